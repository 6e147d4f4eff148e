"""The fast batched path and the training module equal the literal eqs. 1-4 (reference.py) in fp64."""
import numpy as np
import pytest
import torch

from garment_insertion_ros.dynamics.argcn import ARGCN
from garment_insertion_ros.dynamics.attention import attention_aggregate, edge_attention_weights
from garment_insertion_ros.dynamics.graph import build_graph, radius_pairs
from garment_insertion_ros.dynamics.graph_dataset import batch_to, collate_graphs
from garment_insertion_ros.dynamics.predictor import Predictor
from garment_insertion_ros.dynamics.reference import reference_predict
from garment_insertion_ros.dynamics.synthetic import contact_scene, random_targets
from helpers.kernel import kernel_skip_reason

pytestmark = pytest.mark.usefixtures('torch_single_thread')
GRAPH = {'connectivity_radius': 0.5, 'contact_radius': 0.3, 'action_radius': 0.4}
# Both attention paths of the fast path: the torch one and the compiled kernel. A missing kernel fails the
# native cases (Predictor refuses native=True), so True never silently falls back; they skip only where
# helpers/kernel.py says why.
_KERNEL_SKIP = kernel_skip_reason()
ATTENTION_PATHS = pytest.mark.parametrize('native', [
    False, pytest.param(True, marks=pytest.mark.skipif(_KERNEL_SKIP is not None, reason=_KERNEL_SKIP or ''))],
    ids=['torch_attention', 'native_attention'])


def _model(seed=0, layers=8, epsilon=1e-3):
    torch.manual_seed(seed)
    return ARGCN(latent=64, layers=layers, heads=4, attention_epsilon=epsilon).double().eval()


def _scene(n_opening=24, n_body=80, n_candidates=70, seed=0, height=0.45):
    opening, body, grippers, rng = contact_scene(n_opening, n_body, seed=seed, height=height)
    # float32-representable inputs: the training path stores graphs in float32
    as32 = lambda a: a.astype(np.float32).astype(np.float64)  # noqa: E731
    return as32(opening), as32(body), as32(grippers), as32(random_targets(grippers, n_candidates, rng))


@ATTENTION_PATHS
@pytest.mark.parametrize('height', [0.45, 3.0])  # partial contact / no contact at all
def test_fast_path_equals_reference_fp64(height, native):
    model = _model()
    opening, body, grippers, targets = _scene(height=height)
    connected = len(np.unique(radius_pairs(opening, body, GRAPH['contact_radius'])[1]))
    # the reference keeps every body point; the fast path drops the unconnected ones
    assert (0 < connected < len(body)) if height < 1 else connected == 0
    reference = reference_predict(model, opening, body, grippers, targets, GRAPH)
    fast = Predictor(model, 'argcn', GRAPH, dtype=torch.float64, chunk_size=32, native=native).predict(
        opening, body, grippers, targets)
    assert fast.shape == (len(targets), len(opening), 3)
    assert np.abs(fast - reference).max() < 1e-5
    assert np.abs(reference - opening[None]).max() > 1e-3  # the comparison is not between two zeros


@ATTENTION_PATHS
def test_fast_path_full_contact_equals_reference_fp64(native):
    """Every opening point touches the body (the fast path's reordered receivers are then all of them)."""
    model = _model(seed=4)
    opening, body, grippers, targets = _scene(n_candidates=20)
    body = np.concatenate([body, opening * 0.97])  # a body point next to every opening point
    touching = np.unique(radius_pairs(opening, body, GRAPH['contact_radius'])[0])
    assert len(touching) == len(opening)
    reference = reference_predict(model, opening, body, grippers, targets, GRAPH)
    fast = Predictor(model, 'argcn', GRAPH, dtype=torch.float64, chunk_size=8, native=native).predict(
        opening, body, grippers, targets)
    assert np.abs(fast - reference).max() < 1e-5


@ATTENTION_PATHS
def test_fast_path_buffers_follow_changing_states_fp64(native):
    """The fast path reuses its buffers across calls: states of other sizes, other contacts and partial
    last chunks in a row must each still equal the reference."""
    model = _model(seed=5)
    predictor = Predictor(model, 'argcn', GRAPH, dtype=torch.float64, chunk_size=16, native=native)
    for n_opening, n_body, n_candidates, seed, height in ((24, 80, 40, 0, 0.45), (30, 120, 33, 1, 0.3),
                                                          (24, 80, 5, 2, 3.0), (24, 80, 40, 0, 0.45)):
        opening, body, grippers, targets = _scene(n_opening, n_body, n_candidates, seed, height)
        reference = reference_predict(model, opening, body, grippers, targets, GRAPH)
        assert np.abs(predictor.predict(opening, body, grippers, targets) - reference).max() < 1e-5


def test_training_module_equals_reference_fp64():
    model = _model(seed=1)
    opening, body, grippers, targets = _scene(n_candidates=5)
    reference = reference_predict(model, opening, body, grippers, targets, GRAPH)
    graphs = [build_graph(opening, body, grippers, t, GRAPH) for t in targets]
    with torch.no_grad():
        displacement = model(batch_to(collate_graphs(graphs), torch.float64)).numpy()
    assert np.abs(opening[None] + displacement - reference).max() < 1e-5


def _weights(receiver_term, sender_term, adjacency, epsilon=1e-3):
    """The attention weights a_ij (B, K, N, S), read out by aggregating one-hot values."""
    n_send = sender_term.shape[-1]
    one_hot = torch.eye(n_send, dtype=sender_term.dtype).expand(sender_term.shape[0], sender_term.shape[1], -1, -1)
    return attention_aggregate(receiver_term, sender_term, one_hot, adjacency, epsilon)


def _zero_scores_model(model):
    """alpha = 0 makes every attention score exactly zero: the all-zero case everywhere."""
    with torch.no_grad():
        for layer in model.layers:
            layer.alpha.zero_()
    return model


@ATTENTION_PATHS
def test_all_zero_scores_give_uniform_weights_and_paths_agree(native):
    adjacency = torch.tensor([[[1., 1., 0., 0.], [1., 1., 1., 1.], [0., 0., 0., 0.]]])
    weights = _weights(torch.zeros(1, 2, 3), torch.full((1, 2, 4), -5.0), adjacency)  # relu(0 - 5) = 0
    assert torch.allclose(weights[0, 0, 0], torch.tensor([0.5, 0.5, 0., 0.]))
    assert torch.allclose(weights[0, 1, 1], torch.full((4,), 0.25))
    assert torch.equal(weights[0, :, 2], torch.zeros(2, 4))  # no neighbours: no message, no NaN
    edge = edge_attention_weights(torch.zeros(3, 1), torch.tensor([0, 0, 1]), 2, 1e-3)
    assert torch.allclose(edge[:, 0], torch.tensor([0.5, 0.5, 1.0]))

    model = _zero_scores_model(_model(seed=2))
    opening, body, grippers, targets = _scene(n_candidates=40)
    reference = reference_predict(model, opening, body, grippers, targets, GRAPH)
    fast = Predictor(model, 'argcn', GRAPH, dtype=torch.float64, native=native).predict(
        opening, body, grippers, targets)
    assert np.isfinite(reference).all()
    assert np.abs(fast - reference).max() < 1e-5


def test_attention_is_continuous_near_all_zero_scores():
    """A receiver whose scores go from all-zero to one tiny positive score changes its weights by a tiny
    amount (a hard 0/0 -> uniform switch would jump to weight 1 on that neighbour)."""
    adjacency = torch.ones(1, 1, 4, dtype=torch.float64)
    receiver = torch.zeros(1, 1, 1, dtype=torch.float64)
    zero = _weights(receiver, torch.zeros(1, 1, 4, dtype=torch.float64), adjacency)
    tiny = torch.zeros(1, 1, 4, dtype=torch.float64)
    tiny[0, 0, 0] = 1e-7
    assert (_weights(receiver, tiny, adjacency) - zero).abs().max() < 1e-4


@ATTENTION_PATHS
def test_float32_fast_path_matches_float64_reference(native):
    model = _model(seed=3)
    opening, body, grippers, targets = _scene(n_candidates=64)
    reference = reference_predict(model, opening, body, grippers, targets, GRAPH)
    model32 = ARGCN(64, 8, 4, 1e-3)
    model32.load_state_dict({k: v.float() for k, v in model.state_dict().items()})
    fast32 = Predictor(model32.eval(), 'argcn', GRAPH, native=native).predict(opening, body, grippers, targets)
    assert np.abs(fast32 - reference).max() < 1e-4
