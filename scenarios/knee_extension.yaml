# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Knee extension from the seated position, Granados (2015) chapter VI, on the default knee.
# Femur fixed horizontally; tibia and patella free in the plane. Starting pose: the seated
# equilibrium at 90 deg (hip and ankle pinned, thesis 6.4) with the patella solved under the
# quadriceps force; from t = 0 the ankle support is withdrawn over release_s and the
# quadriceps force follows the table of force against knee flexion. The run stops at full
# extension (knee flexion 0) or at max_duration_s.
#
# Smooth without filtering: damped contact (both pairs, beta = 10 s/m) and the gentle start
# (docs/model.md "Gentle start and contact damping"). knee_extension_thesis.yaml is the thesis's undamped set-up
# with the sudden release, whose raw forces ripple and need the LOESS smoothing.
exercise: knee_extension
description: intact default knee, 90 deg to full extension, default quadriceps table, damped
ligament_model: viscoelastic        # fibres and patellar tendon (PCLant response, thesis 4.5.9)
deficiencies: {}                    # e.g. {ACL: 0.05} for an ACL-deficient extension
solver:
  method: dopri5                    # non-stiff here: dopri5 is faster than rosenbrock23
  rtol: 1.0e-6
  atol: 1.0e-9
parameters:
  overrides:
    # CALIBRATED for smoothness (docs/model.md "Gentle start and contact damping"): on the
    # default knee the raw PF force ripple above ~100 Hz is 0.14 N rms (0.33 N with the
    # thesis's undamped set-up), TF 0.40 N rms (2.49 N); beta = 20 s/m removes no more
    # (0.136 N PF); full extension 2.9 % later (0.985 s against 0.957 s).
    contact.tibiofemoral.damping_s_per_m: 10.0      # [s/m]
    contact.patellofemoral.damping_s_per_m: 10.0    # [s/m]
knee_extension:
  start_flexion_deg: 90             # [deg]
  max_duration_s: 3.0               # [s]
  sample_interval_s: 0.002          # [s]
  release_s: 0.2                    # [s] withdrawal of the starting support; 0 = sudden
  # quadriceps force table: default = the parameter set's (lenhart2015:
  # kneesim/parameters/data/quadriceps_force_lenhart2015.csv)
  # (derivation in its header). Either inline rows [flexion_deg, force_n]:
  #   quadriceps_table: [[0, 500], [45, 380], [90, 40]]
  # or a CSV file (header flexion_deg,force_n), relative to this file:
  #   quadriceps_csv: my_quadriceps.csv
  smoothing: true                   # also store robust LOESS (span 0.3, as MATLAB rloess)
  smoothing_span: 0.3
output:
  path: ../results/knee_extension.h5
