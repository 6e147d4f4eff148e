# Scenario 3: a hospital gown's short sleeve around the open-palm hand, fixed horizontally.
# The sleeve is narrow (0.47 m around) and soft; the hand with its spread thumb is wider than it.
name: sleeve_hand
description: "Short gown sleeve (narrow, soft) inserted from the fingertips to the wrist"
scale: 0.075                # real sleeve opening radius in metres
body:
  kind: hand                # palm, four fingers, thumb, wrist/forearm; fingers along +x, palm down
  position: [0.0, 0.0, 0.0] # palm centre
  rpy_deg: [0.0, 0.0, 0.0]
body_points: 512
garment:                    # sim/garments.py: the kind's permitted strain sets the guard's gripper range
  kind: sleeve              # permitted strain 0.25: grippers at most 2.5 radii apart
opening:
  height: 0.25
  columns: 32
  rows: 4
  mass: 0.4
  stretch_stiffness: 300.0
  bending_stiffness: 5.0    # soft thin cotton
  damping: 0.1
  friction: 0.6
sim:
  strain_limit: 0.25
grippers:
  centre: [2.6, 0.0, 0.0]   # in front of the fingertips (middle finger tip at x = 1.73)
  opening_normal: [1.0, 0.0, 0.0]   # opening facing the hand
  grasp_direction: [0.0, 0.0, 1.0]  # one gripper above, one below the hand
  grasp_column: 0
  position_variation: 0.25
  rotation_variation_deg: 20.0
force_injection:            # the rest of the gown hangs from the sleeve
  count: [2, 5]
  magnitude: [0.05, 0.2]
  direction: [0.3, 0.0, -1.0]
  direction_spread: 0.5
camera:                     # L515 in front of the hand, looking back along the arm
  position: [10.0, 0.0, 1.5]  # 0.6 m beyond the fingertips, a little above
  target: [0.0, 0.0, 0.0]
  up: [0.0, 0.0, 1.0]
  width: 640                # a RealSense-class depth stream (the L515 gives 1024 x 768); at 320 x 240 a band
                            # seen edge-on or on the side of the head is 1-2 pixels (results/perception)
  height: 480
  horizontal_fov_deg: 70.0
  depth_noise_m: 0.002
  dropout: 0.01
task:
  axis_origin: [1.733, 0.0, 0.0]    # middle fingertip (0.13 m)
  axis_direction: [-1.0, 0.0, 0.0]  # towards the wrist
  target_depth: 2.333               # wrist: 0.175 m behind the fingertip
  step_budget: 50
  delta: 0.3
