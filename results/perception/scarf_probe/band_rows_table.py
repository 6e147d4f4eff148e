"""Per column of the scarf's cloth grid: how many of the points the ring centre line is made of lie on each of
its four rows, and the perceived opening's error at that index (from band_rows.py's pickle)."""
import pickle, numpy as np
R = pickle.load(open('/tmp/scarf_band_rows.pkl','rb'))
rows_by_col = np.zeros((32, 4)); counts = np.zeros(32)
for r in R:
    grid = r['grid'].reshape(4, 32, 3)
    flat = grid.reshape(-1, 3)
    d = np.linalg.norm(r['visible'][:, None] - flat[None], axis=2)
    idx = d.argmin(1); row, col = idx // 32, idx % 32
    near = d.min(1) < 0.015
    for rr, cc in zip(row[near], col[near]):
        rows_by_col[cc, rr] += 1
    counts += 1
print('grasp idx', set(tuple(r['gi']) for r in R), 'records', len(R))
print('col: visible points per frame by row (0..3), row order along band')
for c in range(32):
    print(c, np.round(rows_by_col[c] / len(R), 1))
# row geometry: mean depth (camera z) per row
g = np.array([r['grid'].reshape(4,32,3) for r in R])
print('mean camera z per row (m)', np.round(g[..., 2].mean((0, 2)), 4))
from garment_insertion_ros.perception.ordering import resample_between_anchors
E = []
for r in R:
    truth = r['grid'].reshape(4,32,3).mean(0)
    res = resample_between_anchors(truth, 32, r['gi'], r['grippers'])
    E.append(np.linalg.norm(r['perceived'] - res, axis=1) * 1000)
E = np.array(E)
print('median same-index error per column (mm)')
print(np.round(np.median(E, 0), 0))
print('frames:', len(R), 'median frame mean err', np.median(E.mean(1)))
# gap analysis: angular coverage of visible points around the ring's centre
