"""``garment-insertion bench TARGET``: benchmarks that print figures and optionally write JSON.

Each target is a module with ``HELP``, ``add_arguments(parser)`` and ``run(args)`` returning the
machine-readable result that ``--json PATH`` writes: a dict of figures (written as one object) or a list
of row dicts (written as a JSON list). The machine description is added to the object / to every row.
"""
import importlib
import json
import platform
import os

HELP = 'run a benchmark (sim, dynamics, mpc, perception, conversions, pipeline, robot) and print its figures'

TARGETS = {
    'conversions': 'garment_insertion_ros.ros.bench',
    'sim': 'garment_insertion_ros.sim.bench',
    'dynamics': 'garment_insertion_ros.dynamics.bench',
    'mpc': 'garment_insertion_ros.control.bench',
    'perception': 'garment_insertion_ros.perception.bench',
    'pipeline': 'garment_insertion_ros.nodes.bench_pipeline',
    'robot': 'garment_insertion_ros.robot.bench',
}


def _available():
    found = {}
    for name, module_name in TARGETS.items():
        try:
            found[name] = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:
                continue
            raise
    return found


def add_arguments(parser):
    sub = parser.add_subparsers(dest='target', metavar='TARGET')
    sub.required = True
    for name, module in _available().items():
        target = sub.add_parser(name, help=module.HELP, description=module.HELP)
        target.add_argument('--json', metavar='PATH', help='also write the results as JSON to PATH')
        module.add_arguments(target)
        target.set_defaults(_bench=module.run)


def machine_description():
    return {'machine': platform.machine(), 'processor': platform.processor() or platform.machine(),
            'cpu_count': os.cpu_count(), 'python': platform.python_version()}


def run(args):
    result = args._bench(args)
    if args.json:
        machine = machine_description()
        if isinstance(result, list):
            payload = [dict(row, machine=machine) for row in result]
        else:
            payload = dict(result, machine=machine, target=args.target)
        with open(args.json, 'w') as f:
            json.dump(payload, f, indent=2)
        print(f'wrote {args.json}')
    return 0
