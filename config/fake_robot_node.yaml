# fake_robot_node (garment_insertion_ros/nodes/fake_robot_node.py): the simulated Baxter-like robot,
# RGB-D camera and cloth scene. Lengths in metres, base frame (REP 103). Every parameter is documented
# (with its allowed range) in the node's ParamSpecs and in the README.
/**/fake_robot_node:   # any namespace (--ros-args -r __ns:=/robot1)
  ros__parameters:
    scene: scarf_head              # config/scenes/<name>.yaml, or a scene YAML path
    seed: 0                        # initial state rebuilt by /sim/reset
    body_motion: scene             # the scene's own motion section (static without one), or a profile
    body_motion_speed: 0.0         # 0: the profile's (or scene's) own speed
    body_motion_start: -1.0        # s of robot time after a reset; negative: the profile's (or scene's) own start
    scene_origin_in_base: []       # [] = default placement: dressing motion centred 0.65 m in front of the base
    base_frame: base
    camera_frame: camera_color_optical_frame
    start_running: true
    control_rate_hz: 50.0          # arm control period 20 ms; /joint_states and /ee_poses at this rate
    camera_rate_hz: 10.0           # RGB-D + ground-truth clouds
    status_rate_hz: 2.0
    depth_encoding: 16UC1          # 16UC1 (mm) like the RealSense driver, or 32FC1 (m)
    garment_after_body_capture: false  # true: the camera shows the body alone until perception_node's body
                                   # cloud arrives (the demo does this: the body captured before the garment)
    publish_clock: false           # true: robot time on /clock and in every stamp (other nodes: use_sim_time:=true)
    speed_scale: 0.3               # 30 % of Baxter's joint velocity limits (1.5 rad/s shoulder/elbow, 4 rad/s wrist)
    max_tool_speed: 0.1            # m/s: quasi-static, about the simulator's own gripper speed at these scales
    max_travel: 0.5                # m: a target farther from the current tool point is refused
    cartesian_step: 0.01           # m between IK waypoints along the straight tool paths
    max_joint_step: 0.35           # rad between neighbouring waypoints, else refused (singularity / flip)
    ik_position_tolerance: 0.002   # m: FK of the IK solution must land this close, else unreachable
    ik_orientation_tolerance: 0.05 # rad, only with track_orientation
    track_orientation: false       # the cloth grippers are points: position-only IK by default
    settle_chunk_steps: 20         # cloth settling steps per control period after a motion: 20 x 1 ms = the
                                   # 20 ms period, so the cloth settles in real time (when the CPU keeps up)
    settle_max_steps: 1500         # ... and at most this many in all (the simulator's own settle cap)
    max_target_age_s: 1.0          # s: a target stamped earlier than this before it starts is refused
    deadman_timeout_s: 1.0         # s: a motion halts without a target or /robot/heartbeat for this long
    cartesian_targets: true        # false: only joint trajectories (e.g. from arm_bridge_node) move the arms
    log_period_s: 2.0
