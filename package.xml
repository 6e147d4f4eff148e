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

  <!-- setup.py builds with setuptools (and torch, for the attention kernel: see below). -->
  <build_depend>python3-setuptools</build_depend>

  <!-- ROS packages the nodes, the core's ROS glue (ros/) and the launch file import. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Python libraries, by their rosdep keys (the -pip keys install from PyPI). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-open3d-pip</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- No rosdep key: torch (CPU build, also needed at build time for the attention kernel) and rosbags;
       `pip install -r requirements.txt` installs them with the versions the package was tested with. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
