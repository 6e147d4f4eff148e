# A training-style scene: the paper's ring (radius 1 m in simulation) above a cylinder.
# Copy and edit: body kind can be cylinder|sphere|box (size), head|hand, primitives (parts: list of
# {kind, size, position, orientation}) or mesh (path to OBJ/STL, mesh_scale, concave).
name: train_cylinder
description: "Ring cloth held above a vertical cylinder, as in the training data"
scale: 1.0                  # the paper simulates a 1 m radius ring
body:
  kind: cylinder
  size: [0.5, 2.0]          # radius, length
  position: [0.0, 0.0, 0.0]
  rpy_deg: [0.0, 0.0, 0.0]
body_points: 512
opening:
  height: 0.2
  columns: 32
  rows: 4
  mass: 0.5
  stretch_stiffness: 500.0
  bending_stiffness: 50.0
  damping: 0.1
  friction: 0.5
grippers:
  centre: [0.0, 0.0, 2.2]   # cylinder top at 1.0
  opening_normal: [0.0, 0.0, 1.0]
  grasp_direction: [0.0, 1.0, 0.0]
  grasp_column: 0
  position_variation: 0.3
  rotation_variation_deg: 180.0
force_injection:
  count: [0, 4]
  magnitude: [0.0, 0.3]
  direction: [0.0, 0.0, -1.0]
  direction_spread: 2.0
camera:
  position: [0.0, 0.0, 5.0]
  target: [0.0, 0.0, 0.0]
  up: [1.0, 0.0, 0.0]
  near_m: 0.5
  far_m: 20.0
task:
  axis_origin: [0.0, 0.0, 1.0]
  axis_direction: [0.0, 0.0, -1.0]
  target_depth: 1.0
  step_budget: 30
  delta: 0.3
