"""GripperAnchors (perception/anchors.py): the grippers' stamped poses and the opening indices they hold."""
import numpy as np

from garment_insertion_ros.perception.anchors import GripperAnchors

CAMERA_ABOVE = np.array([[1.0, 0, 0, 0.5], [0, -1.0, 0, 0], [0, 0, -1.0, 1.0], [0, 0, 0, 1]])   # base_T_camera
LEFT_RIGHT = np.array([[0.5, 0.2, 0.3], [0.5, -0.2, 0.3]])


def _opening_around(grippers_camera, count=8):
    """A ring through the two grippers (camera frame), the first gripper at index 2."""
    centre, radius = grippers_camera.mean(axis=0), np.linalg.norm(grippers_camera[0] - grippers_camera.mean(axis=0))
    start = np.arctan2(*(grippers_camera[0] - centre)[1::-1]) - 2 * 2 * np.pi / count
    angles = start + 2 * np.pi * np.arange(count) / count
    return centre + radius * np.stack([np.cos(angles), np.sin(angles), np.zeros(count)], axis=1)


def test_the_pose_stamped_last_before_the_frame_is_used_in_the_camera_frame():
    anchors = GripperAnchors()
    assert anchors.in_camera(10, CAMERA_ABOVE) is None and anchors.anchors(10, CAMERA_ABOVE) is None
    anchors.add(100, LEFT_RIGHT)
    anchors.add(200, LEFT_RIGHT + [0.0, 0.0, 0.05])
    np.testing.assert_allclose(anchors.positions_at(150), LEFT_RIGHT)
    np.testing.assert_allclose(anchors.positions_at(250), LEFT_RIGHT + [0.0, 0.0, 0.05])
    np.testing.assert_allclose(anchors.positions_at(50), LEFT_RIGHT)      # before any: the oldest known
    camera = anchors.in_camera(150, CAMERA_ABOVE)
    np.testing.assert_allclose(camera, [[0.0, -0.2, 0.7], [0.0, 0.2, 0.7]], atol=1e-12)
    assert anchors.in_camera(150, None) is None                           # no camera pose yet


def test_indices_are_chosen_once_per_capture_and_only_when_enabled():
    anchors = GripperAnchors()
    anchors.add(100, LEFT_RIGHT)
    grippers = anchors.in_camera(100, CAMERA_ABOVE)
    opening = _opening_around(grippers)
    anchors.choose_indices(opening, 100, CAMERA_ABOVE)
    assert anchors.indices.tolist() == [2, 6]
    indices, positions = anchors.anchors(100, CAMERA_ABOVE)
    assert indices.tolist() == [2, 6]
    np.testing.assert_allclose(positions, grippers)
    anchors.choose_indices(np.roll(opening, 1, axis=0), 100, CAMERA_ABOVE)   # kept until the next capture
    assert anchors.indices.tolist() == [2, 6]
    anchors.forget_indices()
    anchors.choose_indices(np.roll(opening, 1, axis=0), 100, CAMERA_ABOVE)
    assert anchors.indices.tolist() == [3, 7]
    off = GripperAnchors(enabled=False)
    off.add(100, LEFT_RIGHT)
    off.choose_indices(opening, 100, CAMERA_ABOVE)
    assert off.indices is None and off.anchors(100, CAMERA_ABOVE) is None
    assert off.in_camera(100, CAMERA_ABOVE) is not None   # the grippers still gate the garment's depth
