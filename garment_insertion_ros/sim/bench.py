"""``garment-insertion bench sim``: data-generation speed at the default (or a given) ring resolution, or
the simulator's time per step in given scenes (``--scene``), e.g. a user mesh against a built-in body.

Without ``--scene``: runs the real generator (same rollouts as ``generate``) and reports tuples per
core-hour from the process CPU time (robust when other jobs share the machine) and from wall time, the
mean cost of one simulation step, contacts, and the blow-up fraction (rejected moves / attempted moves).

With ``--scene A [B ...]`` (scene names, files or ``family:<family>/<garment>/<seed>``): the same scripted
insertion in each (both grippers step ``delta`` along the task axis from the seeded start, the cloth
settling after each move) and the CPU time per move and per simulator step; for user meshes the
collision stand-in and its error (sim/meshio.py). ``--as-mesh TRIANGLES`` also writes each scene's
built-in body as a mesh of about that many triangles, as a scan would be, and runs that scene again
with it for each ``--collision`` mode: the built-in body against the same body as a user mesh.
"""
import dataclasses
import os
import tempfile
import time

import numpy as np

HELP = 'simulator speed: tuples per core-hour and blow-ups, or the time per step of given scenes (--scene)'


def add_arguments(parser):
    parser.add_argument('--tuples', type=int, default=200, help='valid tuples to generate')
    parser.add_argument('--objects', choices=('train', 'test', 'unseen'), default='train')
    parser.add_argument('--seed', type=int, default=12345)
    parser.add_argument('--columns', type=int, help='ring vertices around (default: the generator default)')
    parser.add_argument('--rows', type=int, help='ring vertex circles across the band')
    parser.add_argument('--scene', nargs='+', metavar='FILE', help='time the scripted insertion in these scenes')
    parser.add_argument('--moves', type=int, default=8, help='--scene: gripper moves per episode')
    parser.add_argument('--episodes', type=int, default=2, help='--scene: episodes (seeds 0, 1, ...) per scene')
    parser.add_argument('--as-mesh', type=int, default=0, metavar='TRIANGLES',
                        help='--scene: also run each scene with its body written as a mesh of about this many triangles')
    parser.add_argument('--collision', nargs='+', default=['decomposed'],
                        help='--as-mesh: collision modes of the mesh body (decomposed, simplified, exact)')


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


# ---------------------------------------------------------------- scenes

def measure_scene(scene, label, moves=8, episodes=2):
    """CPU time of the scripted insertion in ``scene`` (a Scene): per move (move plus settling) and per
    simulator step, with the reset (world build) timed apart."""
    from garment_insertion_ros.sim.env import InsertionEnv
    row = {'scene': label, 'body': scene.body.kind, 'moves': 0, 'sim_steps': 0, 'contacts': 0, 'blowups': 0}
    move_cpu = reset_cpu = 0.0
    delta = float(scene.task.delta or 0.3)
    axis = np.asarray(scene.task.axis_direction, float)
    with InsertionEnv(scene) as env:
        if scene.body.mesh_path and scene.body.concave:
            from garment_insertion_ros.sim.meshio import collision_mesh
            stand_in = collision_mesh(scene.body.mesh_path, scene.body.mesh_collision)
            row.update(collision=stand_in.mode, collision_parts=len(stand_in.parts),
                       collision_triangles=stand_in.triangles, source_triangles=stand_in.source_triangles,
                       collision_error_m={k: v * scene.body.mesh_scale * scene.scale for k, v in stand_in.error.items()},
                       collision_seconds=stand_in.seconds)
        for episode in range(episodes):
            started = time.process_time()
            env.reset(episode)
            reset_cpu += time.process_time() - started
            grippers = env.gripper_positions()
            for _ in range(moves):
                grippers = grippers + delta * axis
                started = time.process_time()
                step = env.move_grippers(grippers)
                move_cpu += time.process_time() - started
                row['moves'] += 1
                row['sim_steps'] += step.sim_steps
                row['contacts'] += step.contacts
                row['blowups'] += int(step.blowup)
    row.update(ms_per_move=1e3 * move_cpu / row['moves'], ms_per_sim_step=1e3 * move_cpu / row['sim_steps'],
               ms_per_reset=1e3 * reset_cpu / episodes, mean_contacts=row['contacts'] / row['moves'])
    return row


def subdivided_body_mesh(spec, triangles):
    """The built-in (primitive) body as one closed-looking surface mesh of about ``triangles`` triangles, in
    the body frame (normalised units), as a scan of it would be: every part's mesh split (midpoints) until
    the total reaches the count, its vertices put on the exact curved surface, the faces hidden inside
    other parts dropped."""
    from garment_insertion_ros.sim.primitives import contains, local_mesh, project_to_surface
    from garment_insertion_ros.sim import geometry
    parts = spec.primitives
    meshes = [local_mesh(prim) for prim in parts]
    count = sum(len(t) for _, t in meshes)
    levels = max(0, int(np.ceil(np.log(max(triangles, 1) / count) / np.log(4))))
    all_v, all_t = [], []
    offset = 0
    for prim, (v, t) in zip(parts, meshes):
        for _ in range(levels):
            v, t = _split_triangles(v, t)
        world = geometry.transform_points(v, prim.position, prim.orientation)
        world = project_to_surface(prim, world)
        centres = world[t].mean(axis=1)
        hidden = np.zeros(len(t), bool)
        for other in parts:
            if other is not prim:
                hidden |= contains(other, centres, tolerance=1e-4)
        t = t[~hidden]
        all_v.append(world)
        all_t.append(t + offset)
        offset += len(world)
    return np.concatenate(all_v), np.concatenate(all_t)


def _split_triangles(vertices, triangles):
    """Every triangle into four (edge midpoints shared between neighbours)."""
    edges = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    mids = len(vertices) + inverse.reshape(3, -1).T          # (F, 3): midpoints of edges 01, 12, 20
    vertices = np.concatenate([vertices, vertices[unique].mean(axis=1)])
    a, b, c = triangles.T
    ab, bc, ca = mids.T
    return vertices, np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                                     np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)])


def mesh_variant(scene, triangles, collision, folder):
    """``scene`` with its built-in body replaced by that body written as an .obj mesh (see
    subdivided_body_mesh), colliding through ``collision``."""
    from garment_insertion_ros.sim import bodies, meshio
    vertices, tris = subdivided_body_mesh(scene.body, triangles)
    path = os.path.join(folder, f'{scene.name}_{len(tris)}.obj')
    if not os.path.exists(path):
        meshio.write_obj(path, vertices, tris)
    body = bodies.mesh_body(path, 1.0, scene.body.position, scene.body.orientation, True, collision)
    return dataclasses.replace(scene, body=body), len(tris)


def measure_scenes(refs, moves=8, episodes=2, as_mesh=0, collisions=('decomposed',)):
    from garment_insertion_ros.sim.families import load_scene_ref
    rows = []
    folder = tempfile.mkdtemp(prefix='garment_bench_meshes_') if as_mesh else None
    if folder:
        import atexit
        import shutil
        atexit.register(shutil.rmtree, folder, True)
    for ref in refs:
        scene = load_scene_ref(ref)
        built_in = measure_scene(scene, str(ref), moves, episodes)
        rows.append(built_in)
        if as_mesh and not scene.body.mesh_path:
            for collision in collisions:
                variant, count = mesh_variant(scene, as_mesh, collision, folder)
                row = measure_scene(variant, f'{ref} as a {count}-triangle mesh ({collision})', moves, episodes)
                row['vs_built_in'] = row['ms_per_move'] / built_in['ms_per_move']
                rows.append(row)
    return rows


def run(args):
    if args.scene:
        from garment_insertion_ros.sim.meshio import COLLISION_MODES
        unknown = [c for c in args.collision if c not in COLLISION_MODES]
        if unknown:
            raise SystemExit(f'unknown --collision {unknown}; choose from {", ".join(COLLISION_MODES)}')
        rows = measure_scenes(args.scene, args.moves, args.episodes, args.as_mesh, tuple(args.collision))
        print(f'scripted insertion: {args.episodes} episodes x {args.moves} moves per scene (CPU time)')
        for row in rows:
            line = (f'  {row["scene"]}: {row["ms_per_move"]:.1f} ms per move, {row["ms_per_sim_step"]:.3f} ms per '
                    f'sim step, reset {row["ms_per_reset"]:.0f} ms, {row["mean_contacts"]:.1f} contacts per move, '
                    f'{row["blowups"]} blow-ups')
            if 'vs_built_in' in row:
                line += f'; {row["vs_built_in"]:.2f}x the built-in body'
            print(line)
            if 'collision' in row:
                e = row['collision_error_m']
                print(f'    collision {row["collision"]}: {row["collision_parts"]} part(s), '
                      f'{row["collision_triangles"]} triangles from {row["source_triangles"]}, surface error mean '
                      f'{1e3 * e["mean"]:.1f} mm, p95 {1e3 * e["p95"]:.1f} mm, max {1e3 * e["max"]:.1f} mm'
                      + (f', made in {row["collision_seconds"]:.1f} s' if row['collision_seconds'] else ' (cached)'))
        return rows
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
