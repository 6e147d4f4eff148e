"""Sec. IV and VII-A: opening dynamics models (ARGCN and baselines), graph building, training,
evaluation, checkpoints and the fast batched predictor the MPC calls. Plain numpy/torch, no rclpy."""
