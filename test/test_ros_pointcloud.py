"""numpy <-> sensor_msgs/PointCloud2: round trips, hand-built wire layouts, and errors."""
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

from garment_insertion_ros.ros.buffers import to_uint8_array
from garment_insertion_ros.ros.pointcloud import (
    DATATYPE_TO_NUMPY, pack_rgb, pointcloud2_to_structured, pointcloud2_to_xyz, structured_to_pointcloud2,
    unpack_rgb, xyz_to_pointcloud2)


def over_the_wire(msg):
    """What a subscriber receives: CDR serialization makes data an array.array of bytes."""
    return deserialize_message(serialize_message(msg), PointCloud2)


def test_unorganized_xyz_round_trip_through_cdr():
    points = np.random.default_rng(1).normal(size=(1000, 3)).astype(np.float32)
    msg = over_the_wire(xyz_to_pointcloud2(points, 'camera', stamp=1_500_000_000))
    assert (msg.height, msg.width, msg.point_step, msg.row_step) == (1, 1000, 12, 12000)
    assert [f.name for f in msg.fields] == ['x', 'y', 'z']
    assert msg.header.frame_id == 'camera' and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 500_000_000)
    assert msg.is_dense
    np.testing.assert_array_equal(pointcloud2_to_xyz(msg), points)


def test_organized_cloud_keeps_its_shape_and_extra_fields():
    rng = np.random.default_rng(2)
    points = rng.normal(size=(4, 5, 3)).astype(np.float32)
    colours = rng.integers(0, 256, (4, 5, 3), dtype=np.uint8)
    intensity = rng.random((4, 5)).astype(np.float32)
    msg = over_the_wire(xyz_to_pointcloud2(points, extra_fields={'rgb': pack_rgb(colours),
                                                                 'intensity': intensity}))
    assert (msg.height, msg.width) == (4, 5)
    np.testing.assert_array_equal(pointcloud2_to_xyz(msg), points)
    cloud = pointcloud2_to_structured(msg)
    assert cloud.shape == (4, 5) and cloud.dtype.names == ('x', 'y', 'z', 'rgb', 'intensity')
    np.testing.assert_array_equal(unpack_rgb(cloud['rgb']), colours)
    np.testing.assert_array_equal(cloud['intensity'], intensity)


def test_field_with_count_greater_than_one():
    points = np.zeros((3, 3), dtype=np.float32)
    normals = np.arange(9, dtype=np.float64).reshape(3, 3)
    msg = xyz_to_pointcloud2(points, extra_fields={'normal': normals})
    normal_field = msg.fields[3]
    assert (normal_field.name, normal_field.datatype, normal_field.count, normal_field.offset) == \
        ('normal', PointField.FLOAT64, 3, 12)
    np.testing.assert_array_equal(pointcloud2_to_structured(over_the_wire(msg))['normal'], normals)


def test_pack_rgb_uses_the_pcl_bit_layout():
    packed = pack_rgb(np.array([[255, 0, 128]], dtype=np.uint8))
    assert packed.view(np.uint32)[0] == 0x00FF0080
    np.testing.assert_array_equal(unpack_rgb(packed), [[255, 0, 128]])


def _hand_built_cloud(points, bigendian, point_step, row_padding, height=1):
    """A cloud laid out with struct, independently of the writer: x, y, z float32 at offsets 0, 4, 8."""
    order = '>' if bigendian else '<'
    width = len(points) // height
    row_step = width * point_step + row_padding
    rows = []
    for row in range(height):
        chunk = b''.join(struct.pack(order + 'fff', *p) + b'\xAB' * (point_step - 12)
                         for p in points[row * width:(row + 1) * width])
        rows.append(chunk + b'\xCD' * row_padding)
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate('xyz')]
    return PointCloud2(height=height, width=width, fields=fields, is_bigendian=bigendian, point_step=point_step,
                       row_step=row_step, data=to_uint8_array(np.frombuffer(b''.join(rows), np.uint8)),
                       is_dense=False)


@pytest.mark.parametrize('bigendian', [False, True])
@pytest.mark.parametrize('point_step, row_padding, height', [(12, 0, 1), (13, 0, 1), (16, 3, 2), (32, 7, 3)])
def test_reads_hand_built_layouts(bigendian, point_step, row_padding, height):
    points = np.arange(18, dtype=np.float32).reshape(6, 3) * 0.5 - 2
    msg = over_the_wire(_hand_built_cloud(points, bigendian, point_step, row_padding, height))
    xyz = pointcloud2_to_xyz(msg)
    expected = points.reshape(height, -1, 3) if height > 1 else points
    np.testing.assert_array_equal(xyz, expected)


def test_nan_points_are_skipped_on_request_only():
    points = np.arange(12, dtype=np.float32).reshape(4, 3)
    points[1, 0] = np.nan
    points[3, 2] = np.inf
    msg = xyz_to_pointcloud2(points, extra_fields={'label': np.arange(4, dtype=np.int32)})
    assert not msg.is_dense
    assert pointcloud2_to_xyz(msg).shape == (4, 3)
    np.testing.assert_array_equal(pointcloud2_to_xyz(msg, skip_nans=True), points[[0, 2]])
    np.testing.assert_array_equal(pointcloud2_to_structured(msg, skip_nans=True)['label'], [0, 2])


def test_skip_nans_flattens_organized_clouds():
    points = np.ones((2, 3, 3), dtype=np.float32)
    points[0, 1] = np.nan
    assert pointcloud2_to_xyz(xyz_to_pointcloud2(points), skip_nans=True).shape == (5, 3)


def test_empty_cloud():
    msg = over_the_wire(xyz_to_pointcloud2(np.zeros((0, 3), dtype=np.float32)))
    assert msg.width == 0 and pointcloud2_to_xyz(msg).shape == (0, 3)


# --- property-based: random fields, padding, endianness, NaNs ------------------------------------

_SCALARS = [np.dtype(t) for t in DATATYPE_TO_NUMPY.values()]


@st.composite
def structured_clouds(draw):
    extra = draw(st.lists(st.tuples(st.sampled_from(_SCALARS), st.integers(1, 3)), max_size=4))
    fields = [('x', np.float32), ('y', np.float32), ('z', np.float32)]
    fields += [(f'f{i}', dtype, (count,)) if count > 1 else (f'f{i}', dtype) for i, (dtype, count) in enumerate(extra)]
    dtype = np.dtype(fields)
    shape = draw(st.sampled_from([(0,), (1,), (7,), (2, 3), (3, 1)]))
    raw = draw(st.binary(min_size=dtype.itemsize * int(np.prod(shape)), max_size=dtype.itemsize * int(np.prod(shape))))
    cloud = np.frombuffer(raw, dtype=np.uint8).view(dtype).reshape(shape).copy()
    return cloud


def _assert_clouds_equal(actual, expected):
    assert actual.dtype.names == expected.dtype.names
    for name in expected.dtype.names:
        # Compare bytes: random float bits include NaN payloads, which == would call unequal.
        assert np.ascontiguousarray(actual[name]).tobytes() == np.ascontiguousarray(expected[name]).tobytes(), name


@settings(max_examples=60, deadline=None)
@given(cloud=structured_clouds(), padding=st.integers(0, 9), bigendian=st.booleans())
def test_structured_round_trip_any_fields_padding_endianness(cloud, padding, bigendian):
    msg = over_the_wire(structured_to_pointcloud2(cloud, point_step=cloud.dtype.itemsize + padding,
                                                  bigendian=bigendian))
    assert msg.point_step == cloud.dtype.itemsize + padding and msg.is_bigendian == bigendian
    back = pointcloud2_to_structured(msg)
    assert back.shape == (cloud.shape if cloud.ndim == 2 and cloud.shape[0] > 1 else (cloud.size,))
    _assert_clouds_equal(back.reshape(cloud.shape), cloud)


@settings(max_examples=40, deadline=None)
@given(points=st.lists(st.tuples(*[st.floats(width=32, allow_nan=True, allow_infinity=True)] * 3),
                       max_size=30),
       bigendian=st.booleans())
def test_skip_nans_keeps_exactly_the_finite_points(points, bigendian):
    array = np.array(points, dtype=np.float32).reshape(-1, 3)
    msg = over_the_wire(xyz_to_pointcloud2(array, bigendian=bigendian))
    finite = array[np.isfinite(array).all(axis=1)]
    np.testing.assert_array_equal(pointcloud2_to_xyz(msg, skip_nans=True), finite)
    assert msg.is_dense == (len(finite) == len(array))


# --- errors ----------------------------------------------------------------------------------------

def _valid_msg():
    return xyz_to_pointcloud2(np.zeros((4, 3), dtype=np.float32))


def test_data_size_mismatch_names_expected_and_found():
    msg = _valid_msg()
    msg.data = msg.data[:-1]
    with pytest.raises(ValueError, match=r'holds 47 bytes, expected row_step \* height = 48 \* 1 = 48'):
        pointcloud2_to_xyz(msg)


def test_row_step_smaller_than_a_row():
    msg = _valid_msg()
    msg.row_step = 40
    with pytest.raises(ValueError, match='row_step is 40, expected at least'):
        pointcloud2_to_xyz(msg)


def test_missing_xyz_fields():
    cloud = np.zeros(3, dtype=[('a', np.float32), ('b', np.uint8)])
    with pytest.raises(ValueError, match=r"lacks fields \['x', 'y', 'z'\]"):
        pointcloud2_to_xyz(structured_to_pointcloud2(cloud))
    with pytest.raises(ValueError, match='skip_nans needs fields x, y, z'):
        pointcloud2_to_structured(structured_to_pointcloud2(cloud), skip_nans=True)


def test_field_past_point_step_and_bad_datatype():
    msg = _valid_msg()
    msg.fields[2].offset = 10
    with pytest.raises(ValueError, match="'z' ends at byte 14, expected at most point_step = 12"):
        pointcloud2_to_xyz(msg)
    msg = _valid_msg()
    msg.fields[0].datatype = 42
    with pytest.raises(ValueError, match="'x' has datatype 42"):
        pointcloud2_to_xyz(msg)


def test_writer_rejects_bad_inputs():
    with pytest.raises(ValueError, match=r'expected points of shape \(N, 3\)'):
        xyz_to_pointcloud2(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"extra field 'intensity' has shape \(3,\), expected \(4,\)"):
        xyz_to_pointcloud2(np.zeros((4, 3)), extra_fields={'intensity': np.zeros(3)})
    with pytest.raises(ValueError, match="field 'id' has dtype int64"):
        structured_to_pointcloud2(np.zeros(2, dtype=[('x', np.float32), ('id', np.int64)]))
    with pytest.raises(ValueError, match='expected a structured array'):
        structured_to_pointcloud2(np.zeros((2, 3)))
    with pytest.raises(ValueError, match='point_step 4 is smaller than one point'):
        xyz_to_pointcloud2(np.zeros((2, 3)), point_step=4)
