"""The scarf with perception in the loop (results/perception/README.md, "why the scarf catches"): the
offline evaluation's perception observer with one part of the observation swapped or edited.

    .venv/bin/python results/perception/scarf_probe/probe.py MODE scarf_head TRIALS

MODE: perceived (as shipped); true_body (perceived opening, the simulator's body, no margin); true_opening (the
simulator's opening, the perceived body and margin); gt_resampled (the simulator's ring resampled by arc length
between the grasped points, as perception orders its points); gt_noise_MM, gt_bias_MM (shallower), gt_shrink_MM
(the simulator's ring with noise, a depth offset or shrunk); oracle_fix (perceived points more than 10 mm from
the true ring moved onto its nearest point); oracle_index_MM (perceived points more than MM from the resampled
true ring at the same index replaced by it); visible_fraction_F (opening.min_visible_hole_fraction F); pin,
pin_K (the grasped points put at the grippers, the correction spread over K neighbours); perceived_log,
index_log (the perceived opening's errors, printed).
"""
import sys
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.control.interface import Observation
from garment_insertion_ros.perception.sim_observer import SimObserver

FIXED = []
LOG = []
ILOG = []
GDIST = []
GRIP = []
import numpy
RNG = numpy.random.default_rng(0)
mode, scenario, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])


INSTANCES = []


class Hybrid(SimObserver):
    def __call__(self, env):
        if self not in INSTANCES:
            INSTANCES.append(self)
        obs = super().__call__(env)
        if mode == 'true_body':
            return Observation(obs.opening, env.body_points(), obs.grippers)
        if mode == 'true_opening':
            return Observation(env.opening_points(), obs.body, obs.grippers, extra_clearance=obs.extra_clearance)
        if mode.startswith('gt_noise'):   # the true ring + independent noise per point and frame (mm in the name)
            import numpy as np
            sigma = float(mode.split('_')[-1]) / 1000 / env.scene.scale
            truth = env.opening_points()
            return Observation(truth + RNG.normal(0, sigma, truth.shape), env.body_points(), obs.grippers)
        if mode.startswith('gt_bias'):   # the true ring moved up along the task axis by mm
            import numpy as np
            shift = float(mode.split('_')[-1]) / 1000 / env.scene.scale
            truth = env.opening_points()
            return Observation(truth + shift * np.array([0, 0, 1.0]), env.body_points(), obs.grippers)
        if mode == 'perceived_log':
            import numpy as np
            truth, opening, sc = env.opening_points(), np.asarray(obs.opening), env.scene.scale * 1000
            d = np.linalg.norm(opening[:, None] - truth[None], axis=2)
            same = np.linalg.norm(opening - truth, axis=1)
            c_err = (opening.mean(0) - truth.mean(0)) * sc
            r_p = np.linalg.norm((opening - opening.mean(0))[:, :2], axis=1).mean() * sc
            r_t = np.linalg.norm((truth - truth.mean(0))[:, :2], axis=1).mean() * sc
            LOG.append((d.min(1).mean() * sc, same.mean() * sc, *c_err, r_p - r_t))
            return obs
        if mode.startswith('gt_shrink'):   # the true ring shrunk about its centre in the horizontal plane by mm
            import numpy as np
            shrink = float(mode.split('_')[-1]) / 1000 / env.scene.scale
            truth = env.opening_points()
            centre = truth.mean(0)
            offset = truth - centre
            radial = np.linalg.norm(offset[:, :2], axis=1, keepdims=True)
            scale = np.maximum(radial - shrink, 0) / np.maximum(radial, 1e-9)
            shrunk = truth.copy(); shrunk[:, :2] = centre[:2] + offset[:, :2] * scale
            return Observation(shrunk, env.body_points(), obs.grippers)
        if mode.startswith('oracle_index'):   # points farther than mm from the true ring at the same index (both
            import numpy as np              # parametrised by arc length between the grasps) replaced by it
            from garment_insertion_ros.perception.ordering import resample_between_anchors
            limit = float(mode.split('_')[-1]) / 1000 / env.scene.scale
            truth = env.opening_points()
            resampled = resample_between_anchors(truth, len(truth), env.gripper_indices, obs.grippers)
            opening = np.array(obs.opening)
            bad = np.linalg.norm(opening - resampled, axis=1) > limit
            opening[bad] = resampled[bad]
            FIXED.append(int(bad.sum()))
            return Observation(opening, obs.body, obs.grippers, extra_clearance=obs.extra_clearance)
        if mode == 'index_log':
            import numpy as np
            from garment_insertion_ros.perception.ordering import resample_between_anchors
            truth = env.opening_points()
            resampled = resample_between_anchors(truth, len(truth), env.gripper_indices, obs.grippers)
            err = (np.asarray(obs.opening) - resampled) * env.scene.scale * 1000
            centre = resampled.mean(0)
            radial = (resampled - centre)[:, :2]; radial /= np.linalg.norm(radial, axis=1, keepdims=True)
            ILOG.append((np.linalg.norm(err, axis=1), (err[:, :2] * radial).sum(1), err[:, 2], resampled[:, 0] - centre[0], resampled[:, 1] - centre[1]))
            GRIP.append(tuple(env.gripper_indices))
            g = np.asarray(obs.grippers); gi = list(env.gripper_indices)
            GDIST.append(((truth[gi] - g) * env.scene.scale * 1000, (np.asarray(obs.opening)[gi] - g) * env.scene.scale * 1000))
            return obs
        if mode.startswith('pin'):   # the grasped points at the grippers; their correction spread to neighbours
            import numpy as np
            spread = int(mode.split('_')[-1]) if '_' in mode else 0
            opening = np.array(obs.opening); n = len(opening)
            correction = np.zeros_like(opening); weight = np.zeros(n)
            for index, gripper in zip(env.gripper_indices, obs.grippers):
                delta = gripper - opening[index]
                for k in range(-spread, spread + 1):
                    w = 1.0 - abs(k) / (spread + 1)
                    j = (index + k) % n
                    if w > weight[j]:
                        weight[j] = w; correction[j] = w * delta
            return Observation(opening + correction, obs.body, obs.grippers, extra_clearance=obs.extra_clearance)
        if mode == 'gt_resampled':   # the true ring, parametrised as perception does (arc length between grasps)
            from garment_insertion_ros.perception.ordering import resample_between_anchors
            truth = env.opening_points()
            resampled = resample_between_anchors(truth, len(truth), env.gripper_indices, obs.grippers)
            return Observation(resampled, env.body_points(), obs.grippers)
        if mode == 'oracle_fix':   # perceived points more than 10 mm off the true ring moved onto it
            import numpy as np
            truth = env.opening_points()
            opening = np.array(obs.opening)
            d = np.linalg.norm(opening[:, None] - truth[None], axis=2)
            bad = d.min(axis=1) > 0.010 / env.scene.scale
            opening[bad] = truth[d.argmin(axis=1)[bad]]
            FIXED.append(int(bad.sum()))
            return Observation(opening, obs.body, obs.grippers, extra_clearance=obs.extra_clearance)
        return obs


def make_observer(seed, max_lost_frames):
    if mode.startswith('visible_fraction'):
        import dataclasses
        from garment_insertion_ros.perception.config import PerceptionConfig
        config = PerceptionConfig.from_yaml()
        fraction = float(mode.split('_')[-1])
        config = dataclasses.replace(config, opening=dataclasses.replace(config.opening, min_visible_hole_fraction=fraction))
        return Hybrid(config=config, seed=seed, max_lost_frames=max_lost_frames)
    return Hybrid(seed=seed, max_lost_frames=max_lost_frames)


original = evaluate.observer_for
evaluate.observer_for = lambda observation, seed, max_lost_frames: (
    make_observer(seed, max_lost_frames) if observation == 'perception'
    else original(observation, seed, max_lost_frames))
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, 0, observations=('perception',),
                  json_path=None)
if FIXED:
    import numpy as np
    print('fixed points per observation: mean', np.mean(FIXED), 'max', max(FIXED), 'observations with any', sum(f > 0 for f in FIXED), 'of', len(FIXED))
if LOG:
    import numpy as np
    a = np.array(LOG)
    print('per observation (mm): nearest-point error, same-index error, centroid dx dy dz, mean radius diff')
    print('median', np.round(np.median(a, 0), 2)); print('p10', np.round(np.percentile(a, 10, 0), 2)); print('p90', np.round(np.percentile(a, 90, 0), 2))
    print('frame-to-frame change of centroid error (mm, std)', np.round(np.std(np.diff(a[:, 2:5], axis=0), 0), 2))
if ILOG:
    import numpy as np
    a = np.array(ILOG)   # (obs, 5, N)
    print('grasped indices', set(GRIP))
    print('index  |err| mm   radial mm (+ out)   z mm (+ shallower)   x y (units, ring frame)')
    for i in range(a.shape[2]):
        print(f'{i:3d} {np.median(a[:, 0, i]):7.1f} {np.median(a[:, 1, i]):9.1f} {np.median(a[:, 2, i]):9.1f}   {np.median(a[:, 3, i]):6.2f} {np.median(a[:, 4, i]):6.2f}')
if GDIST:
    t = np.array([d[0] for d in GDIST]); q = np.array([d[1] for d in GDIST])
    print('true grasped node - gripper (mm, median per gripper xyz):', np.round(np.median(t, 0), 1).tolist())
    print('perceived grasped point - gripper (mm):', np.round(np.median(q, 0), 1).tolist())
for inst in INSTANCES:
    print('perception summary', inst.summary())
