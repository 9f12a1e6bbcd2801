# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Lachman test (KT-1000 arthrometer) on the default knee: knee held at 25 degrees, a force
# on the tibia along its anterior axis at the level of the tibial tuberosity, ramped to
# 134 N. A side-to-side difference of 3 mm or more at 134 N indicates an ACL rupture
# (Daniel et al. 1985, Am J Sports Med 13:401). Set deficiencies: {ACL: 0} for the torn knee.
exercise: laxity
description: intact default knee, Lachman test, 25 deg, 134 N anterior
ligament_model: elastic             # quasi-static: the strain-rate factor is not applied
deficiencies: {}
laxity:
  flexion_deg: 25                   # held knee flexion [deg]
  force_n: 134                      # final force, anterior positive [N]
  steps: 14                         # equal force steps [-]
  compressive_load_n: 15            # keeps the joint closed [N]
output:
  path: ../results/lachman.h5
