"""``garment-insertion play``: publish a rosbag2 bag with its original timing."""
import sys
import threading

HELP = 'play a rosbag2 bag (mcap or sqlite3) with its original timing, a rate factor and loop'


def add_arguments(parser):
    parser.add_argument('bag', metavar='BAG', help='bag directory (or a single .mcap / .db3 file)')
    parser.add_argument('--rate', type=float, default=1.0, help='playback speed factor (2 = twice as fast)')
    parser.add_argument('--loop', action='store_true', help='start again at the end until Ctrl-C')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='play only these topics (default: all)')
    parser.add_argument('--clock', action='store_true',
                        help='also publish the recorded time on /clock (for nodes with use_sim_time)')
    parser.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='S',
                        help='first wait up to S seconds until every played topic has a subscriber')
    parser.add_argument('--qos-profile-overrides-path', default=None, metavar='YAML',
                        help="QoS per topic, as for ros2 bag play (a mapping of topic names to history, depth, "
                             "reliability, durability, ...); without one and without QoS in the bag, the camera "
                             "pose, CameraInfo and status topics play latched, the others reliable")
    parser.add_argument('--camera-pose-from-tf', nargs=2, metavar=('BASE', 'CAMERA'), default=None,
                        help="publish /camera/pose (latched) as the transform from frame CAMERA to frame BASE "
                             "composed from the bag's /tf_static, e.g. base camera_color_optical_frame, for a bag "
                             "recorded on a robot (tf2 is not on PyPI; perception_node takes the pose)")


def _say(text):
    print(text, flush=True)


def run(args):
    from garment_insertion_ros.ros.bag import BagError, play_bag
    from garment_insertion_ros.ros.runtime import SpinningNode, stop_on_signals

    stop = threading.Event()
    stop_on_signals(stop)
    with SpinningNode('bag_player') as spinning:
        try:
            published = play_bag(spinning.node, args.bag, rate=args.rate, loop=args.loop, topics=args.topics,
                                 clock=args.clock, wait_for_subscribers_s=args.wait_for_subscribers,
                                 stop=stop, say=_say, qos_overrides_path=args.qos_profile_overrides_path,
                                 camera_pose_from_tf=args.camera_pose_from_tf)
        except BagError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
    _say(f'published {published} messages')
    return 0
