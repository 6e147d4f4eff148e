# dynamics_node parameters (garment_insertion_ros/nodes/dynamics_node.py declares each with its range).
/**/dynamics_node:   # any namespace (--ros-args -r __ns:=/robot1)
  ros__parameters:
    checkpoint: ''                    # empty: the shipped garment_insertion_ros/data/checkpoints/argcn.pt
    torch_threads: 1                  # more threads spin against the other nodes: p95 719 ms with 2
    predict_workers: 2                # this node + 1 worker process share each request (results/pipeline/README.md)
    min_candidates_per_worker: 32     # smaller requests stay in this process
    split_max_load: 0.0               # 0: split whatever the load (a busy core slows only its own part)
    worker_timeout_s: 10.0            # a silent worker is given up; its part is computed here
    native_attention: true            # the compiled attention kernel when built (status: native_attention)
    max_batch: 4096                   # the MPC asks for up to n_candidates (128 in the mpc_node) per request
    opening_topic: perception/opening_points
    body_topic: perception/body_points
    arrival_tolerance: 0.005          # m; same as mpc_node, so the error is measured on the frame it plans from
    error_log_period_s: 2.0
