"""The garment in the task: scene section and defaults per kind, the guard's gripper distance range that
follows from it, the predicted stretch of candidate openings and the MPC's stretch check."""
import numpy as np
import pytest
import yaml

from control_fixtures import RingPredictor, cylinder_cloud, head_task, ring, ring_through
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.context import guard_config_for, task_safety_limits
from garment_insertion_ros.control.costs import grasped_indices, half_stretch
from garment_insertion_ros.control.evaluate import task_from_scene
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import Observation, Task
from garment_insertion_ros.control.task_parameters import explicit_task, scenario_task
from garment_insertion_ros.sim.garments import GARMENT_KINDS, garment_from_dict
from garment_insertion_ros.sim.scene import load_scene, resolve_scene_path

BODY = cylinder_cloud(radius=0.5)


def garment_task(permitted_strain, rest_radius=1.0, **kwargs):
    base = head_task(target_depth=1.5)
    return Task(axis_origin=base.axis_origin, axis_direction=base.axis_direction, target_depth=1.5, name='fake',
                step_budget=40, garment_kind='gown' if permitted_strain else '', rest_radius=rest_radius,
                permitted_strain=permitted_strain, **kwargs)


def test_garment_section_takes_the_kind_defaults_and_rejects_unknown_keys():
    gown = garment_from_dict({'kind': 'gown'})
    assert gown.permitted_strain == GARMENT_KINDS['gown']['permitted_strain'] == 0.2
    assert gown.normalised_rest_radius(0.13) == 1.0
    own = garment_from_dict({'kind': 'gown', 'permitted_strain': 0.4, 'rest_radius': 0.26})
    assert own.permitted_strain == own.grasp_stretch == 0.4 and own.normalised_rest_radius(0.13) == pytest.approx(2.0)
    scarf = garment_from_dict({'kind': 'scarf'})      # a knit takes 0.9 but is held at most 50 % wider
    assert (scarf.permitted_strain, scarf.grasp_stretch) == (0.9, 0.5)
    assert garment_from_dict({'kind': 'scarf', 'permitted_strain': 0.3}).grasp_stretch == 0.3
    assert garment_from_dict(None).permitted_strain == 0.0
    with pytest.raises(ValueError, match='unknown keys'):
        garment_from_dict({'kind': 'gown', 'stretch': 1})
    with pytest.raises(ValueError, match='unknown garment kind'):
        garment_from_dict({'kind': 'tuxedo'})
    with pytest.raises(ValueError, match='needs a kind'):
        garment_from_dict({'permitted_strain': 0.2})


def test_guard_distance_range_follows_from_the_garment():
    guard = load_control_config()['guard']
    # rest diameter 2: at most 2 (1 + strain), at least garment_distance_min x 2
    for strain in (0.15, 0.2, 0.5):
        config = guard_config_for(guard, garment_task(strain))
        assert config['gripper_distance_max'] == pytest.approx(2.0 * (1 + strain))
        assert config['gripper_distance_min'] == pytest.approx(2.0 * guard['garment_distance_min'])
    wide = guard_config_for(guard, garment_task(0.2, rest_radius=1.5))
    assert wide['gripper_distance_max'] == pytest.approx(3.0 * 1.2)
    # no garment: the config's fixed range; an explicit task limit wins over the garment's
    assert guard_config_for(guard, garment_task(0.0))['gripper_distance_max'] == guard['gripper_distance_max']
    explicit = guard_config_for(guard, garment_task(0.2, gripper_distance_max=2.1))
    assert explicit['gripper_distance_max'] == 2.1
    knit = guard_config_for(guard, garment_task(0.9, grasp_stretch=0.5))
    assert knit['gripper_distance_max'] == pytest.approx(3.0)
    limits = task_safety_limits(guard, Task([0, 0, 0], [0, 0, -1], 0.1, scale=0.13, permitted_strain=0.15),
                                np.zeros((1, 3)))
    assert limits.gripper_distance_max == pytest.approx(2.3 * 0.13)


def test_paper_scenes_name_their_garment_and_keep_their_tuned_ranges():
    guard = load_control_config()['guard']
    expected = {'gown_head': ('gown', 2.4), 'scarf_head': ('scarf', 3.0), 'sleeve_hand': ('sleeve', 2.5),
                'jacket_hand': ('jacket', 2.3)}
    for name, (kind, distance) in expected.items():
        task = task_from_scene(load_scene(name), name)
        assert task.garment_kind == kind
        assert guard_config_for(guard, task)['gripper_distance_max'] == pytest.approx(distance)


def test_planner_task_carries_the_garment_from_the_scene_and_from_parameters(tmp_path):
    values = yaml.safe_load(open(resolve_scene_path('gown_head')))
    values['garment'] = {'kind': 'gown', 'permitted_strain': 0.12}
    path = tmp_path / 'gown_tight.yaml'
    path.write_text(yaml.safe_dump(values))
    base_task, sim_task = scenario_task(str(path)), task_from_scene(load_scene(str(path)), 'gown_tight')
    assert base_task.permitted_strain == sim_task.permitted_strain == 0.12
    assert base_task.rest_radius == sim_task.rest_radius == 1.0
    task = explicit_task('robot', [0.5, 0, 1], [0, 0, -1], 0.1, 0.12, 30, garment_kind='jacket')
    assert task.permitted_strain == task.grasp_stretch == GARMENT_KINDS['jacket']['permitted_strain']
    scarf = explicit_task('robot', [0.5, 0, 1], [0, 0, -1], 0.1, 0.085, 30, garment_kind='scarf')
    assert (scarf.permitted_strain, scarf.grasp_stretch) == (0.9, 0.5)
    assert explicit_task('robot', [0.5, 0, 1], [0, 0, -1], 0.1, 0.12, 30).permitted_strain == 0.0
    with pytest.raises(ValueError, match='garment_kind'):
        explicit_task('robot', [0.5, 0, 1], [0, 0, -1], 0.1, 0.12, 30, permitted_strain=0.2)


def test_half_stretch_of_rest_stretched_and_batched_openings():
    rest = ring((0.0, 0.0, 0.0))
    grasped = grasped_indices(rest, rest[[0, 16]])
    assert list(grasped) == [0, 16]
    assert half_stretch(rest, grasped)[0] == pytest.approx(0.0, abs=1e-12)
    # a circle 10 % larger is stretched 0.1 on both halves; metres scale out with the task's scale
    assert half_stretch(ring((0, 0, 0), radius=1.1), grasped)[0] == pytest.approx(0.1)
    assert half_stretch(0.13 * ring((0, 0, 0), radius=1.1), grasped, scale=0.13)[0] == pytest.approx(0.1)
    # one half pulled out: the opening's stretch is the more stretched half's
    pulled = rest.copy()
    pulled[1:16, 1] *= 1.6
    one_sided = half_stretch(pulled, grasped)[0]
    assert one_sided > 0.1
    assert half_stretch(pulled[::-1], grasped_indices(pulled[::-1], pulled[[0, 16]]))[0] == pytest.approx(one_sided)
    batch = np.stack([rest, ring((0, 0, 0), radius=1.1), pulled])
    np.testing.assert_allclose(half_stretch(batch, grasped), [half_stretch(o, grasped)[0] for o in batch])


def stretch_config(fraction=0.7, optimiser='random'):
    return load_control_config(overrides={'mpc': {'n_candidates': 256, 'stretch_reject_fraction': fraction,
                                                  'optimiser': optimiser, 'margin_weight': 0.0}})


def wide_start(distance):
    grippers = np.array([[-distance / 2, 0.2, 0.8], [distance / 2, 0.2, 0.8]])
    return Observation(ring_through(grippers[None])[0], BODY, grippers)


@pytest.mark.parametrize('optimiser', ['random', 'cem'])
def test_mpc_drops_candidates_predicted_past_the_permitted_strain(optimiser):
    """In the fake world the opening is the circle through the grippers, so pulling them apart stretches
    it. With the check no pick is predicted past the limit; without it the picks go past it."""
    config = stretch_config(optimiser=optimiser)
    task = garment_task(0.2)
    controller = make_controller('mpc', task, config, RingPredictor())
    limit = config['mpc']['stretch_reject_fraction'] * 0.2 / config['mpc']['strain_gain']
    assert controller.stretch_limit == pytest.approx(limit)
    unchecked = make_controller('mpc', garment_task(0.2), stretch_config(fraction=0.0), RingPredictor())
    assert unchecked.stretch_limit is None
    spreads, unchecked_spreads = [], []
    for seed in range(6):
        for ctrl, out in ((controller, spreads), (unchecked, unchecked_spreads)):
            ctrl.reset(seed)
            obs = wide_start(2.0)
            for _ in range(4):
                decision = ctrl.act(obs)
                obs = Observation(ring_through(decision.targets[None])[0], BODY, decision.targets)
                out.append(np.linalg.norm(decision.targets[0] - decision.targets[1]))
                if ctrl is controller:
                    assert decision.info['predicted_strain'] <= 0.7 * 0.2 + 1e-9
    assert max(spreads) <= 2.0 * (1 + limit) + 1e-9
    assert max(unchecked_spreads) > 2.0 * (1 + limit)


def test_mpc_eases_the_pull_when_every_candidate_is_past_the_limit():
    config = stretch_config(fraction=0.1)    # half stretch limit 0.1 x 0.5 / 2: grippers at most 2.05 apart
    controller = make_controller('mpc', garment_task(0.5), config, RingPredictor())
    controller.reset(0)
    obs = wide_start(2.95)      # no 0.3 step of each gripper brings them closer than 2.35
    decision = controller.act(obs)
    assert decision.targets is not None and decision.info['n_overstretched'] == decision.info['n_safe'] > 0
    assert np.linalg.norm(decision.targets[0] - decision.targets[1]) < 2.55


def test_stretch_check_needs_a_gain():
    config = load_control_config(overrides={'mpc': {'strain_gain': 0.0}})
    with pytest.raises(ValueError, match='strain_gain'):
        make_controller('mpc', garment_task(0.2), config, RingPredictor())
