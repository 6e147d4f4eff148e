"""``garment-insertion bench robot``: the fake robot's figures.

- IK per arm (from the nominal posture to random targets within +-12 cm): median / p95 ms;
- planning a typical MPC step (both tool points 2.5 cm, IK at every waypoint + FK checks): median / p95 ms;
- refusing an unreachable target: median ms;
- the cloth following the arms through a scripted descent along the scene's insertion axis (no ROS):
  simulator steps per second of tick time and the real-time factor the node could sustain
  (robot time / compute time; >= 1 keeps up with the wall clock).
"""
import time

import numpy as np

HELP = 'fake robot: IK and planning times, cloth steps per second while the arms drive the grippers'


def add_arguments(parser):
    parser.add_argument('--scene', default='scarf_head', help='scene for the cloth-following figure')
    parser.add_argument('--samples', type=int, default=200, help='IK samples per arm')
    parser.add_argument('--descent-steps', type=int, default=6, help='2.5 cm commands along the insertion axis')


def _ms(values):
    values = np.asarray(values) * 1000.0
    return round(float(np.median(values)), 3), round(float(np.percentile(values, 95)), 3)


def kinematics_figures(samples, seed=0):
    from garment_insertion_ros.robot.kinematics import BimanualKinematics
    from garment_insertion_ros.robot.motion import BimanualMotionPlanner, ToolTarget

    kinematics = BimanualKinematics()
    planner = BimanualMotionPlanner(kinematics)
    rng = np.random.default_rng(seed)
    nominal = kinematics.nominal_joints()
    ik_seconds, failures = [], 0
    for arm in ('left', 'right'):
        start, _ = kinematics.tool_pose(arm, nominal)
        for offset in rng.uniform(-0.12, 0.12, (samples, 3)):
            result = kinematics.solve(arm, start + offset, seed=nominal)
            ik_seconds.append(result.seconds)
            failures += not result.reachable
    (left, _), (right, _) = kinematics.tool_poses(nominal)
    plan_seconds = []
    for _ in range(samples // 2):
        steps = rng.normal(size=(2, 3))
        steps = 0.025 * steps / np.linalg.norm(steps, axis=1, keepdims=True)
        plan = planner.plan(nominal, {'left': ToolTarget(left + steps[0]), 'right': ToolTarget(right + steps[1])})
        plan_seconds.append(plan.ik_seconds)
    refusals = [kinematics.solve('left', [3.0, 0.0, 0.3]).seconds for _ in range(20)]
    kinematics.close()
    ik_median, ik_p95 = _ms(ik_seconds)
    plan_median, plan_p95 = _ms(plan_seconds)
    return {'ik_ms_median': ik_median, 'ik_ms_p95': ik_p95, 'ik_failures': failures, 'ik_samples': len(ik_seconds),
            'plan_step_ms_median': plan_median, 'plan_step_ms_p95': plan_p95,
            'unreachable_refusal_ms_median': _ms(refusals)[0]}


def cloth_following_figures(scene_name, descent_steps, seed=0):
    from garment_insertion_ros.robot.fake_robot import FakeRobot
    from garment_insertion_ros.robot.frames import scene_frame_for
    from garment_insertion_ros.robot.sim_adapter import open_scene

    env, scene, monitor = open_scene(scene_name)
    robot = FakeRobot(env, scene_frame_for(scene), task_monitor_factory=monitor)
    try:
        robot.reset(seed)
        direction = np.asarray(scene.task.axis_direction, float)
        compute, robot_time, steps, refused = 0.0, 0.0, 0, 0
        for _ in range(descent_steps):
            if not robot.command(list(robot.tool_positions() + 0.025 * direction)).accepted:
                refused += 1
                continue
            while robot.moving or robot.settling:
                report = robot.tick()
                compute += report.seconds
                robot_time += robot.config.control_period_s
                steps += report.sim_steps
        status = robot.task_status()
        return {'scene': scene_name, 'sim_steps': steps, 'sim_steps_per_s': round(steps / compute, 1) if compute else None,
                'real_time_factor': round(robot_time / compute, 2) if compute else None,
                'refused_commands': refused, 'final_depth_m': status.get('depth_m'), 'blowup': status['blowup'],
                'failure': status['failure']}
    finally:
        robot.close()


def run(args):
    started = time.perf_counter()
    result = kinematics_figures(args.samples)
    result.update(cloth_following_figures(args.scene, args.descent_steps))
    result['wall_s'] = round(time.perf_counter() - started, 1)
    for key, value in result.items():
        print(f'{key:32s} {value}')
    return result
