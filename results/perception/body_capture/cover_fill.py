"""cover.py with the body mask completed under the occluders (hull: the visible body's convex hull; grow_N:
grown N px into the occluders)."""
import sys
import cv2
import numpy as np
from garment_insertion_ros.perception import segmentation, body as body_mod
mode = sys.argv[3]
orig = segmentation.body_mask
def body_mask(depth, depth_range, exclude=None, **kw):
    mask = orig(depth, depth_range, exclude=exclude, **kw)
    if exclude is None or not mask.any():
        return mask
    if mode == 'hull':
        pts = cv2.findNonZero(mask.astype(np.uint8))
        hull = np.zeros(mask.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(pts), 1)
        return mask | (hull.astype(bool) & exclude)
    if mode.startswith('grow'):
        n = int(mode.split('_')[1])
        grown = cv2.dilate(mask.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * n + 1, 2 * n + 1))).astype(bool)
        return mask | (grown & exclude)
    return mask
body_mod.body_mask = body_mask
sys.argv = sys.argv[:3]
exec(open('results/perception/body_capture/cover.py').read())
