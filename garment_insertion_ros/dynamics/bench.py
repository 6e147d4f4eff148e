"""``garment-insertion bench dynamics``: candidates/s of one batched ARGCN prediction call.

One state (a ring of N_o points lowered over a sphere of N_b surface points so that part of it is in
contact, see synthetic.contact_scene) and B random candidate actions of size delta = 0.3. ``fast`` is
Predictor.predict (fast.py) with the compiled attention kernel when it is built, ``fast_torch`` the same
with the torch-only attention (the fallback); ``reference`` is the literal per-edge eqs. 1-4 on B graph copies
(reference.py). Weights are random (speed does not depend on their values); fp32 unless --fp64.
Each row is the fastest repeat in wall-clock time, plus candidates per CPU-second of that same call, the
1-minute load average, and the machine's matmul GFLOP/s measured at the start of the run, because the
cores are shared with other jobs and their speed varies.
"""
import os
import time

import numpy as np
import torch

HELP = 'candidates/s of batched ARGCN prediction: fast path vs the literal reference'


def add_arguments(parser):
    parser.add_argument('--sizes', nargs='+', default=['40x200', '64x400'], help='N_o x N_b scenes')
    parser.add_argument('--batches', nargs='+', type=int, default=[64, 256, 1024], help='candidates per call')
    parser.add_argument('--impls', nargs='+', default=['fast', 'fast_torch', 'reference'],
                        choices=('fast', 'fast_torch', 'reference'))
    parser.add_argument('--repeats', type=int, default=5, help='timed calls per row (fastest is reported)')
    parser.add_argument('--min-seconds', type=float, default=1.0, help='stop repeating after this long')
    parser.add_argument('--threads', type=int, default=0, help='torch threads (0: torch default)')
    parser.add_argument('--fp64', action='store_true')


def _time(call, repeats, min_seconds):
    """(fastest wall-clock seconds, CPU seconds of that same call) over the repeats."""
    if repeats > 1:
        call()  # warm-up (allocations, lazy init); a single slow reference call needs none
    best, best_cpu, started = float('inf'), float('inf'), time.perf_counter()
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        call()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if wall < best:
            best, best_cpu = wall, cpu
        if time.perf_counter() - started > min_seconds:
            break
    return best, best_cpu


def matmul_gflops(dtype, size=2048, repeats=10):
    """fp32 (or fp64) matmul throughput of this machine right now, with the bench's threads: the same
    code ran 30 % faster or slower over one afternoon on the shared 2-core machine, so each run says how
    fast the machine was (the issue's anchor: about 240 GFLOP/s fp32)."""
    a, b = torch.randn(size, size, dtype=dtype), torch.randn(size, size, dtype=dtype)
    a @ b
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * size ** 3 * repeats / (time.perf_counter() - start) / 1e9


def run(args):
    from garment_insertion_ros.dynamics.config import load_config
    from garment_insertion_ros.dynamics.graph import radius_pairs
    from garment_insertion_ros.dynamics.models import build_model
    from garment_insertion_ros.dynamics.predictor import Predictor
    from garment_insertion_ros.dynamics.reference import reference_predict
    from garment_insertion_ros.dynamics.synthetic import contact_scene, random_targets

    if args.threads:
        torch.set_num_threads(args.threads)
    dtype = torch.float64 if args.fp64 else torch.float32
    config = load_config()
    torch.manual_seed(0)
    model = build_model('argcn', config['models']['argcn']).eval()
    predictors = {'fast': Predictor(model, 'argcn', config['graph'], dtype=dtype),
                  'fast_torch': Predictor(model, 'argcn', config['graph'], dtype=dtype, native=False)}
    print(f"fast: {'compiled' if predictors['fast'].fast.native else 'torch (the kernel is not built)'} attention")
    rows = []
    gflops = matmul_gflops(dtype)
    print(f'matmul {gflops:.0f} GFLOP/s ({dtype}, 2048^3, {torch.get_num_threads()} threads)')
    print(f'{"impl":<10} {"N_o x N_b":>10} {"M":>4} {"B":>5} {"ms/call":>9} {"candidates/s":>13} {"per CPU-s":>10}  '
          f'(torch threads {torch.get_num_threads()}, {dtype}, load average {os.getloadavg()[0]:.1f})')
    for size in args.sizes:
        n_opening, n_body = (int(v) for v in size.lower().split('x'))
        opening, body, grippers, rng = contact_scene(n_opening, n_body)
        connected = len(np.unique(radius_pairs(opening, body, config['graph']['contact_radius'])[1]))
        for batch in args.batches:
            targets = random_targets(grippers, batch, rng)
            for impl in args.impls:
                if impl in predictors:
                    call = lambda: predictors[impl].predict(opening, body, grippers, targets)  # noqa: E731
                else:
                    call = lambda: reference_predict(model, opening, body, grippers, targets,  # noqa: E731
                                                     config['graph'], dtype=dtype)
                seconds, cpu_seconds = _time(call, args.repeats if impl in predictors else 1, args.min_seconds)
                native = impl == 'fast' and predictors['fast'].fast.native
                row = {'impl': impl, 'native_attention': native, 'n_opening': n_opening, 'n_body': n_body,
                       'batch': batch,
                       'candidates_per_s': batch / seconds, 'ms_per_call': 1000 * seconds,
                       # per CPU-second (all threads): less sensitive to other jobs on the shared cores
                       'candidates_per_cpu_s': batch / max(cpu_seconds, 1e-9),
                       'connected_body_points': connected, 'dtype': str(dtype).replace('torch.', ''),
                       'threads': torch.get_num_threads(), 'matmul_gflops': round(gflops, 1),
                       'load_average_1min': os.getloadavg()[0]}  # the 2 cores are shared: say how busy
                rows.append(row)
                print(f'{impl:<10} {size:>10} {connected:>4} {batch:>5} {1000 * seconds:>9.1f} '
                      f'{batch / seconds:>13.0f} {row["candidates_per_cpu_s"]:>10.0f}', flush=True)
    return rows
