# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Knee extension from the seated position, Granados (2015) chapter VI, on the default knee.
# Femur fixed horizontally; tibia and patella free in the plane. Starting pose: the seated
# equilibrium at 90 deg (hip and ankle pinned, thesis 6.4) with the patella solved under the
# quadriceps force; from t = 0 the ankle support is withdrawn over release_s and the
# quadriceps force follows the table of force against knee flexion. The run stops at full
# extension (knee flexion 0) or at max_duration_s.
#
# The thesis's set-up (section 6.4): undamped contact and the ankle released at once, so the
# raw forces ripple (the tibia and the patella ring on their ligaments, tendon and contact)
# and the robust LOESS smoothing (MATLAB rloess, span 0.3) is what the thesis plotted.
# knee_extension.yaml is the damped, gently started run that is smooth without filtering.
exercise: knee_extension
description: intact default knee, 90 deg to full extension, thesis set-up (undamped, sudden)
ligament_model: viscoelastic        # fibres and patellar tendon (PCLant response, thesis 4.5.9)
deficiencies: {}                    # e.g. {ACL: 0.05} for an ACL-deficient extension
solver:
  method: dopri5                    # non-stiff here: dopri5 is faster than rosenbrock23
  rtol: 1.0e-6
  atol: 1.0e-9
knee_extension:
  start_flexion_deg: 90             # [deg]
  max_duration_s: 3.0               # [s]
  sample_interval_s: 0.002          # [s]
  release_s: 0                      # [s] sudden release, as the thesis
  # quadriceps force table: default = kneesim/parameters/data/quadriceps_force.csv
  # (derivation in its header). Either inline rows [flexion_deg, force_n]:
  #   quadriceps_table: [[0, 500], [45, 380], [90, 40]]
  # or a CSV file (header flexion_deg,force_n), relative to this file:
  #   quadriceps_csv: my_quadriceps.csv
  smoothing: true                   # also store robust LOESS (span 0.3, as MATLAB rloess)
  smoothing_span: 0.3
output:
  path: ../results/knee_extension_thesis.h5
