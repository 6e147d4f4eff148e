# Scenario 1 (paper Sec. VII-B): a hospital gown's neck opening around the manikin's head.
# All lengths are normalised by the opening radius (1 = `scale` metres) except camera near/far/noise.
name: gown_head
description: "Hospital gown neck opening (wide, soft, heavy: the rest of the gown pulls it down and back)"
scale: 0.13                 # real neck-opening radius in metres (about 0.82 m around)
body:
  kind: head                # skull, ears, nose and neck of an adult manikin, built in metres / scale
  position: [0.0, 0.0, 0.0] # skull centre; the face looks along +x
  rpy_deg: [0.0, 0.0, 0.0]
body_points: 512
garment:                    # sim/garments.py: the kind's permitted strain sets the guard's gripper range
  kind: gown                # permitted strain 0.2: grippers at most 2.4 radii apart
opening:
  height: 0.25              # hem band width
  columns: 32
  rows: 4
  mass: 0.5
  stretch_stiffness: 500.0
  bending_stiffness: 20.0   # soft cotton
  damping: 0.1
  friction: 0.9             # the manikin has human-like hair: high friction
sim:
  strain_limit: 0.2
grippers:
  centre: [0.0, 0.0, 2.0]   # held above the head (skull top at 0.92)
  opening_normal: [0.0, 0.0, 1.0]
  grasp_direction: [0.0, 1.0, 0.0]   # one gripper on each side of the head
  grasp_column: 0
  position_variation: 0.25
  rotation_variation_deg: 25.0
force_injection:            # the rest of the gown: hangs down and towards the back (-x)
  count: [4, 8]
  magnitude: [0.05, 0.25]
  direction: [-0.5, 0.0, -1.0]
  direction_spread: 0.4
camera:                     # L515 above the head, looking down, face towards the image top
  position: [0.0, 0.0, 5.4] # 0.7 m above the skull centre
  target: [0.0, 0.0, 0.0]
  up: [1.0, 0.0, 0.0]
  width: 640                # a RealSense-class depth stream (the L515 gives 1024 x 768); at 320 x 240 a band
                            # seen edge-on or on the side of the head is 1-2 pixels (results/perception)
  height: 480
  horizontal_fov_deg: 70.0
  depth_noise_m: 0.002
  dropout: 0.01
task:
  axis_origin: [0.0, 0.0, 0.923]    # top of the skull
  axis_direction: [0.0, 0.0, -1.0]  # dressed from above
  target_depth: 1.0                 # down to the ears' height (0.13 m)
  step_budget: 40
  delta: 0.3
