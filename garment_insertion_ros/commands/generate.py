"""``garment-insertion generate``: sharded, resumable, deterministic training/test data (paper Sec. V)."""
import argparse
import json
import os
import sys
import threading
import time

HELP = 'generate (state, action, next state) tuples in PyBullet into sharded .npz files'
DESCRIPTION = ('Simulate the ring-cloth opening around random bodies and write compressed .npz shards. '
               'Deterministic per --seed and shard index; finished shards are skipped, so an interrupted '
               'run resumes, and --shard i/n spreads the shards over machines.')


def _shard_spec(text):
    try:
        index, count = (int(v) for v in text.split('/'))
    except ValueError:
        raise argparse.ArgumentTypeError('expected i/n, e.g. 0/4') from None
    if count < 1 or not 0 <= index < count:
        raise argparse.ArgumentTypeError('need 0 <= i < n')
    return index, count


def add_arguments(parser):
    parser.add_argument('--out', required=True, help='output directory for shard-*.npz')
    parser.add_argument('--tuples', type=int, default=33400, help='total tuples in the data set')
    parser.add_argument('--objects', choices=('train', 'test', 'unseen'), default='train',
                        help='train/test: cylinder, sphere, box; unseen: diagonal boxes and T-shape')
    parser.add_argument('--workers', type=int, default=1, help='parallel worker processes')
    parser.add_argument('--seed', type=int, default=0, help='data set seed (use different seeds for train/test)')
    parser.add_argument('--shard', type=_shard_spec, default=(0, 1), metavar='i/n',
                        help='only make the shards k with k %% n == i (spread over n machines)')
    parser.add_argument('--config', help='YAML/JSON file overriding generator parameters '
                                         '(GeneratorConfig: ring, sim, delta, steps_per_rollout, ...)')
    parser.add_argument('--tuples-per-shard', type=int, help='tuples per shard file (default from config: 250)')
    parser.add_argument('--check', action='store_true', help='validate the data set in --out and print statistics')


def _load_config(args):
    from garment_insertion_ros.sim.generator import GeneratorConfig
    values = {}
    if args.config:
        import yaml
        with open(args.config) as f:
            values = yaml.safe_load(f) or {}
    if args.tuples_per_shard:
        values['tuples_per_shard'] = args.tuples_per_shard
    return GeneratorConfig.from_dict(values)


def _plan(args, config):
    """[(shard index, tuples)] for this machine."""
    per = config.tuples_per_shard
    count = (args.tuples + per - 1) // per
    mine, of = args.shard
    return [(k, min(per, args.tuples - k * per)) for k in range(count) if k % of == mine]


def _finished(path, expected, args, config):
    """True when ``path`` is a valid shard made with the same settings; raises on a conflicting shard."""
    from garment_insertion_ros.sim.dataset import finished_shard
    return finished_shard(path, expected, {'config_hash': config.hash(), 'seed': args.seed, 'objects': args.objects})


# ---------------------------------------------------------------- workers
_worker = {}


def _init_worker(config_dict, objects, seed, queue):
    from garment_insertion_ros.sim.generator import GeneratorConfig, RolloutGenerator
    _worker['generator'] = RolloutGenerator(GeneratorConfig.from_dict(config_dict), objects, seed)
    _worker['queue'] = queue


def _make_shard(job):
    from garment_insertion_ros.sim.generator import write_generated_shard
    index, count, path = job
    queue = _worker['queue']
    write_generated_shard(_worker['generator'], path, index, count,
                          progress=lambda tuples, blowup: queue.put((tuples, blowup)))
    return index


def _generate(args, config):
    from garment_insertion_ros.sim.dataset import shard_name
    from garment_insertion_ros.sim.progress import Progress
    os.makedirs(args.out, exist_ok=True)
    plan = _plan(args, config)
    todo, done = [], 0
    for index, count in plan:
        path = os.path.join(args.out, shard_name(index))
        if _finished(path, count, args, config):
            done += count
        else:
            todo.append((index, count, path))
    _write_manifest(args, config)
    total = sum(count for _, count in plan)
    print(f'{len(plan)} shards for this machine ({total} tuples); {len(plan) - len(todo)} already finished; '
          f'objects={args.objects} seed={args.seed} config={config.hash()} nodes={config.ring.nodes}',
          file=sys.stderr)
    progress = Progress(total, done=done)
    if not todo:
        progress.finish()
        return 0
    if args.workers <= 1:
        class Direct:   # same interface as the worker queue, but updates the bar at once
            put = staticmethod(lambda event: progress.update(*event))
        _init_worker(config.to_dict(), args.objects, args.seed, Direct)
        for job in todo:
            _make_shard(job)
    else:
        import multiprocessing as mp
        context = mp.get_context('spawn')   # fresh interpreters: no PyBullet state shared by fork
        events = context.Queue()
        stop = threading.Event()

        def drain():
            while not stop.is_set() or not events.empty():
                try:
                    progress.update(*events.get(timeout=0.5))
                except Exception:   # queue.Empty: keep polling until the pool is done
                    pass
        reader = threading.Thread(target=drain, daemon=True)
        reader.start()
        with context.Pool(args.workers, _init_worker, (config.to_dict(), args.objects, args.seed, events)) as pool:
            for _ in pool.imap_unordered(_make_shard, todo):
                pass
        time.sleep(0.2)
        stop.set()
        reader.join()
    progress.finish()
    return 0


def _write_manifest(args, config):
    from garment_insertion_ros import __version__
    manifest = {'seed': args.seed, 'objects': args.objects, 'tuples': args.tuples,
                'tuples_per_shard': config.tuples_per_shard, 'config_hash': config.hash(),
                'config': config.to_dict(), 'package_version': __version__}
    path = os.path.join(args.out, 'dataset.json')
    if os.path.exists(path):
        with open(path) as f:
            old = json.load(f)
        if (old.get('seed'), old.get('objects'), old.get('config_hash')) != (args.seed, args.objects, config.hash()):
            raise SystemExit(f'{path} describes a data set with other settings; use another --out')
    with open(path + '.partial', 'w') as f:
        json.dump(manifest, f, indent=2)
    os.replace(path + '.partial', path)


# ---------------------------------------------------------------- check
def check(directory, stream=None):
    """Validate every shard; print statistics; return the number of unusable shards."""
    stream = stream or sys.stdout
    import numpy as np
    from garment_insertion_ros.sim.bodies import BODY_KINDS
    from garment_insertion_ros.sim.dataset import ShardError, iter_shards
    bad, tuples, rollouts, rejected = [], 0, 0, 0
    kinds, contact, moved, steps, hashes = {}, 0, [], 0, set()
    for path, shard in iter_shards(directory, errors='skip'):
        if isinstance(shard, ShardError):
            bad.append(shard)
            continue
        meta = shard['metadata']
        tuples += len(shard['step'])
        rollouts += len(meta.get('rollouts', []))
        rejected += meta.get('rejected_rollouts', 0)
        hashes.add(meta.get('config_hash'))
        for code in shard['body_kind']:
            kinds[BODY_KINDS[code]] = kinds.get(BODY_KINDS[code], 0) + 1
        if 'contacts' in shard:
            contact += int(np.sum(shard['contacts'] > 0))
        moved.append(np.linalg.norm(shard['opening_after'] - shard['opening_before'], axis=2).mean(axis=1))
        steps += len(shard['step'])
    for problem in bad:
        print(f'BAD  {problem}', file=stream)
    print(f'{directory}: {tuples} tuples in {tuples and len(moved)} usable shards, {len(bad)} unusable', file=stream)
    if tuples:
        displacement = np.concatenate(moved)
        print(f'  rollouts {rollouts}, rejected (blow-up) {rejected} '
              f'({100.0 * rejected / max(1, rollouts):.2f}%), config hashes {sorted(h for h in hashes if h)}',
              file=stream)
        print(f'  bodies: ' + ', '.join(f'{k} {v}' for k, v in sorted(kinds.items())), file=stream)
        print(f'  tuples with ring-body contact after the move: {100.0 * contact / tuples:.1f}%', file=stream)
        print(f'  mean opening displacement per tuple: {displacement.mean():.3f} '
              f'(p5 {np.percentile(displacement, 5):.3f}, p95 {np.percentile(displacement, 95):.3f})', file=stream)
    return len(bad)


def run(args):
    if args.check:
        return 1 if check(args.out) else 0
    return _generate(args, _load_config(args))


def main(argv=None):
    """Run without the full CLI (whose parser imports every subcommand): used by tests and job runners."""
    parser = argparse.ArgumentParser(prog='garment-insertion generate', description=DESCRIPTION)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
