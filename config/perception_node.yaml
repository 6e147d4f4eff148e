# perception_node parameters (garment_insertion_ros/nodes/perception_node.py declares each with its range).
# The algorithm's own settings (colour ranges, N_o, MLS radius...) are in config/perception.yaml.
perception_node:
  ros__parameters:
    output_frame: base                # base (the planner's frame, through /camera/pose) or camera
    base_frame: base
    perception_config: ''             # empty: config/perception.yaml
    anchor_grippers: true             # pin the grasped points of the ordering to /ee_poses (frame-history independent)
    sync_tolerance_s: 0.02            # the simulated camera stamps colour and depth identically
    error_log_period_s: 2.0
