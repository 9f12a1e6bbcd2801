# yaml-language-server: $schema=../schema/kneesim-scenario.schema.json
# Seated static equilibrium with hip and ankle pinned (thesis section 5.4, target C1).
exercise: static_equilibrium
description: default knee at 90 degrees flexion; the ankle reaction should be 78.5 N
knee:
  flexion_deg: 90
output:
  path: ../results/static_equilibrium.h5
