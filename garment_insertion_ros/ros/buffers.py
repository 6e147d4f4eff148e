"""Moving bytes between numpy arrays and the ``uint8[] data`` fields of generated messages.

The generated setter validates every element of a generic sequence in Python (seconds for a 640x480
cloud) but accepts an ``array.array('B')`` as is, so we always hand it one built by a single memcpy.
"""
import array

import numpy as np


def to_uint8_array(ndarray):
    """A contiguous copy of ``ndarray``'s bytes as ``array.array('B')``."""
    out = array.array('B')
    out.frombytes(memoryview(np.ascontiguousarray(ndarray)).cast('B'))
    return out


def as_uint8_ndarray(data):
    """A uint8 numpy view of a message's ``data`` (array.array, bytes, bytearray or a list of ints)."""
    if isinstance(data, (array.array, bytes, bytearray, memoryview)):
        return np.frombuffer(data, dtype=np.uint8)
    return np.asarray(data, dtype=np.uint8)
