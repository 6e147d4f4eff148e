# perception_node parameters (garment_insertion_ros/nodes/perception_node.py declares each with its range).
# The algorithm's own settings (N_o, MLS radius, depth gating...) are in config/perception.yaml; the colour
# ranges below replace that file's (learn them from one frame: ros2 service call
# /perception_node/calibrate_garment std_srvs/srv/Trigger).
/**/perception_node:   # any namespace (--ros-args -r __ns:=/robot1)
  ros__parameters:
    output_frame: base                # base (the planner's frame, through /camera/pose) or camera
    base_frame: base
    perception_config: ''             # empty: config/perception.yaml
    anchor_grippers: true             # pin the grasped points of the ordering to /ee_poses (frame-history independent)
    sync_tolerance_s: 0.02            # the simulated camera stamps colour and depth identically
    error_log_period_s: 2.0
    colour_transport: raw             # compressed: image_raw/compressed (a bag recorded compressed)
    depth_transport: raw              # compressedDepth: image_raw/compressedDepth
    camera_info_wait_s: 1.0           # a frame before the first CameraInfo is held this long, not dropped
    extra_cameras: []                 # cameras beside the body (e.g. [extra_camera_1, extra_camera_2]): their view
                                      # of the band fills what the main camera cannot see
    extra_camera_max_age_s: 0.25
    body_capture_wait_s: 2.0          # with body.carve_with_side_cameras: how long the capture waits for their frames
    # Garment colour, OpenCV HSV (H 0..179, S and V 0..255); hue_min > hue_max wraps around 0: the sim's red.
    garment_hue_min: 172
    garment_saturation_min: 150
    garment_value_min: 40
    garment_hue_max: 6
    garment_saturation_max: 255
    garment_value_max: 255
    garment_extra_hsv_ranges: []      # other colours of a striped / two-tone garment, 6 per range: h s v min, h s v max
    occluder_hsv_ranges: [18, 120, 40, 35, 255, 255]   # the yellow grippers (their pixels bridge, give no depth)
    # Body tracking (nodes/body_tracking_publisher.py declares them, with their ranges and meaning)
    body_tracking: true
    body_tracking_period_s: 0.0
    body_tracking_min_points: 60
    body_tracking_min_fitness: 0.5
    body_tracking_max_rmse: 0.006
    body_tracking_max_speed: 0.5
    body_tracking_max_angular_speed: 2.0
