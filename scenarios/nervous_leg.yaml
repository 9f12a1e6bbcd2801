# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# The "nervous leg" test of Granados (2015), chapter V, on the default knee.
# Seated, knee at 90 degrees; the ankle is driven vertically with the Table 6 amplitudes
# (A = 0.625 m Hz^2 / f^2); the output is the femur's relative amplitude per frequency.
exercise: nervous_leg
description: intact default knee, viscoelastic ligaments, a coarse 5-40 Hz sweep
ligament_model: viscoelastic        # elastic | viscoelastic
deficiencies: {}                    # e.g. {ACL: 0.05} or {ACL: "5%"}
knee:
  flexion_deg: 90
excitation:
  frequencies_hz: [5, 10, 20, 30, 40]
  amplitude_law: table6
  ramp_periods: 2                   # C2 ramp of the excitation [periods]
steady_state:
  rtol: 1.0e-4                      # amplitude change per period that counts as steady [-]
  consecutive_periods: 3
  min_periods: 6
  max_duration_s: 4.0
  samples_per_period: 100
solver:
  method: auto                      # dopri5; rosenbrock23 for stiff knees (granados2015_table5)
  max_step_s: 1.0e-3
output:
  path: ../results/nervous_leg.h5
  save_histories: true
