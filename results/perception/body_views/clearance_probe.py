"""The captured scarf-head cloud against the simulator's body, with and without the side cameras carving it: per band of
height, how much nearer the perceived cloud (less its clearance margin) puts a point 15, 25 and 35 mm off the true
surface than it is (results/perception/README.md, 2026-12-25, "the body carved by the cameras beside it"):
PYTHONPATH=. .venv/bin/python results/perception/body_views/clearance_probe.py"""
import numpy as np, open3d as o3d
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.sim import bodies
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.geometry import transform_points
from garment_insertion_ros.perception.pipeline import PerceptionPipeline
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.perception.body import clearance_margin
def nearest(reference, query):
    a = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(query)); b = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(reference))
    return np.asarray(a.compute_point_cloud_distance(b))
ref = evaluate.resolve_scenarios('scarf_head')[0]
env = evaluate._env_for(ref[1] if isinstance(ref, tuple) else ref)[1]
config = PerceptionConfig.from_yaml(overrides={'body': {'carve_with_side_cameras': True}})
env.reset(seed=0); scale = env.scene.scale
rng = np.random.default_rng(0)
frame = render_realistic(env, 'realistic', rng=rng, before_garment=True)
cTw = np.linalg.inv(frame.world_T_camera)
truth = bodies.surface_points(env.scene.body, 40000, seed=0) * scale
sides = []
for spec in env.scene.extra_cameras:
    side = render_realistic(env, 'realistic', rng=rng, before_garment=True, camera_spec=spec)
    sides.append((side.rgb, side.depth, side.intrinsics, cTw @ side.world_T_camera))
print('truth z range', truth[:,2].min(), truth[:,2].max(), 'xy extent', np.abs(truth[:,:2]).max(axis=0))
# query points: outward from true surface points by 25 mm
normals_src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(truth)); normals_src.estimate_normals()
centre = truth.mean(axis=0)
n = np.asarray(normals_src.normals); n *= np.sign(np.einsum('ij,ij->i', n, truth - centre))[:, None]
for name, sf in (('scene', []), ('carved', sides)):
    body = PerceptionPipeline(config).capture_body(frame.rgb, frame.depth, frame.intrinsics, side_frames=sf)
    world = transform_points(body, frame.world_T_camera)
    m = clearance_margin(body, config.body)
    print(name, 'margin', round(m*1000,1), 'z range', world[:,2].min().round(3), world[:,2].max().round(3))
    for off in (0.015, 0.025, 0.035):
        q = truth + off * n
        dtrue = nearest(truth, q); dperc = nearest(world, q)
        for lo, hi in ((-0.3, -0.1), (-0.1, -0.05), (-0.05, 0.0), (0.0, 0.05), (0.05, 0.2)):
            zrel = truth[:, 2] - centre[2]
            sel = (zrel >= lo) & (zrel < hi)
            if sel.sum() < 10: continue
            diff = (dperc[sel] - m - dtrue[sel]) * 1000
            print(f'  off {off*1000:.0f} z[{lo},{hi}) n={sel.sum()} perceived-margin-true: p10 {np.percentile(diff,10):.1f} median {np.median(diff):.1f} p99 {np.percentile(diff,99):.1f} max {diff.max():.1f}')
