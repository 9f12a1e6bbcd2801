# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Passive flexion of the default knee: femur fixed, the knee flexed quasi-statically from
# full extension to 120 degrees, the tibia's two translations relaxed to equilibrium under
# its ligaments, the tibio-femoral contact and a small compressive load along the tibia
# (the relaxed shank held by an examiner). Output against flexion: every fibre's length,
# strain and force, the contact force and point on the tibia, the tibial translation.
exercise: passive_flexion
description: intact default knee, passive flexion 0-120 deg, 15 N along the tibia
ligament_model: elastic             # quasi-static: the strain-rate factor is not applied
deficiencies: {}                    # e.g. {ACL: 0} for an ACL-deficient knee
passive_flexion:
  start_deg: 0                      # first flexion [deg]
  stop_deg: 120                     # last flexion [deg]
  step_deg: 5                       # [deg]
  compressive_load_n: 15            # along the tibial long axis [N] (protocol: 10-20 N)
  gravity: false                    # tibial weight (femur vertical) on or off
output:
  path: ../results/passive_flexion.h5
