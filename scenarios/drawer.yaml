# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Ligament drawer test of Granados (2015), section 4.6.4, on the default knee.
# Standing (full extension), femur fixed; the tibia is displaced posteriorly and anteriorly
# relative to the femur, 0-2 cm each way, quasi-statically (elastic fibres, Eqs. 35-37).
# Output per displacement: X and Y components of every fibre force on the tibia, the sum of
# ligament moments about the tibial centre of mass, the contact force (thesis Figs. 13-15).
exercise: drawer
description: intact default knee, held drawer (pure translation), -20 to +20 mm
ligament_model: elastic             # quasi-static: the strain-rate factor is not applied
deficiencies: {}                    # e.g. {ACL: 0} for an ACL-deficient knee
drawer:
  max_displacement_mm: 20           # each way [mm] (thesis: 0-2 cm)
  step_mm: 2                        # [mm]; or give displacements_mm: [-20, -10, 0, 5, 10]
  mode: held                        # held: proximal-distal position and rotation kept at the
                                    #   standing pose; relaxed: they relax to equilibrium
  gravity: false                    # tibial weight (hanging shank) on or off
  standing: reference               # reference: frames coincident (Table 5 pose);
                                    #   equilibrium: relaxed at zero displacement
output:
  path: ../results/drawer.h5
