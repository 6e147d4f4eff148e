"""The scarf with perception in the loop (results/perception/README.md, "why the scarf catches"): the
offline evaluation's perception observer with one part of the observation swapped or edited.

    .venv/bin/python results/perception/scarf_probe/probe.py MODE scarf_head TRIALS [SEED]

MODE: perceived (as shipped); margin_MM (the body cloud's clearance_margin_m MM mm); reversed (the opening's points labelled the other way round); still_bound (with the still body's clearance of mpc_node's planner); true_body (perceived opening, the simulator's body, no margin); true_body_margin
(the same with the perceived body's margin); no_margin (as shipped without the body's margin); nb_N (the body cloud
with N points: a denser cloud has a smaller margin); true_opening (the
simulator's opening, the perceived body and margin); gt_resampled (the simulator's ring resampled by arc length
between the grasped points, as perception orders its points); gt_noise_MM, gt_bias_MM (shallower), gt_shrink_MM
(the simulator's ring with noise, a depth offset or shrunk); oracle_fix (perceived points more than 10 mm from
the true ring moved onto its nearest point); oracle_index_MM (perceived points more than MM from the resampled
true ring at the same index replaced by it); visible_fraction_F (opening.min_visible_hole_fraction F); pin,
pin_K (the grasped points put at the grippers, the correction spread over K neighbours); perceived_log,
index_log (the perceived opening's errors, printed).
Added for the section "the scarf's last phase seen from above": erode_MM (the MPC's cross-section for C_cov
without its samples within MM of its outline), erodeboth_MM / erodesuccess_MM (also / only the planner's
success slice), ringw_W (the coverage weight W on ring_points frames), fuse_A (ring_points frames blended
with the last opening moved with the grippers, weight A on the new frame); with 'steplog' in the mode every
decision is printed (perceived against true coverage and depth quantile, the simulator's strain, the
opening's source and errors, the MPC's stretch check), with 'support' the share of the ring centre line's
sectors that hold garment pixels, with 'viz' frames 8-22 are written to /tmp/pr/ with the rings drawn.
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
np = numpy
mode, scenario, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])
base_seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0     # --seed of evaluate-control


INSTANCES = []


class Hybrid(SimObserver):
    def __call__(self, env):
        if self not in INSTANCES:
            INSTANCES.append(self)
        before = dict(self.stats['sources'])
        obs = super().__call__(env)
        after = dict(self.stats['sources'])
        SRC[:] = [k for k in after if after[k] != before.get(k, 0)]
        if 'steplog' in mode:
            from garment_insertion_ros.perception.ordering import resample_between_anchors
            truth = env.opening_points()
            res = resample_between_anchors(truth, len(truth), env.gripper_indices, obs.grippers)
            e = numpy.linalg.norm(numpy.asarray(obs.opening) - res, axis=1) * env.scene.scale * 1000
            dn = numpy.linalg.norm(numpy.asarray(obs.opening)[:, None] - truth[None], axis=2).min(1) * env.scene.scale * 1000
            ERR[:] = [numpy.median(e), e.max(), int(e.argmax()), numpy.median(dn), dn.max(), int(dn.argmax())]
        if 'viz' in mode and len(FRAMES) and self.observations in (8, 14, 16, 18, 20, 22):
            import cv2
            from garment_insertion_ros.perception.geometry import transform_points, project
            f = FRAMES[-1]
            img = cv2.cvtColor(numpy.ascontiguousarray(f.rgb), cv2.COLOR_RGB2BGR)
            img = cv2.resize(img, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
            cTw = numpy.linalg.inv(f.world_T_camera)
            sc = env.scene.scale
            rows = numpy.asarray(env.world.node_positions()).reshape(env.world.ring.rows, env.world.ring.columns, 3)
            for pts, col in ((rows[0], (255, 255, 0)), (rows[-1], (255, 0, 255)), (env.opening_points(), (0, 255, 0)), (numpy.asarray(obs.opening), (255, 255, 255))):
                cp = transform_points(pts * sc, cTw); fx, fy, cx, cy = f.intrinsics[:4]; uv = numpy.stack([fx * cp[:, 0] / cp[:, 2] + cx, fy * cp[:, 1] / cp[:, 2] + cy], 1) * 3
                for i, (u, v) in enumerate(uv):
                    cv2.circle(img, (int(u), int(v)), 3, col, -1)
                    if col == (255, 255, 255) and i % 4 == 0:
                        cv2.putText(img, str(i), (int(u) + 4, int(v)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, col, 1)
            cv2.imwrite(f'/tmp/pr/viz_{self.observations}.png', img)
        ENV.append(env)
        del ENV[:-1]
        if mode.startswith('fuse_'):
            alpha = float(mode.split('_')[1])
            opening = numpy.asarray(obs.opening, float)
            grippers = numpy.asarray(obs.grippers, float)
            prev = FUSED.get(id(env.world))
            if prev is not None and SRC == ['ring_points']:
                f_prev, g_prev = prev
                n = len(opening)
                idx = numpy.asarray(env.gripper_indices, int)
                k = numpy.arange(n)
                d0 = numpy.minimum((k - idx[0]) % n, (idx[0] - k) % n)
                d1 = numpy.minimum((k - idx[1]) % n, (idx[1] - k) % n)
                w0 = d1 / numpy.maximum(d0 + d1, 1e-9)
                disp = w0[:, None] * (grippers[0] - g_prev[0]) + (1 - w0)[:, None] * (grippers[1] - g_prev[1])
                prior = f_prev + disp
                opening = alpha * opening + (1 - alpha) * prior
            FUSED[id(env.world)] = (opening, grippers)
            obs = Observation(opening, obs.body, obs.grippers, extra_clearance=obs.extra_clearance)
        if mode == 'true_body':
            return Observation(obs.opening, env.body_points(), obs.grippers)
        if mode == 'true_body_margin':
            return Observation(obs.opening, env.body_points(), obs.grippers, extra_clearance=obs.extra_clearance)
        if mode == 'still_bound':   # as mpc_node plans a still tracked body: the captured cloud, clearance grown
            import yaml              # by the most a point moves under the tracker's still thresholds
            from garment_insertion_ros.control.motion import BodyStateEstimator
            motion = yaml.safe_load(open('config/control.yaml'))['motion']
            bodies = BodyStateEstimator(still_shift=motion['still_shift'], still_angle_deg=motion['still_angle_deg'])
            bodies.update(obs.body, 0.0)
            return Observation(obs.opening, obs.body, obs.grippers,
                               extra_clearance=obs.extra_clearance + bodies.still_bound)
        if mode == 'reversed':   # the same points labelled clockwise about the opening normal (grasped indices kept)
            order = (-numpy.arange(len(obs.opening))) % len(obs.opening)
            return Observation(numpy.asarray(obs.opening)[order], obs.body, obs.grippers, extra_clearance=obs.extra_clearance)
        if mode == 'no_margin':
            return Observation(obs.opening, obs.body, obs.grippers)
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
    if mode.startswith('margin_'):   # body.clearance_margin_m MM (mm) instead of perception.yaml's
        import dataclasses
        from garment_insertion_ros.perception.config import PerceptionConfig
        config = PerceptionConfig.from_yaml()
        margin = float(mode.split('_')[1]) / 1000
        config = dataclasses.replace(config, body=dataclasses.replace(config.body, clearance_margin_m=margin))
        return Hybrid(config=config, seed=seed, max_lost_frames=max_lost_frames)
    if mode.startswith('nb_'):    # the body cloud with N points instead of perception.yaml's N_b
        import dataclasses
        from garment_insertion_ros.perception.config import PerceptionConfig
        config = PerceptionConfig.from_yaml()
        config = dataclasses.replace(config, body=dataclasses.replace(config.body, num_points=int(mode.split('_')[1])))
        return Hybrid(config=config, seed=seed, max_lost_frames=max_lost_frames)
    return Hybrid(seed=seed, max_lost_frames=max_lost_frames)


if mode.startswith('erode'):   # the MPC's cross-section for C_cov without the samples within MM of its outline
    import numpy as np
    from garment_insertion_ros.control import context as _ctx
    from garment_insertion_ros.control.cross_section import CrossSection, outline_samples
    _orig = _ctx.body_cross_section
    _mm = float(mode.split('_')[-1])
    _scale = {'scarf_head': 0.085, 'sleeve_hand': 0.075, 'gown_head': 0.13, 'jacket_hand': 0.12}[scenario]
    def _eroded(*a, **k):
        cs = _orig(*a, **k)
        d = np.sqrt(((cs.samples[:, None] - cs.outline[None]) ** 2).sum(-1)).min(1)
        keep = d >= _mm / 1000 / _scale
        s = cs.samples[keep]
        return CrossSection(frame=cs.frame, samples=s, centroid=s.mean(0), cell_area=cs.cell_area, outline=outline_samples(s, np.sqrt(cs.cell_area)))
    _ctx.body_cross_section = _eroded
if mode.startswith('erodeboth') or mode.startswith('erodesuccess'):   # also the planner's success slice
    from garment_insertion_ros.control import episode as _ep
    _init = _ep.EpisodeRules.__init__
    def _init2(self, task, config, body, perceived=False):
        _init(self, task, config, body, perceived)
        if perceived:
            cs = self.rule.cross_section
            d = np.sqrt(((cs.samples[:, None] - cs.outline[None]) ** 2).sum(-1)).min(1)
            s = cs.samples[d >= _mm / 1000 / _scale]
            self.rule.cross_section = CrossSection(frame=cs.frame, samples=s, centroid=s.mean(0), cell_area=cs.cell_area, outline=outline_samples(s, np.sqrt(cs.cell_area)))
    _ep.EpisodeRules.__init__ = _init2
if mode.startswith('erodesuccess'):
    _ctx.body_cross_section = _orig
ENV = []
SUPPORT = []
if 'support' in mode:
    from garment_insertion_ros.perception import opening as _op
    _rcl = _op.ring_centre_line
    def _rcl2(depth, garment, intrinsics, config, trust=_op.DepthTrust()):
        c = _rcl(depth, garment, intrinsics, config, trust)
        SUPPORT.append(len(c) / (4 * config.num_points))
        return c
    _op.ring_centre_line = _rcl2
FUSED = {}
FRAMES = []
if 'viz' in mode:
    from garment_insertion_ros.perception import sim_observer as _so
    _rr = _so.render_realistic
    def _rr2(*a, **k):
        f = _rr(*a, **k)
        FRAMES.append(f); del FRAMES[:-1]
        return f
    _so.render_realistic = _rr2
SRC = []
ERR = []
if 'steplog' in mode:
    from garment_insertion_ros.control import episode as _ep2
    from garment_insertion_ros.control.success import SuccessRule as _SR
    _ns = _ep2.EpisodeRules.next_step
    def _ns2(self, obs, state=None, now_s=0.0):
        step = _ns(self, obs, state, now_s)
        env = ENV[-1]
        tr = _SR(self.task, env.body_points(), self.success_section).assess(env.opening_points())
        pa = self.assess(obs.opening, state)
        w = getattr(env, 'world', None)
        strain = float(w.max_strain()) if w is not None else float('nan')
        print(f'STEP {self.decisions:3d} {step.kind:7s} perc cov {pa.coverage:.2f} dq {pa.depth_quantile:.2f} | true cov {tr.coverage:.2f} dq {tr.depth_quantile:.2f} succ {int(tr.success)} strain {strain:.2f} | sup {SUPPORT[-1] if SUPPORT else -1:.2f} {SRC} idx-err med {ERR[0]:.0f} max {ERR[1]:.0f}@{ERR[2]} near-err med {ERR[3]:.0f} max {ERR[4]:.0f}@{ERR[5]}', flush=True)
        return step
    _ep2.EpisodeRules.next_step = _ns2
from garment_insertion_ros.control import mpc as _mpc
_act = _mpc.MPCController.act
def _act2(self, obs):
    w0 = self.weight
    if mode.startswith('ringw') and SRC == ['ring_points']:
        self.weight = float(mode.split('_')[1])
    d = _act(self, obs)
    self.weight = w0
    i = d.info
    if 'steplog' in mode:
        print(f"   MPC obs_strain {i.get('observed_strain', float('nan')):.2f} pred_strain {i.get('predicted_strain', float('nan')):.2f} overstretched {i.get('n_overstretched')}/{i.get('n_safe')} cost {i.get('cost', float('nan')):.2f} shape {i.get('shape_cost', float('nan')):.2f}", flush=True)
    return d
_mpc.MPCController.act = _act2
original = evaluate.observer_for
evaluate.observer_for = lambda observation, seed, max_lost_frames: (
    make_observer(seed, max_lost_frames) if observation == 'perception'
    else original(observation, seed, max_lost_frames))
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, base_seed, observations=('perception',),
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
