"""The scarf with perception in the loop, the perceived ring's points spaced by polar arc length (angle about
its centroid x mean radius of the two ends; "max": the larger of that and the chord) instead of chord length,
so that a chord across a hidden stretch gets the points an arc would (results/perception/README.md):

    .venv/bin/python results/perception/scarf_probe/polar_spacing.py scarf_head TRIALS [polar|max]
"""
import sys
import numpy as np
from garment_insertion_ros.perception import ordering
from garment_insertion_ros.control import evaluate

scenario, trials = sys.argv[1], int(sys.argv[2])
mode = sys.argv[3] if len(sys.argv) > 3 else 'polar'
orig = ordering._closed_arc_lengths

def polar_arc(polyline):
    p = np.asarray(polyline, float)
    centre = p.mean(0)
    rel = p - centre
    _, _, vt = np.linalg.svd(rel, full_matrices=False)
    e1, e2 = vt[0], vt[1]
    x, y = rel @ e1, rel @ e2
    theta = np.arctan2(y, x); r = np.hypot(x, y)
    nxt = np.roll(np.arange(len(p)), -1)
    dtheta = np.abs(np.angle(np.exp(1j * (theta[nxt] - theta))))
    polar = dtheta * (r + r[nxt]) / 2
    chord = np.linalg.norm(p[nxt] - p, axis=1)
    seg = np.maximum(chord, polar) if mode == 'max' else polar
    return np.concatenate([[0.0], np.cumsum(seg)])

ordering._closed_arc_lengths = polar_arc
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, 0, observations=('perception',), json_path=None)
