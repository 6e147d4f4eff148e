"""IK of the Baxter-like URDF: reaches reachable targets within tolerance, refuses unreachable ones."""
import numpy as np
import pytest

from garment_insertion_ros.robot import urdf_builder
from garment_insertion_ros.robot.kinematics import BimanualKinematics, quaternion_angle


@pytest.fixture(scope='module')
def kinematics():
    solver = BimanualKinematics()
    yield solver
    solver.close()


def test_committed_urdf_matches_generator():
    with open(urdf_builder.URDF_FILE, encoding='utf-8') as handle:
        assert handle.read() == urdf_builder.build_urdf(), 'run python -m garment_insertion_ros.robot.urdf_builder'


def test_urdf_has_two_seven_dof_arms_with_limits(kinematics):
    assert len(kinematics.joint_names) == 14
    assert kinematics.joint_names[:7] == [f'left_{s}' for s in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]
    assert np.all(kinematics.limits.lower < kinematics.limits.upper)
    assert np.all(kinematics.limits.velocity > 0)
    assert kinematics.limits.contains(kinematics.nominal_joints())


def test_nominal_posture_is_mirror_symmetric(kinematics):
    (left, _), (right, _) = kinematics.tool_poses(kinematics.nominal_joints())
    assert left[1] > 0.1 and right[1] < -0.1, 'left arm on +y (REP 103: y left)'
    np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-4)


@pytest.mark.parametrize('arm', ['left', 'right'])
def test_ik_reaches_random_targets_around_the_workspace_centre(kinematics, arm):
    start, _ = kinematics.tool_pose(arm, kinematics.nominal_joints())
    rng = np.random.default_rng(7)
    for offset in rng.uniform(-0.12, 0.12, size=(20, 3)):
        target = start + offset
        result = kinematics.solve(arm, target, seed=kinematics.nominal_joints())
        assert result.reachable, result.reason
        seed = kinematics.nominal_joints()
        seed[kinematics.arm_slice(arm)] = result.joints
        reached, _ = kinematics.tool_pose(arm, seed)
        assert np.linalg.norm(reached - target) <= kinematics.position_tolerance_m
        assert kinematics.limits.contains(seed)


def test_ik_with_orientation_reaches_a_downward_gripper(kinematics):
    down = np.array([1.0, 0.0, 0.0, 0.0])  # tool z axis along -z of the base
    result = kinematics.solve('left', [0.7, 0.25, 0.15], orientation=down, seed=kinematics.nominal_joints())
    assert result.reachable, result.reason
    joints = kinematics.nominal_joints()
    joints[:7] = result.joints
    position, rotation = kinematics.tool_pose('left', joints)
    assert np.linalg.norm(position - [0.7, 0.25, 0.15]) <= kinematics.position_tolerance_m
    assert quaternion_angle(rotation, down) <= kinematics.orientation_tolerance_rad


@pytest.mark.parametrize('target', [[3.0, 0.0, 0.3], [0.0, 0.0, -1.5], [-1.5, 1.0, 0.2]])
def test_ik_refuses_targets_out_of_reach(kinematics, target):
    result = kinematics.solve('left', target)
    assert not result.reachable
    assert result.joints is None
    assert 'cannot reach' in result.reason and 'mm' in result.reason


def test_ik_refuses_non_finite_input(kinematics):
    assert not kinematics.solve('right', [np.nan, 0.0, 0.0]).reachable
    assert 'valid quaternion' in kinematics.solve('right', [0.7, -0.2, 0.2], orientation=[0, 0, 0, 0]).reason


def test_ik_does_not_change_the_robot_state(kinematics):
    before = kinematics.joints
    kinematics.solve('left', [0.6, 0.3, 0.3])
    kinematics.tool_poses(np.zeros(14))
    np.testing.assert_array_equal(kinematics.joints, before)
