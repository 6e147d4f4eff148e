"""Where the captured body cloud misses the true body (cover.py): per depth band along the task axis, the true
surface points farther than the margin + 10 mm from the cloud, by azimuth, and the largest radius of the true
and the perceived body; seed 0. ``away``: captured after the garment was carried out of view (cover.py).

    .venv/bin/python results/perception/body_capture/where.py gown_head [away]
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.perception.accuracy import dense_body_surface, nearest_points
from garment_insertion_ros.perception.body import clearance_margin
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.geometry import transform_points
from garment_insertion_ros.perception.pipeline import PerceptionPipeline
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene

scenario, away = sys.argv[1], len(sys.argv) > 2 and sys.argv[2] == 'away'
scene = load_scene(scenario)
task = evaluate.task_from_scene(scene, scenario)
env = InsertionEnv(scene)
truth = dense_body_surface(scene.body, 20000)
depth = (truth - task.axis_origin) @ task.axis_direction
keep = (depth >= -0.05) & (depth <= task.target_depth)
band, band_depth = truth[keep], depth[keep]
env.reset(0)
for _ in range(10 if away else 0):
    env.move_grippers(env.gripper_positions() + [0, 1.0, 0.3])
frame = render_realistic(env, 'realistic', 'red', rng=np.random.default_rng(0))
pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
cloud = pipeline.capture_body(frame.rgb, frame.depth, frame.intrinsics)
body = transform_points(cloud, frame.world_T_camera) / scene.scale
margin = clearance_margin(cloud, pipeline.config.body) / scene.scale
_, gap = nearest_points(band, body)
missed = gap > margin + 0.01 / scene.scale
azimuth = np.degrees(np.arctan2(band[:, 1], band[:, 0]))
print('grippers', np.round(env.gripper_positions(), 2).tolist())
for low in np.arange(0, task.target_depth, 0.25):
    rows = (band_depth >= low) & (band_depth < low + 0.25)
    hist = np.histogram(azimuth[missed & rows], bins=8, range=(-180, 180))[0]
    print(f'depth {low:.2f}-{low + 0.25:.2f}: {rows.sum():5d} points, missed {(missed & rows).sum():4d}, by azimuth '
          f'(-180..180, 45 deg bins) {hist.tolist()}, max gap {gap[rows].max() * scene.scale * 1e3:.0f} mm')
body_depth = (body - task.axis_origin) @ task.axis_direction
for low in np.arange(0, task.target_depth + 0.5, 0.25):
    true_rows, cloud_rows = (band_depth >= low) & (band_depth < low + 0.25), (body_depth >= low) & (body_depth < low + 0.25)
    true_radius = np.linalg.norm(band[true_rows][:, :2], axis=1).max() if true_rows.any() else np.nan
    cloud_radius = np.linalg.norm(body[cloud_rows][:, :2], axis=1).max() if cloud_rows.any() else np.nan
    print(f'  depth {low:.2f}: true radius max {true_radius:.2f}, perceived max {cloud_radius:.2f} ({cloud_rows.sum()} points)')
