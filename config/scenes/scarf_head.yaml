# Scenario 2: a circular scarf around the head. The scarf is SMALLER than the head's girth
# (0.53 m around vs about 0.57 m at the ears) and elastic: it must be hooked on one side first.
# Three settings make it possible at all (results/control/README.md): without
# any one of them neither the MPC nor any of 14 hand-scripted strategies got the scarf on.
name: scarf_head
description: "Circular knitted scarf (narrow, elastic, light), smaller than the head's girth"
scale: 0.085                # real scarf opening radius in metres
body:
  kind: head
  ears: false               # rigid ears stand 3 cm out exactly at the target level and catch the knit,
                            # which folds real ears flat
  position: [0.0, 0.0, 0.0]
  rpy_deg: [0.0, 0.0, 0.0]
body_points: 512
garment:                    # sim/garments.py: the kind's permitted strain sets the guard's gripper range
  kind: scarf               # permitted strain 0.9 (a knitted tube stretches 50-100 %), held stretched by
                            # up to 50 % across the grasp (grasp_stretch 0.5): grippers up to 3.0 radii
                            # apart, as the head at ear level is 2.8 wide with the clearances
opening:
  height: 0.35              # a wide knitted band
  columns: 32
  rows: 4
  mass: 0.3
  stretch_stiffness: 150.0  # elastic: stretches over the head
  bending_stiffness: 10.0
  damping: 0.1
  friction: 0.9
sim:
  strain_limit: 0.9         # a knitted tube stretches 50-100 %; the scripted insertion peaked at 0.58
grippers:
  centre: [0.0, 0.0, 2.5]   # skull top at 1.41
  opening_normal: [0.0, 0.0, 1.0]
  grasp_direction: [0.0, 1.0, 0.0]
  grasp_column: 0
  position_variation: 0.25
  rotation_variation_deg: 25.0
force_injection:            # little extra fabric: small forces
  count: [0, 2]
  magnitude: [0.0, 0.08]
  direction: [0.0, 0.0, -1.0]
  direction_spread: 1.0
camera:
  position: [0.0, 0.0, 8.2] # 0.7 m above the skull centre
  target: [0.0, 0.0, 0.0]
  up: [1.0, 0.0, 0.0]
  width: 640                # a RealSense-class depth stream (the L515 gives 1024 x 768); at 320 x 240 a band
                            # seen edge-on or on the side of the head is 1-2 pixels (results/perception)
  height: 480
  horizontal_fov_deg: 70.0
  depth_noise_m: 0.002
  dropout: 0.01
task:
  axis_origin: [0.0, 0.0, 1.412]    # top of the skull (0.12 m)
  axis_direction: [0.0, 0.0, -1.0]
  target_depth: 1.53                # ears' height: 0.13 m below the top
  step_budget: 50
  delta: 0.3
# From above, the knit's last part is hidden under the head's widest section (results/perception/README.md):
# four cameras 0.7 m from the head's centre, level with it, on +x, -x, +y and -y, show it to perception
# (perception_node extra_cameras; the fake robot publishes them as extra_camera_1 ... extra_camera_4).
extra_cameras:
  - position: [8.235, 0.0, 0.0]
    target: [0.0, 0.0, 0.0]
    up: [0.0, 0.0, 1.0]
    width: 320
    height: 240
    horizontal_fov_deg: 70.0
    depth_noise_m: 0.002
    dropout: 0.01
  - position: [-8.235, 0.0, 0.0]
    target: [0.0, 0.0, 0.0]
    up: [0.0, 0.0, 1.0]
    width: 320
    height: 240
    horizontal_fov_deg: 70.0
    depth_noise_m: 0.002
    dropout: 0.01
  - position: [0.0, 8.235, 0.0]
    target: [0.0, 0.0, 0.0]
    up: [0.0, 0.0, 1.0]
    width: 320
    height: 240
    horizontal_fov_deg: 70.0
    depth_noise_m: 0.002
    dropout: 0.01
  - position: [0.0, -8.235, 0.0]
    target: [0.0, 0.0, 0.0]
    up: [0.0, 0.0, 1.0]
    width: 320
    height: 240
    horizontal_fov_deg: 70.0
    depth_noise_m: 0.002
    dropout: 0.01
