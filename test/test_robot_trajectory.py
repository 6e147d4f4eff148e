"""Joint trajectories respect joint and velocity limits; bimanual plans move both arms together."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from garment_insertion_ros.robot.kinematics import BimanualKinematics
from garment_insertion_ros.robot.motion import BimanualMotionPlanner, ToolTarget, slerp
from garment_insertion_ros.robot.trajectory import JointTrajectory


@pytest.fixture(scope='module')
def kinematics():
    solver = BimanualKinematics()
    yield solver
    solver.close()


def sampled(trajectory, period):
    times = np.arange(0.0, trajectory.duration + 2 * period, period)
    return times, np.array([trajectory.position(t) for t in times])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3), min_size=1, max_size=6),
       st.floats(0.05, 1.0))
def test_sampled_trajectory_never_exceeds_velocity_limits(waypoints, speed_scale):
    limits = np.array([1.5, 1.5, 4.0])
    trajectory = JointTrajectory(waypoints, limits, speed_scale)
    period = 0.01
    _, positions = sampled(trajectory, period)
    speeds = np.abs(np.diff(positions, axis=0)) / period
    assert np.all(speeds <= limits * speed_scale + 1e-9)
    np.testing.assert_allclose(positions[0], waypoints[0])
    np.testing.assert_allclose(positions[-1], waypoints[-1])
    for t in np.linspace(0, trajectory.duration, 7):
        assert np.all(np.abs(trajectory.velocity(t)) <= limits * speed_scale + 1e-9)


def test_trajectory_rejects_bad_input():
    with pytest.raises(ValueError):
        JointTrajectory([[0.0, np.nan]], [1.0, 1.0])
    with pytest.raises(ValueError):
        JointTrajectory([[0.0, 0.0]], [1.0, 1.0], speed_scale=0.0)


def test_slerp_endpoints_and_unit_norm():
    a, b = np.array([0, 0, 0, 1.0]), np.array([0, 0, np.sin(0.5), np.cos(0.5)])
    np.testing.assert_allclose(slerp(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(slerp(a, b, 1.0), b, atol=1e-12)
    assert abs(np.linalg.norm(slerp(a, b, 0.3)) - 1.0) < 1e-12


def test_bimanual_plan_stays_within_joint_and_velocity_limits_and_reaches_targets(kinematics):
    planner = BimanualMotionPlanner(kinematics, speed_scale=0.5)
    start = kinematics.nominal_joints()
    (left, _), (right, _) = kinematics.tool_poses(start)
    targets = {'left': ToolTarget(left + [0.10, 0.05, -0.12]), 'right': ToolTarget(right + [0.08, -0.03, -0.10])}
    plan = planner.plan(start, targets)
    assert plan.accepted, plan.reason
    period = 0.02
    times, positions = sampled(plan.trajectory, period)
    limits = kinematics.limits
    assert all(limits.contains(q) for q in positions)
    speeds = np.abs(np.diff(positions, axis=0)) / period
    assert np.all(speeds <= limits.velocity * planner.speed_scale + 1e-9)
    (reached_left, _), (reached_right, _) = kinematics.tool_poses(positions[-1])
    assert np.linalg.norm(reached_left - targets['left'].position) <= kinematics.position_tolerance_m
    assert np.linalg.norm(reached_right - targets['right'].position) <= kinematics.position_tolerance_m
    # Straight-line tool paths: the mid-time tool point lies close to the segment between start and target.
    (middle, _), _ = kinematics.tool_poses(plan.trajectory.position(plan.trajectory.duration / 2))
    direction = (targets['left'].position - left) / np.linalg.norm(targets['left'].position - left)
    off_line = (middle - left) - np.dot(middle - left, direction) * direction
    assert np.linalg.norm(off_line) < 0.005


def test_bimanual_plan_refuses_when_one_arm_cannot_reach(kinematics):
    planner = BimanualMotionPlanner(kinematics, max_travel_m=5.0)
    start = kinematics.nominal_joints()
    (left, _), (right, _) = kinematics.tool_poses(start)
    plan = planner.plan(start, {'left': ToolTarget(left + [0.02, 0, 0]), 'right': ToolTarget(np.array([2.5, -1.0, 0.3]))})
    assert not plan.accepted and plan.trajectory is None
    assert 'right arm cannot reach' in plan.reason


def test_bimanual_plan_refuses_travel_beyond_the_limit(kinematics):
    planner = BimanualMotionPlanner(kinematics, max_travel_m=0.2)
    start = kinematics.nominal_joints()
    (left, _), (right, _) = kinematics.tool_poses(start)
    plan = planner.plan(start, {'left': ToolTarget(left + [0.0, 0.0, -0.3]), 'right': ToolTarget(right)})
    assert not plan.accepted and 'max_travel_m' in plan.reason


def test_tool_speed_is_capped(kinematics):
    planner = BimanualMotionPlanner(kinematics, speed_scale=1.0, max_tool_speed_mps=0.05)
    start = kinematics.nominal_joints()
    (left, _), (right, _) = kinematics.tool_poses(start)
    plan = planner.plan(start, {'left': ToolTarget(left + [0.0, 0.0, -0.1]), 'right': ToolTarget(right + [0.0, 0.0, -0.1])})
    assert plan.accepted, plan.reason
    assert plan.trajectory.duration >= 0.1 / 0.05 - 1e-9
    period = 0.05
    times, positions = sampled(plan.trajectory, period)
    tools = np.array([kinematics.tool_poses(q)[0][0] for q in positions])
    assert np.max(np.linalg.norm(np.diff(tools, axis=0), axis=1)) / period <= 0.05 * 1.05
