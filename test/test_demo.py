"""``garment-insertion demo`` as a user runs it: separate node processes, progress, a result that is the
simulator's ground truth (never made up), a figure, and Ctrl-C stopping every process."""
import json
import os
import re
import signal

from std_msgs.msg import String

from garment_insertion_ros.commands.demo import progress_line
from helpers.polling import wait_until
from node_fixtures import Collector


def _pids(output):
    return {name: int(pid) for name, pid in re.findall(r'started (\w+) \(pid (\d+)\)', output)}


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_demo_ends_with_the_ground_truth_result_and_a_figure(processes, ros_node, ros_domain_id, tmp_path):
    sim_status = Collector(ros_node('demo_observer'), String, '/sim/task_status', 10)
    demo = processes.script('garment-insertion', 'demo', '--scenario', 'scarf_head', '--controller',
                            'visual_feedback', '--output', tmp_path, '--domain-id', ros_domain_id,
                            '--timeout', 240)
    code = demo.wait(timeout_s=300)
    output = demo.output
    assert 'step ' in output and 'coverage' in output, output
    assert '[planner sees coverage ' in output, output
    result = re.search(r'result: (SUCCESS|FAILURE) after (\d+) steps.*coverage ([\d.]+)', output)
    assert result, f'no result line:\n{output}'
    assert code == (0 if result.group(1) == 'SUCCESS' else 1)
    truth = json.loads(sim_status.last().data)
    assert result.group(1) == ('SUCCESS' if truth['success'] else 'FAILURE')
    assert abs(float(result.group(3)) - truth['coverage']) < 0.2  # the last status the demo saw vs ours
    figure = tmp_path / 'trajectory_scarf_head_visual_feedback.png'
    assert figure.is_file() and figure.stat().st_size > 10_000
    assert f'trajectory figure: {figure}' in output
    assert not any(_alive(pid) for pid in _pids(output).values())


def test_progress_puts_what_the_planner_sees_next_to_the_ground_truth():
    sim = {'depth_m': 0.139, 'target_depth_m': 0.13, 'coverage': 1.0, 'depth_quantile_m': 0.097}
    planner = {'step': 10, 'state': 'moving', 'coverage': 0.99, 'depth': 0.085}
    assert progress_line(planner, sim) == ('step 10  depth 0.139 / 0.130 m  coverage 1.00  planner moving  '
                                           '[planner sees coverage 0.99, depth quantile 0.085 m (truth 0.097)]')
    assert progress_line({'step': 0}, sim) == 'step 0  depth 0.139 / 0.130 m  coverage 1.00  planner not started'


def test_ctrl_c_stops_every_process(processes, ros_domain_id, tmp_path):
    demo = processes.script('garment-insertion', 'demo', '--scenario', 'sleeve_hand', '--controller',
                            'visual_feedback', '--output', tmp_path, '--domain-id', ros_domain_id)
    demo.wait_for_line(r'^step \d+', timeout_s=120)
    pids = _pids(demo.output)
    assert set(pids) == {'fake_robot_node', 'perception_node', 'dynamics_node', 'mpc_node'}
    assert demo.stop(signal.SIGINT, timeout_s=60) == 130
    assert 'interrupted: stopping every process' in demo.output
    assert 'result:' not in demo.output  # no verdict for an episode that did not end
    wait_until(lambda: not any(_alive(pid) for pid in pids.values()), 10, message='every node process gone')


def test_the_mpc_without_a_checkpoint_refuses_clearly(processes, tmp_path):
    demo = processes.script('garment-insertion', 'demo', '--controller', 'mpc', '--checkpoint',
                            tmp_path / 'missing.pt', '--output', tmp_path)
    assert demo.wait(timeout_s=60) == 2
    assert 'no dynamics checkpoint at' in demo.output and 'missing.pt' in demo.output
    assert 'result:' not in demo.output
