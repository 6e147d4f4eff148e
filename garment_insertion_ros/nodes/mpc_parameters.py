"""mpc_node's parameters: declared from this table (ros/params.py), listed in the README from it
(docs_parameters.py); the ones in LIVE_PARAMETERS apply to the running planner when set."""
from garment_insertion_ros.control.interface import CONTROLLER_NAMES
from garment_insertion_ros.control.planner import PlannerLimits
from garment_insertion_ros.control.task_parameters import TASK_PARAMETER_DOCS
from garment_insertion_ros.ros.params import ParamSpec
from garment_insertion_ros.sim.garments import GARMENT_KINDS

PARAMETERS = (
    ParamSpec('scenario', 'scarf_head', 'scene whose task (body axis, target depth, scale, step budget) is '
              'planned for; config/scenes/<name>.yaml'),
    ParamSpec('scene_origin_in_base', [], 'where the scenario sits in the base frame: the same value as the '
              "fake_robot_node's parameter; empty = its default placement", list_type='double'),
    ParamSpec('axis_origin', [], TASK_PARAMETER_DOCS['axis_origin'], list_type='double'),
    ParamSpec('axis_direction', [0.0, 0.0, -1.0], TASK_PARAMETER_DOCS['axis_direction'], list_type='double'),
    ParamSpec('target_depth', 0.1, TASK_PARAMETER_DOCS['target_depth'], min=0.0, max=5.0),
    ParamSpec('scale', 0.1, TASK_PARAMETER_DOCS['scale'], min=0.001, max=5.0),
    ParamSpec('step_budget', 0, TASK_PARAMETER_DOCS['step_budget'], min=0, max=100000),
    ParamSpec('garment_kind', '', TASK_PARAMETER_DOCS['garment_kind'] + ' (with an explicit axis_origin; a '
              "scenario's garment comes from its scene)", choices=('',) + tuple(GARMENT_KINDS)),
    ParamSpec('garment_permitted_strain', 0.0, TASK_PARAMETER_DOCS['garment_permitted_strain'], min=0.0, max=4.0),
    ParamSpec('controller', 'mpc', 'mpc (the paper), mpc_centroid or visual_feedback (Sec. VII-B baselines)',
              choices=CONTROLLER_NAMES),
    ParamSpec('dynamics', 'remote', 'remote: ask the dynamics_node; in_process: load the model here',
              choices=('remote', 'in_process')),
    ParamSpec('checkpoint', '', 'checkpoint for dynamics=in_process; empty = the shipped one'),
    ParamSpec('control_config', '', 'controller, guard and success YAML (n_candidates, delta, cost weights, '
              'clearance, workspace, ...; lengths in opening radii); empty = the shipped config/control.yaml',
              read_only=True),
    ParamSpec('n_candidates', 0, 'candidate actions per MPC decision, for mpc and mpc_centroid; 0 = the '
              "control config's (512: what the closed-loop tables are measured with); fewer cut the "
              'frame-to-target latency at a cost in insertions', min=0, max=4096, read_only=True),
    ParamSpec('observation_source', 'perception', 'perception (/perception/*) or ground_truth (/sim/*)',
              choices=('perception', 'ground_truth')),
    ParamSpec('base_frame', 'base', 'frame of the clouds, poses and published targets'),
    ParamSpec('control_rate_hz', 10.0, 'watchdog and planning cycle rate', min=0.5, max=100.0),
    ParamSpec('perception_max_age_s', 1.0, 'hold when the newest opening or gripper pose is older than this',
              min=0.05, max=60.0),
    ParamSpec('dynamics_timeout_s', 1.0, 'hold when the dynamics_node has not replied within this',
              min=0.05, max=60.0),
    ParamSpec('motion_timeout_s', 5.0, 'time the robot gets to reach a command before tracking counts',
              min=0.1, max=120.0),
    ParamSpec('command_ack_timeout_s', 10.0, 'with wait_for_robot_settled: end the episode as robot_unresponsive '
              'when /robot/motion_status has not reported the last target this long after it was published '
              '(a target lost on the way); 0 = hold for ever', min=0.0, max=600.0),
    ParamSpec('tracking_tolerance', 0.02, 'hold when a gripper is further than this (m) from the last command '
              'after motion_timeout_s', min=0.001, max=0.5),
    ParamSpec('wait_for_robot_settled', True, 'lock-step with the robot: plan only from an opening and gripper '
              'poses stamped after /robot/motion_status (fake_robot_node) reports the robot settled after the '
              'last command; false (a robot without that topic): the arrival_tolerance and settle_time_s rule',
              read_only=True),
    ParamSpec('arrival_tolerance', 0.005, 'grippers within this (m) of the command have arrived; without '
              'wait_for_robot_settled the next step is planned from the first frame after that', min=1e-4, max=0.1),
    ParamSpec('settle_time_s', 0.2, 'without wait_for_robot_settled: after the grippers arrive, plan from a '
              'frame at least this much later (the cloth settles; the dynamics model predicts the settled state)',
              min=0.0, max=10.0),
    ParamSpec('body_max_age_s', 1.0, 'hold when the newest body cloud arrived longer ago than this (s): with '
              "perception's body tracking (or the simulator's clouds) a fresh cloud comes every frame; 0: any "
              'age (a body captured once and assumed static)', min=0.0, max=3600.0),
    ParamSpec('body_max_offset', 0.15, 'hold when the body cloud centroid is further than this (m) from the '
              "task's body axis (a body far from the expected place)", min=0.0, max=10.0),
    ParamSpec('seed', 0, 'seed of the controller sampling', min=0, max=2 ** 31 - 1),
    ParamSpec('error_log_period_s', 2.0, 'the same kind of error is logged at most once per this period',
              min=0.1, max=600.0),
)
# Parameters that the running planner picks up when set; the others shape the planner at start-up.
LIVE_PARAMETERS = ('control_rate_hz', 'perception_max_age_s', 'body_max_age_s', 'dynamics_timeout_s', 'motion_timeout_s',
                   'command_ack_timeout_s', 'tracking_tolerance', 'arrival_tolerance', 'settle_time_s', 'body_max_offset', 'error_log_period_s')


def planner_limits(p):
    """The planner's watchdog and lock-step limits from the node's parameters."""
    return PlannerLimits(perception_max_age_s=p['perception_max_age_s'], body_max_age_s=p['body_max_age_s'],
                         body_max_offset=p['body_max_offset'], tracking_tolerance=p['tracking_tolerance'],
                         motion_timeout_s=p['motion_timeout_s'],
                         command_ack_timeout_s=p['command_ack_timeout_s'], arrival_tolerance=p['arrival_tolerance'],
                         settle_time_s=p['settle_time_s'])
