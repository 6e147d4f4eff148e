"""The fake robot's core on a real scene: arms drive the cloth grippers, refusals leave everything still."""
import numpy as np
import pytest

from garment_insertion_ros.robot.fake_robot import FakeRobot, FakeRobotConfig
from garment_insertion_ros.robot.frames import SceneFrame, default_scene_origin, scene_frame_for
from garment_insertion_ros.robot.sim_adapter import open_scene
from garment_insertion_ros.sim.world import SEG_BODY, SEG_GARMENT

ROBOT_SCENES = ('scarf_head', 'gown_head', 'sleeve_hand', 'jacket_hand')


@pytest.fixture(scope='module')
def scarf_robot():
    env, scene, task_monitor = open_scene('scarf_head')
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(max_travel_m=2.0),
                      task_monitor_factory=task_monitor)
    yield robot
    robot.close()


@pytest.fixture
def robot(scarf_robot):
    outcome = scarf_robot.reset(0)
    assert outcome.accepted, outcome.reason
    return scarf_robot


def cloth_grippers_by_arm(robot):
    grippers = robot.frame.points_to_base(robot.env.gripper_positions())
    return np.array([grippers[robot.gripper_of_arm['left']], grippers[robot.gripper_of_arm['right']]])


def run_until_still(robot, max_ticks=2000):
    joints = [robot.joints]
    for _ in range(max_ticks):
        robot.tick()
        joints.append(robot.joints)
        if not robot.moving and not robot.settling:
            return np.array(joints)
    raise AssertionError('robot still moving after the tick budget')


def test_scene_frame_round_trip():
    frame = SceneFrame(0.1, [0.5, -0.2, 0.3])
    points = np.random.default_rng(0).normal(size=(10, 3))
    np.testing.assert_allclose(frame.points_to_sim(frame.points_to_base(points)), points)
    np.testing.assert_allclose(frame.points_to_base([0, 0, 1.0]), [0.5, -0.2, 0.4])
    with pytest.raises(ValueError):
        SceneFrame(0.0, [0, 0, 0])


@pytest.mark.parametrize('name', ROBOT_SCENES)
def test_default_placement_puts_every_robot_scene_within_reach(name):
    env, scene, _ = open_scene(name)
    robot = FakeRobot(env, SceneFrame(scene.scale, default_scene_origin(scene)))
    try:
        outcome = robot.reset(3)
        assert outcome.accepted, outcome.reason
        task = scene.task
        # The grippers' goal: the start pair moved so its midpoint lies at the task's target point.
        target = np.asarray(task.axis_origin) + task.target_depth * np.asarray(task.axis_direction)
        grippers = env.gripper_positions()
        goal = robot.frame.points_to_base(grippers - grippers.mean(axis=0) + target)
        for arm in ('left', 'right'):
            result = robot.kinematics.solve(arm, goal[robot.gripper_of_arm[arm]])
            assert result.reachable, result.reason
    finally:
        robot.close()


def test_reset_puts_the_tool_points_on_the_simulated_grippers(robot):
    np.testing.assert_allclose(robot.tool_positions(), cloth_grippers_by_arm(robot),
                               atol=robot.config.ik_position_tolerance_m)
    assert robot.tool_positions()[0, 1] > robot.tool_positions()[1, 1], 'left arm holds the +y gripper'


def test_accepted_target_is_reached_by_arms_and_cloth_within_limits(robot):
    start = robot.tool_positions()
    target = start + np.array([[0.02, 0.0, -0.04], [0.02, 0.0, -0.04]])
    outcome = robot.command(list(target))
    assert outcome.accepted, outcome.reason
    joints = run_until_still(robot)
    np.testing.assert_allclose(robot.tool_positions(), target, atol=robot.config.ik_position_tolerance_m)
    np.testing.assert_allclose(cloth_grippers_by_arm(robot), robot.tool_positions(), atol=1e-6)
    limits = robot.kinematics.limits
    speeds = np.abs(np.diff(joints, axis=0)) / robot.config.control_period_s
    assert np.all(speeds <= limits.velocity * robot.config.speed_scale + 1e-9)
    assert all(limits.contains(q) for q in joints)
    assert robot.sim_steps > 0
    assert robot.task_status()['commands_accepted'] == 1


@pytest.mark.parametrize('bad_target, reason', [
    ([[1.8, 0.4, 0.2], None], 'left arm cannot reach'),
    ([[np.nan, 0.0, 0.0], [0.6, -0.1, 0.1]], 'NaN'),
    ([[0.6, 0.1, 0.1]], 'expected 2'),
])
def test_refused_target_moves_nothing(robot, bad_target, reason):
    tools, cloth, joints = robot.tool_positions(), robot.env.gripper_positions(), robot.joints
    outcome = robot.command(bad_target)
    assert not outcome.accepted and reason in outcome.reason
    for _ in range(20):
        robot.tick()
    np.testing.assert_array_equal(robot.joints, joints)
    np.testing.assert_array_equal(robot.tool_positions(), tools)
    np.testing.assert_allclose(robot.env.gripper_positions(), cloth, atol=1e-9)
    assert robot.task_status()['commands_refused'] == 1


def test_refusal_keeps_the_motion_in_progress(robot):
    target = robot.tool_positions() + [0.0, 0.0, -0.03]
    assert robot.command(list(target)).accepted
    robot.tick()
    assert not robot.command([[1.8, 0.4, 0.2], [1.8, -0.4, 0.2]]).accepted
    run_until_still(robot)
    np.testing.assert_allclose(robot.tool_positions(), target, atol=robot.config.ik_position_tolerance_m)


def test_per_arm_command_keeps_the_other_arm(robot):
    right_before = robot.tool_positions()[1]
    left_target = robot.tool_positions()[0] + [0.0, 0.02, -0.02]
    assert robot.command([left_target, None]).accepted
    run_until_still(robot)
    np.testing.assert_allclose(robot.tool_positions()[0], left_target, atol=robot.config.ik_position_tolerance_m)
    np.testing.assert_allclose(robot.tool_positions()[1], right_before, atol=robot.config.ik_position_tolerance_m)


def test_task_status_reports_depth_and_success_fields(robot):
    status = robot.task_status()
    for key in ('depth_m', 'coverage', 'success', 'depth_reached', 'blowup', 'failure', 'phase', 'target_depth_m',
                'sim_steps'):
        assert key in status
    assert status['ready'] and not status['success'] and not status['blowup'] and status['failure'] is None
    assert status['target_depth_m'] == pytest.approx(robot.env.scene.task.target_depth * robot.frame.scale)


@pytest.mark.parametrize('strain, touching, failure', [(0.2, False, 'overstretched'), (0.2, True, 'caught_on_body'),
                                                      (1.0, False, 'blowup'), (float('nan'), True, 'blowup')])
def test_strain_limit_is_reported_like_the_closed_loop_evaluation(robot, monkeypatch, strain, touching, failure):
    """Past the scene's strain limit: blowup only for a real explosion (control/episode.py's rule and
    EXPLOSION_STRAIN), otherwise caught_on_body or overstretched; sticky until the reset."""
    if touching:  # the opening's points on the body's surface
        monkeypatch.setattr(robot.env, 'opening_points', lambda: robot.env.body_points()[:32].copy())
    monkeypatch.setattr(robot.cloth, 'follow', lambda targets: (1, True, strain))
    assert robot.task_status()['failure'] is None
    assert robot.command(list(robot.tool_positions() + [0.0, 0.0, -0.01])).accepted
    robot.tick()
    status = robot.task_status()
    assert status['failure'] == failure and status['blowup'] == (failure == 'blowup')
    assert status['failure_detail'] and status['failure_strain'] == (None if np.isnan(strain) else strain)
    monkeypatch.undo()
    assert robot.reset(0).accepted and robot.task_status()['failure'] is None


def test_a_later_explosion_replaces_an_overstretch_but_not_the_other_way(robot, monkeypatch):
    strains = iter([0.2, 5.0, 0.2])
    monkeypatch.setattr(robot.cloth, 'follow', lambda targets: (1, True, next(strains)))
    assert robot.command(list(robot.tool_positions() + [0.0, 0.0, -0.02])).accepted
    seen = []
    for _ in range(3):
        robot.tick()
        seen.append(robot.task_status()['failure'])
    assert seen == ['overstretched', 'blowup', 'blowup']


def test_frames_at_rest_are_identical_and_phase_says_when(robot):
    """The depth noise follows the simulator state, not the number of frames rendered: at rest every
    frame is the same, so the planner's observation after a motion does not depend on when it looks."""
    assert robot.phase == 'idle'
    first, second = robot.render(), robot.render()
    np.testing.assert_array_equal(first.depth, second.depth)
    assert robot.command(list(robot.tool_positions() + [0.0, 0.0, -0.01])).accepted
    robot.tick()
    assert robot.phase == 'moving'
    moving = robot.render()
    assert not np.array_equal(moving.depth, first.depth)
    run_until_still(robot)
    assert robot.phase == 'idle' and robot.task_status()['phase'] == 'idle'
    np.testing.assert_array_equal(robot.render().depth, robot.render().depth)


def test_a_frame_at_rest_is_rendered_once_and_again_after_motion_or_reset(robot, monkeypatch):
    """Rendering is the fake camera's main CPU cost; at rest it is skipped (the frame would be the same)."""
    rendered = []
    real_render = robot.cloth.render
    monkeypatch.setattr(robot.cloth, 'render',
                        lambda rng, **kwargs: rendered.append(kwargs) or real_render(rng, **kwargs))
    first = robot.render()
    assert robot.render() is first and len(rendered) == 1
    with pytest.raises(ValueError):   # the reused frame cannot be changed by one of its users
        first.depth[0, 0] = 1.0
    assert robot.command(list(robot.tool_positions() + [0.0, 0.0, -0.01])).accepted
    robot.tick()
    assert robot.render() is not first and len(rendered) == 2
    robot.reset(robot.seed)
    robot.render()
    assert len(rendered) == 3
    # the body alone until the garment comes into view (fake_robot_node garment_after_body_capture)
    robot.garment_in_view = False
    alone = robot.render()
    assert robot.render() is alone and rendered[-1] == {'before_garment': True} and len(rendered) == 4
    assert not (alone.segmentation == SEG_GARMENT).any() and (alone.segmentation == SEG_BODY).any()
    robot.garment_in_view = True
    assert (robot.render().segmentation == SEG_GARMENT).any() and len(rendered) == 5


def test_reset_with_the_same_seed_gives_the_same_start(robot):
    first = robot.tool_positions()
    robot.command(list(first + [0.0, 0.0, -0.02]))
    run_until_still(robot)
    robot.reset(0)
    np.testing.assert_allclose(robot.tool_positions(), first, atol=1e-9)


def test_unreachable_start_makes_the_robot_refuse_everything():
    env, scene, _ = open_scene('scarf_head')
    robot = FakeRobot(env, SceneFrame(scene.scale, [3.0, 0.0, 0.0]))
    try:
        outcome = robot.reset(0)
        assert not outcome.accepted and 'scene_origin' in outcome.reason
        refused = robot.command([[0.6, 0.1, 0.1], [0.6, -0.1, 0.1]])
        assert not refused.accepted and 'not ready' in refused.reason
        assert 'error' in robot.task_status()
    finally:
        robot.close()


def test_track_orientation_reaches_a_downward_gripper_and_refuses_a_zero_quaternion():
    env, scene, _ = open_scene('scarf_head')
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(track_orientation=True))
    try:
        assert robot.reset(0).accepted
        down = np.array([1.0, 0.0, 0.0, 0.0])
        target = robot.tool_positions() + [0.0, 0.0, -0.02]
        outcome = robot.command(list(target), [down, down])
        assert outcome.accepted, outcome.reason
        run_until_still(robot)
        for position, quaternion in robot.tool_poses():
            assert min(np.abs(quaternion - down).max(), np.abs(quaternion + down).max()) < 0.05
        np.testing.assert_allclose(robot.tool_positions(), target, atol=robot.config.ik_position_tolerance_m)
        refused = robot.command(list(target), [np.zeros(4), down])
        assert not refused.accepted and 'quaternion' in refused.reason
    finally:
        robot.close()
