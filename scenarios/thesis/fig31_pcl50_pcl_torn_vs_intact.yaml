# yaml-language-server: $schema=../../schema/kneesim-sweep.schema.json
# Granados (2015), chapter V, the "nervous leg" frequency response: PCL at 50 % strength and torn against the intact knee
# Seated, knee at 90 degrees; the ankle is driven vertically with the thesis Table 6
# amplitudes (A = 0.625 m Hz^2 / f^2) at the Table 6 frequencies 5-40 Hz (the default
# excitation); each case runs from its condition's seated equilibrium until the relative
# amplitude is steady. Run: kneesim run scenarios/thesis/fig31_pcl50_pcl_torn_vs_intact.yaml
#                      (or kneesim sweep --scenario scenarios/thesis/fig31_pcl50_pcl_torn_vs_intact.yaml)
exercise: nervous_leg
description: "PCL at 50 % strength and torn against the intact knee"
knee:
  flexion_deg: 90
steady_state:
  max_duration_s: 4.0          # a case that has not settled by then stops (flagged not steady)
output:
  path: ../../results/thesis/fig31_pcl50_pcl_torn_vs_intact.h5
  save_histories: false         # --save-histories (or true here) keeps full time histories
sweep:
  reference: true
  models: [viscoelastic]
  conditions:
    - {deficiencies: {PCL: 0.50}}
    - {deficiencies: {PCL: 0.0}}
