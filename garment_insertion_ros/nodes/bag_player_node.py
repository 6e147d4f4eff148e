"""bag_player_node: publishes a rosbag2 bag with its original timing, as a node with parameters.

The node form of ``garment-insertion play`` (``ros2 run garment_insertion_ros bag_player_node
--ros-args -p bag:=bags/head``), so recorded camera data can drive perception_node exactly like a live
camera. Exits when playback ends (never with ``loop``), or on Ctrl-C.
"""
import sys
import threading

from rclpy.utilities import remove_ros_args

from garment_insertion_ros.ros.bag import BagError, play_bag
from garment_insertion_ros.ros.params import ParamSpec, ParameterError, declare_parameters, with_default_params
from garment_insertion_ros.ros.runtime import SpinningNode, stop_on_signals

NODE_NAME = 'bag_player'
PARAMETERS = (
    ParamSpec('bag', '', 'path of the bag directory (or .mcap / .db3 file) to play'),
    ParamSpec('rate', 1.0, 'playback speed factor: 2.0 plays twice as fast', min=0.01, max=100.0),
    ParamSpec('loop', False, 'start again at the end of the bag'),
    ParamSpec('topics', [], 'topics to play; empty plays every topic', list_type='string'),
    ParamSpec('publish_clock', False, 'also publish the recorded time on /clock (for use_sim_time nodes)'),
    ParamSpec('wait_for_subscribers_s', 0.0,
              'before playing, wait up to this long until every played topic has a subscriber',
              min=0.0, max=600.0),
    ParamSpec('qos_profile_overrides_path', '', 'QoS override file (YAML, as for ros2 bag play '
              '--qos-profile-overrides-path); empty: the recorded QoS, or latched camera pose / CameraInfo and '
              'reliable others for a bag without QoS metadata'),
    ParamSpec('camera_pose_from_tf', [], 'two frames [BASE, CAMERA]: publish /camera/pose (latched) as '
              "CAMERA's pose in BASE composed from the bag's /tf_static (a bag recorded on a robot); empty: off",
              list_type='string'),
)


def main(args=None):
    stop = threading.Event()
    stop_on_signals(stop)
    ros_args = with_default_params(args, 'bag_player_node')
    extra = remove_ros_args(ros_args)[1:]
    if extra:
        print(f'bag_player_node takes ROS arguments only (got {extra}); use --ros-args -p bag:=PATH',
              file=sys.stderr)
        return 2
    with SpinningNode(NODE_NAME, args=ros_args) as spinning:
        node = spinning.node
        try:
            params = declare_parameters(node, PARAMETERS)
        except ParameterError as exc:
            node.get_logger().error(str(exc))
            return 2
        if not params['bag']:
            node.get_logger().error('parameter bag is empty: give it with --ros-args -p bag:=PATH')
            return 2
        if params['camera_pose_from_tf'] and len(params['camera_pose_from_tf']) != 2:
            node.get_logger().error(f"camera_pose_from_tf takes two frames [BASE, CAMERA], got "
                                    f"{params['camera_pose_from_tf']}")
            return 2
        try:
            published = play_bag(node, params['bag'], rate=params['rate'], loop=params['loop'],
                                 topics=params['topics'] or None, clock=params['publish_clock'],
                                 wait_for_subscribers_s=params['wait_for_subscribers_s'], stop=stop,
                                 qos_overrides_path=params['qos_profile_overrides_path'] or None,
                                 camera_pose_from_tf=params['camera_pose_from_tf'] or None)
        except BagError as exc:
            node.get_logger().error(str(exc))
            return 2
        node.get_logger().info(f'published {published} messages')
    return 0


if __name__ == '__main__':
    sys.exit(main())
