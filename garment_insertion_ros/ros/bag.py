"""rosbag2 recording and playback with ``rosbags`` (rosbag2_py is not on PyPI).

Messages stay serialized end to end: the recorder subscribes with ``raw=True`` and writes the CDR bytes
as received; the player publishes the stored bytes as they are (after checking that they deserialize as
the recorded type), so a replayed frame is byte-identical to the live one. Both adapt their QoS to the
publishers' (recorded) QoS the way ``ros2 bag`` does, so a latched topic replays latched. A bag without QoS
metadata (written by another tool) plays latched what a camera driver and this package latch (the camera
pose and CameraInfo, the body cloud, status topics; ``LATCHED_TOPICS``) and every other topic reliable and
volatile, which every subscriber matches; a QoS override file (``load_qos_overrides``, the format of ``ros2
bag play --qos-profile-overrides-path``) sets any topic's profile. A bag recorded on a robot plays too: topics
of types not installed here (tf2_msgs' /tf) are left out with a warning, and the camera's pose can be composed
from its /tf_static (``BagPlayer``'s ``camera_pose_from_tf``).
"""
import queue
import threading
import time
from pathlib import Path

import numpy as np
import yaml
from geometry_msgs.msg import PoseStamped

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

from garment_insertion_ros.ros.header import to_time_msg
from garment_insertion_ros.ros.message_types import UnknownMessageType, message_class
from garment_insertion_ros.ros.poses import matrix_to_pose_stamped
from garment_insertion_ros.ros.qos import clock_qos
from garment_insertion_ros.ros.static_transforms import STATIC_TOPIC, StaticTransforms, TransformError

STORAGE_PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
# zstd compression where each storage does it natively: mcap compresses its chunks (any mcap tool reads
# them), rosbag2's sqlite3 compresses message by message.
COMPRESSION_MODES = {'mcap': CompressionMode.STORAGE, 'sqlite3': CompressionMode.MESSAGE}
RECORD_QUEUE_DEPTH = 100  # generous: a burst of frames must not be dropped while the disk catches up
LATCHED_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)   # the camera pose from /tf_static
CAMERA_POSE_TOPIC = '/camera/pose'
_ZERO_TIME = QosTime(sec=0, nsec=0)  # "system default" (infinite) deadline / lifespan / lease


class BagError(RuntimeError):
    """A bag that cannot be written, opened or read: the message says which and why."""


def absolute_topic(topic):
    return topic if topic.startswith('/') else '/' + topic


# --- QoS between rclpy and the rosbags metadata ---------------------------------------------------

def _enum_by_name(enum, name, fallback):
    return enum[name] if name in enum.__members__ else fallback


def qos_to_rosbags(profile):
    """rclpy QoSProfile -> rosbags Qos (only the policies that matter for matching are kept)."""
    return Qos(
        history=_enum_by_name(QosHistory, profile.history.name, QosHistory.UNKNOWN),
        depth=int(profile.depth),
        reliability=_enum_by_name(QosReliability, profile.reliability.name, QosReliability.UNKNOWN),
        durability=_enum_by_name(QosDurability, profile.durability.name, QosDurability.UNKNOWN),
        deadline=_ZERO_TIME, lifespan=_ZERO_TIME,
        liveliness=_enum_by_name(QosLiveliness, profile.liveliness.name, QosLiveliness.UNKNOWN),
        liveliness_lease_duration=_ZERO_TIME, avoid_ros_namespace_conventions=False)


# Topics a camera driver and this package's nodes publish latched (transient local): played so without
# QoS metadata, so late subscribers (perception_node's /camera/pose) still get them.
LATCHED_TOPICS = ('/camera/pose', '/camera/color/camera_info', '/perception/body_points', '/robot/motion_status',
                  '/dynamics_node/status', '/dynamics/status', '/tf_static')


def default_playback_qos(topic):
    """The profile a topic without recorded QoS plays with: latched (reliable, transient local, depth 1) for
    ``LATCHED_TOPICS`` and any ``.../camera_info``, else reliable + volatile (depth 10)."""
    if topic in LATCHED_TOPICS or topic.endswith('/camera_info'):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL, liveliness=LivelinessPolicy.AUTOMATIC)
    return adapted_qos([])


_POLICY_VALUES = {
    'history': {'keep_last': HistoryPolicy.KEEP_LAST, 'keep_all': HistoryPolicy.KEEP_ALL,
                'system_default': HistoryPolicy.SYSTEM_DEFAULT},
    'reliability': {'reliable': ReliabilityPolicy.RELIABLE, 'best_effort': ReliabilityPolicy.BEST_EFFORT,
                    'system_default': ReliabilityPolicy.SYSTEM_DEFAULT},
    'durability': {'volatile': DurabilityPolicy.VOLATILE, 'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
                   'system_default': DurabilityPolicy.SYSTEM_DEFAULT},
    'liveliness': {'automatic': LivelinessPolicy.AUTOMATIC, 'manual_by_topic': LivelinessPolicy.MANUAL_BY_TOPIC,
                   'system_default': LivelinessPolicy.SYSTEM_DEFAULT},
}
_DURATION_POLICIES = ('deadline', 'lifespan', 'liveliness_lease_duration')


def load_qos_overrides(path):
    """{topic: QoSProfile} from a QoS override file in ``ros2 bag play --qos-profile-overrides-path``'s
    format: a mapping of topic names to policies (history, depth, reliability, durability, liveliness by
    their short names; deadline, lifespan, liveliness_lease_duration as {sec, nsec}); policies not given keep
    rosbag2's defaults (keep last 10, reliable, volatile). BagError naming the topic and policy otherwise."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise BagError(f'cannot read the QoS override file {path}: {exc}') from None
    if not isinstance(data, dict):
        raise BagError(f'QoS override file {path}: expected a mapping of topic names to policies, got '
                       f'{type(data).__name__}')
    return {absolute_topic(str(topic)): _override_profile(path, topic, policies) for topic, policies in data.items()}


def _override_profile(path, topic, policies):
    where = f'QoS override file {path}, topic {topic}'
    if not isinstance(policies, dict):
        raise BagError(f'{where}: expected a mapping of policies, got {policies!r}')
    profile = QoSProfile(depth=10)
    for name, value in policies.items():
        if name in _POLICY_VALUES:
            if str(value).lower() not in _POLICY_VALUES[name]:
                raise BagError(f"{where}: {name} '{value}' is not one of {', '.join(_POLICY_VALUES[name])}")
            setattr(profile, name, _POLICY_VALUES[name][str(value).lower()])
        elif name == 'depth':
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise BagError(f'{where}: depth must be a non-negative integer, got {value!r}')
            profile.depth = value
        elif name in _DURATION_POLICIES:
            if not (isinstance(value, dict) and set(value) <= {'sec', 'nsec'}
                    and all(isinstance(v, int) and v >= 0 for v in value.values())):
                raise BagError(f'{where}: {name} must be {{sec: int, nsec: int}}, got {value!r}')
            setattr(profile, name, Duration(seconds=value.get('sec', 0), nanoseconds=value.get('nsec', 0)))
        elif name == 'avoid_ros_namespace_conventions':
            profile.avoid_ros_namespace_conventions = bool(value)
        else:
            raise BagError(f"{where}: unknown policy '{name}' (known: history, depth, reliability, durability, "
                           f"liveliness, {', '.join(_DURATION_POLICIES)}, avoid_ros_namespace_conventions)")
    return profile


def adapted_qos(offered, depth=None):
    """A QoSProfile that matches every offered profile (rosbags Qos list) and keeps their guarantees:
    reliable unless one offers best effort, transient local only when all offer it. With nothing
    offered (a bag without QoS metadata) it is reliable + volatile, which every subscriber matches."""
    reliable = all(q.reliability == QosReliability.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    if depth is None:
        depth = max([q.depth for q in offered if q.history == QosHistory.KEEP_LAST] + [1]) if latched else 10
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        liveliness=LivelinessPolicy.AUTOMATIC)


# --- recording -------------------------------------------------------------------------------------

class _WriterThread:
    """Owns the rosbags Writer on one thread: the sqlite3 storage refuses use from any thread but the one
    that opened it, and subscription callbacks run on the executor's thread. Disk writes also stay off
    the executor, so a slow disk cannot stall message reception."""

    def __init__(self, path, storage, typestore, compress):
        self._compress = compress
        self._queue = queue.SimpleQueue()
        self._typestore = typestore
        self._opened = threading.Event()
        self.error = None
        self._thread = threading.Thread(target=self._run, args=(path, storage), name='bag-writer', daemon=True)
        self._thread.start()
        self._opened.wait()
        if self.error is not None:
            raise BagError(f'cannot create bag {path}: {self.error}')

    def _run(self, path, storage):
        try:
            writer = Writer(path, version=9, storage_plugin=STORAGE_PLUGINS[storage])
            if self._compress:
                writer.set_compression(COMPRESSION_MODES[storage], CompressionFormat.ZSTD)
            writer.open()
        except (WriterError, OSError) as exc:
            self.error = exc
            self._opened.set()
            return
        self._opened.set()
        connections = {}
        try:
            for command, topic, *payload in iter(self._queue.get, None):
                if command == 'add':
                    type_name, offered = payload
                    connections[topic] = writer.add_connection(topic, type_name, typestore=self._typestore,
                                                               offered_qos_profiles=offered)
                else:
                    stamp, raw = payload
                    writer.write(connections[topic], stamp, raw)
        except Exception as exc:  # reported by close(); the bag is still closed properly below
            self.error = exc
        finally:
            writer.close()

    def add_connection(self, topic, type_name, offered):
        self._queue.put(('add', topic, type_name, offered))

    def write(self, topic, stamp, raw):
        self._queue.put(('write', topic, stamp, raw))

    def close(self):
        """Write what is queued, close the bag (metadata.yaml), and wait for it."""
        self._queue.put(None)
        self._thread.join()
        if self.error is not None:
            raise BagError(f'writing the bag failed: {type(self.error).__name__}: {self.error}')


class BagRecorder:
    """Records ``topics`` into a new bag at ``path`` once each appears on the graph.

    A topic's type and QoS are taken from its publishers when it is first seen, so topics may appear
    after recording started. ``compress`` stores zstd-compressed data. Call ``poll_graph()``
    periodically (a timer does it when ``node`` spins) and ``close()`` at the end: only a closed bag
    has its metadata written. Callbacks may run on any executor thread: one thread owns the writer.
    """

    def __init__(self, node, path, topics, storage='mcap', compress=False, graph_poll_s=0.2, on_event=None):
        if storage not in STORAGE_PLUGINS:
            raise BagError(f"storage '{storage}' is not supported, expected one of {', '.join(STORAGE_PLUGINS)}")
        if not topics:
            raise BagError('no topics to record')
        self.node = node
        self.path = Path(path)
        self.counts = {}
        self._on_event = on_event or (lambda text: node.get_logger().info(text))
        self._pending = list(dict.fromkeys(absolute_topic(t) for t in topics))
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = _WriterThread(self.path, storage, self._typestore, compress)
        self._last_message_time = time.monotonic()  # when the latest callback ran (or recording began)
        self._last_received_ns = 0  # system-clock reception time of the latest message written
        self._closed = False
        self._subscriptions = []
        # The timer fires on the executor's thread while callers may poll from theirs.
        self._graph_lock = threading.Lock()
        self.poll_graph()
        self._timer = node.create_timer(graph_poll_s, self.poll_graph)

    @property
    def waiting_for(self):
        return list(self._pending)

    def poll_graph(self):
        """Start recording each awaited topic that now has a publisher."""
        with self._graph_lock:
            if not self._pending or self._closed:
                return
            types_by_topic = dict(self.node.get_topic_names_and_types())
            for topic in list(self._pending):
                if types_by_topic.get(topic):
                    self._pending.remove(topic)
                    self._start_recording(topic, types_by_topic[topic])

    def _start_recording(self, topic, type_names):
        type_name = type_names[0]
        if len(type_names) > 1:
            self._on_event(f'warning: {topic} has several types {type_names}; recording {type_name}')
        try:
            cls = message_class(type_name)
        except UnknownMessageType as exc:
            self._on_event(f'warning: not recording {topic}: {exc}')
            return
        if type_name not in self._typestore.fielddefs:  # the writer stores rosbags' definition of it
            self._on_event(f'warning: not recording {topic}: rosbags has no definition of {type_name}')
            return
        offered = [qos_to_rosbags(info.qos_profile) for info in self.node.get_publishers_info_by_topic(topic)]
        self._writer.add_connection(topic, type_name, offered)
        self.counts[topic] = 0

        def write(raw, info, topic=topic):
            if not self._closed:
                self._writer.write(topic, self.node.get_clock().now().nanoseconds, raw)
                self.counts[topic] += 1
                self._last_received_ns = info['received_timestamp']
                self._last_message_time = time.monotonic()
        self._subscriptions.append(self.node.create_subscription(
            cls, topic, write, adapted_qos(offered, depth=RECORD_QUEUE_DEPTH), raw=True))
        self._on_event(f'recording {topic} [{type_name}]')

    def drain(self, stop_requested_ns, quiet_s=0.5, max_s=5.0):
        """Let the callbacks catch up with what DDS already received before ``stop_requested_ns`` (system
        clock): wait, while the node keeps spinning, until a message received after the stop has been
        written or none arrived for ``quiet_s``; at most ``max_s``."""
        deadline = time.monotonic() + max_s
        while (time.monotonic() < deadline and self._last_received_ns < stop_requested_ns
               and time.monotonic() - self._last_message_time < quiet_s):
            time.sleep(0.02)

    def close(self):
        """Stop recording and write the bag's metadata. Safe to call twice."""
        with self._graph_lock:
            if self._closed:
                return
            self._closed = True
        self.node.destroy_timer(self._timer)
        for subscription in self._subscriptions:
            self.node.destroy_subscription(subscription)
        self._subscriptions.clear()
        self._writer.close()


# --- playback --------------------------------------------------------------------------------------

def _open_reader(path):
    path = Path(path)
    if not path.exists():
        raise BagError(f'bag {path} does not exist')
    reader = Reader(path)
    try:
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, but also KeyError/struct.error on bad files
        raise BagError(f'cannot open bag {path}: it is corrupt, truncated or not a rosbag2 bag '
                       f'({type(exc).__name__}: {exc})') from None
    return reader


class BagPlayer:
    """Publishes a bag's messages with their recorded timing, scaled by ``rate`` (2.0 = twice as fast).

    ``topics`` restricts playback (topics not in the bag are skipped with a warning). With ``clock`` the
    recorded time is also published on /clock before each message, for nodes with use_sim_time.
    ``qos_overrides`` ({topic: QoSProfile}, e.g. from ``load_qos_overrides``) replaces those topics' QoS;
    the others play with their recorded QoS, or ``default_playback_qos`` when the bag has none.
    A topic whose type cannot be imported (a robot's bag holds /tf in tf2_msgs, which is not on PyPI) is left
    out with a warning, unless ``topics`` asks for it: then BagError, before anything is published; so does a
    bag with nothing left to play, a message that does not deserialize as its recorded type, or storage that
    turns out to be corrupt while reading. ``camera_pose_from_tf`` = (base frame, camera frame): the camera's
    pose composed from the bag's /tf_static (``static_transforms.py``) is published latched on camera/pose when
    the player is made, in place of any camera/pose the bag holds.
    """

    def __init__(self, node, path, rate=1.0, loop=False, topics=None, clock=False, on_event=None, qos_overrides=None,
                 camera_pose_from_tf=None):
        if not rate > 0:
            raise BagError(f'rate must be > 0, got {rate}')
        self.node = node
        self.path = Path(path)
        self.rate = float(rate)
        self.loop = loop
        self.published = 0
        self._qos_overrides = dict(qos_overrides or {})
        self._on_event = on_event or (lambda text: node.get_logger().info(text))
        self._clock_publisher = node.create_publisher(Clock, '/clock', clock_qos()) if clock else None
        self._reader = _open_reader(self.path)
        self._camera_pose = self._camera_pose_publisher = None
        try:
            self._connections = self._select(topics)
            if camera_pose_from_tf:
                self._camera_pose = self._camera_pose_from_tf(*camera_pose_from_tf)
            self._classes = self._resolve_types(requested=bool(topics))
            self._publishers = self._create_publishers()
            if self._camera_pose is not None:   # now, so that waiting for subscribers covers it too
                self._camera_pose_publisher = node.create_publisher(PoseStamped, CAMERA_POSE_TOPIC.lstrip('/'),
                                                                    LATCHED_QOS)
                self._camera_pose_publisher.publish(self._camera_pose)
        except BaseException:
            self._reader.close()
            raise

    def _select(self, topics):
        in_bag = {c.topic for c in self._reader.connections}
        if not topics:
            return list(self._reader.connections)
        wanted = {absolute_topic(t) for t in topics}
        for topic in sorted(wanted - in_bag):
            self._on_event(f'warning: topic {topic} is not in {self.path}; skipping it '
                           f'(the bag has {", ".join(sorted(in_bag)) or "no topics"})')
        return [c for c in self._reader.connections if c.topic in wanted]

    def _resolve_types(self, requested):
        """Message classes of the connections' types; the connections of unknown types are left out with a
        warning, or (``requested``: the topics were asked for by name) refused."""
        classes, unknown = {}, {}
        for connection in self._connections:
            try:
                classes[connection.msgtype] = message_class(connection.msgtype)
            except UnknownMessageType as exc:
                unknown[connection.topic] = str(exc)
        if unknown and requested:
            raise BagError(f'cannot play {self.path}: unknown message types '
                           f'({"; ".join(f"{topic}: {why}" for topic, why in unknown.items())}); '
                           f'leave those topics out of --topics')
        for topic, why in sorted(unknown.items()):
            hint = (' (give --camera-pose-from-tf BASE CAMERA to play the camera\'s mounting as /camera/pose)'
                    if topic == STATIC_TOPIC and self._camera_pose is None else '')
            self._on_event(f'warning: leaving {topic} out: {why}{hint}')
        self._connections = [c for c in self._connections if c.topic not in unknown]
        if not self._connections and self._camera_pose is None:
            raise BagError(f'cannot play {self.path}: no topic of a known message type is left to play')
        return classes

    def _camera_pose_from_tf(self, base_frame, camera_frame):
        """PoseStamped base_T_camera from the bag's /tf_static; the bag's own camera/pose is left out."""
        statics = [c for c in self._reader.connections if c.topic == STATIC_TOPIC]
        if not statics:
            raise BagError(f'--camera-pose-from-tf: {self.path} has no {STATIC_TOPIC}')
        transforms, first_ns = StaticTransforms(), None
        typestore = get_typestore(Stores.ROS2_JAZZY)
        try:
            for connection, stamp, raw in self._reader.messages(connections=statics):
                first_ns = stamp if first_ns is None else first_ns
                transforms.add_message(typestore.deserialize_cdr(bytes(raw), connection.msgtype))
            base_T_camera = transforms.lookup(base_frame, camera_frame)
        except TransformError as exc:
            raise BagError(f'--camera-pose-from-tf {base_frame} {camera_frame}: {exc}') from None
        except Exception as exc:    # rosbags: a payload that is not a TFMessage
            raise BagError(f'{STATIC_TOPIC} in {self.path} does not read as tf2_msgs/msg/TFMessage '
                           f'({type(exc).__name__}: {exc})') from None
        self._connections = [c for c in self._connections if c.topic != CAMERA_POSE_TOPIC]
        if any(c.topic == CAMERA_POSE_TOPIC for c in self._reader.connections):
            self._on_event(f'warning: leaving the bag\'s {CAMERA_POSE_TOPIC} out: the pose from {STATIC_TOPIC} '
                           f'plays instead')
        pose = matrix_to_pose_stamped(base_T_camera, base_frame, first_ns)
        self._on_event(f'{CAMERA_POSE_TOPIC} from {STATIC_TOPIC}: {camera_frame} at '
                       f'{np.round(base_T_camera[:3, 3], 4).tolist()} m in {base_frame}')
        return pose

    def _create_publishers(self):
        publishers = {}
        for connection in self._connections:
            if connection.topic not in publishers:
                # relative: a player started in a namespace (-r __ns:=/robot1) plays the bag into it
                publishers[connection.topic] = self.node.create_publisher(
                    self._classes[connection.msgtype], connection.topic.lstrip('/'), self.playback_qos(connection))
        for topic in sorted(set(self._qos_overrides) - set(publishers)):
            self._on_event(f'warning: the QoS override for {topic} matches no played topic')
        return publishers

    def playback_qos(self, connection):
        """The QoS a connection plays with: its override, else its recorded QoS, else the default."""
        if connection.topic in self._qos_overrides:
            return self._qos_overrides[connection.topic]
        offered = connection.ext.offered_qos_profiles
        return adapted_qos(offered) if offered else default_playback_qos(connection.topic)

    @property
    def topics(self):
        return sorted(self._publishers)

    def message_count(self):
        return sum(c.msgcount for c in self._connections)

    def wait_for_subscribers(self, timeout_s, stop=None):
        """Wait until every played topic (and the camera pose from /tf_static) has a subscriber, and the
        camera pose has been acknowledged by them; False on timeout. A subscription being matched is not
        enough: the latched pose reached perception_node after all 20 frames (2 s) of a short bag, which
        were refused for want of it."""
        publishers = [p for p in (*self._publishers.values(), self._camera_pose_publisher) if p is not None]
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not (stop and stop.is_set()):
            if all(p.get_subscription_count() > 0 for p in publishers):
                return self._camera_pose_publisher is None or self._camera_pose_publisher.wait_for_all_acked(
                    Duration(seconds=max(0.0, deadline - time.monotonic())))
            time.sleep(0.05)
        return False

    def play(self, stop=None):
        """Publish the bag (repeatedly with ``loop``) until done or ``stop`` (threading.Event) is set.
        Returns the number of messages published."""
        stop = stop or threading.Event()
        while not stop.is_set():
            self._play_once(stop)
            if not self.loop or self.message_count() == 0:
                break
        return self.published

    def _play_once(self, stop):
        start_wall, first_stamp, index = time.monotonic(), None, 0
        messages = self._reader.messages(connections=self._connections)
        try:
            while not stop.is_set():
                try:
                    connection, stamp, raw = next(messages)
                except StopIteration:
                    return
                except Exception as exc:  # rosbags surfaces storage damage as many exception types
                    raise BagError(f'bag {self.path} is corrupt or truncated: reading failed after {index} '
                                   f'messages ({type(exc).__name__}: {exc})') from None
                raw = bytes(raw)
                self._check_deserializes(connection, raw, index)
                first_stamp = stamp if first_stamp is None else first_stamp
                if not self._sleep_until(start_wall + (stamp - first_stamp) / 1e9 / self.rate, stop):
                    return
                if self._clock_publisher is not None:
                    self._clock_publisher.publish(Clock(clock=to_time_msg(stamp)))
                self._publishers[connection.topic].publish(raw)
                self.published += 1
                index += 1
        finally:
            messages.close()  # releases the storage cursor when stopped early

    def _check_deserializes(self, connection, raw, index):
        # Every message: a damaged payload must not reach subscribers (about 2 ms for a 640x480 cloud).
        try:
            deserialize_message(raw, self._classes[connection.msgtype])
        except Exception as exc:
            raise BagError(f'message {index} on {connection.topic} in {self.path} does not deserialize '
                           f'as {connection.msgtype}: the bag is corrupt ({exc})') from None

    @staticmethod
    def _sleep_until(deadline, stop):
        """Sleep in short slices so that stop requests are honoured; False when stopped."""
        while True:
            remaining = deadline - time.monotonic()
            if stop.is_set():
                return False
            if remaining <= 0:
                return True
            stop.wait(min(remaining, 0.05))

    def close(self):
        for publisher in [*self._publishers.values(), self._clock_publisher, self._camera_pose_publisher]:
            if publisher is not None:
                self.node.destroy_publisher(publisher)
        self._publishers.clear()
        self._clock_publisher = self._camera_pose_publisher = None
        if self._reader.is_open:
            self._reader.close()

    def wait_for_delivery(self, timeout_s=2.0):
        """Let reliable subscribers acknowledge the last messages before the publishers go away."""
        for publisher in [*self._publishers.values(), self._camera_pose_publisher]:
            if publisher is not None:
                publisher.wait_for_all_acked(Duration(seconds=timeout_s))


def play_bag(node, path, rate=1.0, loop=False, topics=None, clock=False, wait_for_subscribers_s=0.0, stop=None,
             say=None, qos_overrides_path=None, camera_pose_from_tf=None):
    """Play a bag once (or until ``stop`` with ``loop``) on ``node``; returns messages published.
    ``qos_overrides_path``: a QoS override file (``load_qos_overrides``); ``camera_pose_from_tf``: see
    ``BagPlayer``."""
    say = say or (lambda text: node.get_logger().info(text))
    overrides = load_qos_overrides(qos_overrides_path) if qos_overrides_path else None
    player = BagPlayer(node, path, rate=rate, loop=loop, topics=topics, clock=clock, on_event=say,
                       qos_overrides=overrides, camera_pose_from_tf=camera_pose_from_tf)
    try:
        say(f'playing {path}: {player.message_count()} messages on {", ".join(player.topics) or "no topics"} '
            f'at rate {rate}{" in a loop" if loop else ""}')
        if wait_for_subscribers_s > 0 and not player.wait_for_subscribers(wait_for_subscribers_s, stop):
            say(f'warning: not every topic has a subscriber (or the camera pose was not acknowledged) after '
                f'{wait_for_subscribers_s} s; playing anyway')
        published = player.play(stop)
        player.wait_for_delivery()
        return published
    finally:
        player.close()
