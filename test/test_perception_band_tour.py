"""The band tour (perception/band_tour.py): a ring's centre line from its band's 3-D points, for frames whose
image topology fails because the ring's projection crosses itself.

test/data/sleeve_twisted/ holds three frames of the sleeve scene as evaluate-control renders them (realistic
artefacts, 640 x 480, cropped to the garment's window): seed 7000, trial 6 of Table I with perception,
observations 8, 12 and 17, where the sleeve pulled along the hand is twisted so that it shows as a figure
eight. Written by ``DUMP=8,12,17 results/perception/sleeve_twisted/episode_probe.py sleeve_hand 7000 6 OUT
opening.max_grasp_gap_m=0``; each has the grippers and the simulator's opening in the camera frame."""
from pathlib import Path

import numpy as np
import pytest

from garment_insertion_ros.perception.band_tour import centre_line_tour, gaps_to_curve, shortest_tour
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.errors import InputError, OpeningNotFound
from garment_insertion_ros.perception.pipeline import PerceptionPipeline

FIXTURES = sorted((Path(__file__).parent / 'data' / 'sleeve_twisted').glob('*.npz'))
VOXEL, RADIUS = 0.008, 0.012


def ribbon(curve, normal_of, height, count, rng):
    """Points scattered over a ribbon of ``height`` along ``curve(t)``, t in [0, 2 pi), shuffled."""
    t = rng.uniform(0.0, 2.0 * np.pi, count)
    across = rng.uniform(-height / 2, height / 2, count)
    points = curve(t) + across[:, None] * normal_of(t) + rng.normal(0.0, 0.001, (count, 3))
    return points, t


def circle(t, radius=0.075):
    return np.column_stack([radius * np.cos(t), radius * np.sin(t), 0.8 + 0.0 * t])


def axial(t):
    return np.tile([0.0, 0.0, 1.0], (len(t), 1))


def figure_eight(t):
    """A closed twisted ring whose projection along z crosses itself at t = 0 and pi; there its strands lie
    60 mm apart in depth."""
    return np.column_stack([0.09 * np.sin(t), 0.09 * np.sin(t) * np.cos(t), 0.8 + 0.03 * np.cos(t)])


def turns_once(nodes, centre_line, parameter):
    """The tour's nodes visit the curve's parameter in one direction, once round."""
    nearest = np.argmin(np.linalg.norm(nodes[:, None] - centre_line[None], axis=2), axis=1)
    steps = np.angle(np.exp(1j * np.diff(parameter[nearest], append=parameter[nearest][:1])))
    return abs(steps.sum()) == pytest.approx(2 * np.pi, abs=0.1) and (np.all(steps > -0.2) or np.all(steps < 0.2))


def test_tour_follows_a_shuffled_band_round_its_centre_line():
    rng = np.random.default_rng(0)
    points, _ = ribbon(circle, axial, 0.019, 3000, rng)
    nodes = centre_line_tour(points, VOXEL, RADIUS)
    dense_t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    assert len(nodes) >= 30
    off = gaps_to_curve(circle(dense_t), nodes)
    assert off.mean() < 0.003 and off.max() < 0.006     # near the centre line, not the band's edges 9.5 mm away
    assert turns_once(nodes, circle(dense_t), dense_t)


def test_tour_bridges_a_stretch_hidden_behind_something():
    rng = np.random.default_rng(1)
    points, t = ribbon(circle, axial, 0.019, 3000, rng)
    points = points[(t < 2.0) | (t > 3.0)]                  # about 75 mm of the band not seen
    nodes = centre_line_tour(points, VOXEL, RADIUS)
    dense_t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    steps = np.linalg.norm(np.diff(nodes, axis=0, append=nodes[:1]), axis=1)
    assert np.sort(steps)[-2] < 3 * VOXEL < steps.max()      # one bridge, everything else small steps
    assert turns_once(nodes, circle(dense_t), dense_t)


def test_tour_keeps_strands_apart_that_cross_in_the_image():
    rng = np.random.default_rng(2)
    normal = lambda t: np.tile([0.0, 0.0, 1.0], (len(t), 1))    # noqa: E731 (the band stands along the view)
    points, _ = ribbon(figure_eight, normal, 0.015, 4000, rng)
    nodes = centre_line_tour(points, VOXEL, RADIUS)
    dense_t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    assert gaps_to_curve(figure_eight(dense_t), nodes).max() < 0.006
    assert turns_once(nodes, figure_eight(dense_t), dense_t)


def test_shortest_tour_of_a_square_goes_round_it():
    square = np.array([[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]], float)
    tour = shortest_tour(square)
    length = np.linalg.norm(np.diff(square[tour], axis=0, append=square[tour][:1]), axis=1).sum()
    assert length == pytest.approx(4.0)


def test_gaps_to_curve_measures_to_the_segments_not_only_the_vertices():
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    gaps = gaps_to_curve(square, np.array([[0.5, -0.2, 0.0], [0.5, 0.5, 0.0], [0.0, 0.5, 0.3]]))
    assert gaps == pytest.approx([0.2, 0.5, 0.3])


def test_a_negative_grasp_gap_is_refused():
    with pytest.raises(InputError, match='max_grasp_gap_m'):
        PerceptionConfig.from_yaml(overrides={'opening': {'max_grasp_gap_m': -0.01}})


def _process(fixture, overrides=None):
    frame = np.load(fixture)
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml(overrides=overrides))
    result = pipeline.process(frame['rgb'], frame['depth'], tuple(frame['intrinsics']),
                              anchors=(frame['anchor_indices'], frame['grippers']), grippers=frame['grippers'])
    return result, frame


@pytest.mark.parametrize('fixture', FIXTURES, ids=[path.stem for path in FIXTURES])
def test_a_twisted_sleeve_without_the_tour_is_refused_or_misses_a_gripper(fixture):
    """The failure as it was: the hole of one lobe taken for the opening, or two holes and no opening."""
    try:
        result, frame = _process(fixture, {'opening': {'max_grasp_gap_m': 0.0}})
    except OpeningNotFound as refused:
        assert refused.reason == 'several_holes'
        return
    assert gaps_to_curve(result.opening, frame['grippers']).max() > 0.06
    assert gaps_to_curve(result.opening, frame['truth']).mean() > 0.02     # most of the true ring is not in it


@pytest.mark.parametrize('fixture', FIXTURES, ids=[path.stem for path in FIXTURES])
def test_a_twisted_sleeve_is_found_by_its_band_tour(fixture):
    result, frame = _process(fixture)
    assert result.source == 'band_tour'
    assert gaps_to_curve(result.opening, frame['grippers']).max() <= 0.04
    assert gaps_to_curve(frame['truth'], result.opening).mean() < 0.005     # its points on the true ring ...
    assert gaps_to_curve(result.opening, frame['truth']).mean() < 0.008     # ... and all of the ring covered
    indices = frame['anchor_indices']
    assert np.linalg.norm(result.opening[indices] - frame['grippers'], axis=1).max() < 0.04   # labels kept


def test_without_the_grippers_known_the_tour_is_not_tried():
    frame = np.load(FIXTURES[-1])
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    with pytest.raises(OpeningNotFound) as refused:
        pipeline.process(frame['rgb'], frame['depth'], tuple(frame['intrinsics']))
    assert refused.value.reason == 'several_holes'


def test_a_frame_the_image_refuses_stays_refused_when_the_tour_misses_the_grippers_too():
    """The tour replaces a refusal only where it passes near the grippers (here told 10 cm off their place)."""
    frame = np.load(FIXTURES[-1])
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    misplaced = frame['grippers'] + np.array([0.1, 0.0, 0.0])
    with pytest.raises(OpeningNotFound) as refused:
        pipeline.process(frame['rgb'], frame['depth'], tuple(frame['intrinsics']),
                         anchors=(frame['anchor_indices'], misplaced), grippers=frame['grippers'])
    assert refused.value.reason == 'several_holes'
