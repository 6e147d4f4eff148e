"""``garment-insertion evaluate-control``: closed-loop trials of the controllers on scene files (Table I
and Fig. 6 of the paper, in simulation)."""
import os
import shlex
import sys

HELP = 'closed-loop insertion trials of mpc / mpc_centroid / visual_feedback on scenes; table + figures'
DESCRIPTION = ('Run seeded closed-loop trials (same varied start per trial for every controller) in parallel '
               'processes and write a Markdown table, JSON rows and one trajectory figure per scenario.')


def add_arguments(parser):
    parser.add_argument('--scenarios', default='all',
                        help='"all" (the paper\'s four: gown_head, scarf_head, sleeve_hand, jacket_hand) or a comma '
                             'list of scene names from config/scenes')
    parser.add_argument('--scene', default=None, metavar='FILE', help='evaluate this scene YAML instead')
    parser.add_argument('--family', default=None, metavar='NAME',
                        help='evaluate a body family instead (head, hand, forearm, leg or all; sim/families.py): '
                             'a new seeded body per trial, one table row per garment the family wears')
    parser.add_argument('--motion', default='static', metavar='PROFILE[,PROFILE...]',
                        help='body motion during the trials (sim/body_motion.py): static, slow, nod, turn, '
                             'step_back, withdraw, random, a comma list of them, "all", or "scene" (each '
                             'scene\'s own motion section)')
    parser.add_argument('--motion-speed', type=float, default=0.0, metavar='SPEED',
                        help='speed of the motion profile (m/s, or rad/s for nod and turn); 0: its default')
    parser.add_argument('--observation', default='ground_truth', metavar='OBS[,OBS]',
                        help='what the controllers plan from: ground_truth (the simulator\'s state) or perception '
                             '(the simulated camera rendered with realistic artefacts after every move, through the '
                             'perception core); success is always judged from the ground truth; both: '
                             'ground_truth,perception')
    from garment_insertion_ros.control.evaluate import EXECUTIONS
    parser.add_argument('--execution', default='kinematic', choices=EXECUTIONS,
                        help="how a move is made: kinematic (the simulator's grippers go straight to the target, "
                             "then the cloth settles) or arms (the fake robot's arms execute it as fake_robot_node "
                             'does: IK, a joint trajectory within the joint and velocity limits, the strain checked '
                             'every control period)')
    parser.add_argument('--controllers', default='mpc,mpc_centroid,visual_feedback')
    parser.add_argument('--trials', type=int, default=10, help='trials per scenario and controller')
    parser.add_argument('--seed', type=int, default=0, help='base seed of the trial starts')
    parser.add_argument('--workers', type=int, default=max(1, (os.cpu_count() or 1)),
                        help='parallel worker processes (1 runs in this process)')
    parser.add_argument('--checkpoint', default=None, nargs='+', metavar='CKPT',
                        help='ARGCN checkpoint (default: the shipped one); "zero" = zero-displacement ablation. '
                             'Several: the MPCs run once per checkpoint on the same trials, rows named by file')
    parser.add_argument('--config', default=None, help='control config YAML (default: config/control.yaml)')
    # Not results/control: a run from the source tree would write over the shipped Table I.
    parser.add_argument('--out', default='evaluation', help='output folder (table, trials, figures); the '
                        'README\'s tables were written with --out results/control')
    parser.add_argument('--json', default=None, metavar='PATH', help='summary rows JSON (default: OUT/results.json)')


def run(args):
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.evaluate import evaluate, resolve_scenarios
    from garment_insertion_ros.control.interface import CONTROLLER_NAMES

    controllers = [c.strip() for c in args.controllers.split(',') if c.strip()]
    unknown = [c for c in controllers if c not in CONTROLLER_NAMES]
    if unknown:
        print(f'unknown controller(s) {unknown}; choose from {", ".join(CONTROLLER_NAMES)}', file=sys.stderr)
        return 2
    if args.trials < 1:
        print('--trials must be >= 1', file=sys.stderr)
        return 2
    missing = [c for c in args.checkpoint or [] if c != 'zero' and not os.path.isfile(c)]
    if missing:
        print(f'no checkpoint file {", ".join(missing)}', file=sys.stderr)
        return 2
    try:
        scenarios = resolve_scenarios(args.scenarios, args.scene, args.family)
    except ValueError as exc:     # an unknown family
        print(f'error: {exc}', file=sys.stderr)
        return 2
    from garment_insertion_ros.sim.body_motion import PROFILES
    motions = list(PROFILES) if args.motion == 'all' else [m.strip() for m in args.motion.split(',') if m.strip()]
    unknown = [m for m in motions if m not in PROFILES + ('scene',)]
    if unknown or not motions:
        print(f'unknown motion profile(s) {unknown}; choose from {", ".join(PROFILES)}, all or scene', file=sys.stderr)
        return 2
    if args.motion_speed < 0:
        print('--motion-speed must be >= 0', file=sys.stderr)
        return 2
    from garment_insertion_ros.control.evaluate import OBSERVATIONS
    observations = [o.strip() for o in args.observation.split(',') if o.strip()]
    if not observations or any(o not in OBSERVATIONS for o in observations):
        print(f'unknown observation(s) {observations}; choose from {", ".join(OBSERVATIONS)}', file=sys.stderr)
        return 2
    config = load_control_config(args.config)
    command = 'garment-insertion ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])
    print(f'{len(scenarios)} scenario(s) x {len(controllers)} controller(s) x {args.trials} trials, '
          f'{args.workers} worker(s)', file=sys.stderr)
    try:
        _, summary, wall_s = evaluate(scenarios, controllers, args.trials, args.seed, args.checkpoint, config,
                                      args.workers, args.out, args.json, command, motions=motions,
                                      motion_speed=args.motion_speed, observations=observations,
                                      execution=args.execution)
    except ValueError as exc:     # e.g. two checkpoints with the same file name
        print(f'error: {exc}', file=sys.stderr)
        return 2
    for row in summary:
        clearance = row['min_clearance_m']
        print(f'{row["scenario"]:>20} {row["motion"]:>9} {row["controller"]:>16}: {row["successes"]}/{row["trials"]}  '
              f'min clearance {"-" if clearance is None else f"{clearance * 1e3:.1f} mm"}, robot-caused '
              f'violations {row["robot_caused_clearance_violations"]}, failures {row["failures"]}')
    print(f'wall time {wall_s:.0f} s; wrote {args.out}/results.md')
    return 0
