"""One trial of evaluate-control with perception in the loop (MPC), observation by observation: the perceived
opening against the simulator's (mean distance index-wise and to the nearest true point), its source, how far
it passes from each gripper, and the frame with both rings drawn (OUT/frameNNN_rings.png; refused frames as
OUT/frameNNN_REASON.png). DUMP=8,12 also writes those observations' frames as perception's test fixtures
(OUT/frameNNN.npz, as in test/data/sleeve_twisted/).

    .venv/bin/python results/perception/sleeve_twisted/episode_probe.py SCENARIO BASE_SEED TRIAL OUT [SECTION.NAME=VALUE ...]

SECTION.NAME=VALUE overrides a perception setting (config/perception.yaml), e.g. opening.max_grasp_gap_m=0 for the
perception without the band tour.
"""
import os
import sys

import cv2
import numpy as np

from garment_insertion_ros.control import evaluate
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.perception import sim_observer
from garment_insertion_ros.perception.band_tour import gaps_to_curve
from garment_insertion_ros.perception.geometry import Intrinsics, cropped, project, transform_points
from garment_insertion_ros.perception.sim_frames import render_realistic

scenario, base_seed, trial, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
frames = []
original_render = sim_observer.render_realistic


def recording_render(env, *args, **kwargs):
    frame = original_render(env, *args, **kwargs)
    if kwargs.get('camera_spec') is None and not kwargs.get('before_garment'):
        frames.append(frame)
    return frame


sim_observer.render_realistic = recording_render


def draw(frame, rings, name, scale):
    """The frame's colour, cropped to the rings, with each ring (world, normalised) drawn (BGR colour, index 0 big)."""
    image = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR).copy()
    camera_T_world = np.linalg.inv(frame.world_T_camera)
    every = []
    for ring, colour in rings:
        uv = project(transform_points(np.asarray(ring) * scale, camera_T_world), Intrinsics.from_any(frame.intrinsics))
        every.append(uv)
        for k, (u, v) in enumerate(uv):
            cv2.circle(image, (int(round(u)), int(round(v))), 3 if k else 5, colour, -1)
    uv = np.concatenate(every)
    lo, hi = np.maximum(uv.min(axis=0).astype(int) - 40, 0), uv.max(axis=0).astype(int) + 40
    crop = image[lo[1]:hi[1], lo[0]:hi[0]]
    cv2.imwrite(name, cv2.resize(crop, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST))


DUMP = [int(k) for k in os.environ.get('DUMP', '').split(',') if k]   # frames written as test fixtures


def dump(frame, env, anchor_indices, name):
    """The frame's window around the garment (colour, depth, intrinsics of the window), the grippers and the
    simulator's opening in its camera frame (metres), as perception's tests read them."""
    camera_T_world = np.linalg.inv(frame.world_T_camera)
    scale = env.scene.scale
    grippers = transform_points(np.asarray(env.gripper_positions()) * scale, camera_T_world)
    truth = transform_points(np.asarray(env.opening_points()) * scale, camera_T_world)
    rows, cols = np.nonzero(frame.segmentation == 1)
    top, left = max(rows.min() - 40, 0), max(cols.min() - 40, 0)
    bottom, right = rows.max() + 40, cols.max() + 40
    intrinsics = cropped(Intrinsics.from_any(frame.intrinsics), left, top, right - left, bottom - top)
    np.savez_compressed(name, rgb=frame.rgb[top:bottom, left:right], depth=frame.depth[top:bottom, left:right],
                        intrinsics=np.array([intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
                                             intrinsics.width, intrinsics.height], float),
                        anchor_indices=np.asarray(anchor_indices), grippers=grippers, truth=truth)
    print('wrote', name)


class Logged(sim_observer.SimObserver):
    def _observe(self, env):
        if self.stats['frames'] + 1 in DUMP:
            self._dump_next = True
        sources = dict(self.stats['sources'])
        observation, refusal = super()._observe(env)
        source = [k for k, v in self.stats['sources'].items() if v != sources.get(k, 0)]
        truth = np.asarray(env.opening_points(), float)
        if getattr(self, '_dump_next', False):
            self._dump_next = False
            dump(frames[-1], env, self.anchor_indices, f'{out}/frame{self.stats["frames"]:03d}.npz')
        if observation is None:
            frame = render_realistic(env, self.level, self.look, self.skin, np.random.default_rng(0))
            name = f'{out}/frame{self.stats["frames"]:03d}_{refusal[0]}.png'
            cv2.imwrite(name, cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
            print(f'frame {self.stats["frames"]:3d} refused {refusal[1]} -> {name}')
            return observation, refusal
        seen = observation.opening
        draw(frames[-1], [(truth, (0, 255, 0)), (seen, (255, 0, 0)),
                          (np.asarray(env.gripper_positions()), (0, 255, 255))],
             f'{out}/frame{self.stats["frames"]:03d}_rings.png', env.scene.scale)
        index_wise = np.linalg.norm(seen - truth, axis=1).mean()
        nearest = np.linalg.norm(seen[:, None] - truth[None], axis=2).min(axis=1).mean()
        gaps = gaps_to_curve(seen, observation.grippers) * env.scene.scale * 1e3
        print(f'frame {self.stats["frames"]:3d} {source} index-wise {index_wise:.3f} R  nearest {nearest:.3f} R  '
              f'gripper gaps {np.round(gaps, 1).tolist()} mm')
        return observation, refusal


evaluate.observer_for.__globals__['SimObserver'] = Logged
sim_observer.SimObserver = Logged
config = load_control_config()
if len(sys.argv) > 5:      # perception overrides, e.g. opening.max_grasp_gap_m=0
    from garment_insertion_ros.perception.config import PerceptionConfig
    overrides = {}
    for item in sys.argv[5:]:
        key, value = item.split('=')
        section, name = key.split('.')
        overrides.setdefault(section, {})[name] = float(value)
    _original_init = Logged.__init__

    def _init(self, *args, **kwargs):
        _original_init(self, *args, **kwargs)
        self.config = PerceptionConfig.from_yaml(overrides=overrides)
    Logged.__init__ = _init
seed = evaluate.trial_seed(base_seed, scenario, trial)
spec = evaluate.TrialSpec(scenario, scenario, 'mpc', trial, seed, None, config, False, observation='perception')
row = evaluate.run_trial(spec)
print(row['success'], row['failure'], row['detail'], 'moves', row['moves'])
print('prediction errors', np.round(row['prediction_errors'], 2).tolist())
