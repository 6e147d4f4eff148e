"""Body cloud error with the scene camera turned about its target by 0-60 degrees: the captured cloud extruded
along the camera's z (as shipped) against along the task axis (results/perception/README.md).

    .venv/bin/python results/perception/camera_tilt/body_tilt.py gown_head 0,1,0
"""
import dataclasses, sys
import numpy as np
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene
from garment_insertion_ros.perception import body as body_mod
from garment_insertion_ros.perception.pipeline import PerceptionPipeline
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.perception.accuracy import dense_body_surface, nearest_points
from garment_insertion_ros.perception.geometry import transform_points

DIRECTION = [np.array([0, 0, 1.0])]
orig = body_mod.extend_along_camera_axis
def extend(points, extent, spacing):
    if extent <= 0: return points.copy()
    layers = max(1, int(np.ceil(extent / spacing)) + 1)
    shifts = np.linspace(0, extent, layers)
    return (points[None] + shifts[:, None, None] * DIRECTION[0]).reshape(-1, 3)
body_mod.extend_along_camera_axis = extend

def rotate_about(target, position, axis, deg):
    v = np.asarray(position, float) - target
    a = np.deg2rad(deg); axis = np.asarray(axis, float) / np.linalg.norm(axis)
    rot = (np.cos(a) * np.eye(3) + np.sin(a) * np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
           + (1 - np.cos(a)) * np.outer(axis, axis))
    return target + rot @ v

scenario, tilt_axis = sys.argv[1], [float(x) for x in sys.argv[2].split(',')]
for tilt in (0, 30, 45, 60):
    for mode in ('camera', 'axis'):
        scene = load_scene(scenario)
        target = np.asarray(scene.camera.target, float)
        pos = rotate_about(target, scene.camera.position, tilt_axis, tilt)
        scene = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, position=tuple(pos)))
        env = InsertionEnv(scene); env.reset(0)
        frame = render_realistic(env, 'realistic', 'red', rng=np.random.default_rng(0))
        camera_T_world = np.linalg.inv(frame.world_T_camera)
        axis_cam = camera_T_world[:3, :3] @ np.asarray(scene.task.axis_direction, float)
        DIRECTION[0] = np.array([0, 0, 1.0]) if mode == 'camera' else axis_cam / np.linalg.norm(axis_cam)
        pipe = PerceptionPipeline(PerceptionConfig.from_yaml())
        body = pipe.capture_body(frame.rgb, frame.depth, frame.intrinsics)
        truth = dense_body_surface(scene.body, 40000) * scene.scale
        truth_cam = transform_points(truth, camera_T_world)
        _, err = nearest_points(body, truth_cam)
        world = transform_points(body, frame.world_T_camera) / scene.scale
        # the cloud's band at the target level, perceived vs true
        d_p = (world - np.asarray(scene.task.axis_origin)) @ np.asarray(scene.task.axis_direction)
        d_t = (truth / scene.scale - np.asarray(scene.task.axis_origin)) @ np.asarray(scene.task.axis_direction)
        band_p = world[np.abs(d_p - scene.task.target_depth) < 0.1]
        band_t = truth[np.abs(d_t - scene.task.target_depth) < 0.1] / scene.scale
        off = (band_p.mean(0) - band_t.mean(0)) * scene.scale * 1e3 if len(band_p) else [np.nan] * 3
        print(f'{scenario} tilt {tilt:2d} {mode:6s}: mean {1e3*err.mean():5.1f} p90 {1e3*np.percentile(err,90):5.1f} mm; '
              f'target-level band {len(band_p):3d} pts, centre offset {np.round(off,1)} mm', flush=True)
        env.close()
