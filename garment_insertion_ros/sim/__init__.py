"""Section V of the paper: the PyBullet ring-cloth simulator, bodies, force injection, camera, scenes,
the training-data generator and its shard format. Plain Python (numpy + pybullet); never imports rclpy.

Everything here works in normalised units: the opening (ring) radius is 1.
"""
