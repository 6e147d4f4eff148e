"""The fake robot's own time through the nodes: with publish_clock the fake robot stamps everything with robot
time and publishes it on /clock, and the planner and the dynamics node run on it (use_sim_time). The
simulation runs slower than real time on a busy machine; on the wall clock a person stepping back under the
scarf then moved slower than max_body_speed to the planner while dragging the garment in the robot's time
(0 of 10 demo runs inserted, strain up to 2.05 against 0.9 while the head moved, results/motion/README.md).
On robot time the planner sees the step at its speed and the grippers follow it."""
from rosgraph_msgs.msg import Clock

from garment_insertion_ros.nodes.dynamics_parameters import SHIPPED_CHECKPOINT
from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.qos import sensor_data_qos
from garment_insertion_ros.sim.garments import garment_defaults
from helpers.polling import wait_until
from node_fixtures import Collector, start_node

SCENARIO = 'scarf_head'


def test_a_person_stepping_back_is_followed_on_the_fake_robots_time(processes, ros_node):
    node = ros_node('sim_time_check')
    monitor = EpisodeMonitor(node, body_topic='/sim/body_points', body_latched=False)
    clock = Collector(node, Clock, '/clock', sensor_data_qos(depth=50))
    # the step back (10 cm, 5 cm/s at its fastest) starts 8 s of robot time in, with the scarf on the head
    start_node(processes, 'fake_robot_node', {'scene': SCENARIO, 'body_motion': 'step_back', 'body_motion_start': 8.0,
                                              'publish_clock': True})
    start_node(processes, 'mpc_node', {'scenario': SCENARIO, 'controller': 'mpc', 'dynamics': 'remote',
                                       'observation_source': 'ground_truth', 'use_sim_time': True})
    start_node(processes, 'dynamics_node', {'checkpoint': str(SHIPPED_CHECKPOINT), 'use_sim_time': True})
    wait_until(lambda: monitor.state().get('state') == 'done' or monitor.sim().get('failure'), 240, interval_s=0.2,
               message='the end of the episode')
    planner, sim = monitor.state(), monitor.sim()
    print(f"\n[robot time] planner {planner.get('result')}, simulator failure {sim.get('failure')}, "
          f"{planner.get('follows')} follow moves, largest strain while the body moved "
          f"{sim.get('max_strain_while_body_moved')}, real-time factor {sim.get('real_time_factor')}")
    assert sim.get('max_strain_while_body_moved') is not None, 'the episode ended before the person moved'
    assert planner.get('follows', 0) > 0, (planner, [s[1:] for s in monitor.planner_states[-8:]])
    limit = garment_defaults('scarf')['strain_limit']
    assert sim['max_strain_while_body_moved'] < limit, f'the person dragged the scarf past its limit: {sim}'
    stamps = [time_msg_to_ns(m.clock) for m in clock.matching(lambda m: True)]
    assert len(stamps) > 10 and stamps == sorted(stamps), 'robot time on /clock, every control period'
