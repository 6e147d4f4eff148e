# arm_bridge_node (garment_insertion_ros/nodes/arm_bridge_node.py): tool targets -> joint trajectories for
# each arm's ros2_control joint_trajectory_controller, planned, refused and stopped as fake_robot_node does.
# Lengths in metres, base frame (REP 103). Every parameter is documented (with its allowed range) in the
# node's ParamSpecs and in the README.
/**/arm_bridge_node:   # any namespace (--ros-args -r __ns:=/robot1)
  ros__parameters:
    base_frame: base
    left_arm_controller: left_arm_controller     # trajectories on left_arm_controller/joint_trajectory
    right_arm_controller: right_arm_controller
    control_rate_hz: 50.0          # dead-man, stop repetition and motion status checked every 20 ms
    status_rate_hz: 2.0
    joint_state_timeout_s: 0.5     # s: older joint_states refuse every target (robot not ready)
    at_rest_velocity: 0.01         # rad/s: slower on every joint counts as at rest
    settle_time_s: 0.3             # s after the arms stop before the motion status says settled
    goal_tolerance: 0.01           # rad: farther from the trajectory's end counts as still moving ...
    goal_time_s: 1.0               # s: ... for at most this long after the trajectory's end
    stop_message: hold_point       # hold_point (ros2_controllers) or empty (ROS 1 / industrial drivers)
    stop_time_s: 0.1               # s to the hold point; the stop is repeated this often until at rest
    # The planning limits and stop rules: keep them equal to the robot's own (fake_robot_node.yaml).
    speed_scale: 0.3
    max_tool_speed: 0.1
    max_travel: 0.5
    cartesian_step: 0.01
    max_joint_step: 0.35
    ik_position_tolerance: 0.002
    ik_orientation_tolerance: 0.05
    track_orientation: false
    max_target_age_s: 1.0
    deadman_timeout_s: 1.0
    log_period_s: 2.0
