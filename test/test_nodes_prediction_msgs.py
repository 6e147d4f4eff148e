"""Request/reply layout of batched prediction in std_msgs/Float32MultiArray."""
import numpy as np
import pytest
from std_msgs.msg import Float32MultiArray, MultiArrayDimension

from garment_insertion_ros.ros import prediction_msgs as pm


def _request_arrays(batch=4, n_opening=10, n_body=30, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(n_opening, 3)), rng.normal(size=(n_body, 3)), rng.normal(size=(2, 3)),
            rng.normal(size=(batch, 2, 3)))


def test_request_round_trip_keeps_every_block_and_the_id():
    opening, body, grippers, targets = _request_arrays()
    msg = pm.encode_request(4_000_000_001, 0.12, opening, body, grippers, targets, client_id=77)
    assert [d.label for d in msg.layout.dim] == ['request_id', 'client_id', 'scale', 'opening', 'body', 'grippers',
                                                 'targets']
    assert pm.ids_of(msg) == (77, 4_000_000_001)
    request = pm.decode_request(msg)
    assert request.request_id == 4_000_000_001 and request.client_id == 77
    assert np.isclose(request.scale, 0.12)
    for got, want in ((request.opening, opening), (request.body, body), (request.grippers, grippers),
                      (request.targets, targets)):
        np.testing.assert_allclose(got, want.astype(np.float32))
    assert request.targets.shape == (4, 2, 3)


def test_reply_round_trip_and_error_reply():
    predictions = np.random.default_rng(1).normal(size=(5, 12, 3))
    reply = pm.decode_reply(pm.encode_reply(7, predictions, client_id=123))
    assert reply.request_id == 7 and reply.client_id == 123 and reply.error is None
    np.testing.assert_allclose(reply.predictions, predictions.astype(np.float32))
    failed = pm.decode_reply(pm.encode_error_reply(8, 'opening has 5 points, model expects 64', client_id=5))
    assert failed.request_id == 8 and failed.client_id == 5 and failed.predictions is None
    assert failed.error == 'opening has 5 points, model expects 64'
    timed = pm.decode_reply(pm.encode_reply(9, predictions, server_ms=(0.25, 31.5, 60.0)))
    assert timed.server_ms == pytest.approx((0.25, 31.5, 60.0)) and reply.server_ms is None
    np.testing.assert_allclose(timed.predictions, predictions.astype(np.float32))


def test_malformed_messages_raise_layout_errors_that_say_what_is_wrong():
    opening, body, grippers, targets = _request_arrays()
    with pytest.raises(pm.LayoutError, match='first layout dim'):
        pm.decode_request(Float32MultiArray(data=[1.0, 2.0]))
    msg = pm.encode_request(1, 0.1, opening, body, grippers, targets)
    msg.data = msg.data[:-1]
    with pytest.raises(pm.LayoutError, match='the layout describes'):
        pm.decode_request(msg)
    nan_opening = opening.copy()
    nan_opening[0, 0] = np.nan
    with pytest.raises(pm.LayoutError, match="'opening' holds NaN"):
        pm.decode_request(pm.encode_request(2, 0.1, nan_opening, body, grippers, targets))
    with pytest.raises(pm.LayoutError, match='grippers must be'):
        pm.encode_request(3, 0.1, opening, body, np.zeros((3, 3)), targets)
    with pytest.raises(pm.LayoutError, match='request_id must be'):
        pm.encode_request(-1, 0.1, opening, body, grippers, targets)
    with pytest.raises(pm.LayoutError, match='scale must be one positive'):
        pm.decode_request(pm.encode_request(6, 0.0, opening, body, grippers, targets))
    reply_as_request = pm.encode_reply(4, np.zeros((2, 10, 3)))
    with pytest.raises(pm.LayoutError, match='blocks must be'):
        pm.decode_request(reply_as_request)
    wrong_stride = pm.encode_reply(5, np.zeros((2, 10, 3)))
    wrong_stride.layout.dim[2] = MultiArrayDimension(label='predictions', size=3, stride=20)
    with pytest.raises(pm.LayoutError, match='multiple of 3'):
        pm.decode_reply(wrong_stride)
    assert pm.ids_of(Float32MultiArray()) is None
