"""``garment-insertion bench pipeline``: camera frame -> published target latency of the running system.

Starts fake_robot_node, perception_node, dynamics_node and mpc_node as processes (dynamics remote by
default) and measures, for every /bimanual_target, its arrival time minus its header stamp, which the
planner sets to the stamp of the camera frame the target was planned from: segmentation, opening
extraction, the request to the dynamics_node and back, the cost and the guard, and both DDS hops.
Episodes that end, or hold for longer than ``--max-hold``, are restarted (fake_robot_node/reset + mpc_node/restart) until
enough targets were measured. With
``--duration`` it is a soak: the resident memory of every process is sampled, and its growth reported.

Where the time goes: the planner's mpc_node/status splits each target's latency (``stages_ms``): the frame's
trip through the camera driver, perception and DDS to the planner, the wait for the planning cycle, the
controller's stages, and the dynamics round trip split into encoding, the server's decode and predict
(reported in the reply), transport (DDS both ways and executor queueing) and the planner's wake-up. The
result has the median and p95 of every stage. The benchmark runs on a ROS domain of its own, claimed like
the tests' (ros/domains.py), so a test or another benchmark on the same machine cannot cross-talk with it.
"""
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

HELP = 'camera frame -> target published latency (median, p95) of the running node pipeline; soak with --duration'
NODES = ('fake_robot_node', 'perception_node', 'dynamics_node', 'mpc_node')


def add_arguments(parser):
    parser.add_argument('--scenario', default='scarf_head')
    parser.add_argument('--controller', default='mpc', choices=('mpc', 'mpc_centroid', 'visual_feedback'))
    parser.add_argument('--dynamics', default='remote', choices=('remote', 'in_process'))
    parser.add_argument('--checkpoint', default='', help='dynamics checkpoint; empty = the shipped one')
    parser.add_argument('--untrained-model', action='store_true',
                        help='use a randomly initialised ARGCN (latency does not depend on the weights)')
    parser.add_argument('--targets', type=int, default=40, help='measure this many targets')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='soak: run this many seconds instead (memory and latency sampled)')
    parser.add_argument('--sample-period', type=float, default=10.0, help='soak sampling period (s)')
    parser.add_argument('--warmup', type=float, default=60.0,
                        help='soak: first memory sample after this many seconds (imports and caches settle)')
    parser.add_argument('--max-hold', type=float, default=15.0,
                        help='start a new episode when the planner has been holding this many seconds')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS domain of the nodes (default: a free one, claimed like the tests claim theirs; '
                             'a given one is used as it is)')
    parser.add_argument('--logs', default='', help='folder for node logs (default: a temporary one)')
    parser.add_argument('--set', action='append', default=[], metavar='NODE.NAME=VALUE',
                        help='extra node parameter, e.g. dynamics_node.predict_workers=1 (repeatable)')


def resident_mb(pid):
    """Resident set size in MB (Linux /proc) of a process and its children (the dynamics_node's worker
    processes count as the node's), None when the process is gone."""
    try:
        rss = next(int(line.split()[1]) / 1024.0 for line in Path(f'/proc/{pid}/status').read_text().splitlines()
                   if line.startswith('VmRSS:'))
        children = Path(f'/proc/{pid}/task/{pid}/children').read_text().split()
    except (OSError, StopIteration):
        return None
    return rss + sum(resident_mb(int(child)) or 0.0 for child in children)


def percentile(values, q):
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, int(round(q / 100.0 * (len(ordered) - 1)))))
    return ordered[index]


def run(args):
    from garment_insertion_ros.nodes.dynamics_parameters import checkpoint_path
    checkpoint = checkpoint_path(args.checkpoint)
    model = 'trained'
    if args.untrained_model:
        checkpoint, model = Path(tempfile.mkdtemp(prefix='bench-pipeline-')) / 'untrained.pt', 'untrained'
        _write_untrained(checkpoint)
    elif args.controller != 'visual_feedback' and not checkpoint.is_file():
        raise SystemExit(f'no checkpoint at {checkpoint}: give --checkpoint, or --untrained-model to measure '
                         f'latency with random weights')
    logs = Path(args.logs or tempfile.mkdtemp(prefix='bench-pipeline-logs-'))
    if args.domain_id is None:  # a domain of its own; one given is the caller's (e.g. a test's claimed one)
        from garment_insertion_ros.ros.domains import claim_domain
        with claim_domain() as lease:
            args.domain_id = lease.domain_id
            samples = Bench(args, checkpoint, logs).run()
    else:
        samples = Bench(args, checkpoint, logs).run()
    latencies = samples['latencies_ms']
    if not latencies:
        raise SystemExit(f'no target was published; node logs in {logs}')
    result = {
        'scenario': args.scenario, 'controller': args.controller, 'dynamics': args.dynamics, 'model': model,
        'targets': len(latencies), 'median_ms': round(statistics.median(latencies), 2),
        'p95_ms': round(percentile(latencies, 95), 2), 'max_ms': round(max(latencies), 2),
        'episodes': samples['episodes'], 'seconds': round(samples['seconds'], 1), 'logs': str(logs),
        'parameters': list(args.set)}
    result['stage_median_ms'] = {stage: round(statistics.median(v), 2) for stage, v in samples['stages'].items() if v}
    result['stage_p95_ms'] = {stage: round(percentile(v, 95), 2) for stage, v in samples['stages'].items() if v}
    result['domain_id'] = args.domain_id
    result['load_average'] = samples['load_average']
    if samples['memory']:
        first, last = samples['memory'][0], samples['memory'][-1]
        result['memory_mb_start'] = {k: round(v, 1) for k, v in first.items() if v is not None}
        result['memory_mb_end'] = {k: round(v, 1) for k, v in last.items() if v is not None}
        result['memory_growth_mb'] = {k: round(last[k] - first[k], 1) for k in first
                                      if first[k] is not None and last.get(k) is not None}
        result['latency_p95_ms_per_period'] = samples['p95_per_period']
    print(f"pipeline ({args.controller}, dynamics {args.dynamics}, {model} model, {args.scenario}): "
          f"{result['targets']} targets, frame -> target median {result['median_ms']} ms, p95 {result['p95_ms']} ms, "
          f"max {result['max_ms']} ms")
    print('stage median / p95 (ms): ' + ', '.join(f'{k} {v} / {result["stage_p95_ms"][k]}'
                                                  for k, v in result['stage_median_ms'].items()))
    print(f"load average (1, 5, 15 min) at start and end: {result['load_average']}")
    if 'memory_growth_mb' in result:
        print(f"memory growth over {result['seconds']} s (MB): {result['memory_growth_mb']}")
    return result


def _write_untrained(path):
    import torch

    from garment_insertion_ros.dynamics.checkpoint import save_checkpoint
    from garment_insertion_ros.dynamics.config import load_config, model_config
    from garment_insertion_ros.dynamics.models import build_model
    torch.manual_seed(0)
    config = model_config(load_config(), 'argcn')
    save_checkpoint(str(path), {'model': 'argcn', 'config': config,
                                'state_dict': build_model('argcn', config['architecture']).state_dict()})


class Bench:
    def __init__(self, args, checkpoint, logs):
        from garment_insertion_ros.nodes.processes import NodeProcesses
        self.args = args
        self.processes = NodeProcesses(args.domain_id, logs)
        self.parameters = {
            'fake_robot_node': {'scene': args.scenario},
            'perception_node': {},
            'dynamics_node': {'checkpoint': str(checkpoint)},
            'mpc_node': {'scenario': args.scenario, 'controller': args.controller, 'dynamics': args.dynamics,
                         'checkpoint': str(checkpoint)},
        }
        for item in args.set:
            target, _, value = item.partition('=')
            node, _, name = target.partition('.')
            if node not in self.parameters or not name or not value:
                raise SystemExit(f"--set {item!r}: expected NODE.NAME=VALUE with NODE one of {', '.join(NODES)}")
            self.parameters[node][name] = value
        self.latencies = []
        self.arrivals = []
        self.stages = {}   # stage -> samples (ms): where the latency goes
        self._last_step = None

    def _on_status(self, planner, msg):
        planner['last'] = msg.data
        status = json.loads(msg.data)
        if status.get('step') == self._last_step or status.get('frame_to_target_ms') is None:
            return
        self._last_step = status.get('step')
        samples = dict(status.get('controller_ms') or {}, dynamics_round_trip_ms=status.get('dynamics_round_trip_ms'))
        samples.update({f'stage_{k}': v for k, v in (status.get('stages_ms') or {}).items()
                        if not k.startswith('controller_')})  # those are the controller_ms above
        samples['frame_to_target_ms (planner clock)'] = status.get('frame_to_target_ms')
        for stage, value in samples.items():
            if value is not None:
                self.stages.setdefault(stage, []).append(value)

    def _on_target(self, node, msg):
        now_ns = node.get_clock().now().nanoseconds
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.latencies.append((now_ns - stamp_ns) / 1e6)
        self.arrivals.append(time.monotonic())

    def run(self):
        from geometry_msgs.msg import PoseArray
        from std_msgs.msg import Float32, String
        from std_srvs.srv import Trigger

        from garment_insertion_ros.ros.qos import command_qos
        from garment_insertion_ros.ros.runtime import SpinningNode

        episodes, memory, p95_per_period = 1, [], []
        load_average = [[round(v, 2) for v in os.getloadavg()]]
        try:
            with SpinningNode('bench_pipeline', domain_id=self.args.domain_id) as spinning:
                node = spinning.node
                node.create_subscription(PoseArray, 'bimanual_target', lambda m: self._on_target(node, m),
                                         command_qos(depth=100))
                planner = {}
                node.create_subscription(String, 'mpc_node/status', lambda m: self._on_status(planner, m), 10)
                node.create_subscription(Float32, 'perception_node/processing_ms',
                                         lambda m: self.stages.setdefault('perception_ms', []).append(m.data), 10)
                reset = node.create_client(Trigger, 'fake_robot_node/reset')
                restart = node.create_client(Trigger, 'mpc_node/restart')
                recapture = node.create_client(Trigger, 'perception_node/capture_body')
                for name in NODES:
                    self.processes.start(name, parameters=self.parameters[name])
                start = time.monotonic()
                next_sample = start + min(self.args.warmup, self.args.duration / 2)
                held_since = None
                while not self._finished(start):
                    dead = [name for name in NODES if not self.processes.alive(name)]
                    if dead:
                        raise SystemExit(f'{", ".join(dead)} exited during the benchmark; logs in '
                                         f'{self.processes.log_dir}\n{self.processes.log_tails(dead)}')
                    state = json.loads(planner['last']).get('state') if 'last' in planner else None
                    held_since = (held_since or time.monotonic()) if state == 'holding' else None
                    # An episode that ended, or that holds for good (e.g. the garment pushed out of the
                    # camera's view by an untrained model), is replaced by a fresh one.
                    if state == 'done' or (held_since and time.monotonic() - held_since > self.args.max_hold):
                        self._new_episode((reset, recapture, restart), planner)
                        held_since = None
                        episodes += 1
                    if self.args.duration and time.monotonic() >= next_sample:
                        memory.append({name: resident_mb(self.processes.processes[name].pid) for name in NODES})
                        recent = [lat for lat, t in zip(self.latencies, self.arrivals)
                                  if t >= next_sample - self.args.sample_period]
                        if recent:
                            p95_per_period.append(round(percentile(recent, 95), 2))
                        next_sample += self.args.sample_period
                    time.sleep(0.1)
                seconds = time.monotonic() - start
                load_average.append([round(v, 2) for v in os.getloadavg()])
        finally:
            self.processes.stop_all()
        return {'load_average': load_average, 'latencies_ms': list(self.latencies), 'episodes': episodes,
                'seconds': seconds, 'stages': self.stages,
                'memory': memory, 'p95_per_period': p95_per_period}

    @staticmethod
    def _new_episode(clients, planner):
        """Reset the scene to its seeded start, re-capture the body (and restart the opening ordering),
        restart the planner, and wait until it reports again."""
        from std_srvs.srv import Trigger
        for client in clients:
            if not client.wait_for_service(timeout_sec=10.0):
                raise SystemExit(f'service {client.srv_name} is not available')
            future = client.call_async(Trigger.Request())
            deadline = time.monotonic() + 30.0
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.05)
        planner.clear()
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and ('last' not in planner or '"state": "done"' in planner['last']):
            time.sleep(0.05)

    def _finished(self, start):
        if self.args.duration:
            return time.monotonic() - start >= self.args.duration
        return len(self.latencies) >= self.args.targets or time.monotonic() - start > 120 + 5 * self.args.targets
