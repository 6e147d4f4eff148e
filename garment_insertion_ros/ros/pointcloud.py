"""numpy <-> sensor_msgs/PointCloud2 without sensor_msgs_py.

Clouds are numpy structured arrays whose field names are the PointField names: shape (N,) for an
unorganized cloud, (height, width) for an organized one. ``xyz_to_pointcloud2`` / ``pointcloud2_to_xyz``
cover the common case of plain (..., 3) float32 points. Reading honours any point_step / row_step padding,
either endianness and fields with count > 1; results are always packed, native-endian copies.
"""
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

from garment_insertion_ros.ros.buffers import as_uint8_ndarray, to_uint8_array
from garment_insertion_ros.ros.header import make_header

# PointField.datatype code (the constants of sensor_msgs/PointField) -> numpy scalar type.
DATATYPE_TO_NUMPY = {
    PointField.INT8: np.int8, PointField.UINT8: np.uint8,
    PointField.INT16: np.int16, PointField.UINT16: np.uint16,
    PointField.INT32: np.int32, PointField.UINT32: np.uint32,
    PointField.FLOAT32: np.float32, PointField.FLOAT64: np.float64,
}
NUMPY_TO_DATATYPE = {np.dtype(t).newbyteorder('='): code for code, t in DATATYPE_TO_NUMPY.items()}

XYZ = ('x', 'y', 'z')


# --- reading ---------------------------------------------------------------------------------------

def message_dtype(msg):
    """The numpy dtype of one point as laid out in ``msg.data`` (offsets, padding, endianness)."""
    byteorder = '>' if msg.is_bigendian else '<'
    names, formats, offsets = [], [], []
    for field in msg.fields:
        if field.datatype not in DATATYPE_TO_NUMPY:
            raise ValueError(f"PointField '{field.name}' has datatype {field.datatype}, expected one of "
                             f'{sorted(DATATYPE_TO_NUMPY)} (sensor_msgs/PointField constants)')
        if field.name in names:
            raise ValueError(f"PointField name '{field.name}' appears more than once")
        scalar = np.dtype(DATATYPE_TO_NUMPY[field.datatype]).newbyteorder(byteorder)
        count = max(int(field.count), 1)
        end = field.offset + scalar.itemsize * count
        if end > msg.point_step:
            raise ValueError(f"PointField '{field.name}' ends at byte {end}, expected at most "
                             f'point_step = {msg.point_step}')
        names.append(field.name)
        formats.append(scalar if count == 1 else (scalar, (count,)))
        offsets.append(field.offset)
    if not names:
        raise ValueError('PointCloud2 has no fields, expected at least x, y, z')
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': msg.point_step})


def _strided_view(msg, dtype):
    """A zero-copy (height, width) structured view of msg.data, after checking every size."""
    height, width = int(msg.height), int(msg.width)
    data = as_uint8_ndarray(msg.data)
    if msg.row_step < width * msg.point_step:
        raise ValueError(f'PointCloud2 row_step is {msg.row_step}, expected at least '
                         f'width * point_step = {width} * {msg.point_step} = {width * msg.point_step}')
    expected = msg.row_step * height
    if data.size != expected:
        raise ValueError(f'PointCloud2 data holds {data.size} bytes, expected row_step * height = '
                         f'{msg.row_step} * {height} = {expected}')
    if height * width == 0:
        return np.empty((height, width), dtype=dtype)
    return np.ndarray(shape=(height, width), dtype=dtype, buffer=data,
                      strides=(msg.row_step, msg.point_step))


def _packed_native(dtype):
    """The same fields, packed without padding, in native byte order."""
    return np.dtype([(name, dtype.fields[name][0].newbyteorder('=')) for name in dtype.names])


def _finite_xyz_mask(cloud):
    names = cloud.dtype.names
    missing = [axis for axis in XYZ if axis not in names]
    if missing:
        raise ValueError(f'skip_nans needs fields x, y, z; the cloud lacks {missing} (has {list(names)})')
    return np.isfinite(cloud['x']) & np.isfinite(cloud['y']) & np.isfinite(cloud['z'])


def pointcloud2_to_structured(msg, *, skip_nans=False):
    """All fields of ``msg`` as a packed native structured array.

    Shape (height, width) for organized clouds (height > 1), else (width,); with ``skip_nans`` the points
    whose x, y or z is NaN/inf are dropped and the result is always 1-D.
    """
    view = _strided_view(msg, message_dtype(msg))
    packed = np.empty(view.shape, dtype=_packed_native(view.dtype))
    for name in view.dtype.names:
        packed[name] = view[name]
    if skip_nans:
        return packed[_finite_xyz_mask(packed)]
    return packed if packed.shape[0] > 1 else packed.reshape(-1)


def pointcloud2_to_xyz(msg, *, skip_nans=False, dtype=np.float32):
    """The x, y, z fields as an (N, 3) array, or (height, width, 3) for an organized cloud."""
    view = _strided_view(msg, message_dtype(msg))
    missing = [axis for axis in XYZ if axis not in view.dtype.names]
    if missing:
        raise ValueError(f'PointCloud2 lacks fields {missing}; expected x, y, z, found '
                         f'{list(view.dtype.names)}')
    if any(view.dtype.fields[axis][0].shape for axis in XYZ):
        raise ValueError('PointCloud2 fields x, y, z must have count 1')
    xyz = np.empty(view.shape + (3,), dtype=dtype)
    for column, axis in enumerate(XYZ):
        xyz[..., column] = view[axis]
    if skip_nans:
        return xyz[np.isfinite(xyz).all(axis=-1)]
    return xyz if view.shape[0] > 1 else xyz.reshape(-1, 3)


# --- writing ---------------------------------------------------------------------------------------

def _point_fields(dtype):
    fields = []
    for name in dtype.names:
        field_dtype, offset = dtype.fields[name][:2]
        base, shape = field_dtype.base, field_dtype.shape
        if base.names is not None:
            raise ValueError(f"field '{name}' is a nested structure; PointCloud2 fields must be scalars "
                             f'or fixed-size arrays of scalars')
        code = NUMPY_TO_DATATYPE.get(base.newbyteorder('='))
        if code is None:
            raise ValueError(f"field '{name}' has dtype {base}, expected one of int8/16/32, uint8/16/32, "
                             f'float32/64')
        fields.append(PointField(name=name, offset=offset, datatype=code, count=int(np.prod(shape, dtype=int))))
    return fields


def _wire_dtype(dtype, point_step, bigendian):
    """``dtype`` with its offsets kept, itemsize widened to point_step and every field in one byte order."""
    order = '>' if bigendian else '<'
    formats = []
    for name in dtype.names:
        field_dtype = dtype.fields[name][0]
        base = field_dtype.base.newbyteorder(order)
        formats.append(base if not field_dtype.shape else (base, field_dtype.shape))
    return np.dtype({'names': list(dtype.names), 'formats': formats,
                     'offsets': [dtype.fields[name][1] for name in dtype.names], 'itemsize': point_step})


def structured_to_pointcloud2(cloud, frame_id='', stamp=None, *, point_step=None, bigendian=False,
                              is_dense=None):
    """A PointCloud2 holding every field of the structured array ``cloud`` ((N,) or (height, width)).

    ``point_step`` pads each point to that many bytes (at least the dtype's itemsize); ``bigendian``
    writes big-endian data, as some sensors do. ``is_dense`` (computed when None) is False when any
    x/y/z is not finite.
    """
    cloud = np.asarray(cloud)
    if cloud.dtype.names is None:
        raise ValueError(f'expected a structured array with named fields, got dtype {cloud.dtype}; '
                         f'use xyz_to_pointcloud2 for plain (N, 3) points')
    if cloud.ndim not in (1, 2):
        raise ValueError(f'expected cloud shape (N,) or (height, width), got {cloud.shape}')
    height, width = cloud.shape if cloud.ndim == 2 else (1, cloud.shape[0])
    point_step = cloud.dtype.itemsize if point_step is None else int(point_step)
    if point_step < cloud.dtype.itemsize:
        raise ValueError(f'point_step {point_step} is smaller than one point ({cloud.dtype.itemsize} bytes)')
    fields = _point_fields(cloud.dtype)
    wire = _wire_dtype(cloud.dtype, point_step, bigendian)
    if wire == cloud.dtype:
        packed = np.ascontiguousarray(cloud)
    else:
        packed = np.zeros(cloud.shape, dtype=wire)  # zeros: deterministic padding bytes
        for name in cloud.dtype.names:
            packed[name] = cloud[name]
    if is_dense is None:
        is_dense = not all(axis in cloud.dtype.names for axis in XYZ) or bool(_finite_xyz_mask(cloud).all())
    return PointCloud2(header=make_header(frame_id, stamp), height=height, width=width, fields=fields,
                       is_bigendian=bool(bigendian), point_step=point_step, row_step=point_step * width,
                       data=to_uint8_array(packed), is_dense=is_dense)


def xyz_dtype(extra_fields=None, point_ndim=1, coordinate_dtype=np.float32):
    """Structured dtype: x, y, z followed by the extra fields ({name: per-point array}) in order; axes of
    an extra array beyond the ``point_ndim`` point axes become the field's count."""
    parts = [(axis, coordinate_dtype) for axis in XYZ]
    for name, values in (extra_fields or {}).items():
        count_shape = values.shape[point_ndim:]
        parts.append((name, values.dtype, count_shape) if count_shape else (name, values.dtype))
    return np.dtype(parts)


def xyz_to_pointcloud2(points, frame_id='', stamp=None, *, extra_fields=None, point_step=None,
                       bigendian=False):
    """A PointCloud2 with float32 x, y, z from ``points`` ((N, 3) or (height, width, 3)).

    ``extra_fields`` maps field names to arrays shaped like the points without the last axis, e.g.
    ``{'intensity': (N,) float32, 'rgb': pack_rgb(colours)}``; a trailing axis becomes the field count.
    """
    points = np.asarray(points)
    if points.ndim not in (2, 3) or points.shape[-1] != 3:
        raise ValueError(f'expected points of shape (N, 3) or (height, width, 3), got {points.shape}')
    extra_fields = {name: np.asarray(values) for name, values in (extra_fields or {}).items()}
    point_shape = points.shape[:-1]
    for name, values in extra_fields.items():
        if name in XYZ:
            raise ValueError(f"extra field '{name}' clashes with the x, y, z fields")
        if values.shape[:len(point_shape)] != point_shape or values.ndim > len(point_shape) + 1:
            raise ValueError(f"extra field '{name}' has shape {values.shape}, expected {point_shape} "
                             f'(or {point_shape} + (count,)) to match points {points.shape}')
    if not extra_fields:
        # (..., 3) float32 has the byte layout of a packed x, y, z structured array: reinterpret, no copy.
        cloud = np.ascontiguousarray(points, dtype=np.float32).view(xyz_dtype())[..., 0]
    else:
        cloud = np.empty(point_shape, dtype=xyz_dtype(extra_fields, point_ndim=len(point_shape)))
        for column, axis in enumerate(XYZ):
            cloud[axis] = points[..., column]
        for name, values in extra_fields.items():
            cloud[name] = values
    # is_dense from the contiguous input: cheaper than from the strided fields of the cloud.
    return structured_to_pointcloud2(cloud, frame_id, stamp, point_step=point_step, bigendian=bigendian,
                                     is_dense=bool(np.isfinite(points).all()))


# --- colour packing (PCL convention: 0x00RRGGBB stored in the bits of a float32 'rgb' field) ---------

def pack_rgb(colours):
    """uint8 (..., 3) colours -> float32 (...,) whose bits are 0x00RRGGBB."""
    colours = np.asarray(colours)
    if colours.shape[-1:] != (3,) or colours.dtype != np.uint8:
        raise ValueError(f'expected uint8 colours of shape (..., 3), got {colours.dtype} {colours.shape}')
    rgb = colours.astype(np.uint32)
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    return packed.view(np.float32)


def unpack_rgb(packed):
    """float32 or uint32 (...,) packed 0x00RRGGBB -> uint8 (..., 3)."""
    bits = np.ascontiguousarray(packed)
    if bits.dtype.itemsize != 4:
        raise ValueError(f'expected a 4-byte packed rgb field, got dtype {bits.dtype}')
    bits = bits.view(np.uint32)
    return np.stack([(bits >> 16) & 0xFF, (bits >> 8) & 0xFF, bits & 0xFF], axis=-1).astype(np.uint8)
