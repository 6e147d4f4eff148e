"""How much of the true body (from its top to the target depth) the captured body cloud misses, from the first
frame of an episode (the garment held above the body, as every trial starts): each true surface point's distance
to the nearest cloud point, against the clearance margin perception reports (results/perception/README.md,
"the body captured behind the garment").

    .venv/bin/python results/perception/body_capture/cover.py scarf_head,gown_head,sleeve_hand,jacket_hand 3
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene
from garment_insertion_ros.perception.accuracy import dense_body_surface, nearest_points
from garment_insertion_ros.perception.sim_observer import SimObserver

for scenario in sys.argv[1].split(','):
    scene = load_scene(scenario)
    task = evaluate.task_from_scene(scene, scenario)
    env = InsertionEnv(scene)
    truth = dense_body_surface(scene.body, 20000)
    depth = (truth - task.axis_origin) @ task.axis_direction
    band = truth[(depth >= -0.05) & (depth <= task.target_depth)]
    for seed in range(int(sys.argv[2])):
        env.reset(seed)
        obs = SimObserver(seed=seed)(env)
        _, gap = nearest_points(band, obs.body)
        sc = scene.scale * 1e3
        lim = obs.extra_clearance
        print(f'{scenario} seed {seed}: true surface to the captured cloud p50 {np.median(gap)*sc:.1f} p95 {np.percentile(gap,95)*sc:.1f} '
              f'max {gap.max()*sc:.1f} mm; margin {lim*sc:.1f} mm; beyond the margin {np.mean(gap > lim)*100:.1f} % '
              f'(beyond margin + 10 mm {np.mean(gap > lim + 0.01/scene.scale)*100:.1f} %)', flush=True)
    env.close()
