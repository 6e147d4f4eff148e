"""Two robots in one ROS graph: each stack (fake_robot_node + mpc_node) runs in its own namespace
(``--ros-args -r __ns:=/robotN``, nothing else changed), both planners ask one shared dynamics_node, and
neither robot executes the other planner's targets nor does a planner take the other's predictions."""
import json
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseArray
from std_msgs.msg import String

from garment_insertion_ros.nodes.dynamics_parameters import SHIPPED_CHECKPOINT
from garment_insertion_ros.ros.qos import command_qos
from helpers.polling import wait_until
from node_fixtures import Collector, start_node

# namespace: (scene seed, candidates). Different starts give different targets; different batch sizes make a
# reply taken by the wrong planner visible (its shape would not match the request).
STACKS = {'/robot1': (0, 64), '/robot2': (1, 48)}
BAGS = Path(__file__).resolve().parents[1] / 'bags'
SHARED_DYNAMICS = {'dynamics/request': '/dynamics/request', 'dynamics/reply': '/dynamics/reply'}


def test_two_namespaced_stacks_share_a_graph_and_a_dynamics_node_without_cross_talk(processes, ros_node):
    node = ros_node('namespace_check')
    start_node(processes, 'dynamics_node', {'checkpoint': str(SHIPPED_CHECKPOINT)})
    seen = {}
    for namespace, (seed, candidates) in STACKS.items():
        start_node(processes, 'fake_robot_node', {'scene': 'gown_head', 'seed': seed}, {'__ns': namespace})
        start_node(processes, 'mpc_node', {'scenario': 'gown_head', 'controller': 'mpc', 'dynamics': 'remote',
                                           'observation_source': 'ground_truth', 'n_candidates': candidates},
                   dict(SHARED_DYNAMICS, __ns=namespace))
        seen[namespace] = {'targets': Collector(node, PoseArray, f'{namespace}/bimanual_target', command_qos(100)),
                           'planner': Collector(node, String, f'{namespace}/mpc_node/status', 10),
                           'robot': Collector(node, String, f'{namespace}/sim/task_status', 10)}

    def status(namespace, kind):
        last = seen[namespace][kind].last()
        return json.loads(last.data) if last is not None else {}
    wait_until(lambda: all(seen[ns]['targets'].count() >= 3 for ns in STACKS), 240, interval_s=0.2,
               message=f'3 targets from each planner ({[status(ns, "planner") for ns in STACKS]})')
    assert node.count_publishers('/bimanual_target') == 0, 'a node outside the namespaces'
    assert node.count_subscribers('/robot1/dynamics/request') == 0, 'the planners use the shared dynamics topics'

    for namespace in STACKS:
        def caught_up():
            planner, robot = status(namespace, 'planner'), status(namespace, 'robot')
            return robot.get('commands_accepted', 0) + robot.get('commands_refused', 0) >= planner.get('published', 0)
        wait_until(caught_up, 30, message=f'{namespace} robot answering every target of its planner')
        planner, robot = status(namespace, 'planner'), status(namespace, 'robot')
        # Each robot counts exactly its own planner's targets (another planner's would add to its count), and
        # each planner only planned from the shared model's replies to its own requests.
        assert robot['commands_accepted'] + robot['commands_refused'] <= planner['published'] + 1, (robot, planner)
        assert planner['robot_refusals'] == 0 and planner['state'] in ('moving', 'done'), planner
        reasons = [json.loads(m.data).get('hold_reason') or '' for m in seen[namespace]['planner'].messages]
        assert not [r for r in reasons if 'dynamics reply' in r], f'{namespace} took another planner\'s reply'
    first = {ns: np.array([[p.position.x, p.position.y, p.position.z] for p in seen[ns]['targets'].messages[0].poses])
             for ns in STACKS}
    assert np.abs(first['/robot1'] - first['/robot2']).max() > 1e-3, 'the two stacks planned different moves'


def test_a_bag_replayed_into_a_namespace_reaches_the_perception_of_that_namespace_only(processes, ros_node):
    from sensor_msgs.msg import PointCloud2

    from garment_insertion_ros.ros.qos import sensor_data_qos
    node = ros_node('namespaced_replay_check')
    inside = Collector(node, PointCloud2, '/robot1/perception/opening_points', sensor_data_qos())
    outside = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    start_node(processes, 'perception_node', remaps={'__ns': '/robot1'})
    wait_until(lambda: node.count_subscribers('/robot1/camera/color/image_raw') >= 1, 60,
               message='perception_node subscribed in /robot1')
    player = start_node(processes, 'bag_player_node', {'bag': str(BAGS / 'gown_head'), 'rate': 2.0},
                        {'__ns': '/robot1'})
    assert player.wait(timeout_s=120) == 0, player.output
    wait_until(lambda: inside.count() >= 5, 30, message='openings perceived in /robot1')
    assert outside.count() == 0, 'the namespaced replay leaked into the root namespace'
