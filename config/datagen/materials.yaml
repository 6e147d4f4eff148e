# Generator overrides for the "materials" training set (garment-insertion generate --config this file).
# The paper trains on one cloth. The dressing scenes range from a thin cotton sleeve (bending stiffness 5,
# stretch 300) to a quilted jacket (150, 800), while the default ring is 50 / 500. Here each rollout draws
# its cloth from a grid of bending x stretch stiffness spanning that range (a grid, not the scenes' own
# values; 11 cells, see below). Everything else is the default GeneratorConfig.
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
  # not {bending_stiffness: 150, stretch_stiffness: 800}: with damping 0.1 PyBullet blew up in all 7 of its first
  # rollouts (its hanging shape was already twisted); the jacket scene has that cloth with damping 0.2
# Soft cloth stretches more under its own weight and the injected forces. With the default 15 % edge-strain
# limit 11 of the first 53 rollouts ended as "blow-ups" (the 150 / 800 cell above among them); 25 % is the
# sleeve scene's own limit.
sim:
  strain_limit: 0.25
