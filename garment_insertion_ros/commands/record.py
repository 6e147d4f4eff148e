"""``garment-insertion record``: write chosen topics to a rosbag2 bag (mcap or sqlite3) with rosbags."""
import sys
import threading
import time

HELP = 'record topics to a rosbag2 bag (mcap or sqlite3) until Ctrl-C or --duration'
DESCRIPTION = (HELP + '. Topics may appear after recording starts; each is recorded with its publishers\' '
               'type and QoS (a latched topic stays latched on replay).')


def add_arguments(parser):
    parser.add_argument('--out', required=True, metavar='BAG', help='bag directory to create (must not exist)')
    parser.add_argument('--topics', required=True, nargs='+', metavar='TOPIC', help='topics to record')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap', help='storage plugin')
    parser.add_argument('--compress', action='store_true',
                        help='zstd compression (mcap: compressed chunks; sqlite3: per message)')
    parser.add_argument('--duration', type=float, metavar='S', help='stop after S seconds')


def _say(text):
    print(text, flush=True)  # flushed: tests and wrappers wait for these lines


def run(args):
    from garment_insertion_ros.ros.bag import BagError, BagRecorder
    from garment_insertion_ros.ros.runtime import SpinningNode, stop_on_signals

    if args.duration is not None and args.duration <= 0:
        print(f'error: --duration must be > 0, got {args.duration}', file=sys.stderr)
        return 2
    stop = threading.Event()
    stop_on_signals(stop)
    with SpinningNode('bag_recorder') as spinning:
        try:
            recorder = BagRecorder(spinning.node, args.out, args.topics, args.storage, compress=args.compress,
                                   on_event=_say)
        except BagError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        for topic in recorder.waiting_for:
            _say(f'waiting for {topic} to appear')
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            stop.wait(0.05 if deadline is None else max(0.0, min(0.05, deadline - time.monotonic())))
        recorder.drain(time.time_ns())  # messages DDS received before the stop still get written
        spinning.stop_spinning()  # no callback may write while the bag is being closed
        recorder.close()
    counts = ', '.join(f'{topic}: {n}' for topic, n in recorder.counts.items()) or 'no topic appeared'
    _say(f'wrote {args.out} ({sum(recorder.counts.values())} messages; {counts})')
    return 0
