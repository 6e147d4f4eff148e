"""garment_insertion_ros: MPC with graph dynamics for garment opening insertion (robot-assisted dressing).

The algorithms live in plain Python modules that never import rclpy (sim, dynamics, control, perception);
the ROS 2 nodes in ``nodes/`` only convert messages and call them.
"""
__version__ = '0.1.0'
