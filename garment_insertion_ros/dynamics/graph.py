"""Sec. IV-A graph construction: nodes are the opening and body points, two relations of edges.

- ``oo``: bidirectional opening-opening edges between points closer than ``connectivity_radius``
  (deformation dynamics);
- ``bo``: directed body->opening edges between points closer than ``contact_radius`` (contact dynamics);
- ``go`` (only ARGCN-3REL and LG-DEC): directed gripper->opening edges within ``action_radius`` of the
  gripper's post-action position (the geometric action encoding of those baselines).

All positions are centred on the body (centroid of its points) and in opening-radius units. Body points
without any edge are dropped: they have no incoming edges, so they can never influence an opening node
(an exact simplification, checked against the full graph in the tests).
Edges are stored as (receiver, sender) index pairs.
"""
from dataclasses import dataclass

import numpy as np


def centre_of(body_points):
    """The point the scene is centred on: the body points' centroid (available at run time too)."""
    return np.asarray(body_points, np.float64).mean(axis=0)


def radius_pairs(receivers, senders, radius, exclude_self=False):
    """(receiver, sender) index pairs with distance < radius."""
    diff = receivers[:, None, :] - senders[None, :, :]
    close = np.einsum('ijk,ijk->ij', diff, diff) < radius * radius
    if exclude_self:
        np.fill_diagonal(close, False)
    receiver, sender = np.nonzero(close)
    return np.stack([receiver, sender]).astype(np.int64)


@dataclass
class SampleGraph:
    """One state-action pair, centred; ``body`` holds only the body points that have edges."""
    opening: np.ndarray          # (N_o, 3)
    body: np.ndarray             # (M, 3), M <= N_b
    body_all: np.ndarray         # (N_b, 3) every body point (PointNet uses the whole cloud)
    grippers_before: np.ndarray  # (2, 3)
    grippers_after: np.ndarray   # (2, 3)
    oo_edges: np.ndarray         # (2, E_oo) into opening
    bo_edges: np.ndarray         # (2, E_bo) receiver into opening, sender into body
    go_edges: np.ndarray         # (2, E_go) receiver into opening, sender into the 2 grippers
    centre: np.ndarray           # (3,) subtracted from every input


def build_graph(opening, body, grippers_before, grippers_after, graph_config):
    """Graph of one state-action pair; inputs in normalised units, world frame."""
    centre = centre_of(body)
    opening = np.asarray(opening, np.float64) - centre
    body_all = np.asarray(body, np.float64) - centre
    before = np.asarray(grippers_before, np.float64) - centre
    after = np.asarray(grippers_after, np.float64) - centre
    oo = radius_pairs(opening, opening, graph_config['connectivity_radius'], exclude_self=True)
    bo_full = radius_pairs(opening, body_all, graph_config['contact_radius'])
    kept, bo_sender = np.unique(bo_full[1], return_inverse=True)
    bo = np.stack([bo_full[0], bo_sender.reshape(-1)]).astype(np.int64)
    go = radius_pairs(opening, after, graph_config['action_radius'])
    as32 = lambda a: np.ascontiguousarray(a, np.float32)  # noqa: E731
    return SampleGraph(as32(opening), as32(body_all[kept]), as32(body_all), as32(before), as32(after),
                       oo, bo, go, centre.astype(np.float32))


def dense_adjacency(edges, n_receivers, n_senders):
    """(n_receivers, n_senders) 0/1 matrix from (receiver, sender) pairs."""
    adjacency = np.zeros((n_receivers, n_senders), np.float32)
    adjacency[edges[0], edges[1]] = 1.0
    return adjacency


def neighbour_counts(opening, body, graph_config):
    """Per opening point: number of opening and body neighbours (used to choose the radii)."""
    graph = build_graph(opening, body, np.zeros((2, 3)), np.zeros((2, 3)), graph_config)
    n = len(graph.opening)
    return (np.bincount(graph.oo_edges[0], minlength=n), np.bincount(graph.bo_edges[0], minlength=n),
            len(graph.body))
