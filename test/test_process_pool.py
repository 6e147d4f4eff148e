"""Worker processes of the dynamics_node (dynamics/process_pool.py): same predictions, clear failures."""
import numpy as np
import pytest

from garment_insertion_ros.dynamics.predictor import Predictor
from garment_insertion_ros.dynamics.process_pool import PredictorProcesses, WorkerError
from garment_insertion_ros.dynamics.synthetic import contact_scene, random_targets
from node_fixtures import untrained_checkpoint

pytestmark = pytest.mark.integration   # starts worker processes

# The model runs in float32 (about 7 significant digits). A worker on one thread and the in-process
# predictor, or a batch of 3 against a slice of a batch of 20, sum in another order and differ by about
# 1e-8 m (7.7e-9 seen); 1e-6 m is far below anything the planner can tell apart and far above that noise.
FLOAT32_ATOL_M = 1e-6


@pytest.fixture(scope='module')
def checkpoint(tmp_path_factory):
    return untrained_checkpoint(tmp_path_factory.mktemp('pool') / 'argcn.pt')


def test_a_worker_predicts_what_the_predictor_predicts_in_process(checkpoint):
    opening, body, grippers, rng = contact_scene(40, 200)
    scale = 0.08
    state = (opening * scale, body * scale, grippers * scale)
    targets = random_targets(grippers, 20, rng) * scale
    pool = PredictorProcesses(checkpoint, 1)
    try:
        assert len(pool) == 1
        pool.submit(0, scale, *state, targets)
        predicted = pool.result(0, timeout_s=60)
        pool.submit(0, scale, *state, targets[:3])  # the same worker serves the next request
        again = pool.result(0, timeout_s=60)
    finally:
        pool.close()
    expected = Predictor.from_checkpoint(str(checkpoint), scale=scale).predict(*state, targets)
    np.testing.assert_allclose(predicted, expected, rtol=0, atol=FLOAT32_ATOL_M)
    np.testing.assert_allclose(again, expected[:3], rtol=0, atol=FLOAT32_ATOL_M)


def test_a_bad_request_is_an_error_and_a_dead_worker_is_reported_not_waited_for(checkpoint):
    pool = PredictorProcesses(checkpoint, 1)
    try:
        pool.submit(0, 1.0, np.zeros((40, 3)), np.zeros((5, 3)), np.zeros((3, 3)), np.zeros((1, 2, 3)))
        with pytest.raises(WorkerError, match='worker 0'):
            pool.result(0, timeout_s=60)      # grippers of the wrong shape: the worker says why
        process = pool._workers[0][0]
        process.kill()
        process.join()
        with pytest.raises(WorkerError, match='worker 0'):
            pool.submit(0, 1.0, np.zeros((40, 3)), np.zeros((5, 3)), np.zeros((2, 3)), np.zeros((1, 2, 3)))
            pool.result(0, timeout_s=5)
    finally:
        pool.close()


def test_a_missing_checkpoint_fails_the_start_with_the_reason(tmp_path):
    with pytest.raises(WorkerError, match='missing.pt'):
        PredictorProcesses(tmp_path / 'missing.pt', 1)
