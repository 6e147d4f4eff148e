# Generator overrides for the "materials" training set (garment-insertion generate --config this file).
# The paper trains on one cloth. The dressing scenes range from a thin cotton sleeve (bending stiffness 5,
# stretch 300) to a quilted jacket (150, 800), while the default ring is 50 / 500. Here each rollout draws
# its cloth from a grid of bending x stretch stiffness spanning that range (a grid, not the scenes' own
# values). Everything else is the default GeneratorConfig.
ring_variants:
  - {bending_stiffness: 5.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 5.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 5.0, stretch_stiffness: 800.0}
  - {bending_stiffness: 15.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 15.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 15.0, stretch_stiffness: 800.0}
  - {bending_stiffness: 50.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 50.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 50.0, stretch_stiffness: 800.0}
  - {bending_stiffness: 150.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 150.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 150.0, stretch_stiffness: 800.0}
