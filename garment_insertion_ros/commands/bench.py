"""``garment-insertion bench TARGET [--json PATH] [target options]``: benchmarks that print figures.

Each target is a module with ``HELP``, ``add_arguments(parser)`` and ``run(args)`` returning the
machine-readable result that ``--json PATH`` writes: a dict of figures (written as one object) or a list
of row dicts (written as a JSON list). The machine description is added to the object / to every row.
Target modules are imported only when chosen: most of them pull in torch, pybullet or open3d, which would
make every ``garment-insertion`` start slow.
"""
import argparse
import importlib
import json
import os
import platform

HELP = ('run a benchmark (sim, dynamics, mpc, perception, perception-accuracy, conversions, pipeline, robot) and '
        'print its figures')

TARGETS = {
    'conversions': ('garment_insertion_ros.ros.bench', 'numpy <-> PointCloud2/Image at 640x480'),
    'sim': ('garment_insertion_ros.sim.bench', 'data generation: tuples per core-hour, blow-ups'),
    'dynamics': ('garment_insertion_ros.dynamics.bench', 'batched ARGCN inference: candidates per second'),
    'mpc': ('garment_insertion_ros.control.bench', 'time per MPC decision by stage'),
    'perception': ('garment_insertion_ros.perception.bench', 'time per RGB-D frame, MLS vs PCL'),
    'perception-accuracy': ('garment_insertion_ros.perception.accuracy',
                            'opening and body error on realistic frames per scene, artefact level and garment'),
    'pipeline': ('garment_insertion_ros.commands.bench_pipeline', 'camera frame -> published target latency'),
    'robot': ('garment_insertion_ros.robot.bench', 'IK and bimanual motion planning time'),
}


def add_arguments(parser):
    parser.epilog = 'targets: ' + '; '.join(f'{name}: {text}' for name, (_, text) in TARGETS.items()) + \
        '. Run `garment-insertion bench TARGET --help` for the options of one target.'
    parser.add_argument('target', choices=sorted(TARGETS), help='what to benchmark')
    parser.add_argument('target_args', nargs=argparse.REMAINDER,
                        help='options of the target, including --json PATH')


def target_parser(name):
    module = importlib.import_module(TARGETS[name][0])
    parser = argparse.ArgumentParser(prog=f'garment-insertion bench {name}', description=module.HELP,
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON to PATH')
    module.add_arguments(parser)
    return module, parser


def machine_description():
    return {'machine': platform.machine(), 'processor': platform.processor() or platform.machine(),
            'cpu_count': os.cpu_count(), 'python': platform.python_version()}


def run(args):
    module, parser = target_parser(args.target)
    target_args = parser.parse_args(args.target_args)
    result = module.run(target_args)
    if target_args.json:
        machine = machine_description()
        if isinstance(result, list):
            payload = [dict(row, machine=machine) for row in result]
        else:
            payload = dict(result, machine=machine, target=args.target)
        with open(target_args.json, 'w') as f:
            json.dump(payload, f, indent=2)
        print(f'wrote {target_args.json}')
    return 0
