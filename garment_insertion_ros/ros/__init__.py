"""ROS 2 glue: numpy <-> message conversions, parameter helpers, QoS profiles and rosbag2 I/O.

The conversion modules import message classes only (no node, no executor), so the core and the tests can
use them without a running ROS graph. ``sensor_msgs_py`` is not on PyPI, hence our own conversions.
"""
