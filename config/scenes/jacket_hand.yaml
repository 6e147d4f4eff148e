# Scenario 4: a sleeveless jacket's arm opening around the hand: wide and stiff, the easy case.
name: jacket_hand
description: "Sleeveless jacket armhole (wide, stiff) inserted from the fingertips to the wrist"
scale: 0.12                 # real armhole radius in metres (0.75 m around)
body:
  kind: hand
  position: [0.0, 0.0, 0.0]
  rpy_deg: [0.0, 0.0, 0.0]
body_points: 512
garment:                    # sim/garments.py: the kind's permitted strain sets the guard's gripper range
  kind: jacket              # permitted strain 0.15: grippers at most 2.3 radii apart
opening:
  height: 0.2
  columns: 32
  rows: 4
  mass: 0.6
  stretch_stiffness: 800.0
  bending_stiffness: 150.0  # stiff quilted fabric keeps its shape
  damping: 0.2
  friction: 0.5
sim:
  strain_limit: 0.15
grippers:
  centre: [2.0, 0.0, 0.0]   # fingertip at x = 1.08
  opening_normal: [1.0, 0.0, 0.0]
  grasp_direction: [0.0, 0.0, 1.0]
  grasp_column: 0
  position_variation: 0.25
  rotation_variation_deg: 20.0
force_injection:            # the jacket's body pulls the armhole down and back
  count: [2, 5]
  magnitude: [0.05, 0.25]
  direction: [0.3, 0.0, -1.0]
  direction_spread: 0.5
camera:
  position: [6.5, 0.0, 1.0] # 0.65 m beyond the fingertips
  target: [0.0, 0.0, 0.0]
  up: [0.0, 0.0, 1.0]
  width: 640                # a RealSense-class depth stream (the L515 gives 1024 x 768); at 320 x 240 a band
                            # seen edge-on or on the side of the head is 1-2 pixels (results/perception)
  height: 480
  horizontal_fov_deg: 70.0
  depth_noise_m: 0.002
  dropout: 0.01
task:
  axis_origin: [1.083, 0.0, 0.0]    # middle fingertip
  axis_direction: [-1.0, 0.0, 0.0]
  target_depth: 1.458               # wrist: 0.175 m behind the fingertip
  step_budget: 40
  delta: 0.3
