"""The ``garment-insertion`` command line: one entry point, one subcommand per job.

Each subcommand lives in its own module under ``garment_insertion_ros.commands`` exposing
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Heavy imports (torch,
pybullet, open3d) happen inside ``run`` so that ``--help`` stays fast.
"""
import argparse
import importlib
import sys

from garment_insertion_ros import __version__

# Order is the order shown by --help.
COMMANDS = (
    'generate',
    'collect-onpolicy',
    'train',
    'evaluate-model',
    'evaluate-control',
    'bench',
    'demo',
    'record',
    'play',
)


def _command_module(name):
    return importlib.import_module('garment_insertion_ros.commands.' + name.replace('-', '_'))


def build_parser():
    parser = argparse.ArgumentParser(
        prog='garment-insertion',
        description='Garment opening insertion with ARGCN graph dynamics and MPC: simulate, train, '
                    'evaluate, benchmark, record/replay bags, and run the end-to-end demo.')
    parser.add_argument('--version', action='version', version='%(prog)s ' + __version__)
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    for name in COMMANDS:
        try:
            module = _command_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith('garment_insertion_ros.commands'):
                continue  # command not part of this build
            raise
        cmd = sub.add_parser(name, help=module.HELP, description=getattr(module, 'DESCRIPTION', module.HELP),
                             formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
