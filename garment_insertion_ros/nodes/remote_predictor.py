"""Predictors for the planner node: the dynamics_node over ROS (request/reply by id), or the model in-process,
both recording their last batch so the node can draw the candidates and predictions in RViz.

``RemotePredictor.predict`` blocks the calling (planner) thread until the matching reply arrives; the reply
callback runs on the executor thread. A missing, late or error reply raises ``DynamicsUnavailable``: the
planner holds and reports the reason, and the next cycle simply tries again (so it resumes by itself).
``last_timings_ms`` splits the last call: encode, round trip (publish -> reply callback), the server's
decode, predict and predict CPU time (from the reply), transport (round trip less the server's part: DDS both ways and
queueing in the two executors), wake-up of the planner thread after the reply callback, decode.
"""
import itertools
import random
import threading
import time

import numpy as np
from std_msgs.msg import Float32MultiArray

from garment_insertion_ros.ros import prediction_msgs
from garment_insertion_ros.ros.qos import command_qos

REQUEST_TOPIC = 'dynamics/request'
REPLY_TOPIC = 'dynamics/reply'


class DynamicsUnavailable(RuntimeError):
    """No usable prediction: the dynamics_node is absent, too slow, or answered with an error."""


class RecordingPredictor:
    """Wraps any predictor; keeps the last call's candidate targets and predictions."""

    def __init__(self, predictor):
        self.predictor = predictor
        self.last_targets = self.last_predictions = None

    def predict(self, opening, body, grippers, targets):
        predictions = self.predictor.predict(opening, body, grippers, targets)
        self.last_targets, self.last_predictions = np.asarray(targets), np.asarray(predictions)
        return predictions


class RemotePredictor:
    def __init__(self, node, scale, timeout_s, callback_group=None):
        self.scale = float(scale)
        self.timeout_s = float(timeout_s)
        self._ids = itertools.count(1)
        # drawn at random: planners sharing one dynamics_node each take only their own replies
        self.client_id = random.SystemRandom().randint(1, prediction_msgs.MAX_REQUEST_ID)
        self._lock = threading.Lock()
        self._waiting_id = None
        self._reply = None
        self._reply_time = None
        self._arrived = threading.Event()
        self._publisher = node.create_publisher(Float32MultiArray, REQUEST_TOPIC, command_qos())
        node.create_subscription(Float32MultiArray, REPLY_TOPIC, self._on_reply, command_qos(),
                                 callback_group=callback_group)
        self.last_round_trip_ms = None
        self.last_timings_ms = {}

    def server_count(self):
        """How many dynamics_nodes subscribe to the requests right now (0: none is running)."""
        return self._publisher.get_subscription_count()

    def _on_reply(self, msg):
        ids = prediction_msgs.ids_of(msg)
        with self._lock:
            if ids is None or ids != (self.client_id, self._waiting_id):
                return  # another planner's reply, or a late one to a request we gave up on
            self._reply, self._reply_time = msg, time.perf_counter()
        self._arrived.set()

    def predict(self, opening, body, grippers, targets):
        if self.server_count() == 0:
            raise DynamicsUnavailable(f'no dynamics_node subscribed to {REQUEST_TOPIC}')
        request_id = next(self._ids) % (prediction_msgs.MAX_REQUEST_ID + 1)
        encode_start = time.perf_counter()
        message = prediction_msgs.encode_request(request_id, self.scale, opening, body, grippers, targets,
                                                 client_id=self.client_id)
        with self._lock:
            self._waiting_id, self._reply, self._reply_time = request_id, None, None
            self._arrived.clear()
        start = time.perf_counter()
        self._publisher.publish(message)
        arrived = self._arrived.wait(self.timeout_s)
        woken = time.perf_counter()
        with self._lock:
            reply, reply_time, self._waiting_id = self._reply, self._reply_time, None
        waited = woken - start
        if not arrived or reply is None:
            raise DynamicsUnavailable(f'no dynamics reply within {self.timeout_s:.2f} s '
                                      f'(request {request_id}, waited {waited:.2f} s)')
        self.last_round_trip_ms = waited * 1e3
        try:
            decoded = prediction_msgs.decode_reply(reply)
        except prediction_msgs.LayoutError as exc:
            raise DynamicsUnavailable(f'malformed dynamics reply: {exc}') from exc
        round_trip = (reply_time - start) * 1e3
        timings = {'encode_ms': (start - encode_start) * 1e3, 'round_trip_ms': round_trip,
                   'wake_ms': (woken - reply_time) * 1e3, 'decode_ms': (time.perf_counter() - woken) * 1e3}
        if decoded.server_ms is not None:
            decode, predict, predict_cpu = decoded.server_ms
            timings.update(server_decode_ms=decode, server_predict_ms=predict, server_predict_cpu_ms=predict_cpu,
                           transport_ms=round_trip - decode - predict)
        self.last_timings_ms = timings
        if decoded.error is not None:
            raise DynamicsUnavailable(f'dynamics_node could not predict: {decoded.error}')
        expected = (len(np.asarray(targets).reshape(-1, 6)), len(opening), 3)
        if decoded.predictions.shape != expected:
            raise DynamicsUnavailable(f'dynamics reply has shape {decoded.predictions.shape}, expected {expected}')
        return decoded.predictions.astype(np.float64)
