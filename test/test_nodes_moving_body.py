"""A person who moves, through all four nodes over DDS with perception in the loop: the fake robot sways the
head, perception tracks it, the planner plans against the moved body. Every published target is re-checked
against the simulator's ground-truth body where it was when the target arrived (not against the cloud the
planner used): none may break a guard rule."""
from garment_insertion_ros.control.guard import segment_distances
from garment_insertion_ros.nodes.dynamics_parameters import SHIPPED_CHECKPOINT
from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor, unsafe_targets
from garment_insertion_ros.control.task_parameters import scenario_task
from helpers.polling import wait_until
from node_fixtures import guard_limits_for, start_node

ARRIVAL = 0.005


def _closest_on_paths(grippers, targets, body):
    """The closest the straight paths from ``grippers`` to ``targets`` come to ``body``."""
    return min(float(segment_distances(start, end[None], body)[0]) for start, end in zip(grippers, targets))


def test_a_swaying_head_through_all_four_nodes_gets_no_unsafe_target_against_the_ground_truth(processes, ros_node):
    scenario = 'gown_head'
    node = ros_node('moving_body_check')
    monitor = EpisodeMonitor(node, body_topic='/sim/body_points', body_latched=False)
    start_node(processes, 'fake_robot_node', {'scene': scenario, 'body_motion': 'slow',
                                              'garment_after_body_capture': True})
    start_node(processes, 'perception_node')
    wait_until(lambda: monitor.grippers is not None and monitor.body is not None and monitor.sim(), 120,
               message='gripper poses, ground-truth body and simulator status at the monitor')
    start_node(processes, 'mpc_node', {'scenario': scenario, 'controller': 'mpc', 'dynamics': 'remote',
                                       'arrival_tolerance': ARRIVAL})
    wait_until(lambda: monitor.state() and node.count_publishers('/bimanual_target') >= 1, 60,
               message='the planner, seen by the monitor')
    start_node(processes, 'dynamics_node', {'checkpoint': str(SHIPPED_CHECKPOINT)})
    shifts = []

    def ended():
        shifts.append(monitor.state().get('body_shift', 0.0))
        return monitor.state().get('state') == 'done' or monitor.sim().get('failure')
    try:
        wait_until(ended, 240, interval_s=0.2, message='the end of the episode')
    except AssertionError as exc:
        raise AssertionError(f'{exc}: planner {monitor.state()}; last states '
                             f'{[s[1:] for s in monitor.planner_states[-8:]]}; simulator {monitor.sim()}') from exc
    assert max(shifts) > 0.005, f'the planner never saw the body move (body_shift {max(shifts)})'
    records = monitor.targets_since(0.0)
    assert len(records) >= 3, (monitor.state(), [s[1:] for s in monitor.planner_states[-10:]])
    limits = guard_limits_for(scenario_task(scenario).scale, scenario)
    unsafe = unsafe_targets(records, limits, slack=ARRIVAL + 1e-4)
    assert unsafe == [], f'{len(unsafe)} of {len(records)} targets break a guard rule against the true body: {unsafe[:5]}'
    # The outcome itself (success, or the cloth caught while the head sways) is the evaluation's business
    # (evaluate-control --motion slow); here it is printed for the record.
    sim = monitor.sim()
    closest = min(_closest_on_paths(r.grippers, r.targets, r.body) for r in records)
    print(f"\n[moving body] planner {monitor.state().get('result')}, simulator failure {sim.get('failure')}, "
          f'success {sim.get("success")}, {len(records)} targets, body shift seen up to {max(shifts) * 1e3:.1f} mm, '
          f'0 unsafe against the ground truth, the paths to them at least {closest * 1e3:.1f} mm from it (clearance '
          f'{limits(records[-1].body).clearance * 1e3:.1f} mm)')
