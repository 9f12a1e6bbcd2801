# yaml-language-server: $schema=../../schema/kneesim-sweep.schema.json
# Granados (2015), chapter V, the "nervous leg" frequency response: ACL at 10 % and 5 % strength against the intact knee (targets C2, C3, C4)
# Seated, knee at 90 degrees; the ankle is driven vertically with the thesis Table 6
# amplitudes (A = 0.625 m Hz^2 / f^2) at the Table 6 frequencies 5-40 Hz (the default
# excitation); each case runs from its condition's seated equilibrium until the relative
# amplitude is steady. Run: kneesim run scenarios/thesis/fig30_acl10_acl5_vs_intact.yaml
#                      (or kneesim sweep --scenario scenarios/thesis/fig30_acl10_acl5_vs_intact.yaml)
exercise: nervous_leg
description: "ACL at 10 % and 5 % strength against the intact knee (targets C2, C3, C4)"
knee:
  flexion_deg: 90
steady_state:
  max_duration_s: 4.0          # a case that has not settled by then stops (flagged not steady)
output:
  path: ../../results/thesis/fig30_acl10_acl5_vs_intact.h5
  save_histories: false         # --save-histories (or true here) keeps full time histories
sweep:
  reference: true              # intact knee: C4, no peak in 5-40 Hz
  models: [viscoelastic]
  conditions:
    - {deficiencies: {ACL: 0.10}}    # C2: peak at 37 +- 2 Hz
    - {deficiencies: {ACL: 0.05}}    # C3: peak near 32 +- 2 Hz, higher than at 10 %
