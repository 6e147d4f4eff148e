# dynamics_node parameters (garment_insertion_ros/nodes/dynamics_node.py declares each with its range).
dynamics_node:
  ros__parameters:
    checkpoint: ''                    # empty: the shipped garment_insertion_ros/data/checkpoints/argcn.pt
    torch_threads: 1                  # more threads oversubscribe the 2 shared cores: 10-20x slower
    predict_workers: 1                # >1 splits a request over threads; they share the fast path's buffers (one at a time)
    min_candidates_per_worker: 32     # smaller requests stay in one thread
    split_max_load: 1.5               # 1-min load average; above it (no free core) one thread
    max_batch: 4096                   # the MPC asks for n_candidates (256) per request
    opening_topic: /perception/opening_points
    body_topic: /perception/body_points
    arrival_tolerance: 0.005          # m; same as mpc_node, so the error is measured on the frame it plans from
    error_log_period_s: 2.0
