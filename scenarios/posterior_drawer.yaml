# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Posterior drawer test on the default knee: knee held at 90 degrees, 134 N pushing the
# tibia posteriorly along its anterior-posterior axis at the level of the tibial
# tuberosity. Clinical grades: I 0-5 mm, II 5-10 mm, III > 10 mm of posterior translation
# (Harner and Hoher 1998, Am J Sports Med 26:471). Set deficiencies: {PCL: 0} for a tear.
exercise: laxity
description: intact default knee, posterior drawer, 90 deg, 134 N posterior
ligament_model: elastic             # quasi-static: the strain-rate factor is not applied
deficiencies: {}
laxity:
  flexion_deg: 90                   # held knee flexion [deg]
  force_n: -134                     # final force; negative = posterior [N]
  steps: 14
  compressive_load_n: 15
output:
  path: ../results/posterior_drawer.h5
