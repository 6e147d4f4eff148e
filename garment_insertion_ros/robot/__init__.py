"""Baxter-like two-arm robot standing in for the hardware: URDF, kinematics, motion, and the fake-robot core.

Pure core: nothing here imports rclpy (``garment_insertion_ros.nodes.fake_robot_node`` wraps it).

- ``urdf_builder``: writes ``data/robot/baxter_like.urdf`` (7-DOF arms, Baxter joint origins, position and
  velocity limits, a gripper tool point 0.13 m beyond each wrist flange);
- ``kinematics``: FK / IK per arm in a private PyBullet DIRECT client; IK answers are FK-checked and
  refused as unreachable when they miss the target;
- ``trajectory``: velocity-limited joint trajectories through waypoints;
- ``motion``: one synchronised bimanual plan along straight tool paths, or a refusal with its reason;
- ``frames``: where a scene (normalised units) sits in the base frame (metres);
- ``sim_adapter``: opening a scene and stepping its cloth in bounded pieces;
- ``task_status``: depth, coverage and success from the ground truth (control/success.py's rule);
- ``fake_robot``: the arms dragging the cloth grippers, one control period per ``tick()``;
- ``runner``: the simulation thread paced to the wall clock, with a mailbox for the ROS side;
- ``bench``: ``garment-insertion bench robot`` figures.

Limitations: no collision checking (arm against arm, arm against body or cloth); the command guard in
control/ keeps the grippers clear of the body. In the hand scenes the two wrists pass within a few
centimetres of each other.
"""
