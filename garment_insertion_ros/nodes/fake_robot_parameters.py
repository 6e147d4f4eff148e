"""fake_robot_node's parameters (declared from this table, listed in the README by docs_parameters.py) and
the simulated robot they describe."""
from garment_insertion_ros.robot.fake_robot import FakeRobot, FakeRobotConfig
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.ros.motion_parameters import MOTION_PARAMETERS, STOP_PARAMETERS
from garment_insertion_ros.ros.params import ParamSpec
from garment_insertion_ros.sim.body_motion import PROFILES as MOTION_PROFILES

PARAMETERS = (
    ParamSpec('scene', 'scarf_head', 'scenario: a name in config/scenes/ (e.g. scarf_head) or a scene YAML path',
              read_only=True),
    ParamSpec('seed', 0, 'seed of the initial state that /fake_robot_node/reset rebuilds', min=0, max=2 ** 31 - 1),
    ParamSpec('body_motion', 'scene', "motion of the body on robot time (sim/body_motion.py); scene: the scene's "
              'motion section (static without one)', choices=('scene',) + MOTION_PROFILES, read_only=True),
    ParamSpec('body_motion_speed', 0.0, 'speed of body_motion (m/s for drifts and translations, rad/s for nod and '
              "turn); 0: the profile's (or scene's) own", min=0.0, max=10.0, read_only=True),
    ParamSpec('body_motion_start', -1.0, 'robot time (s) after a reset at which body_motion starts; negative: '
              "the profile's (or scene's) own", min=-1.0, max=3600.0, read_only=True),
    ParamSpec('scene_origin_in_base', [], 'position [x, y, z] (m, base frame) of the simulator origin (its axes '
              'are parallel to the base axes); empty: the default placement in front of the robot '
              '(robot.frames.default_scene_origin)', list_type='double', read_only=True),
    ParamSpec('base_frame', 'base', 'frame_id of the robot base (poses, targets, clouds)', read_only=True),
    ParamSpec('camera_frame', 'camera_color_optical_frame', 'frame_id of the images and CameraInfo',
              read_only=True),
    ParamSpec('start_running', True, 'run the simulation from start-up (else wait for /fake_robot_node/set_running)',
              read_only=True),
    ParamSpec('control_rate_hz', 50.0, 'arm control and joint-state rate (robot time per tick = 1/rate)',
              min=1.0, max=500.0, read_only=True),
    ParamSpec('camera_rate_hz', 10.0, 'RGB-D frame rate (and ground-truth clouds)', min=0.1, max=60.0,
              read_only=True),
    ParamSpec('status_rate_hz', 2.0, '/sim/task_status rate', min=0.1, max=50.0, read_only=True),
    ParamSpec('publish_clock', False, 'publish robot time on /clock and stamp every message with it (run the '
              'other nodes with use_sim_time:=true): when the simulation runs slower than real time, rates, '
              "timeouts and a moving person's speed are then measured in the robot's time, as on a real robot",
              read_only=True),
    ParamSpec('garment_after_body_capture', False, 'the camera shows the body alone until perception/body_points '
              'arrives, then the garment too: the body captured before the robot brings the garment in, as on a '
              'real robot (a body captured with the garment in view misses what the garment hides)',
              read_only=True),
    ParamSpec('depth_encoding', '16UC1', 'aligned depth encoding (REP 118): 16UC1 millimetres or 32FC1 metres',
              choices=('16UC1', '32FC1'), read_only=True),
    *MOTION_PARAMETERS,
    ParamSpec('settle_chunk_steps', 20, 'simulator steps of cloth settling per control period after a '
              'motion (bounds the work per tick)', min=1, max=5000, read_only=True),
    ParamSpec('settle_max_steps', 1500, 'cloth settling after a motion stops after this many simulator steps',
              min=0, max=100000, read_only=True),
    *STOP_PARAMETERS,
    ParamSpec('cartesian_targets', True, 'subscribe bimanual_target and the per-arm target poses; false: only '
              'joint trajectories on <arm>_arm_controller/joint_trajectory move the arms', read_only=True),
    ParamSpec('log_period_s', 2.0, 'the same kind of refusal or error is logged at most once per this period',
              min=0.1, max=600.0),
)


def build_robot(params):
    """The FakeRobot for the node's parameters (scene loaded, arms ready, not yet reset)."""
    from garment_insertion_ros.robot.sim_adapter import open_scene
    env, scene, task_monitor_factory = open_scene(params['scene'], params['body_motion'], params['body_motion_speed'],
                                                  params['body_motion_start'])
    frame = scene_frame_for(scene, params['scene_origin_in_base'])
    config = FakeRobotConfig(
        control_period_s=1.0 / params['control_rate_hz'], speed_scale=params['speed_scale'],
        max_tool_speed_mps=params['max_tool_speed'], cartesian_step_m=params['cartesian_step'],
        max_joint_step_rad=params['max_joint_step'], max_travel_m=params['max_travel'],
        ik_position_tolerance_m=params['ik_position_tolerance'],
        ik_orientation_tolerance_rad=params['ik_orientation_tolerance'],
        track_orientation=params['track_orientation'], settle_chunk_steps=params['settle_chunk_steps'],
        settle_max_steps=params['settle_max_steps'])
    return FakeRobot(env, frame, config, task_monitor_factory=task_monitor_factory)
