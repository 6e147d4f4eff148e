"""``garment-insertion demo``: the whole system as separate processes over DDS, like on the robot.

Starts fake_robot_node, perception_node, dynamics_node and mpc_node with the venv's python, shows the
progress (step, depth, coverage from /sim/task_status; the planner's state, hold reasons and what its success
rule reads from its observation, from mpc_node/status), and ends with the result as the simulator's ground
truth reports it plus a trajectory figure. Ctrl-C stops every process (SIGINT, then SIGTERM/SIGKILL if one does not exit).
Exit status: 0 success, 1 failure (or a process died / no result in time), 2 bad setup, 130 Ctrl-C.
"""
import os
import sys
import time
from pathlib import Path

from garment_insertion_ros.sim.body_motion import PROFILES as MOTION_PROFILES

HELP = 'run the end-to-end demo: fake robot + perception + dynamics + MPC nodes, progress, result, figure'

NODES = ('fake_robot_node', 'perception_node', 'dynamics_node', 'mpc_node')


def add_arguments(parser):
    # gown_head as `make demo`: with perception in the loop the scarf is not inserted (README, Limitations)
    parser.add_argument('--scenario', default='gown_head', help='scene name in config/scenes/')
    parser.add_argument('--controller', default='mpc', choices=('mpc', 'mpc_centroid', 'visual_feedback'))
    parser.add_argument('--checkpoint', default='', help='dynamics checkpoint; empty = the shipped one')
    parser.add_argument('--observation', default='perception', choices=('perception', 'ground_truth'),
                        help='plan from the perception pipeline or from the simulator ground truth')
    parser.add_argument('--seed', type=int, default=0, help='initial state of the scene')
    parser.add_argument('--body-motion', default='scene', choices=('scene',) + MOTION_PROFILES,
                        help="how the person moves (sim/body_motion.py); scene: the scene's own motion section")
    parser.add_argument('--body-motion-start', type=float, default=-1.0,
                        help="seconds after the start at which the person moves; negative: the profile's own")
    parser.add_argument('--wall-clock', action='store_true',
                        help="run the nodes on the wall clock instead of the fake robot's time (/clock, "
                             'use_sim_time): when the simulation is slower than real time the person then seems '
                             'to move slower to the planner than to the robot')
    parser.add_argument('--timeout', type=float, default=600.0, help='give up after this many seconds')
    parser.add_argument('--max-hold', type=float, default=60.0,
                        help='stop without a result when the planner has been holding this long')
    parser.add_argument('--output', default='demo-output', help='folder for the figure and the node logs')
    parser.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '42')),
                        help='ROS_DOMAIN_ID of all the processes (default: $ROS_DOMAIN_ID or 42)')


def run(args):
    from garment_insertion_ros.nodes.dynamics_parameters import checkpoint_path

    checkpoint = checkpoint_path(args.checkpoint)
    if args.controller != 'visual_feedback' and not checkpoint.is_file():
        print(f'error: no dynamics checkpoint at {checkpoint}; the {args.controller} controller needs a trained '
              f'model (garment-insertion train, or --checkpoint PATH), or run --controller visual_feedback',
              file=sys.stderr)
        return 2
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    return Demo(args, checkpoint, output).run()


class Demo:
    def __init__(self, args, checkpoint, output):
        from garment_insertion_ros.nodes.camera_publishers import scene_extra_cameras
        from garment_insertion_ros.nodes.processes import NodeProcesses
        self.args, self.output = args, output
        self.processes = NodeProcesses(args.domain_id, output / 'logs')
        sim_time = not args.wall_clock
        self.parameters = {
            # the body captured before the garment is in the camera's view, as a user captures it
            'fake_robot_node': {'scene': args.scenario, 'seed': args.seed, 'garment_after_body_capture': True,
                                'body_motion': args.body_motion, 'body_motion_start': args.body_motion_start,
                                'publish_clock': sim_time},
            'perception_node': dict({'use_sim_time': sim_time}, **scene_extra_cameras(args.scenario)),
            'dynamics_node': {'checkpoint': str(checkpoint), 'use_sim_time': sim_time},
            'mpc_node': {'scenario': args.scenario, 'controller': args.controller,
                         'observation_source': args.observation, 'seed': args.seed, 'use_sim_time': sim_time},
        }

    def run(self):
        from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor
        from garment_insertion_ros.ros.runtime import SpinningNode

        print(f'demo: scenario {self.args.scenario}, controller {self.args.controller}, observation '
              f'{self.args.observation}, body motion {self.args.body_motion}, ROS_DOMAIN_ID {self.args.domain_id}; '
              f'logs in {self.processes.log_dir}')
        try:
            with SpinningNode('demo_monitor', domain_id=self.args.domain_id) as spinning:
                monitor = EpisodeMonitor(spinning.node, body_topic='sim/body_points', body_latched=False)
                for name in NODES:
                    process = self.processes.start(name, parameters=self.parameters[name])
                    print(f'started {name} (pid {process.pid})')
                outcome = self._follow(monitor)
                figure = self._save_figure(monitor)
        except KeyboardInterrupt:
            print('\ninterrupted: stopping every process')
            self._stop()
            return 130
        self._stop()
        print(outcome['line'])
        if figure:
            print(f'trajectory figure: {figure}')
        return outcome['code']

    def _stop(self):
        codes = self.processes.stop_all()
        print('stopped: ' + ', '.join(f'{name} (exit {code})' for name, code in codes.items()))

    def _follow(self, monitor):
        """Print progress until the planner ends the episode; the verdict comes from the simulator."""
        start, last_line, held_since = time.monotonic(), None, None
        while time.monotonic() - start < self.args.timeout:
            dead = [name for name in NODES if not self.processes.alive(name)]
            if dead:
                return {'code': 1, 'line': f'no result: {", ".join(dead)} exited unexpectedly\n'
                                           f'{self.processes.log_tails(dead)}'}
            planner, sim = monitor.state(), monitor.sim()
            line = progress_line(planner, sim)
            if line != last_line:
                print(line, flush=True)
                last_line = line
            if planner.get('state') == 'done' and sim:
                time.sleep(1.0)  # one more status from the simulator after the last motion settled
                return verdict(planner, monitor.sim())
            if sim.get('failure') or sim.get('blowup'):
                what = 'the cloth simulation blew up' if sim.get('blowup') else \
                    f"{sim['failure']}: {sim.get('failure_detail') or 'strain limit passed'}"
                moved = sim.get('max_strain_while_body_moved')
                felt = '' if moved is None else f', largest strain while the body moved {moved:.3f}'
                return {'code': 1, 'line': f"result: FAILURE after {planner.get('step', 0)} steps: {what} "
                                           f'(ground truth: coverage {sim.get("coverage", 0):.2f}{felt})'}
            held_since = (held_since or time.monotonic()) if planner.get('state') == 'holding' else None
            if held_since and time.monotonic() - held_since > self.args.max_hold:
                return {'code': 1, 'line': f"no result: the planner has been holding for {self.args.max_hold:.0f} s "
                                           f"at step {planner.get('step', 0)}: {planner.get('hold_reason')}"}
            time.sleep(0.2)
        return {'code': 1, 'line': f'no result: the episode did not end within {self.args.timeout:.0f} s '
                                   f'(last planner status: {monitor.state()})'}

    def _save_figure(self, monitor):
        with monitor.lock:
            openings = [o for _, o in monitor.openings] + ([monitor.latest_opening] if monitor.latest_opening
                                                           is not None else [])
            grippers = [g for _, g in monitor.gripper_track]
            body = monitor.gt_body
        if not openings:
            return None
        path = self.output / f'trajectory_{self.args.scenario}_{self.args.controller}.png'
        save_trajectory_figure(path, openings, grippers, body, title=f'{self.args.scenario}, {self.args.controller}')
        return path


def progress_line(planner, sim):
    if not sim:
        return 'waiting for the fake robot ...'
    depth, target = sim.get('depth_m'), sim.get('target_depth_m')
    parts = [f"step {planner.get('step', 0)}",
             f'depth {depth:.3f} / {target:.3f} m' if depth is not None and target is not None else 'depth ?',
             f"coverage {sim['coverage']:.2f}" if sim.get('coverage') is not None else 'coverage ?',
             f"planner {planner.get('state', 'not started')}"]
    seen = seen_against_truth(planner, sim)
    if seen:
        parts.append(seen)
    if planner.get('hold_reason'):
        parts.append(f"({planner['hold_reason']})")
    return '  '.join(parts)


def seen_against_truth(planner, sim):
    """What the success rule reads from the planner's observation next to the same figures from the ground
    truth: a perceived opening that ends too early or too late shows here."""
    if planner.get('coverage') is None or planner.get('depth') is None:
        return ''
    truth_depth = sim.get('depth_quantile_m')
    truth = f' (truth {truth_depth:.3f})' if truth_depth is not None else ''
    return f"[planner sees coverage {planner['coverage']:.2f}, depth quantile {planner['depth']:.3f} m{truth}]"


def verdict(planner, sim):
    """The result line: the simulator's ground truth decides, the planner's reason explains a failure."""
    steps = planner.get('step', 0)
    facts = f"coverage {sim.get('coverage', float('nan')):.2f}, depth {sim.get('depth_m', float('nan')):.3f} of " \
            f"{sim.get('target_depth_m', float('nan')):.3f} m"
    if sim.get('max_strain_while_body_moved') is not None:
        facts += f", largest strain while the body moved {sim['max_strain_while_body_moved']:.3f}"
    if planner.get('follows'):
        facts += f", {planner['follows']} moves following the body"
    if sim.get('success'):
        return {'code': 0, 'line': f'result: SUCCESS after {steps} steps (ground truth: {facts})'}
    reason = planner.get('result') or 'unknown'
    if reason == 'success':
        reason = 'the planner saw success in its observation, the ground truth disagrees'
    return {'code': 1, 'line': f'result: FAILURE after {steps} steps: {reason} (ground truth: {facts})'}


def save_trajectory_figure(path, openings, grippers, body, title=''):
    """Side (x-z) and top (x-y) views: the opening at every step (light to dark), the grippers' paths,
    the body points (grey)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    figure, axes = plt.subplots(1, 2, figsize=(11, 5))
    colours = plt.cm.Reds(np.linspace(0.25, 1.0, len(openings)))
    track = np.asarray(grippers) if len(grippers) else np.zeros((0, 2, 3))
    for axis, (i, j, names) in zip(axes, ((0, 2, ('x (m)', 'z (m)')), (0, 1, ('x (m)', 'y (m)')))):
        if body is not None and len(body):
            axis.scatter(body[:, i], body[:, j], s=2, c='0.7', label='body')
        for colour, opening in zip(colours, openings):
            ring = np.vstack([opening, opening[:1]])
            axis.plot(ring[:, i], ring[:, j], color=colour, lw=1)
        for arm, colour in ((0, 'goldenrod'), (1, 'darkorange')):
            if len(track):
                axis.plot(track[:, arm, i], track[:, arm, j], color=colour, lw=1.5,
                          label=('left' if arm == 0 else 'right') + ' gripper')
        axis.set_xlabel(names[0])
        axis.set_ylabel(names[1])
        axis.set_aspect('equal', adjustable='datalim')
    axes[0].set_title('side view (opening light -> dark over time)')
    axes[1].set_title('top view')
    axes[1].legend(loc='best', fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
