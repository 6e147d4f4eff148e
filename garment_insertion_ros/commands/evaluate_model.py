"""``garment-insertion evaluate-model``: per-point prediction errors of dynamics checkpoints on test sets.

Prints a Markdown table (mean, median, p90 in opening-radius units and in mm at ``--scale``), and writes
it (``--markdown``), the numbers (``--json``) and a Fig. 5-style box plot (``--plot``).
"""
HELP = 'evaluate dynamics checkpoints on test shards: per-point error table and box plot'


def add_arguments(parser):
    parser.add_argument('--data', required=True, nargs='+', metavar='DIR', help='test set folder(s) of shards')
    parser.add_argument('--models', required=True, nargs='+', metavar='CKPT', help='checkpoint file(s)')
    parser.add_argument('--scale', type=float, default=0.1,
                        help='real opening radius in metres for the mm columns (0.1 m: middle of the scenes, 0.075-0.13 m)')
    parser.add_argument('--json', metavar='PATH', help='write all figures as JSON')
    parser.add_argument('--markdown', metavar='PATH', help='write the table as Markdown')
    parser.add_argument('--plot', metavar='PNG', help='write a box plot like the paper\'s Fig. 5')
    parser.add_argument('--no-static', action='store_true', help='leave out the no-motion reference row')
    parser.add_argument('--threads', type=int, default=0, help='torch threads (0: torch default)')


def run(args):
    import sys

    import torch

    from garment_insertion_ros.dynamics.checkpoint import CheckpointError
    from garment_insertion_ros.dynamics.evaluation import box_plot, evaluate, markdown_table, write_json
    from garment_insertion_ros.dynamics.shards import ShardError

    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        results, errors = evaluate(args.data, args.models, args.scale, include_static=not args.no_static)
    except (CheckpointError, ShardError, FileNotFoundError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    table = markdown_table(results)
    print(table, end='')
    if args.json:
        write_json(results, args.json)
    if args.markdown:
        with open(args.markdown, 'w') as f:
            f.write(table)
    if args.plot:
        box_plot(errors, args.scale, args.plot)
    return 0
