"""rosbag2 record/play: real bags (mcap, sqlite3) through real processes, timing, and damaged bags."""
import threading
import time

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.ros.bag import BagError, BagPlayer, BagRecorder
from garment_insertion_ros.ros.image import metres_to_depth_image
from garment_insertion_ros.ros.pointcloud import xyz_to_pointcloud2
from garment_insertion_ros.ros.qos import command_qos, latched_qos
from helpers.polling import wait_until

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
FRAMES = 8


def write_bag(path, storage, messages):
    """A bag written directly with rosbags: messages are (topic, type name, stamp ns, raw bytes)."""
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        connections = {}
        for topic, type_name, stamp, raw in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, type_name, typestore=TYPESTORE)
            writer.write(connections[topic], stamp, raw)
    return path


def string_bag(path, storage='mcap', stamps_s=(0.0, 0.4, 0.8), topic='/chatter'):
    return write_bag(path, storage, [(topic, 'std_msgs/msg/String', int(1e9 * (100 + t)),
                                      serialize_message(String(data=f'message {i}')))
                                     for i, t in enumerate(stamps_s)])


def storage_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def frames():
    """FRAMES distinct (cloud, depth image) pairs, stamped by index."""
    rng = np.random.default_rng(5)
    for i in range(FRAMES):
        cloud = xyz_to_pointcloud2(rng.normal(size=(500, 3)).astype(np.float32), 'camera', stamp=i)
        depth = metres_to_depth_image(rng.uniform(0.3, 2, (24, 32)), '16UC1', 'camera', stamp=i)
        yield cloud, depth


MESSAGE_TYPES = {'/camera/points': PointCloud2, '/camera/depth': Image, '/body': String, '/chatter': String}


def read_bag(path):
    """{topic: [message, ...]} and {topic: [stamp ns, ...]} of a bag, in order."""
    messages, stamps = {}, {}
    with Reader(path) as reader:
        for connection, stamp, data in reader.messages():
            msg = deserialize_message(bytes(data), MESSAGE_TYPES[connection.topic])
            messages.setdefault(connection.topic, []).append(msg)
            stamps.setdefault(connection.topic, []).append(stamp)
    return messages, stamps


# --- record -> play through real processes ---------------------------------------------------------

def _record(processes, ros_node, bag, storage):
    """Publish frames (and a latched body message sent before recording starts) while the record
    command runs; returns what was sent."""
    node = ros_node('bag_test_source')
    body = node.create_publisher(String, '/body', latched_qos())
    body.publish(String(data='body cloud'))
    clouds = node.create_publisher(PointCloud2, '/camera/points', command_qos())
    depths = node.create_publisher(Image, '/camera/depth', command_qos())

    recorder = processes.script('garment-insertion', 'record', '--out', bag, '--storage', storage,
                                '--topics', '/camera/points', 'camera/depth', '/body')
    for topic in ('/camera/points', '/camera/depth', '/body'):
        recorder.wait_for_line(f'recording {topic} ', timeout_s=60)
    wait_until(lambda: clouds.get_subscription_count() and depths.get_subscription_count(), 60,
               message='the recorder to subscribe')
    sent = {'/camera/points': [], '/camera/depth': [], '/body': [String(data='body cloud')]}
    for cloud, depth in frames():
        clouds.publish(cloud)
        depths.publish(depth)
        sent['/camera/points'].append(cloud)
        sent['/camera/depth'].append(depth)
        time.sleep(0.1)  # the recorded timing that playback must reproduce
    # Reliable QoS: once acknowledged, the recorder holds every message.
    for publisher in (clouds, depths, body):
        assert publisher.wait_for_all_acked(_duration(30))
    for publisher in (clouds, depths, body):
        node.destroy_publisher(publisher)  # from now on only the player publishes on these topics
    assert recorder.stop() == 0, recorder.output
    assert f'wrote {bag} ({2 * FRAMES + 1} messages' in recorder.output
    return sent


def _duration(seconds):
    from rclpy.duration import Duration
    return Duration(seconds=seconds)


def _start_player(processes, bag, storage, rate):
    if storage == 'mcap':  # the CLI for one storage, the node for the other: both paths get exercised
        return processes.script('garment-insertion', 'play', bag, '--rate', str(rate), '--wait-for-subscribers', '60')
    return processes.script('bag_player_node', '--ros-args', '-p', f'bag:={bag}', '-p', f'rate:={float(rate)}',
                            '-p', 'wait_for_subscribers_s:=60.0')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_record_then_play_round_trip(storage, tmp_path, processes, ros_node):
    bag = tmp_path / f'bag_{storage}'
    sent = _record(processes, ros_node, bag, storage)

    recorded, stamps = read_bag(bag)
    assert recorded == sent  # every message, in order, the latched one included
    assert storage_file(bag).suffix == {'mcap': '.mcap', 'sqlite3': '.db3'}[storage]
    with Reader(bag) as reader:
        body_qos = next(c for c in reader.connections if c.topic == '/body').ext.offered_qos_profiles
    assert body_qos and body_qos[0].durability.name == 'TRANSIENT_LOCAL'

    listener = ros_node('bag_test_listener')
    received = {topic: [] for topic in sent}
    arrival = []

    def keep(topic):
        def callback(msg):
            received[topic].append(msg)
            if topic == '/camera/points':
                arrival.append(time.monotonic())
        return callback
    listener.create_subscription(PointCloud2, '/camera/points', keep('/camera/points'), command_qos())
    listener.create_subscription(Image, '/camera/depth', keep('/camera/depth'), command_qos())
    listener.create_subscription(String, '/body', keep('/body'), latched_qos())

    rate = 2.0
    player = _start_player(processes, bag, storage, rate)
    assert player.wait(timeout_s=90) == 0, player.output
    wait_until(lambda: all(len(received[t]) == len(sent[t]) for t in sent), 30,
               message=f'every replayed message (got { {t: len(v) for t, v in received.items()} })')
    assert received == sent
    recorded_span_s = (stamps['/camera/points'][-1] - stamps['/camera/points'][0]) / 1e9
    assert recorded_span_s > 0.5
    # Original timing at twice the speed: never faster than the schedule (allowing delivery jitter).
    assert arrival[-1] - arrival[0] > 0.6 * recorded_span_s / rate


# The error-path tests run the command module alone: the full CLI also imports every bench target
# (torch, open3d), seconds per start on a loaded machine; the round trip above covers the CLI itself.
RUN_COMMAND = ('import argparse, importlib, sys; '
               "command = importlib.import_module('garment_insertion_ros.commands.' + sys.argv[1]); "
               'parser = argparse.ArgumentParser(); command.add_arguments(parser); '
               'sys.exit(command.run(parser.parse_args(sys.argv[2:])))')


def test_record_refuses_an_existing_bag(tmp_path, processes):
    bag = string_bag(tmp_path / 'existing')
    recorder = processes.python('-c', RUN_COMMAND, 'record', '--out', bag, '--topics', '/x', '--duration', '1')
    assert recorder.wait(60) == 2
    assert 'error: cannot create bag' in recorder.output and 'Traceback' not in recorder.output


def test_record_duration_ends_a_recording_even_without_messages(tmp_path, processes):
    bag = tmp_path / 'quiet'
    recorder = processes.python('-c', RUN_COMMAND, 'record', '--out', bag, '--topics', '/never', '--duration', '0.5')
    assert recorder.wait(60) == 0, recorder.output
    assert 'waiting for /never to appear' in recorder.output and 'no topic appeared' in recorder.output
    with Reader(bag) as reader:
        assert reader.message_count == 0


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_in_process_recorder_with_compression(tmp_path, ros_node, storage):
    """The recorder driven by a background executor thread (sqlite3 objects are thread-bound)."""
    node = ros_node('compressing_recorder')
    publisher = node.create_publisher(String, '/chatter', command_qos())
    recorder = BagRecorder(node, tmp_path / 'bag', ['/chatter'], storage, compress=True, on_event=lambda _: None)
    wait_until(lambda: publisher.get_subscription_count(), 30, message='the recorder to subscribe')
    sent = [String(data=str(i) * 100_000) for i in range(5)]
    for msg in sent:
        publisher.publish(msg)
    # Acknowledged means the DDS reader holds them; the executor may not have run the callbacks yet.
    wait_until(lambda: recorder.counts['/chatter'] == len(sent), 30, message='the recorder to take all')
    recorder.close()
    assert read_bag(tmp_path / 'bag')[0] == {'/chatter': sent}
    assert storage_file(tmp_path / 'bag').stat().st_size < 100_000  # 500 kB of repetitive text, compressed


def test_drain_on_a_continuous_stream_stops_soon_after_the_stop_request(tmp_path, ros_node):
    node = ros_node('draining_recorder')
    publisher = node.create_publisher(String, '/stream', command_qos())
    recorder = BagRecorder(node, tmp_path / 'bag', ['/stream'], 'mcap', on_event=lambda _: None)
    streaming = threading.Event()

    def stream():
        while not streaming.wait(0.02):
            publisher.publish(String(data='frame'))
    thread = threading.Thread(target=stream)
    thread.start()
    try:
        wait_until(lambda: recorder.counts.get('/stream', 0) > 3, 30, message='the stream to be recorded')
        start = time.monotonic()
        recorder.drain(time.time_ns(), quiet_s=0.5, max_s=5.0)
        assert time.monotonic() - start < 2.5  # a message received after the stop ends it, not max_s
    finally:
        streaming.set()
        thread.join()
    recorder.close()


def test_a_graph_poll_during_another_takes_each_topic_once(tmp_path, ros_node):
    """The recorder's timer polls on the executor thread while the constructor (or a caller) polls on
    another. Here a second poll runs in the middle of the first one's work on its first topic."""
    node = ros_node('polling_recorder')
    topics = ['/polled_a', '/polled_b', '/polled_c']
    for topic in topics:
        node.create_publisher(String, topic, command_qos())
    wait_until(lambda: set(topics) <= {name for name, _ in node.get_topic_names_and_types()}, 30,
               message='the topics to be on the graph')
    recorder = BagRecorder(node, tmp_path / 'bag', ['/absent'], 'mcap', graph_poll_s=3600.0, on_event=lambda _: None)
    errors, start_recording = [], recorder._start_recording

    def poll_in_another_thread():
        try:
            recorder.poll_graph()
        except Exception as exc:
            errors.append(exc)

    def start_recording_with_a_concurrent_poll(topic, type_names):
        if not errors and topic == topics[0]:
            other = threading.Thread(target=poll_in_another_thread)
            other.start()
            other.join(0.5)  # finishes unless poll_graph excludes concurrent polls
        start_recording(topic, type_names)
    recorder._start_recording = start_recording_with_a_concurrent_poll
    recorder._pending.extend(topics)
    try:
        recorder.poll_graph()
    except Exception as exc:
        errors.append(exc)
    wait_until(lambda: recorder.waiting_for == ['/absent'], 30, message='every topic to be taken')
    subscriptions = len(recorder._subscriptions)
    recorder.close()
    assert errors == [] and subscriptions == len(topics)


def test_recorder_skips_topics_whose_type_it_cannot_store(tmp_path, ros_node):
    node = ros_node('recorder_host')
    events = []
    recorder = BagRecorder(node, tmp_path / 'bag', ['/chatter'], 'sqlite3', on_event=events.append)
    recorder._start_recording('/chatter', ['no_such_pkg/msg/Thing'])
    recorder.close()
    assert any("not recording /chatter: message type 'no_such_pkg/msg/Thing'" in e for e in events)
    assert read_bag(tmp_path / 'bag')[0] == {}


# --- playback timing, rate and loop (in-process) ---------------------------------------------------

@pytest.mark.parametrize('rate, expected_s', [(1.0, 0.8), (4.0, 0.2)])
def test_playback_keeps_recorded_timing_scaled_by_rate(tmp_path, ros_node, rate, expected_s):
    player = BagPlayer(ros_node('timing_player'), string_bag(tmp_path / 'bag'), rate=rate)
    start = time.monotonic()
    assert player.play() == 3
    elapsed = time.monotonic() - start
    player.close()
    assert expected_s - 0.02 <= elapsed < expected_s + 1.5


def test_loop_replays_until_stopped(tmp_path, ros_node):
    node = ros_node('loop_player')
    heard = []
    node.create_subscription(String, '/chatter', heard.append, command_qos())
    player = BagPlayer(node, string_bag(tmp_path / 'bag', stamps_s=(0.0, 0.05)), rate=1.0, loop=True)
    wait_until(lambda: player.wait_for_subscribers(1.0), 30, message='the listener to match')
    stop = threading.Event()
    thread = threading.Thread(target=player.play, args=(stop,))
    thread.start()
    try:
        wait_until(lambda: len(heard) >= 5, 30, message='three passes over a two-message bag')
    finally:
        stop.set()
        thread.join(10)
    player.close()
    assert [m.data for m in heard[:5]] == ['message 0', 'message 1'] * 2 + ['message 0']


def test_clock_carries_the_recorded_time(tmp_path, ros_node):
    from rosgraph_msgs.msg import Clock
    node = ros_node('clock_player')
    clock = []
    node.create_subscription(Clock, '/clock', clock.append, command_qos())
    player = BagPlayer(node, string_bag(tmp_path / 'bag', stamps_s=(0.0, 0.25)), rate=10.0, clock=True)
    wait_until(lambda: player._clock_publisher.get_subscription_count(), 30, message='the /clock listener')
    player.play()
    wait_until(lambda: len(clock) == 2, 30, message='two /clock messages')
    player.close()
    assert [(c.clock.sec, c.clock.nanosec) for c in clock] == [(100, 0), (100, 250_000_000)]


def test_unknown_topics_are_skipped_with_a_warning(tmp_path, ros_node):
    events = []
    player = BagPlayer(ros_node('filter_player'), string_bag(tmp_path / 'bag'), rate=100.0,
                       topics=['/chatter', '/not_there'], on_event=events.append)
    assert player.topics == ['/chatter'] and player.play() == 3
    player.close()
    assert any('topic /not_there is not in' in e and 'skipping' in e for e in events)


# --- damaged bags: a clear BagError, never a crash -------------------------------------------------

@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_truncated_bag(tmp_path, ros_node, storage):
    bag = string_bag(tmp_path / 'bag', storage, stamps_s=[i * 0.001 for i in range(100)])
    data_file = storage_file(bag)
    data_file.write_bytes(data_file.read_bytes()[:data_file.stat().st_size // 2])
    with pytest.raises(BagError, match='corrupt, truncated or not a rosbag2 bag'):
        BagPlayer(ros_node('truncated_player'), bag)


def test_garbage_metadata_and_missing_bag(tmp_path, ros_node):
    node = ros_node('garbage_player')
    bag = string_bag(tmp_path / 'bag')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [not, a, mapping')
    with pytest.raises(BagError, match='cannot open bag'):
        BagPlayer(node, bag)
    with pytest.raises(BagError, match='does not exist'):
        BagPlayer(node, tmp_path / 'nowhere')


def test_payload_that_does_not_deserialize(tmp_path, ros_node):
    huge_string_length = b'\x00\x01\x00\x00' + b'\xff\xff\xff\x7f'  # CDR header, then a 2 GB string length with no bytes
    bag = write_bag(tmp_path / 'bag', 'mcap', [('/chatter', 'std_msgs/msg/String', 1, huge_string_length)])
    player = BagPlayer(ros_node('bad_payload_player'), bag)
    with pytest.raises(BagError, match='message 0 on /chatter .* does not deserialize as std_msgs/msg/String'):
        player.play()
    player.close()


def test_unknown_message_type(tmp_path, ros_node):
    """A topic of a type this Python cannot import is left out with a warning (a robot's bag holds /tf, whose
    tf2_msgs is not on PyPI, and every such bag used to be refused); asked for by name, it is an error."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    from rosbags.typesys import get_types_from_msg
    typestore.register(get_types_from_msg('int32 value', 'no_such_pkg/msg/Thing'))
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/thing', 'no_such_pkg/msg/Thing', typestore=typestore)
        writer.write(connection, 1, b'\x00\x01\x00\x00\x05\x00\x00\x00')
        chatter = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=typestore)
        writer.write(chatter, 2, serialize_message(String(data='hi')))
    node = ros_node('unknown_type_player')
    with pytest.raises(BagError, match="unknown message types .*/thing: message type 'no_such_pkg/msg/Thing'"):
        BagPlayer(node, tmp_path / 'bag', topics=['/thing', '/chatter'])
    events = []
    player = BagPlayer(node, tmp_path / 'bag', rate=100.0, on_event=events.append)
    assert player.topics == ['/chatter'] and player.play() == 1
    player.close()
    assert any("leaving /thing out: message type 'no_such_pkg/msg/Thing'" in e for e in events)
    with pytest.raises(BagError, match='no topic of a known message type is left to play'):
        BagPlayer(node, _only_unknown_bag(tmp_path / 'only', typestore))


def _only_unknown_bag(path, typestore):
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/thing', 'no_such_pkg/msg/Thing', typestore=typestore)
        writer.write(connection, 1, b'\x00\x01\x00\x00\x05\x00\x00\x00')
    return path


def test_play_command_reports_a_corrupt_bag_without_a_traceback(tmp_path, processes):
    bag = string_bag(tmp_path / 'bag', 'sqlite3')
    storage_file(bag).write_bytes(b'this is not an sqlite database' * 10)
    player = processes.python('-c', RUN_COMMAND, 'play', bag)
    assert player.wait(60) == 2
    assert 'error: cannot open bag' in player.output and 'Traceback' not in player.output


# --- QoS of a bag without QoS metadata, and QoS override files (issue #16) ---------------------------------

def _pose_bag(path):
    """A bag written by another tool: no offered QoS recorded for its topics."""
    from geometry_msgs.msg import PoseStamped
    pose = PoseStamped()
    pose.header.frame_id = 'base'
    pose.pose.orientation.w = 1.0
    return write_bag(path, 'mcap', [('/camera/pose', 'geometry_msgs/msg/PoseStamped', int(100e9), serialize_message(pose)),
                                    ('/chatter', 'std_msgs/msg/String', int(100.1e9), serialize_message(String(data='hi')))])


def test_a_bag_without_qos_metadata_plays_the_camera_pose_latched(tmp_path, ros_node):
    """Issue #16: such a bag played /camera/pose volatile, and perception_node's latched subscription
    ('offering incompatible QoS ... DURABILITY') never got it. It plays latched, as the camera driver does."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy
    bag = _pose_bag(tmp_path / 'bag')
    with Reader(bag) as reader:
        assert all(not c.ext.offered_qos_profiles for c in reader.connections)
    node = ros_node('pose_player')
    player = BagPlayer(node, bag, rate=100.0)
    player.play()
    late = []   # a subscriber that only starts after the pose was published: latched, it still gets it
    node.create_subscription(PoseStamped, '/camera/pose', late.append, latched_qos())
    wait_until(lambda: late, 20, message='the latched camera pose for a late subscriber')
    chatter = node.get_publishers_info_by_topic('/chatter')[0].qos_profile
    assert chatter.durability == DurabilityPolicy.VOLATILE     # the rest stays volatile
    player.close()


def test_a_qos_override_file_sets_a_topics_profile(tmp_path, ros_node):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from garment_insertion_ros.ros.bag import load_qos_overrides
    overrides = tmp_path / 'qos.yaml'
    overrides.write_text('/chatter:\n  reliability: best_effort\n  depth: 3\n'
                         'camera/pose:\n  durability: volatile\n  deadline:\n    sec: 1\n    nsec: 0\n')
    node = ros_node('override_player')
    player = BagPlayer(node, _pose_bag(tmp_path / 'bag'), rate=100.0, qos_overrides=load_qos_overrides(overrides))
    chatter = node.get_publishers_info_by_topic('/chatter')[0].qos_profile
    pose = node.get_publishers_info_by_topic('/camera/pose')[0].qos_profile
    assert chatter.reliability == ReliabilityPolicy.BEST_EFFORT
    assert pose.durability == DurabilityPolicy.VOLATILE and pose.deadline.nanoseconds == 10 ** 9
    player.close()
    for text, match in (('/chatter:\n  reliability: sometimes\n', "reliability 'sometimes' is not one of"),
                        ('/chatter:\n  colour: red\n', "unknown policy 'colour'"),
                        ('[1, 2]\n', 'expected a mapping of topic names')):
        overrides.write_text(text)
        with pytest.raises(BagError, match=match):
            load_qos_overrides(overrides)


# --- a bag recorded on a robot: /tf_static instead of /camera/pose ---------------------------------------

def _tf_static_bag(path, links, extra=()):
    """A bag as a robot records it: /tf_static (tf2_msgs/TFMessage, unknown to this Python) and a chatter."""
    types = TYPESTORE.types
    Time, Header = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    Vector3, Quaternion = types['geometry_msgs/msg/Vector3'], types['geometry_msgs/msg/Quaternion']
    Transform, Stamped = types['geometry_msgs/msg/Transform'], types['geometry_msgs/msg/TransformStamped']
    stamped = [Stamped(header=Header(stamp=Time(sec=100, nanosec=0), frame_id=parent), child_frame_id=child,
                       transform=Transform(translation=Vector3(x=t[0], y=t[1], z=t[2]),
                                           rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))
               for parent, child, t, q in links]
    raw = TYPESTORE.serialize_cdr(types['tf2_msgs/msg/TFMessage'](transforms=stamped), 'tf2_msgs/msg/TFMessage')
    return write_bag(path, 'mcap', [('/tf_static', 'tf2_msgs/msg/TFMessage', int(100e9), bytes(raw)),
                                    ('/chatter', 'std_msgs/msg/String', int(100.1e9), serialize_message(String(data='hi'))),
                                    *extra])


ROBOT_CAMERA = [('base', 'head', (0.1, 0.0, 0.8), (0.0, 0.3826834, 0.0, 0.9238795)),
                ('head', 'camera_color_optical_frame', (0.05, 0.0, 0.02), (-0.5, 0.5, -0.5, 0.5))]


def test_a_robots_bag_plays_with_the_camera_pose_from_its_tf_static(tmp_path, ros_node):
    from geometry_msgs.msg import PoseStamped
    from garment_insertion_ros.ros.poses import pose_to_matrix
    from garment_insertion_ros.ros.static_transforms import StaticTransforms
    recorded_pose = PoseStamped()
    recorded_pose.header.frame_id = 'base'
    recorded_pose.pose.orientation.w = 1.0     # a stale pose in the bag: the /tf_static one replaces it
    bag = _tf_static_bag(tmp_path / 'bag', ROBOT_CAMERA,
                         [('/camera/pose', 'geometry_msgs/msg/PoseStamped', int(100.2e9), serialize_message(recorded_pose))])
    node = ros_node('tf_static_player')
    events = []
    player = BagPlayer(node, bag, rate=100.0, on_event=events.append)     # as before: no pose from /tf_static
    assert player.topics == ['/camera/pose', '/chatter']
    player.close()
    assert any('leaving /tf_static out' in e and '--camera-pose-from-tf' in e for e in events)

    player = BagPlayer(node, bag, rate=100.0, on_event=events.append,
                       camera_pose_from_tf=('base', 'camera_color_optical_frame'))
    assert player.topics == ['/chatter'] and player.play() == 1
    poses = []
    node.create_subscription(PoseStamped, '/camera/pose', poses.append, latched_qos())   # a late subscriber
    wait_until(lambda: poses, 20, message='the camera pose from /tf_static, latched')
    player.close()
    expected = StaticTransforms()
    for parent, child, translation, rotation in ROBOT_CAMERA:
        expected.add(parent, child, translation, rotation)
    assert poses[-1].header.frame_id == 'base' and len(poses) == 1
    np.testing.assert_allclose(pose_to_matrix(poses[-1].pose), expected.lookup('base', 'camera_color_optical_frame'),
                               atol=1e-6)
    assert any("leaving the bag's /camera/pose out" in e for e in events)
    with pytest.raises(BagError, match="no static transforms connect 'map' and 'camera_color_optical_frame'|"
                                       "frame 'map' is not in /tf_static"):
        BagPlayer(node, bag, camera_pose_from_tf=('map', 'camera_color_optical_frame'))
    with pytest.raises(BagError, match='has no /tf_static'):
        BagPlayer(node, string_bag(tmp_path / 'plain'), camera_pose_from_tf=('base', 'camera'))
