"""``garment-insertion bench mpc``: time per MPC decision, split into sampling, filtering (guard rules),
prediction (one batched ARGCN call), cost (eqs. 5-7) and argmin, for several candidate counts.

The state is synthetic but representative: the simulator's sizes (32 opening points, 512 body points)
with the opening hooked half over a cylinder, so the contact edges are active. Without a trained
checkpoint an untrained ARGCN of the configured architecture is timed (the cost of a forward pass does not
depend on the weights); the row says which model was used. Besides wall time, each row gives the median
process CPU time per decision: with one torch thread it is what a decision costs on a free core, which on
a shared, overloaded machine the wall time is not.
"""
import os
import time

import numpy as np

from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import Observation, Task

HELP = 'time per MPC decision (sampling, filtering, prediction, cost, argmin) for N candidates'
STAGES = ('sampling_ms', 'filtering_ms', 'prediction_ms', 'cost_ms', 'argmin_ms')


def add_arguments(parser):
    parser.add_argument('--candidates', default='128,256,512', help='comma-separated candidate counts N')
    parser.add_argument('--repeats', type=int, default=40, help='timed decisions per N (after 3 warm-up ones)')
    parser.add_argument('--checkpoint', default=None,
                        help='ARGCN checkpoint (default: the shipped one; an untrained ARGCN when none exists)')
    parser.add_argument('--threads', type=int, default=None, help='torch threads (default: torch default)')


def bench_state(n_opening=32, n_body=512, seed=0):
    """(task, observation): a cylinder (radius 0.6) with a ring tilted half over its top."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, 2 * np.pi, n_body)
    z = rng.uniform(-2.0, 0.0, n_body)
    body = np.stack([0.6 * np.cos(theta), 0.6 * np.sin(theta), z], -1)
    phi = np.linspace(0, 2 * np.pi, n_opening, endpoint=False)
    opening = np.stack([0.2 + np.cos(phi), np.sin(phi), -0.3 + 0.25 * np.cos(phi)], -1)
    grippers = opening[[0, n_opening // 2]]   # 0.25 clear of the body's side
    task = Task(axis_origin=[0, 0, 0], axis_direction=[0, 0, -1], target_depth=1.2, name='bench')
    return task, Observation(opening, body, grippers)


def _predictor(checkpoint):
    from garment_insertion_ros.control.predictors import SHIPPED_CHECKPOINT, untrained_argcn_predictor
    from garment_insertion_ros.dynamics.predictor import Predictor
    path = checkpoint or SHIPPED_CHECKPOINT
    if checkpoint or os.path.exists(path):
        return Predictor.from_checkpoint(path), os.path.relpath(path)
    return untrained_argcn_predictor(), 'untrained ARGCN (no checkpoint yet)'


def run(args):
    import torch
    if args.threads:
        torch.set_num_threads(args.threads)
    predictor, model_label = _predictor(args.checkpoint)
    task, obs = bench_state()
    rows = []
    print(f'model: {model_label}; torch threads {torch.get_num_threads()}; '
          f'{len(obs.opening)} opening / {len(obs.body)} body points; load average {os.getloadavg()[0]:.1f} '
          f'on {os.cpu_count()} CPUs (wall times grow with the load; cpu ms is this process\'s CPU time)')
    print(f'{"N":>5} {"median ms":>10} {"p95 ms":>8} {"cpu ms":>7}  ' + ' '.join(f'{s[:-3]:>10}' for s in STAGES)
          + '  safe')
    for n in [int(v) for v in args.candidates.split(',')]:
        config = load_control_config(overrides={'mpc': {'n_candidates': n}})
        controller = make_controller('mpc', task, config, predictor)
        controller.reset(0)
        controller.act(obs)   # builds the body's cross-section once (not part of a decision)
        totals, cpu, stages, safe = [], [], {s: [] for s in STAGES}, []
        for i in range(3 + args.repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            decision = controller.act(obs)
            elapsed = (time.perf_counter() - start) * 1e3
            if i >= 3:
                totals.append(elapsed)
                cpu.append((time.process_time() - start_cpu) * 1e3)
                safe.append(decision.info['n_safe'])
                for s in STAGES:
                    stages[s].append(decision.info['timings'].get(s, 0.0))
        row = {'n_candidates': n, 'median_ms': float(np.median(totals)), 'p95_ms': float(np.percentile(totals, 95)),
               **{s.replace('_ms', '_median_ms'): float(np.median(v)) for s, v in stages.items()},
               'median_cpu_ms': float(np.median(cpu)), 'median_safe_candidates': float(np.median(safe)),
               'model': model_label, 'load_average_1min': os.getloadavg()[0],
               'torch_threads': torch.get_num_threads()}
        rows.append(row)
        print(f'{n:>5} {row["median_ms"]:>10.1f} {row["p95_ms"]:>8.1f} {row["median_cpu_ms"]:>7.1f}  '
              + ' '.join(f'{row[s.replace("_ms", "_median_ms")]:>10.2f}' for s in STAGES)
              + f'  {row["median_safe_candidates"]:.0f}')
    return rows
