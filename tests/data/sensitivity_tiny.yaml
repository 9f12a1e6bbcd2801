# A short sensitivity study for the tests: one frequency, short runs, few knees.
exercise: nervous_leg
knee: {flexion_deg: 90}
excitation: {frequencies_hz: [80], amplitude_law: table6, ramp_periods: 1}
steady_state: {rtol: 1.0e-2, consecutive_periods: 1, min_periods: 2, max_duration_s: 0.1,
               samples_per_period: 40}
solver: {method: auto, max_step_s: 1.0e-3}
output: {path: results/sensitivity_tiny.h5}
sweep:
  models: [viscoelastic]
  conditions:
    - {deficiencies: {ACL: 0.05}}
  analysis: {modes: false}
  execution: {workers: 1}
sensitivity:
  samples: 8
  parameters: [acl_stiffness, acl_reference_strain, cartilage_stiffness]
  validation: {samples: 2, seed: 1, noise: [0.02], output: results/sensitivity_tiny_val.h5}
