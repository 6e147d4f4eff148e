"""Why perception refuses the sleeve's first frames on some trials (seed 7000 trials 4, 6, 8 of Table I):
reset the trial's world, render its first frames as the evaluation does and save colour, mask and refusal."""
import sys

import cv2
import numpy as np

from garment_insertion_ros.perception.errors import PerceptionError
from garment_insertion_ros.perception.sim_observer import SimObserver
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene

scenario, out = sys.argv[1], sys.argv[2]
seeds = [int(s) for s in sys.argv[3:]]
env = InsertionEnv(load_scene(scenario))
for seed in seeds:
    env.reset(seed)
    observer = SimObserver(seed=seed)
    observer._start(env)
    for attempt in range(3):
        frame = render_realistic(env, observer.level, observer.look, observer.skin, observer.rng)
        camera_T_world = np.linalg.inv(frame.world_T_camera)
        grippers = np.asarray(env.gripper_positions(), np.float64) * env.scene.scale
        from garment_insertion_ros.perception.geometry import transform_points
        grippers_camera = transform_points(grippers, camera_T_world)
        if observer.body is None:
            observer._capture(env, frame, grippers_camera, camera_T_world, env.scene.scale)
        cv2.imwrite(f'{out}/{seed}_{attempt}_rgb.png', cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        try:
            result = observer.pipeline.process(frame.rgb, frame.depth, frame.intrinsics,
                                               anchors=(observer.anchor_indices, grippers_camera),
                                               grippers=grippers_camera)
            print(seed, attempt, 'ok', result.source)
        except PerceptionError as error:
            print(seed, attempt, 'refused', getattr(error, 'reason', ''), error)
