<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>garment_insertion_ros</name>
  <version>0.1.0</version>
  <description>
    Bimanual garment-opening insertion for robot-assisted dressing: a PyBullet ring-cloth simulator,
    the ARGCN graph dynamics model and baselines, a one-step MPC with progress and coverage costs,
    and ROS 2 nodes (perception, dynamics, MPC planner, fake Baxter-like robot).
  </description>
  <maintainer email="maintainers@garment-insertion.invalid">garment_insertion_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Not in rosdep's base set; installed with pip (see requirements.txt): torch, open3d, pybullet, rosbags. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
