"""Perception in the simulated closed loop: what the planner sees when it plans from the camera, as the
perception node gives it, not from the simulator's ground truth.

``SimObserver(env) -> Observation`` (normalised world units, like ``episode.observe_ground_truth``), one
instance per episode, stateful across its steps. Every call renders the scene camera as a real camera
would deliver it (``sim_frames.render_realistic``, ``level`` artefacts, the garment's ``look``, a skin
tone drawn from the seed) and runs the same perception core as perception_node:

* first call: the garment's colours learned from the frame when its look is not the shipped red
  (``calibrate``, the node's ``~/calibrate_garment``), the body captured (``capture_body``) from a frame of the
  body alone, as a camera sees it before the robot brings the garment in (``capture='before_garment'``; with
  ``'first_frame'`` from the first frame, where the held garment hides part of the body's outline and the
  cloud misses up to 4-6 cm of a head: results/perception/README.md); every
  observation carries the perceived surface's error (``body.clearance_margin_m``) as its ``extra_clearance``
  and the captured cloud's ``body.sample_gap`` as its ``sample_gap``, which the command guard and the MPC add
  to their clearance (a gripper may be nearer the true surface than the nearest perceived point);
* every call: the opening with the grippers known (the robot's poses: depth gate and anchors), and the band
  as the scene's ``extra_cameras`` beside the body see it (``extra_band_points``), if it has any. The points
  are labelled as the simulator labels its opening: the grasped points are the grasped columns'
  indices and the indices run counterclockwise about the scene's opening normal (fixed on the first
  frame). The planner does not depend on the labels; the evaluation's index-wise prediction error does;
* a frame perception refuses (``OpeningNotFound`` ...): the planner waits for the camera's next frame
  (the scene has not moved; the sensor's noise and dropout differ), for at most ``max_lost_frames`` frames;
  when none of them shows the opening either (a hand inside it, the band folded or hidden under the
  body), ``PerceptionLost`` says why perception stopped: the episode cannot go on blind. (Moving the last
  opening with the grippers instead was tried: where the cloth catches on the body the grippers go on
  and the opening does not, and the planner saw successes the ground truth did not confirm.)

``stats`` counts frames, refusals by reason, waits for another frame and the sources of the openings.
"""
from collections import Counter

import numpy as np

from garment_insertion_ros.control.interface import Observation, ObservationLost

from .appearance import SKIN_TONES
from .body import sample_gap
from .config import PerceptionConfig
from .errors import PerceptionError
from .geometry import transform_points
from .pipeline import PerceptionPipeline
from .sim_frames import render_realistic


class PerceptionLost(ObservationLost):
    """Perception has not found the opening (or the body) for too long: the reason, measured."""


class SimObserver:
    def __init__(self, config=None, level='realistic', look='red', calibrate=None, seed=0, max_lost_frames=5,
                 capture='before_garment'):
        if capture not in ('before_garment', 'first_frame'):
            raise ValueError(f"capture must be 'before_garment' or 'first_frame', got {capture!r}")
        self.capture = capture
        self.config = config or PerceptionConfig.from_yaml()
        self.level = level
        self.look = look
        self.calibrate = look != 'red' if calibrate is None else calibrate
        self.max_lost_frames = int(max_lost_frames)
        self.rng = np.random.default_rng([int(seed), 16])
        self.skin = SKIN_TONES[int(seed) % len(SKIN_TONES)]
        self.stats = {'frames': 0, 'refused': Counter(), 'waited_frames': 0, 'sources': Counter()}
        self.observations = 0
        self._world = None

    def __call__(self, env):
        if env.world is not self._world:         # a new episode: perception starts afresh
            self._start(env)
        self.observations += 1
        reasons = Counter()
        for attempt in range(self.max_lost_frames + 1):
            if attempt:
                self.stats['waited_frames'] += 1
            observation, refusal = self._observe(env)
            if observation is not None:
                return observation
            reasons[refusal[0]] += 1
            detail = refusal[1]
        raise PerceptionLost(f'perception found no opening in {self.max_lost_frames + 1} frames in a row ('
                             + ', '.join(f'{k} {v}' for k, v in reasons.most_common()) + f'; last: {detail})')

    def _observe(self, env):
        """(Observation, None) from one new camera frame, or (None, (reason, detail)) when refused."""
        frame = render_realistic(env, self.level, self.look, self.skin, self.rng)
        scale = env.scene.scale
        camera_T_world = np.linalg.inv(frame.world_T_camera)
        grippers = np.asarray(env.gripper_positions(), np.float64)
        grippers_camera = transform_points(grippers * scale, camera_T_world)
        self.stats['frames'] += 1
        if self.body is None:
            self._capture(env, frame, grippers_camera, camera_T_world, scale)
        anchors = None if self.anchor_indices is None else (self.anchor_indices, grippers_camera)
        try:
            extra = self._extra_band_points(env, camera_T_world, grippers * scale)
            result = self.pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors,
                                           grippers=grippers_camera, extra_band_points=extra)
        except PerceptionError as error:
            reason = getattr(error, 'reason', type(error).__name__)
            self.stats['refused'][reason] += 1
            return None, (reason, str(error))
        opening = transform_points(result.opening, frame.world_T_camera) / scale
        if not self._labelled:                  # the first opening: the simulator's direction round it
            self._labelled = True
            if _turn(opening, env.scene.grippers.opening_normal) < 0:
                order = (-np.arange(len(opening))) % len(opening)     # reversed, grasped indices kept
                opening = opening[order]
                self.pipeline.tracker.update(result.opening[order])
        self.stats['sources'][result.source] += 1
        return Observation(opening, self.body, grippers, extra_clearance=self.margin, sample_gap=self.gap), None

    def _extra_band_points(self, env, camera_T_world, grippers_m):
        """The band as the scene's ``extra_cameras`` see it now, in the scene camera's frame (metres); None
        without extra cameras. Each is rendered with the same artefacts and runs the same segmentation."""
        if not env.scene.extra_cameras:
            return None
        pooled = []
        for spec in env.scene.extra_cameras:
            frame = render_realistic(env, self.level, self.look, self.skin, self.rng, camera_spec=spec)
            own = transform_points(grippers_m, np.linalg.inv(frame.world_T_camera))
            points = self.pipeline.band_points(frame.rgb, frame.depth, frame.intrinsics, own)
            pooled.append(transform_points(points, camera_T_world @ frame.world_T_camera))
        return np.concatenate(pooled)

    def summary(self):
        """JSON-able stats of the episode's perception."""
        return {'frames': self.stats['frames'], 'refused': dict(self.stats['refused']),
                'waited_frames': self.stats['waited_frames'], 'sources': dict(self.stats['sources'])}

    def lost_result(self, lost):
        """The EpisodeResult of an episode that ended because perception was lost before its first observation
        (``PerceptionLost``: no body cloud, no opening in the first frames): a failure ``perception_lost``
        with its reason. Lost later, run_episode ends the episode itself, with its moves and clearances."""
        from garment_insertion_ros.control.episode import EpisodeResult
        return EpisodeResult(success=False, failure='perception_lost', steps=self.observations, detail=str(lost))

    def _start(self, env):
        self._world = env.world
        self.pipeline = PerceptionPipeline(self.config)
        self.body = None
        self.anchor_indices = np.asarray(env.gripper_indices, int)    # the robot knows what it holds
        self._labelled = False

    def _capture(self, env, frame, grippers_camera, camera_T_world, scale):
        try:
            if self.calibrate:
                self.pipeline.calibrate_garment(frame.rgb, frame.depth, frame.intrinsics, grippers_camera)
            side_frames = []
            if self.capture == 'before_garment':
                frame = render_realistic(env, self.level, self.look, self.skin, self.rng, before_garment=True)
                if self.config.body.carve_with_side_cameras:
                    side_frames = [self._side_frame(env, spec, camera_T_world) for spec in env.scene.extra_cameras]
            body = self.pipeline.capture_body(frame.rgb, frame.depth, frame.intrinsics, side_frames=side_frames)
        except PerceptionError as error:
            raise PerceptionLost(f'no body cloud from the first frame: {error}') from None
        self.body = transform_points(body, np.linalg.inv(camera_T_world)) / scale
        self.margin = float(self.config.body.clearance_margin_m) / scale
        self.gap = sample_gap(body) / scale

    def _side_frame(self, env, spec, camera_T_world):
        """(rgb, depth, intrinsics, camera_T_view) of an extra camera's frame of the body alone."""
        frame = render_realistic(env, self.level, self.look, self.skin, self.rng, before_garment=True,
                                 camera_spec=spec)
        return frame.rgb, frame.depth, frame.intrinsics, camera_T_world @ frame.world_T_camera


def _turn(points, normal):
    """Sign of the turn of a closed polyline about ``normal`` (> 0: counterclockwise)."""
    centre = points.mean(axis=0)
    return float(np.cross(points - centre, np.roll(points, -1, axis=0) - centre).sum(axis=0) @ np.asarray(normal, float))
