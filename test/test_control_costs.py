"""Costs (eqs. 5-7), the cross-section sampling and the polygon test on hand-made geometry."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from control_fixtures import cylinder_cloud, head_task, ring
from garment_insertion_ros.control import costs
from garment_insertion_ros.control.cross_section import body_cross_section
from garment_insertion_ros.control.polygon import points_in_polygons, winding_numbers
from garment_insertion_ros.control.frame import AxisFrame


@pytest.fixture(scope='module')
def cylinder():
    task = head_task(target_depth=1.5)
    body = cylinder_cloud(radius=0.5)
    return task, body, body_cross_section(body, task.frame, max_depth=task.target_depth)


def test_cross_section_is_the_filled_disk(cylinder):
    _, _, section = cylinder
    assert section.area == pytest.approx(np.pi * 0.25, rel=0.08)
    assert np.linalg.norm(section.centroid) < 0.03
    radii = np.linalg.norm(section.samples, axis=1)
    assert radii.max() <= 0.53 and (radii < 0.2).any()   # interior filled, not only the outline


def test_ring_around_cylinder_covers_everything(cylinder):
    task, _, section = cylinder
    assert costs.coverage_cost(ring([0, 0, 0.5]), section)[0] == 0.0


def test_ring_beside_cylinder_covers_nothing(cylinder):
    task, _, section = cylinder
    assert costs.coverage_cost(ring([3.0, 0, -0.5]), section)[0] == 1.0


def test_ring_half_over_cylinder_covers_part(cylinder):
    _, _, section = cylinder
    partial = costs.coverage_cost(ring([1.0, 0, 0.5]), section)[0]
    assert 0.3 < partial < 0.7


def test_coverage_with_an_inset_is_the_coverage_of_the_shrunk_opening(cylinder):
    """A circle of radius 0.6 round a cylinder of radius 0.5 encloses all of it; counting only what lies 0.2
    inside it, it encloses what a circle of radius 0.4 does, about (0.4 / 0.5)^2. The batch gives each the same
    as one at a time."""
    _, _, section = cylinder
    loose, snug = ring([0, 0, 0.5], radius=0.6), ring([0, 0, 0.5], radius=0.4)
    assert costs.coverage_fraction(loose, section)[0] == 1.0
    inset = costs.coverage_fraction(loose, section, inset=0.2)[0]
    assert inset == pytest.approx(costs.coverage_fraction(snug, section)[0], abs=0.04)
    assert inset == pytest.approx(0.64, abs=0.08)
    batch = costs.coverage_fraction(np.stack([loose, snug]), section, inset=0.05)
    np.testing.assert_allclose(batch, [costs.coverage_fraction(o, section, inset=0.05)[0] for o in (loose, snug)])
    assert batch[1] < costs.coverage_fraction(snug, section)[0]


def test_progress_cost_zero_at_target_depth(cylinder):
    task, _, _ = cylinder
    at_target = ring([0, 0, -task.target_depth])
    assert costs.progress_cost(at_target, task.frame, task.target_depth)[0] == pytest.approx(0.0, abs=1e-12)
    above = ring([0, 0, -task.target_depth + 0.4])
    assert costs.progress_cost(above, task.frame, task.target_depth)[0] == pytest.approx(0.4)


def test_progress_cost_uses_scale(cylinder):
    task, _, _ = cylinder
    metres = costs.progress_cost(ring([0, 0, -1.0]) * 0.1, AxisFrame.from_axis([0, 0, 0], [0, 0, -1]), 0.15, 0.1)
    assert metres[0] == pytest.approx(0.5)


def test_total_cost_is_progress_plus_weighted_coverage_batched(cylinder):
    task, _, section = cylinder
    batch = np.stack([ring([0, 0, -1.5]), ring([3, 0, -1.5]), ring([1.0, 0, 0.5])])
    result = costs.coverage_total_cost(batch, section, task.target_depth, weight=2.0)
    one_by_one = [costs.coverage_total_cost(b, section, task.target_depth, 2.0).total[0] for b in batch]
    np.testing.assert_allclose(result.total, one_by_one)
    np.testing.assert_allclose(result.total, result.progress + 2.0 * result.shape)
    assert result.total[0] == pytest.approx(0.0) and result.total[1] == pytest.approx(2.0)


def test_centroid_cost(cylinder):
    task, _, section = cylinder
    result = costs.centroid_total_cost(np.stack([ring([0, 0, -1.5]), ring([0.6, 0.8, -1.5])]), section,
                                       task.target_depth, weight=1.0)
    assert result.shape[0] < 0.03 and result.shape[1] == pytest.approx(1.0, abs=0.03)


# --- polygon test ---------------------------------------------------------------------------------------

SQUARE = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
U_SHAPE = np.array([[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]], float)
# Square with a slit from the right edge to the centre: the slit's two edges coincide (self-touching).
KEYHOLE = np.array([[0, 0], [4, 0], [4, 2], [2, 2], [4, 2], [4, 4], [0, 4]], float)
# Two squares meeting at one vertex (2, 2), traced as one loop (figure-eight / bow-tie, self-touching).
BOW_TIE = np.array([[0, 0], [2, 0], [2, 2], [4, 2], [4, 4], [2, 4], [2, 2], [0, 2]], float)


def inside(polygon, pts):
    return points_in_polygons(np.asarray(polygon)[None], np.asarray(pts, float))[0].tolist()


def test_convex_and_orientation():
    assert inside(SQUARE, [[1, 1], [5, 1], [-1, 2]]) == [True, False, False]
    assert inside(SQUARE[::-1], [[1, 1], [5, 1]]) == [True, False]


def test_concave_notch_is_outside():
    assert inside(U_SHAPE, [[0.5, 2], [2.5, 2], [1.5, 2], [1.5, 0.5], [1.5, 3.5]]) == [True, True, False, True, False]


def test_self_touching_keyhole():
    assert inside(KEYHOLE, [[1, 1], [3, 3], [3, 1], [1, 3], [5, 2]]) == [True, True, True, True, False]


def test_self_touching_bow_tie():
    assert inside(BOW_TIE, [[1, 1], [3, 3], [3, 1], [1, 3]]) == [True, True, False, False]


def test_doubly_wound_loop_still_encloses():
    theta = np.linspace(0, 4 * np.pi, 64, endpoint=False)
    twice = np.stack([np.cos(theta), np.sin(theta)], -1)
    assert winding_numbers(twice[None], np.array([[0.0, 0.0]]))[0, 0] == 2
    assert inside(twice, [[0, 0], [2, 0]]) == [True, False]


def test_degenerate_polygons_enclose_nothing():
    assert not points_in_polygons(np.zeros((3, 2, 2)), np.ones((4, 2))).any()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 12))
def test_row_path_matches_full_path(seed, n_vertices):
    """Grid-row points (fast path) and jittered points (full path) agree away from edges."""
    rng = np.random.default_rng(seed)
    polygons = rng.uniform(-1, 1, (5, n_vertices, 2))     # random, usually self-intersecting
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 12), np.linspace(-1, 1, 12)), -1).reshape(-1, 2) + 0.013
    jitter = grid + rng.normal(0, 1e-9, grid.shape)   # 144 distinct rows -> full broadcast path
    np.testing.assert_array_equal(winding_numbers(polygons, grid), winding_numbers(polygons, jitter))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 30))
def test_matches_matplotlib_on_star_shaped_polygons(seed, n_vertices):
    """Simple (star-shaped, often concave) polygons: winding rule == matplotlib's reference test."""
    from matplotlib.path import Path
    rng = np.random.default_rng(seed)
    theta = np.sort(rng.uniform(0, 2 * np.pi, n_vertices))
    radius = rng.uniform(0.2, 1.0, n_vertices)
    polygon = np.stack([radius * np.cos(theta), radius * np.sin(theta)], -1)
    scattered = rng.uniform(-1, 1, (200, 2))                        # full path
    lattice = np.stack(np.meshgrid(np.linspace(-1, 1, 15), np.linspace(-1, 1, 15)), -1).reshape(-1, 2) + 0.007
    for points in (scattered, lattice):                                # lattice path
        assert inside(polygon, points) == Path(polygon).contains_points(points).tolist()


def test_cross_section_outline_is_the_disk_edge(cylinder):
    _, _, section = cylinder
    radii = np.linalg.norm(section.outline - section.centroid, axis=1)
    inner = np.linalg.norm(section.samples - section.centroid, axis=1)
    assert 8 <= len(section.outline) < len(section.samples) / 2
    assert radii.min() > 0.6 * inner.max()


def test_tightness_grows_as_the_opening_closes_in_on_the_body(cylinder):
    task, body, section = cylinder
    openings = np.stack([ring((0, 0, -0.5), radius=r) for r in (1.2, 0.8, 0.6, 0.52)])
    tight = costs.tightness_cost(openings, section, margin=0.3)
    assert tight[0] == 0.0 and np.all(np.diff(tight) > 0) and tight[-1] > 0.8
    np.testing.assert_allclose(tight, [costs.tightness_cost(o, section, margin=0.3)[0] for o in openings])
    # metres in (scale 0.1), the same cost: lengths are divided by the scale
    import dataclasses
    assert np.allclose(task.frame.origin, 0)     # so the frame serves both units
    in_metres = dataclasses.replace(section, samples=0.1 * section.samples, outline=0.1 * section.outline,
                                    centroid=0.1 * section.centroid, cell_area=0.01 * section.cell_area)
    np.testing.assert_allclose(costs.tightness_cost(0.1 * openings, in_metres, margin=0.3, scale=0.1), tight,
                               atol=1e-6)
