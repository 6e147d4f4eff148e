"""``garment-insertion collect-onpolicy``: training tuples from the MPC's own closed-loop episodes on random
training bodies (control/onpolicy.py), in the generator's shard format; resumable like ``generate``."""
import argparse
import json
import os
import sys

HELP = "on-policy training tuples: the MPC's own episodes on training bodies, labelled by the simulator"
DESCRIPTION = ('Run the MPC (with a share of random safe moves) on random cylinders, spheres and boxes, upright '
               'and turned like the hand scenes, and write every executed move as a (state, action, next '
               'state) tuple into .npz shards that `train` reads beside the generated ones. Finished shards '
               'made with the same settings and checkpoint are skipped, so an interrupted run resumes.')


def add_arguments(parser):
    parser.add_argument('--out', required=True, help='output directory for shard-*.npz')
    parser.add_argument('--tuples', type=int, default=6000, help='total tuples in the data set')
    parser.add_argument('--seed', type=int, default=0, help='data set seed')
    parser.add_argument('--workers', type=int, default=1, help='parallel worker processes')
    parser.add_argument('--checkpoint', default=None, help='ARGCN checkpoint the MPC runs (default: the shipped one)')
    parser.add_argument('--config', default=None,
                        help='YAML overriding OnPolicyConfig (ring, sim, ring_variants, explore, ...)')
    parser.add_argument('--control-config', default=None, help='control config YAML (default: config/control.yaml)')


def _settings(args):
    import yaml

    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.onpolicy import OnPolicyConfig, collection_hash
    from garment_insertion_ros.control.predictors import SHIPPED_CHECKPOINT
    from garment_insertion_ros.dynamics.shards import file_sha256

    values = {}
    if args.config:
        with open(args.config) as f:
            values = yaml.safe_load(f) or {}
    config = OnPolicyConfig.from_dict(values)
    control = load_control_config(args.control_config)
    checkpoint = os.path.abspath(args.checkpoint or SHIPPED_CHECKPOINT)
    if not os.path.isfile(checkpoint):
        raise SystemExit(f'no checkpoint {checkpoint}')
    sha = file_sha256(checkpoint)
    return config, control, checkpoint, sha, collection_hash(config, control, sha)


def _finished(path, expected, seed, digest):
    from garment_insertion_ros.sim.dataset import finished_shard
    return finished_shard(path, expected, {'collection_hash': digest, 'seed': seed})


_worker = {}


def _init_worker(config_dict, control, checkpoint):
    import torch

    from garment_insertion_ros.control.onpolicy import OnPolicyConfig
    from garment_insertion_ros.control.predictors import load_predictor
    torch.set_num_threads(1)
    _worker.update(config=OnPolicyConfig.from_dict(config_dict), control=control,
                   predictor=load_predictor(checkpoint))


def _make_shard(job):
    from garment_insertion_ros.control.onpolicy import collect_shard
    from garment_insertion_ros.sim.dataset import write_shard
    index, count, path, seed, extra = job
    arrays, metadata = collect_shard(_worker['config'], _worker['control'], _worker['predictor'], seed, index, count)
    metadata.update(extra)
    write_shard(path, arrays, metadata)
    episodes = metadata['rollouts']
    return index, count, len(episodes), sum(e['success'] for e in episodes)


def run(args):
    from garment_insertion_ros import __version__
    from garment_insertion_ros.sim.dataset import shard_name
    from garment_insertion_ros.sim.progress import Progress

    if args.tuples < 1:
        print('--tuples must be >= 1', file=sys.stderr)
        return 2
    config, control, checkpoint, sha, digest = _settings(args)
    os.makedirs(args.out, exist_ok=True)
    per = config.tuples_per_shard
    plan = [(k, min(per, args.tuples - k * per)) for k in range((args.tuples + per - 1) // per)]
    extra = {'collection_hash': digest, 'checkpoint': checkpoint, 'checkpoint_sha256': sha,
             'control_config': control, 'package_version': __version__}
    todo, done = [], 0
    for index, count in plan:
        path = os.path.join(args.out, shard_name(index))
        if _finished(path, count, args.seed, digest):
            done += count
        else:
            todo.append((index, count, path, args.seed, extra))
    manifest = dict(extra, seed=args.seed, tuples=args.tuples, config=config.to_dict())
    with open(os.path.join(args.out, 'dataset.json'), 'w') as f:
        json.dump(manifest, f, indent=2, default=str)
    print(f'{len(plan)} shards ({args.tuples} tuples), {len(plan) - len(todo)} already finished; checkpoint '
          f'{os.path.relpath(checkpoint)} (sha256 {sha[:12]}), settings {digest}', file=sys.stderr)
    progress = Progress(args.tuples, done=done, log_every=0.0)
    episodes = successes = 0

    def finished(result):
        nonlocal episodes, successes
        _, count, shard_episodes, shard_successes = result
        episodes += shard_episodes
        successes += shard_successes
        progress.update(count)

    if args.workers <= 1:
        _init_worker(config.to_dict(), control, checkpoint)
        for job in todo:
            finished(_make_shard(job))
    elif todo:
        import multiprocessing as mp
        context = mp.get_context('spawn')
        with context.Pool(args.workers, _init_worker, (config.to_dict(), control, checkpoint)) as pool:
            for result in pool.imap_unordered(_make_shard, todo):
                finished(result)
    progress.finish()
    if episodes:
        print(f'{episodes} episodes in the new shards, {successes} of them reached their target', file=sys.stderr)
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog='garment-insertion collect-onpolicy', description=DESCRIPTION)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
