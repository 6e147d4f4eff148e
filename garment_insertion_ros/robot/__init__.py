"""Baxter-like two-arm robot: URDF, kinematics (PyBullet DIRECT), trajectories and the fake-robot core.

Pure core: nothing here imports rclpy. ``garment_insertion_ros.nodes.fake_robot_node`` wraps it.
"""
