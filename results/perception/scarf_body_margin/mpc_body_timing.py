"""One MPC decision timed with a 256- and a 1024-point body cloud (results/perception/README.md, "what the scarf
loses with perception"): PYTHONPATH=. .venv/bin/python results/perception/scarf_body_margin/mpc_body_timing.py"""
import time, numpy as np, torch
from garment_insertion_ros.control import bench
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
predictor, label = bench._predictor(None)
for n_body in (256, 1024):
    task, obs = bench.bench_state(n_body=n_body)
    config = load_control_config(overrides={'mpc': {'n_candidates': 512}})
    c = make_controller('mpc', task, config, predictor); c.reset(0); c.act(obs)
    times = []
    for i in range(23):
        s = time.perf_counter(); c.act(obs); times.append((time.perf_counter() - s) * 1e3)
    print(n_body, 'body points: median', round(float(np.median(times[3:])), 1), 'ms, p95', round(float(np.percentile(times[3:], 95)), 1), 'torch threads', torch.get_num_threads())
