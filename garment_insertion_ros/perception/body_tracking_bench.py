"""Body tracking on the simulator's own camera: how far the tracked pose is from the truth, per motion
profile, and what a frame costs.

Each episode: a scene with its body moving along a profile (sim/body_motion.py), the opening lowered
towards the body during the first second (so the garment occludes parts of it, as during dressing), a
frame rendered every ``frame_period_s`` of simulated time (``InsertionEnv.render``: depth noise and
dropout as the scene's camera says), the body captured from the first frame and tracked in the others.
The truth is the simulator's body displacement in the camera frame. Errors, over the frames the tracker
accepted: the captured cloud's centroid (mm), the rotation (deg) and the farthest point of the moved cloud
from its true place (mm; the pipeline's body cloud, which reaches 0.2 m beyond the visible surface); failures
are counted by status; CPU time per frame (process time: body pixels, thinning, registration).

With ``--robot`` the episodes run on the fake robot's core instead: the body moves on robot time (each
profile's own start), the arms hold the garment where it starts, frames every 0.1 s of robot time.

    python -m garment_insertion_ros.perception.body_tracking_bench --json out.json [--robot]
"""
import argparse
import json
import os
import platform
import time

import numpy as np

from garment_insertion_ros.perception.body_tracking import BodyTracker, BodyTrackingConfig, body_surface_points
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.pipeline import PerceptionPipeline

DEFAULT_PROFILES = ('static', 'slow', 'nod', 'turn', 'step_back', 'withdraw', 'random')


def truth_in_camera(env, frame):
    """The body's displacement since the start (4, 4) in the camera optical frame, metres."""
    displacement = env.body_displacement().copy()
    displacement[:3, 3] *= env.scene.scale
    world_T_camera = frame.world_T_camera
    return np.linalg.inv(world_T_camera) @ displacement @ world_T_camera


def _angle_deg(rotation):
    return float(np.rad2deg(np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1.0, 1.0))))


def run_episode(scene_name, profile, speed=None, seed=0, frames=40, frame_period_s=0.1, lower_by=1.2,
                lower_frames=10, tracking_config=None, perception_config=None, motion_params=None):
    """Track one rendered episode; per-frame records and the tracker's failures by status."""
    from garment_insertion_ros.sim.env import InsertionEnv
    perception_config = perception_config or PerceptionConfig.from_yaml()
    tracker = BodyTracker(tracking_config or BodyTrackingConfig())
    motion = dict(motion_params or {}, profile=profile)
    if speed is not None:
        motion['speed'] = speed
    env = InsertionEnv(scene_name, motion=motion)
    records = []
    try:
        env.reset(seed)
        steps_per_frame = max(1, int(round(frame_period_s / env.scene.sim.time_step)))
        axis = np.asarray(env.scene.task.axis_direction, float)
        first = env.render()
        surface = body_surface_points(first.rgb, first.depth, first.intrinsics, perception_config, tracker.config)
        # The cloud that gets moved and published: the pipeline's captured body (as in perception_node)
        body = PerceptionPipeline(perception_config).capture_body(first.rgb, first.depth, first.intrinsics)
        tracker.capture(surface, body, 0.0)
        for index in range(1, frames):
            world = env.world
            if index <= lower_frames:
                targets = world.gripper_positions() + axis * (lower_by / lower_frames)
                taken = world.move_grippers(targets, settle=False).sim_steps
                world.advance(max(0, steps_per_frame - taken))
            else:
                world.advance(steps_per_frame)
            frame = env.render()
            records.append(_record(index, env, frame, tracker, body, perception_config, index * frame_period_s))
    finally:
        env.close()
    return records


def run_robot_episode(scene_name, profile, speed=None, seed=0, frames=30, ticks_per_frame=10,
                      tracking_config=None, perception_config=None):
    """The same on the fake robot's core (robot/fake_robot.py): the body moves on robot time, the arms hold
    the garment where the episode starts (so a body that moves goes under it), a frame every
    ``ticks_per_frame`` control periods, stamped with robot time."""
    from garment_insertion_ros.robot.fake_robot import FakeRobot, FakeRobotConfig
    from garment_insertion_ros.robot.frames import scene_frame_for
    from garment_insertion_ros.robot.sim_adapter import open_scene
    perception_config = perception_config or PerceptionConfig.from_yaml()
    tracker = BodyTracker(tracking_config or BodyTrackingConfig())
    env, scene, monitor = open_scene(scene_name, motion=profile, motion_speed=speed or 0.0)
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(), task_monitor_factory=monitor)
    records = []
    try:
        if not robot.reset(seed).accepted:
            raise RuntimeError(f'{scene_name} seed {seed}: {robot.not_ready_reason}')
        first = robot.render()
        surface = body_surface_points(first.rgb, first.depth, first.intrinsics, perception_config, tracker.config)
        body = PerceptionPipeline(perception_config).capture_body(first.rgb, first.depth, first.intrinsics)
        start = robot.robot_time
        tracker.capture(surface, body, 0.0)
        for index in range(1, frames):
            for _ in range(ticks_per_frame):
                robot.tick()
            frame = robot.render()
            records.append(_record(index, env, frame, tracker, body, perception_config, robot.robot_time - start))
    finally:
        robot.close()
    return records


def _record(index, env, frame, tracker, body, perception_config, stamp):
    started = time.process_time()
    surface = body_surface_points(frame.rgb, frame.depth, frame.intrinsics, perception_config, tracker.config)
    result = tracker.track(surface, stamp)
    cpu_ms = (time.process_time() - started) * 1e3
    truth = truth_in_camera(env, frame)
    centroid = tracker.centroid
    true_centre = truth[:3, :3] @ centroid + truth[:3, 3]
    pose = result.pose
    return {'frame': index, 'ok': result.ok, 'status': result.status, 'cpu_ms': cpu_ms,
            'true_shift_mm': float(np.linalg.norm(true_centre - centroid) * 1e3),
            'true_angle_deg': _angle_deg(truth[:3, :3]), 'fitness': result.fitness,
            'rmse_mm': result.inlier_rmse_m * 1e3, 'points': result.points, 'weak_rotations': result.weak_rotations,
            'error_mm': float(np.linalg.norm(pose[:3, :3] @ centroid + pose[:3, 3] - true_centre) * 1e3),
            'error_deg': _angle_deg(pose[:3, :3] @ truth[:3, :3].T),
            # the farthest any point of the moved cloud is from where the true motion puts it
            'cloud_error_mm': float(np.linalg.norm(body @ (pose[:3, :3] - truth[:3, :3]).T
                                                   + (pose[:3, 3] - truth[:3, 3]), axis=1).max() * 1e3)}


def summarise(records):
    good = [r for r in records if r['ok']]
    failures = {}
    for r in records:
        if not r['ok']:
            failures[r['status']] = failures.get(r['status'], 0) + 1

    def stats(key, rows):
        values = np.array([r[key] for r in rows]) if rows else np.zeros(0)
        if not len(values):
            return None
        return {'median': round(float(np.median(values)), 3), 'p95': round(float(np.percentile(values, 95)), 3),
                'max': round(float(values.max()), 3)}
    return {'frames': len(records), 'tracked': len(good), 'failures': failures,
            'error_mm': stats('error_mm', good), 'error_deg': stats('error_deg', good),
            'cloud_error_mm': stats('cloud_error_mm', good),
            'true_shift_mm_max': round(max((r['true_shift_mm'] for r in records), default=0.0), 1),
            'true_angle_deg_max': round(max((r['true_angle_deg'] for r in records), default=0.0), 2),
            'cpu_ms': stats('cpu_ms', records)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenes', nargs='+', default=['gown_head', 'jacket_hand'])
    parser.add_argument('--profiles', nargs='+', default=list(DEFAULT_PROFILES))
    parser.add_argument('--seeds', type=int, nargs='+', default=[0])
    parser.add_argument('--frames', type=int, default=40)
    parser.add_argument('--frame-period', type=float, default=0.1, help='simulated seconds between frames')
    parser.add_argument('--start', type=float, default=0.5,
                        help='every profile starts this many seconds in (the one-shot ones default to later)')
    parser.add_argument('--robot', action='store_true',
                        help="the fake robot's core instead (body on robot time, garment held at the start)")
    parser.add_argument('--json', metavar='PATH')
    args = parser.parse_args(argv)
    rows = []
    for scene in args.scenes:
        for profile in args.profiles:
            records = []
            for seed in args.seeds:
                if args.robot:
                    records += run_robot_episode(scene, profile, seed=seed, frames=args.frames,
                                                 ticks_per_frame=max(1, int(round(args.frame_period / 0.02))))
                else:
                    records += run_episode(scene, profile, seed=seed, frames=args.frames,
                                           frame_period_s=args.frame_period, motion_params={'start_s': args.start})
            row = dict(scene=scene, profile=profile, seeds=args.seeds, rig='fake_robot' if args.robot else 'env',
                       **summarise(records))
            rows.append(row)
            print(json.dumps(row), flush=True)
    report = {'rows': rows, 'frames_per_episode': args.frames, 'frame_period_s': args.frame_period,
              'machine': platform.processor() or platform.machine(), 'load_average': list(os.getloadavg())}
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(report, f, indent=1)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
