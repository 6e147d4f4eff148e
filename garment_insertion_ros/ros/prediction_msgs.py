"""Batched dynamics prediction over standard messages: one std_msgs/Float32MultiArray per request and
per reply, matched by a client id and a request id (custom .msg/.srv would need an ament_cmake build).

Layout ("sections"): ``layout.dim`` lists named blocks in the order their floats appear in ``data``.
For a block, ``label`` is its name, ``size`` its number of rows and ``stride`` its floats per row, so the
block holds ``size * stride`` floats. Three kinds of block carry no floats (``stride == 0``):
``request_id`` and ``client_id`` (their ``size`` field holds the id, a uint32, exact; the client id is drawn
at random by each planner, so that planners sharing one dynamics_node take only their own replies) and
``error:<text>`` (a failed reply).
``layout.data_offset`` is 0. All coordinates are metres in one frame (the planner's ``base`` frame).

Request, planner -> dynamics_node (topic ``dynamics/request``), blocks in this order:
  request_id (id, 0) | client_id (id, 0) | scale (1, 1) | opening (N_o, 3) | body (N_b, 3) | grippers (2, 3)
  | targets (B, 6)
  where scale is the real opening radius in metres (the model works in units of it) and a targets row is
  [left x, y, z, right x, y, z], the candidate gripper positions after the action.
Reply, dynamics_node -> planner (topic ``dynamics/reply``), echoing both ids:
  request_id (id, 0) | client_id (id, 0) | predictions (B, N_o * 3) [| server_ms (1, 3)]
  [row b: predicted opening for candidate b, point-major; the optional server_ms row is the server's
  decode time, predict time and predict CPU time (all its threads) of this request in milliseconds, so
  the planner can split its round trip]
  or, when the request could not be served:  request_id (id, 0) | client_id (id, 0) | error:<reason> (0, 0)
A message without a client_id block has client id 0.
"""
import array
from dataclasses import dataclass

import numpy as np
from std_msgs.msg import Float32MultiArray, MultiArrayDimension, MultiArrayLayout

REQUEST_ID = 'request_id'
CLIENT_ID = 'client_id'
ERROR_PREFIX = 'error:'
REQUEST_BLOCKS = ('scale', 'opening', 'body', 'grippers', 'targets')
REQUEST_WIDTHS = {'scale': 1, 'opening': 3, 'body': 3, 'grippers': 3, 'targets': 6}
MAX_REQUEST_ID = 2 ** 32 - 1


class LayoutError(ValueError):
    """A Float32MultiArray that does not follow the prediction layout; the text says what is wrong."""


@dataclass
class PredictionRequest:
    request_id: int
    scale: float          # real opening radius, metres
    opening: np.ndarray   # (N_o, 3)
    body: np.ndarray      # (N_b, 3)
    grippers: np.ndarray  # (2, 3)
    targets: np.ndarray   # (B, 2, 3)
    client_id: int = 0


@dataclass
class PredictionReply:
    request_id: int
    predictions: np.ndarray = None  # (B, N_o, 3), None when error is set
    error: str = None
    server_ms: tuple = None         # (decode, predict, predict CPU) milliseconds on the server, if it said
    client_id: int = 0


def _float_data(chunks):
    flat = np.concatenate([np.asarray(c, dtype=np.float32).reshape(-1) for c in chunks]) if chunks \
        else np.zeros(0, np.float32)
    # array.array('f') is taken by the generated setter without per-element checks (fast for big batches).
    data = array.array('f')
    data.frombytes(flat.tobytes())
    return data


def _id_dims(request_id, client_id):
    dims = []
    for label, value in ((REQUEST_ID, request_id), (CLIENT_ID, client_id)):
        value = int(value)
        if not 0 <= value <= MAX_REQUEST_ID:
            raise LayoutError(f'{label} must be in [0, {MAX_REQUEST_ID}], got {value}')
        dims.append(MultiArrayDimension(label=label, size=value, stride=0))
    return dims


def _block_dims(msg):
    """The layout dims after the ids, and the client id (0 without a client_id block)."""
    dims = list(msg.layout.dim)[1:]
    if dims and dims[0].label == CLIENT_ID and dims[0].stride == 0:
        return dims[1:], int(dims[0].size)
    return dims, 0


def _blocks(msg):
    """(request_id, error or None, {label: (rows, width) float32 array}) after checking sizes."""
    dims = list(msg.layout.dim)
    if not dims or dims[0].label != REQUEST_ID or dims[0].stride != 0:
        raise LayoutError(f"first layout dim must be '{REQUEST_ID}' with stride 0, got "
                          f'{[(d.label, d.size, d.stride) for d in dims[:1]]}')
    request_id = int(dims[0].size)
    dims, client_id = _block_dims(msg)
    data = np.asarray(msg.data, dtype=np.float32)
    expected = sum(int(d.size) * int(d.stride) for d in dims)
    if data.size != expected:
        raise LayoutError(f'request {request_id}: data holds {data.size} floats, the layout describes '
                          f'{expected}')
    blocks, error, offset = {}, None, 0
    for dim in dims:
        if dim.label.startswith(ERROR_PREFIX):
            error = dim.label[len(ERROR_PREFIX):]
            continue
        count = int(dim.size) * int(dim.stride)
        if dim.stride == 0:
            raise LayoutError(f"request {request_id}: block '{dim.label}' has stride 0")
        blocks[dim.label] = data[offset:offset + count].reshape(int(dim.size), int(dim.stride))
        offset += count
    return request_id, client_id, error, blocks


def ids_of(msg):
    """(client id, request id) of a request or reply, or None when the message does not carry them."""
    dims = msg.layout.dim
    if dims and dims[0].label == REQUEST_ID and dims[0].stride == 0:
        return _block_dims(msg)[1], int(dims[0].size)
    return None


# --- request ----------------------------------------------------------------------------------------

def encode_request(request_id, scale, opening, body, grippers, targets, client_id=0):
    """A Float32MultiArray request; ``targets`` (B, 2, 3) or (B, 6)."""
    arrays = {'scale': np.asarray([[scale]], dtype=np.float32), 'opening': np.asarray(opening, dtype=np.float32), 'body': np.asarray(body, dtype=np.float32),
              'grippers': np.asarray(grippers, dtype=np.float32),
              'targets': np.asarray(targets, dtype=np.float32).reshape(-1, 6)}
    for name, width in REQUEST_WIDTHS.items():
        if arrays[name].ndim != 2 or arrays[name].shape[1] != width:
            raise LayoutError(f'{name} must have {width} values per row, got shape {arrays[name].shape}')
    if arrays['grippers'].shape[0] != 2:
        raise LayoutError(f'grippers must be (2, 3), got {arrays["grippers"].shape}')
    dims = _id_dims(request_id, client_id) + [MultiArrayDimension(label=name, size=arrays[name].shape[0],
                                                                  stride=width) for name, width in REQUEST_WIDTHS.items()]
    return Float32MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0),
                             data=_float_data([arrays[name] for name in REQUEST_BLOCKS]))


def decode_request(msg):
    """PredictionRequest from a Float32MultiArray; LayoutError says what is missing or inconsistent."""
    request_id, client_id, error, blocks = _blocks(msg)
    labels = [d.label for d in _block_dims(msg)[0]]
    if error is not None or labels != list(REQUEST_BLOCKS):
        raise LayoutError(f'request {request_id}: blocks must be {list(REQUEST_BLOCKS)}, got {labels}')
    for name, width in REQUEST_WIDTHS.items():
        if blocks[name].shape[1] != width:
            raise LayoutError(f"request {request_id}: block '{name}' must have stride {width}, "
                              f'got {blocks[name].shape[1]}')
    if blocks['grippers'].shape[0] != 2:
        raise LayoutError(f'request {request_id}: grippers must have 2 rows, got {blocks["grippers"].shape[0]}')
    for name in ('opening', 'body', 'targets'):
        if blocks[name].shape[0] == 0:
            raise LayoutError(f"request {request_id}: block '{name}' is empty")
    for name in REQUEST_BLOCKS:
        if not np.isfinite(blocks[name]).all():
            raise LayoutError(f"request {request_id}: block '{name}' holds NaN/inf")
    scale = float(blocks['scale'].reshape(-1)[0]) if blocks['scale'].size == 1 else 0.0
    if not scale > 0:
        raise LayoutError(f'request {request_id}: scale must be one positive number, got {blocks["scale"].tolist()}')
    return PredictionRequest(request_id, scale, blocks['opening'].copy(), blocks['body'].copy(),
                             blocks['grippers'].copy(), blocks['targets'].reshape(-1, 2, 3).copy(), client_id)


# --- reply ------------------------------------------------------------------------------------------

def encode_reply(request_id, predictions, server_ms=None, client_id=0):
    """A reply carrying (B, N_o, 3) predicted openings; ``server_ms`` (decode, predict, predict CPU) optional
    timings in milliseconds."""
    predictions = np.asarray(predictions, dtype=np.float32)
    if predictions.ndim != 3 or predictions.shape[2] != 3:
        raise LayoutError(f'predictions must be (B, N_o, 3), got {predictions.shape}')
    batch, points = predictions.shape[:2]
    dims = _id_dims(request_id, client_id) + [MultiArrayDimension(label='predictions', size=batch, stride=points * 3)]
    chunks = [predictions]
    if server_ms is not None:
        timings = np.asarray(server_ms, dtype=np.float32).reshape(1, -1)
        if timings.shape != (1, 3):
            raise LayoutError(f'server_ms must be (decode, predict, predict CPU), got {timings.shape}')
        dims.append(MultiArrayDimension(label='server_ms', size=1, stride=3))
        chunks.append(timings)
    return Float32MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0), data=_float_data(chunks))


def encode_error_reply(request_id, reason, client_id=0):
    """A reply saying why request ``request_id`` was not served (a bad request, a model failure)."""
    dims = _id_dims(request_id, client_id) + [MultiArrayDimension(label=ERROR_PREFIX + str(reason), size=0, stride=0)]
    return Float32MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0), data=_float_data([]))


def decode_reply(msg):
    """PredictionReply (predictions (B, N_o, 3) or error text); LayoutError for a malformed message."""
    request_id, client_id, error, blocks = _blocks(msg)
    if error is not None:
        return PredictionReply(request_id, error=error, client_id=client_id)
    server = blocks.pop('server_ms', None)
    if list(blocks) != ['predictions'] or blocks['predictions'].shape[1] % 3 or \
            (server is not None and server.shape != (1, 3)):
        raise LayoutError(f"reply {request_id}: expected one 'predictions' block with a multiple of 3 floats "
                          f"per row (and optionally 'server_ms' (1, 3)), got "
                          f'{[(k, v.shape) for k, v in blocks.items()]}')
    predictions = blocks['predictions']
    return PredictionReply(request_id, predictions.reshape(predictions.shape[0], -1, 3).copy(),
                           server_ms=None if server is None else tuple(float(v) for v in server[0]),
                           client_id=client_id)
