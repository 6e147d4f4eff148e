"""The captured body cloud against the simulator's body surface, with and without the scene's extra cameras
carving it (results/perception/README.md, "the body carved by the cameras beside it"):
PYTHONPATH=. .venv/bin/python results/perception/body_views/capture_error.py [SCENARIO] [SEEDS]"""
import sys
import numpy as np
import open3d as o3d
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.sim import bodies
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.geometry import transform_points
from garment_insertion_ros.perception.pipeline import PerceptionPipeline
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.perception.body import clearance_margin



def nearest(reference, query):
    a = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(query))
    b = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(reference))
    return np.asarray(a.compute_point_cloud_distance(b))


scenario = sys.argv[1] if len(sys.argv) > 1 else 'scarf_head'
seeds = range(int(sys.argv[2]) if len(sys.argv) > 2 else 3)
ref = evaluate.resolve_scenarios(scenario)[0]
env = evaluate._env_for(ref[1] if isinstance(ref, tuple) else ref)[1]
config = PerceptionConfig.from_yaml(overrides={'body': {'carve_with_side_cameras': True}})
for seed in seeds:
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    scale = env.scene.scale
    frame = render_realistic(env, 'realistic', rng=rng, before_garment=True)
    camera_T_world = np.linalg.inv(frame.world_T_camera)
    truth = bodies.surface_points(env.scene.body, 20000, seed=0) * scale    # the still body at rest
    sides = []
    for spec in env.scene.extra_cameras:
        side = render_realistic(env, 'realistic', rng=rng, before_garment=True, camera_spec=spec)
        sides.append((side.rgb, side.depth, side.intrinsics, camera_T_world @ side.world_T_camera))
    for name, side_frames in (('scene camera', []), ('carved by extra cameras', sides)):
        body = PerceptionPipeline(config).capture_body(frame.rgb, frame.depth, frame.intrinsics, side_frames=side_frames)
        world = transform_points(body, frame.world_T_camera)
        line = f'{scenario} seed {seed} {name}: {len(body)} points, margin {clearance_margin(body, config.body) * 1000:.1f} mm'
        if truth is not None:
            d = nearest(truth, world) * 1000
            back = nearest(world, truth) * 1000
            line += (f'; cloud -> surface mean {d.mean():.1f} p90 {np.percentile(d, 90):.1f} max {d.max():.1f} mm;'
                     f' surface -> cloud p90 {np.percentile(back, 90):.1f} max {back.max():.1f} mm')
        print(line, flush=True)
