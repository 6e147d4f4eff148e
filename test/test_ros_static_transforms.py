"""The camera's pose from a bag's /tf_static (ros/static_transforms.py): chains composed as tf2 composes them."""
import numpy as np
import pytest

from garment_insertion_ros.ros.static_transforms import StaticTransforms, TransformError
from garment_insertion_ros.sim.geometry import quat_from_axis_angle, quat_to_matrix


def transform(translation, quaternion):
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = quat_to_matrix(np.asarray(quaternion, float)), translation
    return matrix


# A robot's tree as robot_state_publisher and a camera driver give it (parent, child, translation, x y z w).
MOUNT = [
    ('base', 'torso', (0.05, 0.0, 0.6), quat_from_axis_angle((0, 0, 1), 0.3)),
    ('torso', 'head_camera_link', (0.12, -0.02, 0.45), quat_from_axis_angle((0, 1, 0), 0.9)),
    ('head_camera_link', 'camera_color_optical_frame', (0.0, 0.015, 0.0), (-0.5, 0.5, -0.5, 0.5)),
    ('base', 'left_arm_mount', (0.06, 0.26, 0.1), (0.0, 0.0, 0.0, 1.0)),
]


def tree(links=MOUNT):
    transforms = StaticTransforms()
    for parent, child, translation, rotation in links:
        transforms.add(parent, child, translation, rotation)
    return transforms


def test_a_chain_is_composed_from_parent_to_child_and_back():
    expected = np.eye(4)
    for _, _, translation, rotation in MOUNT[:3]:
        expected = expected @ transform(translation, rotation)
    base_T_camera = tree().lookup('base', 'camera_color_optical_frame')
    np.testing.assert_allclose(base_T_camera, expected, atol=1e-12)
    np.testing.assert_allclose(tree().lookup('camera_color_optical_frame', 'base'), np.linalg.inv(expected),
                               atol=1e-12)
    # across branches: arm mount <- base -> camera
    np.testing.assert_allclose(tree().lookup('left_arm_mount', 'camera_color_optical_frame'),
                               np.linalg.inv(transform(*MOUNT[3][2:])) @ expected, atol=1e-12)
    # a leading slash (tf's old style) names the same frame; a frame to itself is the identity
    np.testing.assert_allclose(tree().lookup('/base', 'torso'), transform(*MOUNT[0][2:]), atol=1e-12)
    np.testing.assert_allclose(tree().lookup('torso', 'torso'), np.eye(4), atol=1e-12)


def test_the_last_transform_given_for_a_child_wins():
    transforms = tree()
    transforms.add('base', 'torso', (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0))
    np.testing.assert_allclose(transforms.lookup('base', 'torso')[:3, 3], [0.0, 0.0, 1.0])


def test_what_cannot_be_composed_is_a_clear_error():
    with pytest.raises(TransformError, match="no static transforms connect 'base' and 'map'"):
        tree(MOUNT + [('map', 'odom', (0, 0, 0), (0, 0, 0, 1))]).lookup('base', 'map')
    with pytest.raises(TransformError, match="frame 'camera_depth_frame' is not in /tf_static"):
        tree().lookup('base', 'camera_depth_frame')
    with pytest.raises(TransformError, match='loop'):
        tree([('a', 'b', (0, 0, 0), (0, 0, 0, 1)), ('b', 'a', (0, 0, 0), (0, 0, 0, 1))]).lookup('a', 'b')
    with pytest.raises(TransformError, match='non-zero quaternion'):
        StaticTransforms().add('base', 'camera', (0, 0, 0), (0, 0, 0, 0))
    with pytest.raises(TransformError, match='two different frames'):
        StaticTransforms().add('base', 'base', (0, 0, 0), (0, 0, 0, 1))
