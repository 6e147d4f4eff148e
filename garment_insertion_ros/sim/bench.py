"""``garment-insertion bench sim``: data-generation speed at the default (or a given) ring resolution.

Runs the real generator (same rollouts as ``generate``) and reports tuples per core-hour from the process
CPU time (robust when other jobs share the machine) and from wall time, the mean cost of one simulation
step, contacts, and the blow-up fraction (rejected moves / attempted moves).
"""
import dataclasses
import time

HELP = 'simulator / data-generation throughput: tuples per core-hour, ms per sim step, blow-ups'


def add_arguments(parser):
    parser.add_argument('--tuples', type=int, default=200, help='valid tuples to generate')
    parser.add_argument('--objects', choices=('train', 'test', 'unseen'), default='train')
    parser.add_argument('--seed', type=int, default=12345)
    parser.add_argument('--columns', type=int, help='ring vertices around (default: the generator default)')
    parser.add_argument('--rows', type=int, help='ring vertex circles across the band')


def measure(tuples=200, objects='train', seed=12345, columns=None, rows=None):
    from garment_insertion_ros.sim.generator import GeneratorConfig, RolloutGenerator
    config = GeneratorConfig()
    if columns or rows:
        config.ring = dataclasses.replace(config.ring, columns=columns or config.ring.columns,
                                          rows=rows or config.ring.rows)
    wall, cpu = time.perf_counter(), time.process_time()
    generator = RolloutGenerator(config, objects, seed)
    made, attempted_rollouts, rollout = 0, 0, 0
    while made < tuples:
        batch, _ = generator.rollout(0, rollout, min(config.steps_per_rollout, tuples - made))
        made += len(batch)
        rollout += 1
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    stats = generator.stats
    blowups = generator.rejected
    return {
        'tuples': made,
        'nodes': config.ring.nodes,
        'resolution': f'{config.ring.columns}x{config.ring.rows}',
        'time_step': config.sim.time_step,
        'tuples_per_core_hour': 3600.0 * made / cpu,
        'tuples_per_hour_wall': 3600.0 * made / wall,
        'ms_per_sim_step': 1000.0 * stats['step_seconds'] / max(1, stats['sim_steps']),
        'sim_steps_per_tuple': stats['sim_steps'] / max(1, stats['moves']),
        'mean_contacts': stats['contacts'] / max(1, stats['moves']),
        'contact_fraction': stats['moves_in_contact'] / max(1, stats['moves']),
        'blowup_fraction': blowups / max(1, made + blowups),
        'blowups': blowups,
        'rollouts': rollout,
        'cpu_seconds': cpu,
        'wall_seconds': wall,
    }


def run(args):
    result = measure(args.tuples, args.objects, args.seed, args.columns, args.rows)
    print(f"sim bench ({result['resolution']} = {result['nodes']} nodes, dt {result['time_step']:.4f}, "
          f"{args.objects} bodies, {result['tuples']} tuples in {result['rollouts']} rollouts)")
    print(f"  tuples per core-hour   {result['tuples_per_core_hour']:10.0f}  (CPU time; wall: "
          f"{result['tuples_per_hour_wall']:.0f}/h)")
    print(f"  mean sim step          {result['ms_per_sim_step']:10.3f} ms CPU  ({result['sim_steps_per_tuple']:.0f} steps per tuple, "
          f"incl. gripper moves and settle checks)")
    print(f"  contacts per tuple     {result['mean_contacts']:10.1f}  (in contact: {100 * result['contact_fraction']:.0f}% of moves)")
    print(f"  rejected (blow-ups)    {100 * result['blowup_fraction']:10.2f} %  ({result['blowups']})")
    return result
