"""dynamics_node's parameters and its checkpoint: declared from this table (ros/params.py), listed in the
README from it (docs_parameters.py)."""
from pathlib import Path

import garment_insertion_ros
from garment_insertion_ros.ros.params import ParamSpec

SHIPPED_CHECKPOINT = Path(garment_insertion_ros.__file__).parent / 'data' / 'checkpoints' / 'argcn.pt'
PARAMETERS = (
    ParamSpec('checkpoint', '', f'dynamics checkpoint (.pt); empty = the shipped {SHIPPED_CHECKPOINT.name}'),
    ParamSpec('torch_threads', 1, 'torch intra-op threads per process; keep 1 and use predict_workers (2 threads '
              'in the pipeline: median 36 ms but p95 719 ms, the waiting threads spin against the other nodes)',
              min=1, max=256),
    ParamSpec('predict_workers', 2, 'a request\'s candidates are split over this node and predict_workers - 1 '
              'worker processes, one torch thread and one predictor each (processes: a preempted thread '
              'holding the GIL stalled the other threads); 1: all in the executor thread', min=1, max=64,
              read_only=True),
    ParamSpec('min_candidates_per_worker', 32, 'a request is split only into parts of at least this many '
              'candidates (small batches are not worth the hand-over)', min=1, max=65536),
    ParamSpec('split_max_load', 0.0, 'split a request only while the 1-minute load average is below this '
              '(0: always split)', min=0.0, max=1024.0),
    ParamSpec('worker_timeout_s', 10.0, 'a worker process that has not answered its part after this long is '
              'given up: its part is computed here and the node goes on without workers', min=0.1, max=600.0),
    ParamSpec('native_attention', True, 'use the compiled attention kernel when it is built (false: the '
              'torch-only attention, e.g. to compare them)', read_only=True),
    ParamSpec('max_batch', 4096, 'largest number of candidates served in one request', min=1, max=65536),
    ParamSpec('opening_topic', 'perception/opening_points', 'observed opening, for the prediction error'),
    ParamSpec('body_topic', 'perception/body_points', 'body cloud (latched), for the executed prediction'),
    ParamSpec('arrival_tolerance', 0.005, 'grippers within this (m) of the target count as arrived',
              min=1e-4, max=0.1),
    ParamSpec('error_log_period_s', 2.0, 'the same kind of error is logged at most once per this period',
              min=0.1, max=600.0),
)


def checkpoint_path(value):
    return Path(value) if value else SHIPPED_CHECKPOINT
