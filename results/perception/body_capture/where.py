"""Where the captured cloud misses the true body (cover.py), by depth along the task axis and azimuth.

    .venv/bin/python results/perception/body_capture/where.py gown_head
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene
from garment_insertion_ros.perception.accuracy import dense_body_surface, nearest_points
from garment_insertion_ros.perception.sim_observer import SimObserver
scenario = sys.argv[1]
scene = load_scene(scenario); task = evaluate.task_from_scene(scene, scenario)
env = InsertionEnv(scene)
truth = dense_body_surface(scene.body, 20000)
depth = (truth - task.axis_origin) @ task.axis_direction
keep = (depth >= -0.05) & (depth <= task.target_depth)
band, bd = truth[keep], depth[keep]
env.reset(0)
obs = SimObserver(seed=0)(env)
_, gap = nearest_points(band, obs.body)
miss = gap > obs.extra_clearance + 0.01 / scene.scale
az = np.degrees(np.arctan2(band[:, 1], band[:, 0]))
print('grippers', np.round(obs.grippers, 2).tolist())
for lo in np.arange(0, task.target_depth, 0.25):
    sel = (bd >= lo) & (bd < lo + 0.25)
    m = miss & sel
    hist = np.histogram(az[m], bins=8, range=(-180, 180))[0]
    print(f'depth {lo:.2f}-{lo+0.25:.2f}: {sel.sum():5d} pts, missed {m.sum():4d}, by azimuth (-180..180, 45 deg bins) {hist.tolist()}, max gap {gap[sel].max()*scene.scale*1e3:.0f} mm')
# perceived cloud radius vs true radius per depth
pd = (obs.body - task.axis_origin) @ task.axis_direction
for lo in np.arange(0, task.target_depth + 0.5, 0.25):
    s1 = (bd >= lo) & (bd < lo + 0.25); s2 = (pd >= lo) & (pd < lo + 0.25)
    r1 = np.linalg.norm(band[s1][:, :2], axis=1) if s1.any() else np.array([np.nan])
    r2 = np.linalg.norm(obs.body[s2][:, :2], axis=1) if s2.any() else np.array([np.nan])
    print(f'  depth {lo:.2f}: true radius max {r1.max():.2f}, perceived max {r2.max():.2f} ({s2.sum()} pts)')
