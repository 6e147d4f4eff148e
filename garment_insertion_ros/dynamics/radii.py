"""Measure neighbour counts on shard data to choose the graph radii of config/dynamics.yaml.

    python -m garment_insertion_ros.dynamics.radii data/train [--max-tuples N]

Prints, per candidate radius: opening-opening neighbours per opening point (at rest the ring spacing is
2 pi / N_o); body neighbours per opening point, the share of opening points with any body neighbour and
the number of connected body points M (what the fast path pays for); for the action relation, the
distance from each post-action gripper to its grasped point and how many opening points lie within r.
"""
import argparse

import numpy as np

from garment_insertion_ros.dynamics.graph import centre_of, radius_pairs
from garment_insertion_ros.dynamics.shards import load_shard, shard_paths


def _stats(values):
    values = np.asarray(values, np.float64)
    return f'mean {values.mean():6.2f}  p10 {np.percentile(values, 10):6.2f}  p90 {np.percentile(values, 90):6.2f}'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('data')
    parser.add_argument('--max-tuples', type=int, default=1000)
    parser.add_argument('--connectivity', type=float, nargs='+', default=[0.3, 0.4, 0.5, 0.6])
    parser.add_argument('--contact', type=float, nargs='+', default=[0.15, 0.2, 0.25, 0.3, 0.4])
    parser.add_argument('--action', type=float, nargs='+', default=[0.3, 0.4, 0.5])
    args = parser.parse_args(argv)
    samples = []
    for path in shard_paths(args.data):
        shard = load_shard(path)
        for i in range(len(shard['opening_before'])):
            samples.append({k: shard[k][i] for k in ('opening_before', 'body_points', 'grippers_after',
                                                      'gripper_indices') if k in shard})
            if len(samples) >= args.max_tuples:
                break
        if len(samples) >= args.max_tuples:
            break
    n_o, n_b = samples[0]['opening_before'].shape[0], samples[0]['body_points'].shape[0]
    print(f'{len(samples)} tuples, N_o = {n_o}, N_b = {n_b}, ring spacing at rest {2 * np.pi / n_o:.3f}')
    body_spacing = []
    for s in samples[:100]:
        body = s['body_points']
        d = np.linalg.norm(body[:, None] - body[None], axis=-1) + np.eye(len(body)) * 1e9
        body_spacing.append(np.median(d.min(1)))
    print(f'body nearest-neighbour spacing: median {np.median(body_spacing):.3f}')
    for r in args.connectivity:
        counts = [np.bincount(radius_pairs(s['opening_before'], s['opening_before'], r, True)[0], minlength=n_o)
                  for s in samples]
        print(f'connectivity r={r:.2f}: oo neighbours per point {_stats(np.concatenate(counts))}')
    for r in args.contact:
        per_point, touching, kept = [], [], []
        for s in samples:
            pairs = radius_pairs(s['opening_before'], s['body_points'], r)
            count = np.bincount(pairs[0], minlength=n_o)
            touching.append((count > 0).mean())
            per_point.extend(count[count > 0])
            kept.append(len(np.unique(pairs[1])))
        in_contact = np.mean([t > 0 for t in touching])
        print(f'contact r={r:.2f}: tuples with contact {in_contact:.2f}; points touching {_stats(touching)}; '
              f'body nbrs of touching points {_stats(per_point or [0])}; connected body points M {_stats(kept)}')
    if 'gripper_indices' in samples[0]:
        reach = [np.linalg.norm(s['grippers_after'] - s['opening_before'][s['gripper_indices']], axis=1)
                 for s in samples]
        print(f'post-action gripper to its grasped point: {_stats(np.concatenate(reach))} '
              f'max {np.max(np.concatenate(reach)):.3f}')
    for r in args.action:
        counts = [np.bincount(radius_pairs(s['opening_before'], s['grippers_after'], r)[1], minlength=2)
                  for s in samples]
        print(f'action r={r:.2f}: opening points per gripper {_stats(np.concatenate(counts))}')


if __name__ == '__main__':
    main()
