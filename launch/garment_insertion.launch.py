"""ros2 launch garment_insertion_ros garment_insertion.launch.py [scenario:=scarf_head] [controller:=mpc]
[use_fake_robot:=true] [observation_source:=perception] [namespace:=robot1]

For a real ROS 2 Jazzy install (colcon build). UNTESTED in this repository: `launch`/`launch_ros` are not on
PyPI, so the tested way to start the same four processes is `garment-insertion demo` (commands/demo.py).
Each node loads config/<node>.yaml from the package share directory; the arguments override a few values.
With use_fake_robot:=false, arm_bridge_node drives the real arms' joint_trajectory_controllers instead, and
the camera driver must provide the camera topics (README). Every node runs in ``namespace`` (default: none).
With the fake robot every node runs on its time (publish_clock, use_sim_time): the simulation may run
slower than real time.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'garment_insertion_ros'


def _config(name):
    return os.path.join(get_package_share_directory(PACKAGE), 'config', f'{name}.yaml')


def _perception_node(context, namespace, fake):
    """perception_node, with the fake robot's cameras beside the body when the scene has any."""
    from garment_insertion_ros.nodes.camera_publishers import scene_extra_cameras
    extra = {}
    if LaunchConfiguration('use_fake_robot').perform(context).lower() == 'true':
        extra = scene_extra_cameras(LaunchConfiguration('scenario').perform(context))
    return [Node(package=PACKAGE, executable='perception_node', name='perception_node', output='screen',
                 namespace=namespace, parameters=[_config('perception_node'), {'use_sim_time': fake}, extra])]


def generate_launch_description():
    scenario = LaunchConfiguration('scenario')
    controller = LaunchConfiguration('controller')
    observation = LaunchConfiguration('observation_source')
    namespace = LaunchConfiguration('namespace')
    fake = LaunchConfiguration('use_fake_robot')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='', description='namespace of the whole stack'),
        DeclareLaunchArgument('scenario', default_value='scarf_head', description='config/scenes/<name>.yaml'),
        DeclareLaunchArgument('controller', default_value='mpc', description='mpc | mpc_centroid | visual_feedback'),
        DeclareLaunchArgument('observation_source', default_value='perception',
                              description='perception | ground_truth (ground truth needs the fake robot)'),
        DeclareLaunchArgument('use_fake_robot', default_value='true',
                              description='start the simulated robot and camera (fake_robot_node)'),
        Node(package=PACKAGE, executable='fake_robot_node', name='fake_robot_node', output='screen',
             namespace=namespace, parameters=[_config('fake_robot_node'), {'scene': scenario, 'publish_clock': True}],
             condition=IfCondition(fake)),
        Node(package=PACKAGE, executable='arm_bridge_node', name='arm_bridge_node', output='screen',
             namespace=namespace, parameters=[_config('arm_bridge_node')], condition=UnlessCondition(fake)),
        OpaqueFunction(function=_perception_node, args=[namespace, fake]),
        Node(package=PACKAGE, executable='dynamics_node', name='dynamics_node', output='screen',
             namespace=namespace, parameters=[_config('dynamics_node'), {'use_sim_time': fake}]),
        Node(package=PACKAGE, executable='mpc_node', name='mpc_node', output='screen', namespace=namespace,
             parameters=[_config('mpc_node'), {'scenario': scenario, 'controller': controller,
                                                'observation_source': observation, 'use_sim_time': fake}]),
    ])
