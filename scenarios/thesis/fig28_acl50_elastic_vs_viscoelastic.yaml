# yaml-language-server: $schema=../../schema/kneesim-sweep.schema.json
# Granados (2015), chapter V, the "nervous leg" frequency response: ACL at 50 % strength, elastic against viscoelastic ligaments
# Seated, knee at 90 degrees; the ankle is driven vertically with the thesis Table 6
# amplitudes (A = 0.625 m Hz^2 / f^2) at the Table 6 frequencies 5-40 Hz (the default
# excitation); each case runs from its condition's seated equilibrium until the relative
# amplitude is steady. Run: kneesim run scenarios/thesis/fig28_acl50_elastic_vs_viscoelastic.yaml
#                      (or kneesim sweep --scenario scenarios/thesis/fig28_acl50_elastic_vs_viscoelastic.yaml)
exercise: nervous_leg
description: "ACL at 50 % strength, elastic against viscoelastic ligaments"
knee:
  flexion_deg: 90
steady_state:
  max_duration_s: 4.0          # a case that has not settled by then stops (flagged not steady)
output:
  path: ../../results/thesis/fig28_acl50_elastic_vs_viscoelastic.h5
  save_histories: false         # --save-histories (or true here) keeps full time histories
sweep:
  reference: false             # ligament models compared, not conditions
  models: [elastic, viscoelastic]
  conditions:
    - {deficiencies: {ACL: 0.50}}
