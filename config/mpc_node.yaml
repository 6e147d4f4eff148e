# mpc_node parameters (garment_insertion_ros/nodes/mpc_node.py declares each with its description and range;
# values outside the range are refused at start-up and when set at run time, naming the allowed range).
# Controller, guard and success settings are in config/control.yaml (lengths there in opening radii).
/**/mpc_node:   # any namespace (--ros-args -r __ns:=/robot1)
  ros__parameters:
    scenario: scarf_head            # task (body axis, target depth, scale, step budget) of config/scenes/<name>.yaml
    scene_origin_in_base: []        # same as fake_robot_node's; [] = its default placement
    axis_origin: []                 # set these on a real robot instead of a scenario (m, base frame)
    axis_direction: [0.0, 0.0, -1.0]
    target_depth: 0.1
    scale: 0.1
    step_budget: 0
    garment_kind: ''                # with an explicit axis: gown, scarf, sleeve, jacket, stiff_ring, trouser
    garment_permitted_strain: 0.0   # 0: the garment kind's own
    controller: mpc                 # mpc (the paper) | mpc_centroid | visual_feedback
    dynamics: remote                # remote (dynamics_node over dynamics/request) | in_process
    checkpoint: ''                  # for in_process; '' = the shipped checkpoint
    control_config: ''              # controller/guard/success YAML; '' = config/control.yaml
    n_candidates: 0                 # per decision (mpc, mpc_centroid); 0 = control.yaml's (512), as the tables
    observation_source: perception  # perception (/perception/*) | ground_truth (/sim/*)
    base_frame: base
    control_rate_hz: 10.0           # watchdog period; planning also starts on every new opening
    perception_max_age_s: 1.0       # camera at 10 Hz: 10 frames missing -> hold
    dynamics_timeout_s: 1.0         # 128 candidates take 16 ms median, 27 ms p95 in the pipeline; a wide margin for a loaded machine
    motion_timeout_s: 5.0           # a 0.3-radius step (~2.5 cm) takes < 1 s at the fake robot's 0.1 m/s
    command_ack_timeout_s: 10.0     # lock-step: a target the robot never reports ends the episode (robot_unresponsive)
    tracking_tolerance: 0.02        # m
    wait_for_robot_settled: true    # lock-step on /robot/motion_status (fake_robot_node); false on a robot without it
    arrival_tolerance: 0.005        # m; the fake robot's IK lands within 2 mm (used without wait_for_robot_settled)
    settle_time_s: 0.2              # used without wait_for_robot_settled: wait this long after arrival
    body_max_age_s: 1.0             # s: hold on an older body cloud (perception tracks the body every frame)
    body_max_offset: 0.15           # m from the task axis; a head or a hand is well within this
    seed: 0
    error_log_period_s: 2.0
