"""Closed-loop evaluation (Table I and Fig. 6 of the paper, in simulation).

Every (scenario, controller, trial) is one episode; trial i of a scenario is reset with the same seed for
every controller, so all controllers start from the same varied initial gripper pose. Episodes run in
worker processes (spawned, one torch thread each); each worker keeps one simulator per scene and one
predictor per checkpoint.
"""
import atexit
import json
import multiprocessing
import os
import sys
import time
import zlib
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import ObservationLost, Task


@dataclass(frozen=True)
class TrialSpec:
    scenario: str        # label in the tables
    scene: str           # scene name or YAML path for load_scene
    controller: str
    trial: int
    seed: int
    checkpoint: object   # path, None (shipped) or 'zero'
    config: dict
    record: bool
    label: str = ''      # the controller's name in the tables (default: ``controller``)
    motion: str = 'static'   # body motion profile (sim/body_motion.py); 'scene': the scene's own
    motion_speed: float = 0.0    # its speed (m/s or rad/s); 0: the profile's default
    observation: str = 'ground_truth'   # what the controller plans from: the simulator's state, or 'perception'
    execution: str = 'kinematic'        # how a move is made: EXECUTIONS


def trial_seed(base_seed, scenario, trial):
    """Same for every controller: depends on the base seed, the scenario and the trial index only."""
    entropy = [int(base_seed), zlib.crc32(scenario.encode()), int(trial)]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


# Table I order: the paper's four scenarios (other scenes, e.g. train_cylinder, are evaluated by name).
PAPER_SCENARIOS = ('gown_head', 'scarf_head', 'sleeve_hand', 'jacket_hand')


def resolve_scenarios(scenarios, scene_file=None, family=None):
    """[(label, scene name or path)] for ``all`` (the paper's four scenarios), a comma list, --scene, or a
    body family (sim/families.py: one scenario per garment, a new body drawn for every trial)."""
    if family:
        from garment_insertion_ros.sim.families import family_scenarios
        return family_scenarios(family)
    if scene_file:
        return [(os.path.splitext(os.path.basename(scene_file))[0], scene_file)]
    if scenarios in (None, '', 'all'):
        from garment_insertion_ros.sim.scene import available_scenes
        names = [name for name in PAPER_SCENARIOS if name in available_scenes()]
        if not names:
            raise FileNotFoundError(f'none of the scenario scenes {PAPER_SCENARIOS} found in config/scenes')
        return [(name, name) for name in names]
    return [(name.strip(), name.strip()) for name in scenarios.split(',') if name.strip()]


def task_from_scene(scene, label):
    """Task of a Scene (normalised units: the simulator's clouds have scale 1)."""
    from garment_insertion_ros.sim.garments import task_garment_fields
    task = scene.task
    return Task(axis_origin=task.axis_origin, axis_direction=task.axis_direction,
                target_depth=task.target_depth, name=label, scale=1.0, step_budget=int(task.step_budget),
                delta=float(getattr(task, 'delta', 0.0) or 0.0),
                gripper_distance_max=float(getattr(task, 'gripper_distance_max', 0.0) or 0.0),
                **task_garment_fields(scene))


# ---------------------------------------------------------------- worker side
_WORKER = {'envs': {}, 'predictors': {}}


def _init_worker():
    import torch
    torch.set_num_threads(1)


def _env_for(scene_ref, execution='kinematic'):
    from garment_insertion_ros.sim.families import REF_PREFIX
    key = (scene_ref, execution)
    if key not in _WORKER['envs']:
        from garment_insertion_ros.sim.families import load_scene_ref
        if scene_ref.startswith(REF_PREFIX):   # a new body every trial: keep one family world open at a time
            for old in [k for k in _WORKER['envs'] if k[0].startswith(REF_PREFIX)]:
                _WORKER['envs'].pop(old)[1].close()
        scene = load_scene_ref(scene_ref)
        _WORKER['envs'][key] = (scene, _new_env(scene, execution))
    return _WORKER['envs'][key]


# kinematic: the simulator's grippers go straight to each target, then the cloth settles (sim/env.py);
# arms: the fake robot's arms execute it as fake_robot_node does (IK, a joint trajectory within the joint and
# velocity limits, the cloth's strain checked every control period: robot/robot_env.py)
EXECUTIONS = ('kinematic', 'arms')


def _new_env(scene, execution):
    if execution == 'kinematic':
        from garment_insertion_ros.sim.env import InsertionEnv
        return InsertionEnv(scene)
    if execution == 'arms':
        from garment_insertion_ros.robot.robot_env import robot_env_for
        return robot_env_for(scene)
    raise ValueError(f'execution must be one of {EXECUTIONS}, got {execution!r}')


def _predictor_for(checkpoint):
    key = str(checkpoint)
    if key not in _WORKER['predictors']:
        from garment_insertion_ros.control.predictors import load_predictor
        _WORKER['predictors'][key] = load_predictor(checkpoint)
    return _WORKER['predictors'][key]


def run_trial(spec):
    """One episode -> a JSON-able result row (plus the trajectory when recorded)."""
    from garment_insertion_ros.control.episode import run_episode
    from garment_insertion_ros.sim.families import trial_scene_ref
    scene, env = _env_for(trial_scene_ref(spec.scene, spec.seed), spec.execution)
    task = task_from_scene(scene, spec.scenario)
    predictor = _predictor_for(spec.checkpoint) if uses_model(spec.controller) else None
    controller = make_controller(spec.controller, task, spec.config, predictor)
    from garment_insertion_ros.sim.body_motion import MotionSpec
    motion = scene.motion if spec.motion == 'scene' else MotionSpec(profile=spec.motion)
    env.set_motion(motion.with_overrides(speed=spec.motion_speed) if spec.motion_speed else motion)
    started = time.perf_counter()
    observe = observer_for(spec.observation, spec.seed, int(spec.config['evaluation']['max_lost_frames']))
    if spec.observation == 'perception' and spec.config['evaluation'].get('still_body_clearance', True):
        from garment_insertion_ros.control.still_body import StillBodyObserver
        observe = StillBodyObserver(observe, spec.config)
    try:
        result = run_episode(env, controller, task, spec.config, spec.seed, record=spec.record, observe=observe)
    except ObservationLost as lost:   # perception lost before the first observation (no body cloud): why
        result = observe.lost_result(lost)
    row = {'scenario': spec.scenario, 'controller': spec.label or spec.controller, 'trial': spec.trial, 'seed': spec.seed,
           'motion': env.motion_spec.profile, 'observation': spec.observation, 'execution': spec.execution,
           'success': result.success, 'failure': result.failure, 'steps': result.steps, 'moves': result.moves,
           'holds': result.holds, 'retreats': result.retreats, 'follows': result.follows,
           'motion_waits': result.motion_waits,
           'guard_rejections': result.guard_rejections,
           'min_clearance_m': float(result.min_clearance) * float(scene.scale),
           'robot_caused_clearance_violations': int(result.robot_caused_clearance_violations),
           'max_strain_while_body_moved': result.max_strain_while_body_moved,
           'strain_limit': float(scene.sim.strain_limit),
           'coverage': result.coverage, 'depth_quantile': result.depth_quantile,
           'median_decision_ms': float(np.median(result.decision_ms)) if result.decision_ms else 0.0,
           'decision_ms': [float(v) for v in result.decision_ms], 'detail': result.detail,
           'prediction_errors': [float(v) for v in result.prediction_errors],
           'wall_s': time.perf_counter() - started}
    if spec.observation == 'perception':
        row['perception'] = observe.summary()
        row['seen_and_true'] = result.seen_and_true   # [seen coverage, depth quantile, true coverage, depth]
    if spec.record and result.openings:       # (an episode perception lost has none)
        row['trajectory'] = {'openings': np.asarray(result.openings), 'grippers': np.asarray(result.grippers),
                             'body': env.body_points(), 'axis_direction': task.axis_direction}
    return row


OBSERVATIONS = ('ground_truth', 'perception')


def observer_for(observation, seed, max_lost_frames):
    """The ``observe`` callable of run_episode: the simulator's ground truth, or perception on realistic
    camera frames (perception/sim_observer.py, one per episode)."""
    if observation == 'ground_truth':
        from garment_insertion_ros.control.episode import observe_ground_truth
        return observe_ground_truth
    if observation == 'perception':
        from garment_insertion_ros.perception.sim_observer import SimObserver
        return SimObserver(seed=seed, max_lost_frames=max_lost_frames)
    raise ValueError(f'observation must be one of {OBSERVATIONS}, got {observation!r}')


def observation_label(label, observation):
    """A run's name in the tables: the controller, marked when it plans from perception."""
    return label if observation == 'ground_truth' else f'{label} [{observation}]'


# ---------------------------------------------------------------- driver side
def uses_model(controller):
    return controller.startswith('mpc')


def model_runs(controllers, checkpoints, names=None):
    """[(table label, controller, checkpoint)]: every model-based controller once per checkpoint (labelled
    by ``names``, default the checkpoints' file names, when there are several, e.g. ``mpc (argcn_onpolicy)``),
    the others once."""
    names = names or [checkpoint_name(c) for c in checkpoints]
    if len(set(names)) < len(names):
        raise ValueError(f'checkpoints to compare need distinct file names (they label the rows): {names}')
    runs = []
    for controller in controllers:
        if not uses_model(controller) or len(checkpoints) == 1:
            runs.append((controller, controller, checkpoints[0]))
        else:
            runs += [(f'{controller} ({name})', controller, c) for name, c in zip(names, checkpoints)]
    return runs


def checkpoint_name(checkpoint):
    if checkpoint in (None, 'zero'):
        return 'shipped' if checkpoint is None else 'zero'
    return os.path.splitext(os.path.basename(checkpoint))[0]


def build_specs(scenarios, controllers, trials, seed, checkpoint, config, record_trials=1, runs=None,
                motions=('static',), motion_speed=0.0, observations=('ground_truth',), execution='kinematic'):
    """One spec per (scenario, motion, run, observation, trial); ``runs`` as from ``model_runs`` (default: each
    controller with ``checkpoint``). Trial i of a scenario has the same seed in every run, under every motion
    and observation."""
    runs = runs or [(controller, controller, checkpoint) for controller in controllers]
    return [TrialSpec(label, scene_ref, controller, trial, trial_seed(seed, label, trial), run_checkpoint, config,
                      record=trial < record_trials, label=observation_label(run_label, observation), motion=motion,
                      motion_speed=motion_speed, observation=observation, execution=execution)
            for label, scene_ref in scenarios for motion in motions for run_label, controller, run_checkpoint in runs
            for observation in observations for trial in range(trials)]


def _progress(done, total, started, row, stream):
    elapsed = time.time() - started
    eta = elapsed / done * (total - done) if done else 0.0
    width = 24
    bar = '#' * int(width * done / total) + '.' * (width - int(width * done / total))
    outcome = f'success in {row["steps"]} steps' if row['success'] else f'{row["failure"]} after {row["steps"]} steps'
    print(f'[{bar}] {done}/{total} {elapsed:6.0f}s eta {eta:5.0f}s | {row["scenario"]} {row["controller"]} '
          f'trial {row["trial"]}: {outcome}', file=stream, flush=True)


def run_trials(specs, workers=1, stream=sys.stderr):
    """Run all trials (in parallel when workers > 1); rows in spec order."""
    rows, started = [None] * len(specs), time.time()
    if workers <= 1:
        _init_worker()
        for index, spec in enumerate(specs):
            rows[index] = run_trial(spec)
            _progress(index + 1, len(specs), started, rows[index], stream)
        return rows
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_init_worker) as pool:
        futures = {pool.submit(run_trial, spec): index for index, spec in enumerate(specs)}
        for done, future in enumerate(as_completed(futures), start=1):
            rows[futures[future]] = future.result()
            _progress(done, len(specs), started, rows[futures[future]], stream)
    return rows


def _median_of_lists(lists):
    values = [v for values in lists if values for v in values]
    return float(np.median(values)) if values else None


def summarise(rows):
    """One row per (scenario, controller): trials, successes, steps, time per decision, failure reasons."""
    groups = {}
    for row in rows:
        groups.setdefault((row['scenario'], row['controller'], row.get('motion', 'static')), []).append(row)
    table = []
    for (scenario, controller, motion), group in groups.items():
        decisions = np.concatenate([r['decision_ms'] for r in group if r['decision_ms']] or [np.zeros(0)])
        wins = [r for r in group if r['success']]
        clearances = [r['min_clearance_m'] for r in group if r.get('min_clearance_m') is not None]
        table.append({
            'scenario': scenario, 'controller': controller, 'motion': motion, 'trials': len(group),
            'observation': group[0].get('observation', 'ground_truth'),
            'execution': group[0].get('execution', 'kinematic'),
            'successes': len(wins),
            'min_clearance_m': float(min(clearances)) if clearances else None,
            'robot_caused_clearance_violations': int(sum(r.get('robot_caused_clearance_violations', 0)
                                                         for r in group)),
            'max_strain_while_body_moved': max((r['max_strain_while_body_moved'] for r in group
                                                if r.get('max_strain_while_body_moved') is not None), default=None),
            'strain_limit': group[0].get('strain_limit'),
            'mean_steps_success': float(np.mean([r['steps'] for r in wins])) if wins else None,
            'mean_steps': float(np.mean([r['steps'] for r in group])),
            'median_decision_ms': float(np.median(decisions)) if len(decisions) else None,
            'p95_decision_ms': float(np.percentile(decisions, 95)) if len(decisions) else None,
            'median_prediction_error': _median_of_lists([r.get('prediction_errors') for r in group]),
            'failures': dict(Counter(r['failure'] for r in group if not r['success'])),
        })
        if any('seen_and_true' in r for r in group):
            table[-1]['seen_against_true'] = seen_against_true(group)
    return table


def seen_against_true(rows):
    """How the success rule's readings from perception differ from the ground truth's over every decision of
    ``rows`` (seen minus true: coverage, and depth quantile in opening radii), and how many trials ended on a
    success perception saw and the ground truth did not confirm."""
    from garment_insertion_ros.control.episode import UNCONFIRMED_SUCCESS
    pairs = np.array([p for r in rows for p in r.get('seen_and_true', []) if None not in p], dtype=float)
    out = {'decisions': int(len(pairs)),
           'unconfirmed_successes': sum(1 for r in rows if not r['success']
                                        and r['detail'].startswith(UNCONFIRMED_SUCCESS))}
    for name, seen, true in (('coverage', 0, 2), ('depth_quantile', 1, 3)):
        error = pairs[:, seen] - pairs[:, true] if len(pairs) else np.zeros(0)
        out[f'{name}_median_error'] = float(np.median(error)) if len(error) else None
        out[f'{name}_median_abs_error'] = float(np.median(np.abs(error))) if len(error) else None
    return out


def _column(row):
    """A table column: the scenario, with its body motion when the body moves."""
    motion = row.get('motion', 'static')
    return row['scenario'] if motion == 'static' else f'{row["scenario"]} ({motion})'


def _strain_cell(row):
    strain = row.get('max_strain_while_body_moved')
    return '-' if strain is None else f'{strain:.3f} ({row.get("strain_limit") or 0:g})'


def markdown_table(summary, controllers, command=None, wall_s=None, model=None):
    scenarios = list(dict.fromkeys(_column(row) for row in summary))
    cell = {(_column(r), r['controller']): r for r in summary}
    lines = ['# Closed-loop insertion results (simulation)', '']
    if command:
        lines += [f'Command: `{command}`', '']
    if model:
        lines += [f'Dynamics model: {model}', '']
    if wall_s is not None:
        lines += [f'Wall time of the whole table: {wall_s:.0f} s', '']
    if any(r.get('execution', 'kinematic') == 'arms' for r in summary):
        lines += ["Moves executed by the fake robot's arms, as fake_robot_node executes them", '']
    lines += ['## Successes / trials', '', '| controller | ' + ' | '.join(scenarios) + ' | total |',
              '|---|' + '---|' * (len(scenarios) + 1)]
    for controller in controllers:
        parts = [cell.get((s, controller)) for s in scenarios]
        wins = sum(p['successes'] for p in parts if p)
        trials = sum(p['trials'] for p in parts if p)
        lines.append(f'| {controller} | ' + ' | '.join(f'{p["successes"]}/{p["trials"]}' if p else '-' for p in parts)
                     + f' | {wins}/{trials} |')
    lines += ['', '## Details', '',
              '| scenario | controller | successes | mean steps (successes) | mean steps (all) | '
              'decision ms (median / p95) | model error (median, R) | min clearance mm | robot-caused clearance '
              'violations | max strain while the body moved (limit) | failure reasons |',
              '|---|---|---|---|---|---|---|---|---|---|---|']
    fmt = lambda v, spec='.1f': '-' if v is None else format(v, spec)  # noqa: E731
    for r in summary:
        failures = ', '.join(f'{k} {v}' for k, v in sorted(r['failures'].items())) or '-'
        clearance = r.get('min_clearance_m')
        lines.append(f'| {_column(r)} | {r["controller"]} | {r["successes"]}/{r["trials"]} | '
                     f'{fmt(r["mean_steps_success"])} | {fmt(r["mean_steps"])} | '
                     f'{fmt(r["median_decision_ms"])} / {fmt(r["p95_decision_ms"])} | '
                     f'{fmt(r.get("median_prediction_error"), ".3f")} | '
                     f'{fmt(None if clearance is None else clearance * 1e3)} | '
                     f'{r.get("robot_caused_clearance_violations", "-")} | {_strain_cell(r)} | {failures} |')
    perceived = [r for r in summary if r.get('seen_against_true')]
    if perceived:
        lines += ['', '## What the success rule read from perception against the ground truth', '',
                  'Over every decision: the median of seen minus true, and of its size.', '',
                  '| scenario | controller | decisions | coverage (median / median size) | depth quantile, R '
                  '(median / median size) | successes the ground truth did not confirm |', '|---|---|---|---|---|---|']
        for r in perceived:
            seen = r['seen_against_true']
            lines.append(f'| {_column(r)} | {r["controller"]} | {seen["decisions"]} | '
                         f'{fmt(seen["coverage_median_error"], "+.3f")} / {fmt(seen["coverage_median_abs_error"], ".3f")} | '
                         f'{fmt(seen["depth_quantile_median_error"], "+.3f")} / '
                         f'{fmt(seen["depth_quantile_median_abs_error"], ".3f")} | {seen["unconfirmed_successes"]} |')
    return '\n'.join(lines) + '\n'


def write_outputs(rows, summary, controllers, out_dir, json_path=None, command=None, wall_s=None, model=None):
    """results.md, results.json (summary rows), trials.json (every trial) and one figure per scenario."""
    from garment_insertion_ros.control.figures import trajectory_figure
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, 'results.md'), 'w') as f:
        f.write(markdown_table(summary, controllers, command, wall_s, model))
    with open(json_path or os.path.join(out_dir, 'results.json'), 'w') as f:
        json.dump(summary, f, indent=2)
    with open(os.path.join(out_dir, 'trials.json'), 'w') as f:
        json.dump([{k: v for k, v in r.items() if k != 'trajectory'} for r in rows], f, indent=1)
    figures = []
    for scenario in dict.fromkeys(r['scenario'] for r in rows):
        recorded = [r for r in rows if r['scenario'] == scenario and 'trajectory' in r and r['trial'] == 0]
        if recorded:
            path = os.path.join(out_dir, f'{scenario}_trajectories.png')
            trajectory_figure(recorded, scenario, path)
            figures.append(path)
    return figures


def _snapshot(checkpoint):
    """A private copy of the checkpoint, so every worker loads the same weights even while training is
    still rewriting the file."""
    if checkpoint == 'zero':
        return checkpoint
    import shutil
    import tempfile
    from garment_insertion_ros.control.predictors import SHIPPED_CHECKPOINT
    folder = tempfile.mkdtemp(prefix='evaluate-control-')
    atexit.register(shutil.rmtree, folder, True)     # one copy per checkpoint per evaluation otherwise stays
    copy = os.path.join(folder, 'checkpoint.pt')
    shutil.copyfile(checkpoint or SHIPPED_CHECKPOINT, copy)
    return copy


def describe_model(checkpoint, shown_as=None):
    """Which dynamics model a table was made with: path, sha256 prefix and training epoch."""
    if checkpoint == 'zero':
        return 'zero-displacement ablation (the opening never moves)'
    import hashlib
    from garment_insertion_ros.control.predictors import SHIPPED_CHECKPOINT
    path = checkpoint or SHIPPED_CHECKPOINT
    shown = shown_as or SHIPPED_CHECKPOINT
    with open(path, 'rb') as f:
        digest = hashlib.sha256(f.read()).hexdigest()[:12]
    try:
        import torch
        payload = torch.load(path, map_location='cpu', weights_only=True)
        extra = (f', {payload.get("model")} epoch {payload.get("epoch")}, best validation loss '
                 f'{payload.get("best_validation", float("nan")):.4g}, {sum(d.get("tuples", 0) for d in payload.get("data", []))} '
                 'training tuples')
    except Exception as exc:  # noqa: BLE001 - the description is informative only
        extra = f' (metadata unreadable: {exc})'
    return f'{os.path.relpath(shown)} (sha256 {digest}{extra})'


def evaluate(scenarios, controllers, trials, seed, checkpoint=None, config=None, workers=1, out_dir=None,
             json_path=None, command=None, stream=sys.stderr, motions=('static',), motion_speed=0.0,
             observations=('ground_truth',), execution='kinematic'):
    """``checkpoint``: one (path, None for the shipped one, or 'zero') or a list of them; with several, the
    model-based controllers run once per checkpoint on the same trials, labelled by file name. ``execution``:
    how the moves are made (EXECUTIONS)."""
    config = config or load_control_config()
    checkpoints = list(checkpoint) if isinstance(checkpoint, (list, tuple)) else [checkpoint]
    snapshots = [_snapshot(c) for c in checkpoints]
    runs = model_runs(controllers, snapshots, names=[checkpoint_name(c) for c in checkpoints])
    models = [describe_model(snap, shown_as=c) for c, snap in zip(checkpoints, snapshots)]
    if len(models) > 1:
        models = [f'`{checkpoint_name(c)}`: {m}' for c, m in zip(checkpoints, models)]
    specs = build_specs(scenarios, controllers, trials, seed, snapshots[0], config, runs=runs, motions=motions,
                        motion_speed=motion_speed, observations=observations, execution=execution)
    started = time.time()
    rows = run_trials(specs, workers, stream)
    wall_s = time.time() - started
    summary = summarise(rows)
    if out_dir:
        write_outputs(rows, summary, [observation_label(label, observation) for label, _, _ in runs
                                      for observation in observations], out_dir, json_path, command, wall_s,
                      '; '.join(models))
    return rows, summary, wall_s

