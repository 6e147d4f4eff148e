"""How much of the true body (from its top to the target depth) the captured body cloud misses: each true surface
point's distance to the nearest cloud point, against the clearance margin perception reports with the cloud
(results/perception/README.md, "the body captured behind the garment"). The body is captured from an episode's
first frame, the garment held above the body as every trial starts, or (``away``) after the grippers carried the
garment out of the camera's view (10 moves of one radius sideways and 0.3 up): what a capture before the
garment is brought in sees.

    .venv/bin/python results/perception/body_capture/cover.py scarf_head,gown_head,sleeve_hand,jacket_hand 3 [away]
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

away = len(sys.argv) > 3 and sys.argv[3] == 'away'
for scenario in sys.argv[1].split(','):
    scene = load_scene(scenario)
    task = evaluate.task_from_scene(scene, scenario)
    env = InsertionEnv(scene)
    truth = dense_body_surface(scene.body, 20000)
    depth = (truth - task.axis_origin) @ task.axis_direction
    band = truth[(depth >= -0.05) & (depth <= task.target_depth)]
    for seed in range(int(sys.argv[2])):
        env.reset(seed)
        for _ in range(10 if away else 0):
            env.move_grippers(env.gripper_positions() + [0, 1.0, 0.3])
        frame = render_realistic(env, 'realistic', 'red', rng=np.random.default_rng(seed))
        pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
        cloud = pipeline.capture_body(frame.rgb, frame.depth, frame.intrinsics)
        body = transform_points(cloud, frame.world_T_camera) / scene.scale
        margin = clearance_margin(cloud, pipeline.config.body) / scene.scale
        _, gap = nearest_points(band, body)
        mm = scene.scale * 1e3
        print(f'{scenario} seed {seed}{" (garment away)" if away else ""}: true surface to the captured cloud p50 '
              f'{np.median(gap) * mm:.1f} p95 {np.percentile(gap, 95) * mm:.1f} max {gap.max() * mm:.1f} mm; margin '
              f'{margin * mm:.1f} mm; beyond the margin {np.mean(gap > margin) * 100:.1f} %, beyond the margin + 10 mm '
              f'{np.mean(gap > margin + 0.01 / scene.scale) * 100:.1f} %', flush=True)
    env.close()
