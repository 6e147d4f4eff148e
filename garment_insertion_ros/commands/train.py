"""``garment-insertion train``: train (or resume) a dynamics model on simulator shards.

Runs as one process, or data-parallel with ``torchrun --nproc_per_node N -m garment_insertion_ros.cli
train ...`` (DDP over gloo). Hyper-parameters default to config/dynamics.yaml; the flags override them
and everything used is recorded in the checkpoint, together with the shard files and their hashes.
"""
HELP = 'train a dynamics model (argcn, argcn3rel, lgdec, pointnet) on simulator shards'


def add_arguments(parser):
    parser.add_argument('--model', required=True, choices=('argcn', 'argcn3rel', 'lgdec', 'pointnet'))
    parser.add_argument('--data', required=True, nargs='+', metavar='DIR', help='folder(s) of shard-*.npz')
    parser.add_argument('--out', required=True, metavar='CKPT', help='checkpoint file; resumed if it exists')
    parser.add_argument('--config', metavar='YAML', help='dynamics config (default: config/dynamics.yaml)')
    parser.add_argument('--epochs', type=int, help='total number of epochs (overrides the config)')
    parser.add_argument('--lr', type=float, help='learning rate (overrides the config)')
    parser.add_argument('--batch-size', type=int, help='tuples per batch and process (overrides the config)')
    parser.add_argument('--max-tuples', type=int, help='use only the first N tuples (quick runs)')
    parser.add_argument('--init', metavar='CKPT',
                        help='start from the (best) weights of this checkpoint, e.g. to fine-tune a shipped model on '
                             'more data; recorded in the new checkpoint (ignored when --out exists: that resumes)')
    parser.add_argument('--threads', type=int, default=0, help='torch threads per process (0: torch default)')


def run(args):
    import os
    import shlex
    import sys

    import torch

    from garment_insertion_ros.dynamics.checkpoint import CheckpointError
    from garment_insertion_ros.dynamics.config import load_config, model_config
    from garment_insertion_ros.dynamics.shards import ShardError
    from garment_insertion_ros.dynamics.training import train

    if args.threads:
        torch.set_num_threads(args.threads)
    config = load_config(args.config)
    training = dict(config['training'])
    for key, value in (('epochs', args.epochs), ('learning_rate', args.lr), ('batch_size', args.batch_size),
                       ('max_tuples', args.max_tuples)):
        if value is not None:
            training[key] = value
    command = 'garment-insertion ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])
    try:
        payload = train(args.model, args.data, args.out, model_config(config, args.model), training,
                        command=command, init=args.init)
    except (CheckpointError, ShardError, FileNotFoundError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if payload['history'] and os.environ.get('RANK', '0') == '0':
        last = payload['history'][-1]
        print(f'{args.out}: epoch {payload["epoch"]}, validation loss {last["validation_loss"]:.4e} '
              f'(best {payload["best_validation"]:.4e}), {payload["train_seconds"]:.0f} s of training')
    return 0
