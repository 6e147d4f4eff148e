"""A ring's centre line from its band's 3-D points alone, and whether an opening passes where it is held.

The image's topology fails where the ring's projection crosses itself: a ring seen nearly edge-on and
twisted (a sleeve pulled along a hand) shows as a figure eight, two holes in the garment's mask, or as one
lobe's hole with the other lobe a sliver. In 3-D its strands stay apart (one lies behind the other), so:

* ``centre_line_tour``: the band's trusted points voxel-downsampled, contracted towards the band's centre
  line (each point moved to the mean of its neighbours within ``radius``, twice) and ordered as the
  shortest closed tour through them (nearest neighbour, then 2-opt). A strand hidden behind the other where
  they cross leaves a gap, which the tour bridges as its shortest way round.
* ``gaps_to_curve``: how far each grasped point's known position (the robot's gripper) lies from a closed
  curve. An opening that does not pass near the grippers holding it is not the garment's opening.
"""
import numpy as np
import open3d as o3d


def centre_line_tour(points, voxel_m, radius_m, iterations=2):
    """(M,3) band points -> (K,3) closed polyline along the band's centre line, in tour order."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    nodes = np.asarray(cloud.voxel_down_sample(voxel_m).points)
    if len(nodes) < 4:
        return nodes
    for _ in range(iterations):
        near = np.linalg.norm(nodes[:, None] - nodes[None], axis=2) <= radius_m
        nodes = near @ nodes / near.sum(axis=1, keepdims=True)
    merged = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(nodes)).voxel_down_sample(voxel_m / 2)
    nodes = np.asarray(merged.points)
    return nodes[shortest_tour(nodes)] if len(nodes) >= 4 else nodes


def shortest_tour(points, max_passes=50):
    """Order of a short closed tour through (K,3) ``points``: nearest neighbour from the first, then 2-opt
    (reverse the stretch between two edges while that shortens the tour)."""
    distances = np.linalg.norm(points[:, None] - points[None], axis=2)
    count = len(points)
    unvisited = np.ones(count, bool)
    tour = [0]
    unvisited[0] = False
    for _ in range(count - 1):
        row = np.where(unvisited, distances[tour[-1]], np.inf)
        tour.append(int(np.argmin(row)))
        unvisited[tour[-1]] = False
    tour = np.array(tour)
    for _ in range(max_passes):
        improved = False
        for i in range(count - 2):
            a, b = tour[i], tour[i + 1]
            js = np.arange(i + 2, count if i else count - 1)
            c, d = tour[js], tour[(js + 1) % count]
            gain = distances[a, b] + distances[c, d] - distances[a, c] - distances[b, d]
            best = int(np.argmax(gain))
            if gain[best] > 1e-12:
                j = js[best]
                tour[i + 1:j + 1] = tour[i + 1:j + 1][::-1].copy()
                improved = True
        if not improved:
            break
    return tour


def gaps_to_curve(curve, positions):
    """(A,) distance of each of ``positions`` (A,3) to the closed polyline ``curve`` (K,3)."""
    curve = np.asarray(curve, np.float64)
    start, step = curve, np.roll(curve, -1, axis=0) - curve
    offsets = np.asarray(positions, np.float64)[:, None] - start[None]            # (A, K, 3)
    along = np.clip((offsets * step).sum(axis=2) / np.maximum((step * step).sum(axis=1), 1e-18), 0.0, 1.0)
    return np.linalg.norm(offsets - along[..., None] * step[None], axis=2).min(axis=1)
