"""The body's cross-section for the coverage cost (eq. 7): body points of uniform density in the plane
perpendicular to the body axis.

Projecting the body's surface cloud directly would not do: a cylinder's surface seen along its axis
projects onto its outline only, so the points would not have uniform density over the area. Instead the
projected cloud is rasterised on a fine grid, thickened by about the cloud spacing so neighbouring points
touch, the enclosed interior is filled (flood fill of the exterior from the border), thinned back by the
same radius, and the filled silhouette is sampled on a regular lattice. The
samples lie on few grid rows, which the polygon test exploits. Computed once per body.
"""
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.control.frame import AxisFrame

# Fine raster used to build the silhouette (cells across the larger extent).
_FINE_CELLS = 96


@dataclass(frozen=True)
class CrossSection:
    frame: AxisFrame
    samples: np.ndarray     # (M, 2) area-uniform samples of the silhouette, plane coordinates
    centroid: np.ndarray    # (2,) mean of the samples (area centroid of the silhouette)
    cell_area: float        # area represented by one sample
    outline: np.ndarray = None   # (K, 2) the samples on the silhouette's edge (a lattice neighbour missing)

    @property
    def area(self):
        return self.cell_area * len(self.samples)


def _nearest_spacing(points, max_points=400):
    """Median nearest-neighbour distance of a (subsampled) cloud: its typical point spacing."""
    if len(points) > max_points:
        points = points[np.linspace(0, len(points) - 1, max_points).astype(int)]
    diff = points[:, None, :] - points[None, :, :]
    dist = np.sqrt((diff ** 2).sum(-1))
    np.fill_diagonal(dist, np.inf)
    return float(np.median(dist.min(axis=1)))


def _disk_offsets(radius_cells):
    r = int(radius_cells)
    di, dj = np.mgrid[-r:r + 1, -r:r + 1]
    keep = di ** 2 + dj ** 2 <= radius_cells ** 2 + 1e-9
    return list(zip(di[keep], dj[keep]))


def _shifted(mask, di, dj):
    out = np.zeros_like(mask)
    h, w = mask.shape
    src = mask[max(0, -di):h - max(0, di), max(0, -dj):w - max(0, dj)]
    out[max(0, di):max(0, di) + src.shape[0], max(0, dj):max(0, dj) + src.shape[1]] = src
    return out


def _dilate(mask, offsets):
    out = np.zeros_like(mask)
    for di, dj in offsets:
        out |= _shifted(mask, di, dj)
    return out


def _erode(mask, offsets):
    return ~_dilate(~mask, offsets)


def _fill_holes(occupied):
    """Occupied cells plus every free cell not reachable from the border through free cells."""
    free = ~occupied
    exterior = np.zeros_like(occupied)
    exterior[0, :], exterior[-1, :], exterior[:, 0], exterior[:, -1] = (
        free[0, :], free[-1, :], free[:, 0], free[:, -1])
    cross = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)]
    while True:
        grown = _dilate(exterior, cross) & free
        if np.array_equal(grown, exterior):
            return ~exterior
        exterior = grown


def silhouette_samples(planar, spacing, target_samples=300):
    """Area-uniform lattice samples (M, 2) and the area per sample of the filled silhouette of 2D points.

    planar: (K, 2) projected cloud; spacing: typical distance between neighbouring cloud points (gaps up to
    about twice it are bridged).
    """
    lo, hi = planar.min(axis=0), planar.max(axis=0)
    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6))
    cell = extent / _FINE_CELLS
    close_radius = max(1.0, np.ceil(spacing / cell))
    pad = int(close_radius) + 2
    origin = lo - pad * cell
    shape = (int(np.ceil((hi[1] - lo[1]) / cell)) + 2 * pad + 1, int(np.ceil((hi[0] - lo[0]) / cell)) + 2 * pad + 1)
    occupied = np.zeros(shape, dtype=bool)
    ij = np.floor((planar - origin) / cell).astype(int)
    occupied[ij[:, 1], ij[:, 0]] = True
    disk = _disk_offsets(close_radius)
    # Thicken the cloud until neighbouring points touch, fill what the thick outline encloses, then thin
    # it back by the same radius so the outer boundary returns to where the cloud is.
    filled = _erode(_fill_holes(_dilate(occupied, disk)), disk) | occupied
    rows, cols = np.nonzero(filled)
    # Coarser lattice (every stride-th fine cell in both directions) so that about target_samples remain.
    stride = max(1, int(round(np.sqrt(len(rows) / max(target_samples, 1)))))
    keep = (rows % stride == 0) & (cols % stride == 0)
    centres = origin + (np.stack([cols[keep], rows[keep]], axis=-1) + 0.5) * cell
    return centres, (cell * stride) ** 2


def body_cross_section(body_points, frame, max_depth=None, min_depth=None, target_samples=300):
    """Cross-section of the body part to be dressed, seen along the axis.

    Only body points with min_depth <= depth <= max_depth count (e.g. max_depth = the target depth: the head
    above the ears, not the shoulders below). Falls back to the whole cloud when the band is empty.
    """
    body_points = np.asarray(body_points, dtype=np.float64)
    if body_points.ndim != 2 or body_points.shape[1] != 3 or len(body_points) == 0:
        raise ValueError(f'body_points must be a non-empty (N, 3) array, got {body_points.shape}')
    depth = frame.depth(body_points)
    band = np.ones(len(body_points), dtype=bool)
    if max_depth is not None:
        band &= depth <= max_depth
    if min_depth is not None:
        band &= depth >= min_depth
    selected = body_points[band] if band.sum() >= 3 else body_points
    spacing = _nearest_spacing(body_points)
    samples, cell_area = silhouette_samples(frame.project(selected), spacing, target_samples)
    return CrossSection(frame=frame, samples=samples, centroid=samples.mean(axis=0), cell_area=cell_area,
                        outline=outline_samples(samples, np.sqrt(cell_area)))


def outline_samples(samples, step):
    """The lattice samples (M, 2) with spacing ``step`` that miss one of their four lattice neighbours."""
    cells = np.rint((samples - samples.min(axis=0)) / step).astype(np.int64)
    present = {tuple(c) for c in cells.tolist()}
    edge = [any((i + di, j + dj) not in present for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)))
            for i, j in cells.tolist()]
    return samples[np.asarray(edge, bool)]
