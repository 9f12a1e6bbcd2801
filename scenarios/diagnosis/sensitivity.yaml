# Sensitivity of the nervous-leg response to the uncertain default knee, and the data the
# diagnosis is built from (docs/diagnosis.md). Each sampled knee runs every condition at
# four frequencies that reach the femur's mode (about 79 Hz intact, linearised); viscoelastic
# ligaments. About 5 s of compute per knee.
exercise: nervous_leg
description: uncertain default knee, intact and four deficiencies, 20-80 Hz
knee:
  flexion_deg: 90
excitation:
  frequencies_hz: [20, 40, 60, 80]
  amplitude_law: table6
  ramp_periods: 2
steady_state:
  rtol: 1.0e-4
  consecutive_periods: 3
  min_periods: 6
  max_duration_s: 2.0
  samples_per_period: 100
solver:
  method: auto
  max_step_s: 1.0e-3
output:
  path: ../../results/sensitivity.h5
sweep:
  models: [viscoelastic]
  reference: true
  conditions:
    - {deficiencies: {ACL: 0.5}}
    - {deficiencies: {ACL: 0.05}}
    - {deficiencies: {PCL: 0}}
    - {deficiencies: {MCL: 0}}
  analysis: {modes: false}
sensitivity:
  samples: 24
  sampling: sobol
  seed: 0
  validation: {samples: 6, seed: 1, noise: [0.02, 0.05], output: ../../results/sensitivity_validation.h5}
