"""A body that moves: the motion profiles (sim/body_motion.py), the simulator moving the PyBullet body along
them (sim/world.py KinematicBody, InsertionEnv), and the fake robot playing them on robot time."""
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from garment_insertion_ros.sim import body_motion
from garment_insertion_ros.sim.body_motion import BodyMotion, MotionSpec, PROFILES, moving_points
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene, scene_from_dict
from garment_insertion_ros.sim.world import SEG_BODY

GOLDEN = Path(__file__).parent / 'data' / 'static_body_trajectory.npz'
HEAD_AXIS = dict(axis_origin=(0, 0, 0.92), axis_direction=(0, 0, -1), target_depth=1.0)


def head_motion(profile, scale=0.13, **params):
    return BodyMotion(MotionSpec(profile=profile, **params), scale, seed=3, **HEAD_AXIS)


def sample_speeds(motion, points, duration=40.0, dt=0.01):
    """Largest point speed (m/s at the motion's scale) and angular rate (rad/s) over ``duration``."""
    times = np.arange(0.0, duration, dt)
    fastest = rate = 0.0
    for t in times:
        before, after = motion.displacement(t), motion.displacement(t + dt)
        moved = body_motion.transform(after, points) - body_motion.transform(before, points)
        fastest = max(fastest, np.linalg.norm(moved, axis=1).max() / dt * motion.scale)
        rate = max(rate, np.linalg.norm(body_motion.rotation_vector(after[:3, :3] @ before[:3, :3].T)) / dt)
    return fastest, rate


# ---- profiles --------------------------------------------------------------------------------------------
@pytest.mark.parametrize('profile', PROFILES)
def test_every_profile_starts_at_the_rest_pose_and_stays_rigid(profile):
    motion = head_motion(profile)
    np.testing.assert_allclose(motion.displacement(0.0), np.eye(4), atol=1e-12)
    points = np.random.default_rng(0).normal(size=(50, 3))
    moved = motion.apply(points, 7.3)
    distances = lambda q: np.linalg.norm(q[:, None] - q[None], axis=2)   # noqa: E731
    np.testing.assert_allclose(distances(moved), distances(points), atol=1e-9)
    assert np.linalg.det(motion.displacement(7.3)[:3, :3]) == pytest.approx(1.0)
    if profile != 'static':
        assert not np.allclose(moved, points), f'{profile} did not move anything in 7.3 s'


@pytest.mark.parametrize('profile, speed', [('slow', 0.02), ('step_back', 0.05), ('withdraw', 0.1)])
def test_translations_reach_their_speed_and_never_pass_it(profile, speed):
    motion = head_motion(profile, speed=speed)
    fastest, rate = sample_speeds(motion, np.zeros((1, 3)))
    assert 0.95 * speed < fastest <= 1.001 * speed
    assert rate == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize('profile, speed', [('nod', 0.4), ('turn', 0.6)])
def test_rotations_reach_their_rate_and_never_pass_it(profile, speed):
    _, rate = sample_speeds(head_motion(profile, speed=speed), np.zeros((1, 3)), duration=20.0, dt=0.005)
    assert 0.95 * speed < rate <= 1.001 * speed


def test_the_one_shot_profiles_end_where_they_say_and_hold():
    scale = 0.13
    withdraw = head_motion('withdraw', amplitude=0.15, start_s=1.0)
    np.testing.assert_allclose(withdraw.displacement(0.9), np.eye(4))
    np.testing.assert_allclose(withdraw.displacement(30.0)[:3, 3], [0, 0, -0.15 / scale], atol=1e-12)
    np.testing.assert_allclose(withdraw.displacement(60.0), withdraw.displacement(30.0))
    step_back = head_motion('step_back', amplitude=0.1)
    np.testing.assert_allclose(step_back.displacement(30.0)[:3, 3], [0.1 / scale, 0, 0], atol=1e-12)
    turn = head_motion('turn', amplitude=30.0)
    end = turn.displacement(30.0)
    assert np.rad2deg(np.linalg.norm(body_motion.rotation_vector(end[:3, :3]))) == pytest.approx(30.0)
    # about the task axis: its points stay on it
    np.testing.assert_allclose(body_motion.transform(end, [0, 0, 0.92]), [0, 0, 0.92], atol=1e-12)
    np.testing.assert_allclose(body_motion.transform(end, [0, 0, -3.0]), [0, 0, -3.0], atol=1e-12)


def test_nod_pivots_about_the_target_depth_on_the_task_axis():
    nod = head_motion('nod')
    pivot = [0, 0, 0.92 - 1.0]
    for t in (0.5, 1.7, 3.1):
        np.testing.assert_allclose(nod.apply([pivot], t)[0], pivot, atol=1e-12)
    axis = body_motion.rotation_vector(nod.displacement(1.0)[:3, :3])
    assert abs(axis[1]) > 0.99 * np.linalg.norm(axis), 'a head nods about its left-right (y) axis'


def test_random_is_smooth_seeded_and_within_its_bounds():
    points = np.random.default_rng(1).uniform(-1, 1, (200, 3))
    points *= (0.15 / 0.13) / np.linalg.norm(points, axis=1, keepdims=True).max()   # within 0.15 m of the pivot
    pivot = np.array([0, 0, 0.92 - 1.0])
    motion = head_motion('random', speed=0.03, amplitude=0.05)
    fastest, _ = sample_speeds(motion, points + pivot, duration=60.0, dt=0.02)
    assert 0.3 * 0.03 < fastest <= 1.001 * 0.03
    shifts = [np.linalg.norm(motion.displacement(t)[:3, 3]) for t in np.arange(0, 60, 0.5)]
    assert max(shifts) * 0.13 < 0.05 + 0.15 * np.deg2rad(10.0) + 1e-9
    same = head_motion('random', speed=0.03, amplitude=0.05)
    np.testing.assert_array_equal(same.displacement(12.0), motion.displacement(12.0))
    other = BodyMotion(MotionSpec('random', seed=4), 0.13, **HEAD_AXIS)
    assert not np.allclose(other.displacement(12.0), motion.displacement(12.0))


def test_velocity_matches_the_motion_of_the_points():
    motion = head_motion('nod', speed=0.5)
    points = np.array([[0.0, 0.0, 0.9], [0.3, 0.2, 0.1]])
    t, dt = 1.3, 1e-4
    numeric = (motion.apply(points, t + dt) - motion.apply(points, t - dt)) / (2 * dt)
    np.testing.assert_allclose(motion.point_velocities(points, t), numeric, atol=1e-6)
    linear, angular = motion.velocity(t, points[0])
    np.testing.assert_allclose(linear, numeric[0], atol=1e-6)
    assert np.linalg.norm(angular) == pytest.approx(abs(0.5 * np.cos(0.5 / np.deg2rad(15) * t)), rel=1e-4)


def test_moving_points_moves_any_cloud_over_time():
    cloud = np.random.default_rng(2).normal(size=(30, 3)) * 0.05     # metres
    frames = moving_points(cloud, 'withdraw', 0.1, times=[0.0, 3.5, 10.0], axis_direction=(-1, 0, 0))
    assert frames.shape == (3, 30, 3)
    np.testing.assert_allclose(frames[0], cloud)
    np.testing.assert_allclose(frames[2] - cloud, np.tile([-0.15, 0, 0], (30, 1)), atol=1e-12)
    single = moving_points(cloud, 'withdraw', 0.1, times=3.5, axis_direction=(-1, 0, 0))
    np.testing.assert_allclose(single, frames[1])


def test_bad_motion_specs_are_refused_with_a_clear_error():
    with pytest.raises(ValueError, match='unknown body motion profile'):
        MotionSpec('dance')
    with pytest.raises(ValueError, match='speed'):
        MotionSpec('nod', speed=-1.0)
    with pytest.raises(ValueError, match='direction'):
        MotionSpec('slow', direction=(0, 0, 0))
    with pytest.raises(ValueError, match='unknown keys'):
        MotionSpec.from_dict({'profile': 'nod', 'sped': 1.0})
    with pytest.raises(ValueError, match='scale'):
        BodyMotion(MotionSpec('nod'), scale=0.0)


def test_a_scene_file_scripts_the_motion():
    scene = load_scene('gown_head')
    assert scene.motion == MotionSpec()
    values = {'scale': 0.1, 'body': {'kind': 'sphere', 'size': [0.5]},
              'motion': {'profile': 'withdraw', 'speed': 0.2, 'direction': [1, 0, 0]}}
    moving = scene_from_dict(values)
    assert moving.motion.profile == 'withdraw' and moving.motion.speed == 0.2
    assert moving.to_dict()['motion']['profile'] == 'withdraw'
    with pytest.raises(ValueError, match='unknown body motion profile'):
        scene_from_dict(dict(values, motion={'profile': 'wave'}))


# ---- in the simulator ----------------------------------------------------------------------------------------
def static_trajectory(make_env):
    """The opening over a few moves of two scenes (the recording in GOLDEN was made the same way before the
    body could move)."""
    out = {}
    for scene, seed, moves in (('gown_head', 5, [(0, 0, -0.3), (0.1, 0, -0.3), (0, 0.1, -0.3)]),
                               ('jacket_hand', 2, [(-0.3, 0, 0), (-0.3, 0.1, 0), (-0.3, 0, 0.1)])):
        env = make_env(scene)
        try:
            frames, steps = [env.reset(seed)['opening']], []
            for move in moves:
                steps.append(env.move_grippers(env.gripper_positions() + np.asarray(move)).sim_steps)
                frames.append(env.opening_points())
        finally:
            env.close()
        out[scene], out[scene + '_steps'] = np.array(frames), np.array(steps)
    return out


def test_a_static_body_gives_exactly_the_trajectory_it_gave_before_bodies_could_move():
    default = static_trajectory(InsertionEnv)
    static = static_trajectory(lambda scene: InsertionEnv(scene, motion='static'))
    zero_speed = static_trajectory(lambda scene: InsertionEnv(scene, motion={'profile': 'nod', 'speed': 0.0}))
    for key in default:
        np.testing.assert_array_equal(static[key], default[key])
        np.testing.assert_array_equal(zero_speed[key], default[key])
    recorded = np.load(GOLDEN)
    for key in recorded.files:
        # Same code path and seed as the recording; PyBullet is deterministic on a given build (NOTES.md),
        # and a moving body changes these by whole millimetres, not by rounding.
        np.testing.assert_allclose(default[key], recorded[key], rtol=0, atol=1e-9)


def part_poses(env):
    return [p.getBasePositionAndOrientation(i, physicsClientId=env.world.client) for i in env.world.body_ids]


@pytest.fixture
def head_env():
    env = InsertionEnv('gown_head', motion={'profile': 'step_back', 'speed': 0.1, 'start_s': 0.0})
    yield env
    env.close()


def test_the_simulated_body_moves_with_simulated_time_and_pushes_the_cloth(head_env):
    env = head_env
    obs = env.reset(0)
    rest_parts = part_poses(env)
    np.testing.assert_array_equal(obs['body'], env.body_points())
    rest_points = obs['body']
    # lower the opening around the skull, then let the body step back into it
    result = env.move_grippers(env.gripper_positions() + [0, 0, -1.3])
    assert env.sim_time == pytest.approx(result.sim_steps * env.scene.sim.time_step)
    assert env.body_time == pytest.approx(env.sim_time)
    displacement = env.body_displacement()
    assert displacement[0, 3] > 0.1, 'the body stepped back along +x'
    np.testing.assert_allclose(env.body_points(), body_motion.transform(displacement, rest_points), atol=1e-12)
    # the PyBullet parts are where body_points says
    for (position, _), (rest_position, _) in zip(part_poses(env), rest_parts):
        np.testing.assert_allclose(position, body_motion.transform(displacement, rest_position), atol=1e-6)
    nodes = env.node_positions()
    assert env.body_spec().within(nodes, 0.0).sum() <= 2, 'the moving body must push the cloth, not pass through it'
    assert env.world.contact_count() > 0


def test_body_velocity_and_pose_follow_the_motion(head_env):
    env = head_env
    env.reset(0)
    env.world.advance(100)                                    # 0.2 s
    linear, angular = env.body_velocity()
    motion = env.motion
    expected, _ = motion.velocity(env.body_time, env.scene.body.position)
    np.testing.assert_allclose(linear, expected, atol=1e-6)
    np.testing.assert_allclose(angular, 0.0, atol=1e-9)
    assert np.linalg.norm(linear) * env.scene.scale < 0.1 + 1e-6
    pose = env.body_pose()
    np.testing.assert_allclose(pose[:3, 3], body_motion.transform(env.body_displacement(), env.scene.body.position))
    speeds = np.linalg.norm(env.body_point_velocities(), axis=1)
    np.testing.assert_allclose(speeds, np.linalg.norm(linear))   # a translation: every point alike


def test_the_rendered_body_moves_with_it():
    env = InsertionEnv('gown_head', motion={'profile': 'step_back', 'speed': 0.1, 'start_s': 0.0})
    try:
        env.reset(1)
        before = env.render()
        env.world.advance(1000)                               # 2 s: the whole 0.1 m step back
        after = env.render()
    finally:
        env.close()
    def centroid(frame):
        rows, cols = np.nonzero(frame.segmentation == SEG_BODY)
        return np.array([cols.mean(), rows.mean()])
    shift = centroid(after) - centroid(before)
    # camera above, face (+x) towards the image top: +x is up in the image (-v)
    assert shift[1] < -10 and abs(shift[0]) < 3


def test_set_motion_switches_from_where_the_body_is(head_env):
    env = head_env
    env.reset(0)
    env.world.advance(200)
    here = env.body_displacement()
    env.set_motion('nod', 0.3)
    np.testing.assert_allclose(env.body_displacement(), here, atol=1e-12)
    env.world.advance(200)
    after = env.body_displacement()
    assert not np.allclose(after[:3, :3], np.eye(3)), 'now it nods'
    env.set_motion('static')
    frozen = env.body_displacement()
    env.world.advance(50)
    np.testing.assert_allclose(env.body_displacement(), frozen)
    velocities = [p.getBaseVelocity(i, physicsClientId=env.world.client) for i in env.world.body_ids]
    np.testing.assert_allclose(np.array([v[0] + v[1] for v in velocities]), 0.0, atol=1e-12)
    env.reset(0)                                              # later resets use the new motion from rest
    np.testing.assert_array_equal(env.body_displacement(), np.eye(4))


def test_an_external_clock_moves_the_body_only_as_far_as_scheduled():
    env = InsertionEnv('jacket_hand', motion={'profile': 'withdraw', 'speed': 0.1, 'start_s': 0.0},
                       body_clock='external')
    try:
        env.reset(0)
        driver = env.world.kinematic_body
        env.world.advance(20)
        np.testing.assert_array_equal(env.body_displacement(), np.eye(4))
        driver.schedule(0.5, 10)
        env.world.advance(4)
        assert 0.0 < env.body_time < 0.5 and driver.pending_steps == 6
        env.world.advance(6)
        assert env.body_time == 0.5 and driver.pending_steps == 0
        held = env.body_displacement()
        env.world.advance(30)
        np.testing.assert_array_equal(env.body_displacement(), held)
        np.testing.assert_allclose(env.body_displacement(), env.motion.displacement(0.5), atol=1e-12)
        velocities = [p.getBaseVelocity(i, physicsClientId=env.world.client)[0] for i in env.world.body_ids]
        np.testing.assert_allclose(velocities, 0.0, atol=1e-12)
    finally:
        env.close()


def test_the_fake_robot_moves_the_body_on_robot_time_with_the_arms_at_rest():
    from garment_insertion_ros.robot.fake_robot import FakeRobot, FakeRobotConfig
    from garment_insertion_ros.robot.frames import scene_frame_for
    from garment_insertion_ros.robot.sim_adapter import open_scene
    env, scene, monitor = open_scene('gown_head', motion='nod', motion_speed=0.4)
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(max_travel_m=2.0), task_monitor_factory=monitor)
    try:
        assert robot.reset(0).accepted
        assert robot.task_status()['max_strain_while_body_moved'] is None
        robot.robot_time = 5.0          # robot time does not restart with an episode; the body's motion does
        rest = robot.body_points_base()
        steps = sum(robot.tick().sim_steps for _ in range(25))   # 0.5 s of robot time, no command
        felt = robot.task_status()['max_strain_while_body_moved']
        assert felt is not None and felt >= env.world.max_strain() - 1e-12   # the last tick's strain counts too
        assert robot.phase == 'idle' and steps == 25 * 10, 'one control period of cloth steps per tick'
        expected = robot.frame.points_to_base(env.motion.apply(env._body_points.astype(float), 0.5))
        np.testing.assert_allclose(robot.body_points_base(), expected, atol=1e-9)
        assert np.abs(robot.body_points_base() - rest).max() > 0.005
        frame_before = robot.render()
        robot.tick()
        assert robot.render() is not frame_before, 'a moving body makes a new camera frame'
    finally:
        robot.close()


def test_open_scene_takes_the_start_and_speed_of_the_motion_from_the_node_parameters():
    from garment_insertion_ros.robot.sim_adapter import open_scene
    env, _, _ = open_scene('gown_head', motion='step_back', motion_speed=0.02, motion_start_s=12.0)
    try:
        assert (env.motion_spec.profile, env.motion_spec.speed, env.motion_spec.start_s) == ('step_back', 0.02, 12.0)
        env.reset(seed=0)
        assert env.motion.start_s == 12.0
    finally:
        env.close()
    env, _, _ = open_scene('gown_head', motion='step_back')     # negative start (the default): the profile's own
    try:
        env.reset(seed=0)
        assert env.motion.start_s == body_motion.DEFAULTS['step_back'][2]
    finally:
        env.close()


def test_the_fake_robot_with_a_static_body_steps_nothing_at_rest():
    from garment_insertion_ros.robot.fake_robot import FakeRobot, FakeRobotConfig
    from garment_insertion_ros.robot.frames import scene_frame_for
    from garment_insertion_ros.robot.sim_adapter import open_scene
    env, scene, monitor = open_scene('gown_head')
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(), task_monitor_factory=monitor)
    try:
        assert robot.reset(0).accepted
        assert sum(robot.tick().sim_steps for _ in range(10)) == 0
        assert robot.task_status()['max_strain_while_body_moved'] is None
    finally:
        robot.close()
