"""dynamics_node as a real process: batched request/reply by id, error replies, checkpoint validation on
set, and the prediction error of the executed action."""
import json

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32, Float32MultiArray, String

from garment_insertion_ros.ros import prediction_msgs as pm
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz, xyz_to_pointcloud2
from garment_insertion_ros.ros.poses import positions_to_pose_array
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, call_service, start_node, untrained_checkpoint

SCALE = 0.1  # metres per normalised unit, like a small scene


def _ring(n=40, radius=SCALE, z=0.3):
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([radius * np.cos(angles), radius * np.sin(angles), np.full(n, z)], axis=1)


def _body(n=200):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(n, 3))
    return 0.6 * SCALE * points / np.linalg.norm(points, axis=1, keepdims=True)


def _poses(positions):
    return positions_to_pose_array(positions, 'base')


def _set_parameter(node, name, value):
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return call_service(node, SetParameters, '/dynamics_node/set_parameters', request).results[0]


@pytest.fixture
def client(ros_node):
    node = ros_node('dynamics_test_client')
    node.request_pub = node.create_publisher(Float32MultiArray, '/dynamics/request', command_qos())
    node.replies = Collector(node, Float32MultiArray, '/dynamics/reply', command_qos())
    node.statuses = Collector(node, String, '/dynamics_node/status', latched_qos())
    return node


def _ask(client, request_id, **overrides):
    opening, body = _ring(), _body()
    grippers = opening[[0, 20]]
    arrays = dict(opening=opening, body=body, grippers=grippers,
                  targets=grippers[None] + np.random.default_rng(request_id).normal(scale=0.01, size=(8, 2, 3)))
    arrays.update(overrides)
    wait_until(lambda: client.request_pub.get_subscription_count() > 0, 30, message='dynamics_node subscription')
    client.request_pub.publish(pm.encode_request(request_id, SCALE, **arrays))
    reply = wait_until(lambda: client.replies.matching(lambda m: pm.ids_of(m) == (0, request_id)), 30,
                       message=f'reply to request {request_id}')
    return pm.decode_reply(reply[0])


def test_batched_requests_are_answered_by_id_and_bad_ones_get_an_error_reply(processes, client, tmp_path):
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint)})
    reply = _ask(client, 11)
    assert reply.error is None and reply.predictions.shape == (8, 40, 3)
    assert np.isfinite(reply.predictions).all()
    nan_opening = _ring()
    nan_opening[3] = np.nan
    failed = _ask(client, 12, opening=nan_opening)
    assert failed.predictions is None and 'NaN' in failed.error
    assert _ask(client, 13).error is None  # still serving after a bad request


def test_a_request_split_over_the_predict_workers_equals_one_in_process_call(processes, client, tmp_path):
    from garment_insertion_ros.dynamics.predictor import Predictor
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint), 'predict_workers': 3,
                                            'min_candidates_per_worker': 16,
                                            'split_max_load': 0.0})  # split whatever the load
    opening, body = _ring(), _body()
    grippers = opening[[0, 20]]
    targets = grippers[None] + np.random.default_rng(5).normal(scale=0.01, size=(50, 2, 3))  # 3 parts: 17+16+17
    reply = _ask(client, 21, targets=targets)
    assert reply.error is None and reply.predictions.shape == (50, 40, 3)
    assert reply.server_ms is not None and reply.server_ms[1] > 0  # (decode, predict, CPU) ms, for the planner
    f32 = lambda a: np.asarray(a, np.float32).astype(np.float64)  # noqa: E731  what the request carried
    expected = Predictor.from_checkpoint(str(checkpoint), scale=SCALE).predict(f32(opening), f32(body),
                                                                               f32(grippers), f32(targets))
    np.testing.assert_allclose(reply.predictions, expected, atol=1e-5)


def test_missing_checkpoint_is_reported_in_replies_and_bad_parameter_values_are_refused(processes, client,
                                                                                         tmp_path):
    start_node(processes, 'dynamics_node', {'checkpoint': str(tmp_path / 'missing.pt')})
    failed = _ask(client, 1)
    assert 'missing.pt' in failed.error and 'does not exist' in failed.error
    status = json.loads(wait_until(client.statuses.last, 20, message='dynamics status').data)
    assert status['loaded'] is False and 'does not exist' in status['error']

    (tmp_path / 'corrupt.pt').write_bytes(b'not a checkpoint')
    refused = _set_parameter(client, 'checkpoint', str(tmp_path / 'corrupt.pt'))
    assert not refused.successful and 'cannot be read' in refused.reason
    out_of_range = _set_parameter(client, 'max_batch', 0)
    assert not out_of_range.successful  # rclpy's range check names the range, so does params.py's validator
    assert 'Min: 1, Max: 65536' in out_of_range.reason or '[1, 65536]' in out_of_range.reason

    good = untrained_checkpoint(tmp_path / 'argcn.pt')
    assert _set_parameter(client, 'checkpoint', str(good)).successful
    assert _ask(client, 2).error is None


def test_executed_action_prediction_error_is_published(processes, ros_node, tmp_path):
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint), 'opening_topic': '/test/opening',
                                            'body_topic': '/test/body'})
    node = ros_node('dynamics_monitor_test')
    opening_pub = node.create_publisher(PointCloud2, '/test/opening', sensor_data_qos())
    body_pub = node.create_publisher(PointCloud2, '/test/body', latched_qos())
    ee_pub = node.create_publisher(PoseArray, '/ee_poses', sensor_data_qos())
    target_pub = node.create_publisher(PoseArray, '/bimanual_target', command_qos())
    executed = Collector(node, PointCloud2, '/dynamics_node/executed_prediction', 10)
    errors = Collector(node, Float32, '/dynamics_node/prediction_error', 10)
    opening = _ring()
    grippers = opening[[0, 20]]
    target = grippers + [0.0, 0.0, -0.02]

    def publish_state(ring, ee):
        stamp = node.get_clock().now().to_msg()
        opening_pub.publish(xyz_to_pointcloud2(ring.astype(np.float32), 'base', stamp))
        ee_pub.publish(_poses(ee))

    wait_until(lambda: target_pub.get_subscription_count() > 0 and opening_pub.get_subscription_count() > 0,
               30, message='dynamics_node subscriptions')
    body_pub.publish(xyz_to_pointcloud2(_body().astype(np.float32), 'base'))

    def target_until_predicted():
        publish_state(opening, grippers)
        target_pub.publish(_poses(target))
        return executed.count()
    wait_until(target_until_predicted, 30, interval_s=0.3, message='executed prediction')
    predicted = pointcloud2_to_xyz(executed.last())
    observed = opening + [0.0, 0.0, -0.02]

    def arrived_until_error():
        publish_state(observed, target)
        return errors.count()
    wait_until(arrived_until_error, 30, interval_s=0.2, message='prediction error')
    expected = np.linalg.norm(predicted - observed, axis=1).mean()
    assert errors.last().data == pytest.approx(expected, rel=1e-4, abs=1e-6)


def _worker_processes(pid):
    """The node's spawned workers (not multiprocessing's resource tracker, also a child)."""
    with open(f'/proc/{pid}/task/{pid}/children') as listing:
        children = [int(child) for child in listing.read().split()]
    def command(child):
        with open(f'/proc/{child}/cmdline', 'rb') as line:
            return line.read().decode(errors='replace')
    return [child for child in children if 'spawn_main' in command(child)]


def test_a_killed_worker_process_costs_no_reply_and_the_node_goes_on_alone(processes, client, tmp_path):
    import os
    import signal

    from garment_insertion_ros.dynamics.predictor import Predictor
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    node = start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint), 'predict_workers': 2,
                                                   'min_candidates_per_worker': 4})
    targets = _ring()[[0, 20]][None] + np.random.default_rng(3).normal(scale=0.01, size=(8, 2, 3))
    assert _ask(client, 31, targets=targets).error is None   # the worker is up and serving its half
    status = json.loads(wait_until(lambda: (m := client.statuses.last()) and json.loads(m.data)['workers'] == 1
                                   and m, 30, message='status with one worker').data)
    assert status['workers'] == 1
    workers = _worker_processes(node.popen.pid)
    assert len(workers) == 1, 'the dynamics_node should have one worker process'
    for worker in workers:
        os.kill(worker, signal.SIGKILL)
    reply = _ask(client, 32, targets=targets)
    assert reply.error is None   # the dead worker's half was computed by the node itself
    f32 = lambda a: np.asarray(a, np.float32).astype(np.float64)  # noqa: E731
    opening, body = _ring(), _body()
    expected = Predictor.from_checkpoint(str(checkpoint), scale=SCALE).predict(
        f32(opening), f32(body), f32(opening[[0, 20]]), f32(targets))
    np.testing.assert_allclose(reply.predictions, expected, atol=1e-5)
    wait_until(lambda: json.loads(client.statuses.last().data)['workers'] == 0, 30, message='status: no workers')
    assert _ask(client, 33, targets=targets).error is None
