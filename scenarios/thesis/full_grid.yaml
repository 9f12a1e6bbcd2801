# yaml-language-server: $schema=../../schema/kneesim-sweep.schema.json
# Granados (2015), chapter V, the "nervous leg" frequency response: the whole chapter V grid: 8 conditions x 2 ligament models x 12 frequencies = 192 cases (benchmarks/bench_sweep.py)
# Seated, knee at 90 degrees; the ankle is driven vertically with the thesis Table 6
# amplitudes (A = 0.625 m Hz^2 / f^2) at the Table 6 frequencies 5-40 Hz (the default
# excitation); each case runs from its condition's seated equilibrium until the relative
# amplitude is steady. Run: kneesim run scenarios/thesis/full_grid.yaml
#                      (or kneesim sweep --scenario scenarios/thesis/full_grid.yaml)
exercise: nervous_leg
description: "the whole chapter V grid: 8 conditions x 2 ligament models x 12 frequencies = 192 cases (benchmarks/bench_sweep.py)"
knee:
  flexion_deg: 90
steady_state:
  max_duration_s: 4.0          # a case that has not settled by then stops (flagged not steady)
output:
  path: ../../results/thesis/full_grid.h5
  save_histories: false         # --save-histories (or true here) keeps full time histories
sweep:
  reference: true
  models: [elastic, viscoelastic]
  conditions:
    - {deficiencies: {ACL: 0.50}}
    - {deficiencies: {ACL: 0.10}}
    - {deficiencies: {ACL: 0.05}}
    - {deficiencies: {PCL: 0.50}}
    - {deficiencies: {PCL: 0.0}}
    - {deficiencies: {MCL: 0.0}}
    - {deficiencies: {LCL: 0.0}}
