"""The planner's Task in the robot ``base`` frame, metres: given explicitly by parameters (a real robot,
where someone measured the body axis), or derived from a simulated scenario (its task in normalised
units placed in the base frame by the scene's SceneFrame, like the fake robot places it)."""
import numpy as np

from garment_insertion_ros.control.interface import Task

# ParamSpecs for an explicit task; an empty axis_origin means "take the task from the scenario".
TASK_PARAMETER_DOCS = {
    'axis_origin': 'body axis origin [x, y, z] (m, base frame) where depth is 0; empty: from the scenario',
    'axis_direction': 'unit direction of insertion [x, y, z] (base frame), e.g. [0, 0, -1] from above',
    'target_depth': 'depth (m) along the axis where the opening should end up (ears, wrist)',
    'scale': 'real opening radius (m): the unit of the model and of the control config lengths',
    'step_budget': 'commands allowed per episode (0: unlimited)',
    'garment_kind': 'garment held (gown, scarf, sleeve, jacket, stiff_ring, trouser): its permitted strain sets '
                    "the guard's gripper distance range and the MPC's stretch check; empty: the fixed range",
    'garment_permitted_strain': "relative stretch the garment may take (0: the garment kind's default)",
}


def explicit_task(name, axis_origin, axis_direction, target_depth, scale, step_budget, garment_kind='',
                  permitted_strain=0.0):
    if len(axis_origin) != 3 or len(axis_direction) != 3:
        raise ValueError(f'axis_origin and axis_direction need 3 values each, got {list(axis_origin)} and '
                         f'{list(axis_direction)}')
    if not target_depth > 0 or not scale > 0:
        raise ValueError(f'target_depth and scale must be > 0 m, got {target_depth} and {scale}')
    if permitted_strain and not garment_kind:
        raise ValueError('garment_permitted_strain needs a garment_kind')
    garment = {}
    if garment_kind:
        from garment_insertion_ros.sim.garments import garment_from_dict
        spec = garment_from_dict(dict({'kind': garment_kind},
                                      **({'permitted_strain': float(permitted_strain)} if permitted_strain else {})))
        # The opening's rest radius is the scale (the model's unit), so normalised it is 1.
        garment = dict(garment_kind=garment_kind, permitted_strain=spec.permitted_strain,
                       grasp_stretch=spec.grasp_stretch)
    return Task(axis_origin=np.asarray(axis_origin, float), axis_direction=np.asarray(axis_direction, float),
                target_depth=float(target_depth), name=name, scale=float(scale), step_budget=int(step_budget),
                **garment)


def scenario_task(name, scene_origin_in_base=None):
    """The base-frame Task of a simulated scenario (config/scenes/<name>.yaml), placed like the fake robot
    places it (the same ``scene_origin_in_base``; empty = the default placement)."""
    from garment_insertion_ros.robot.frames import scene_frame_for
    from garment_insertion_ros.sim.garments import task_garment_fields
    from garment_insertion_ros.sim.scene import load_scene
    scene = load_scene(name)
    frame = scene_frame_for(scene, scene_origin_in_base)
    task = scene.task
    return Task(axis_origin=frame.points_to_base(np.asarray(task.axis_origin, float)),
                axis_direction=np.asarray(task.axis_direction, float),
                target_depth=float(task.target_depth) * frame.scale, name=name, scale=frame.scale,
                step_budget=int(getattr(task, 'step_budget', 0) or 0),
                delta=float(getattr(task, 'delta', 0.0) or 0.0),   # normalised, like the control config's
                gripper_distance_max=float(getattr(task, 'gripper_distance_max', 0.0) or 0.0),
                **task_garment_fields(scene))


def task_from_parameters(params):
    """Explicit task parameters win; otherwise the scenario's."""
    if params['axis_origin']:
        return explicit_task(params['scenario'], params['axis_origin'], params['axis_direction'],
                             params['target_depth'], params['scale'], params['step_budget'],
                             params.get('garment_kind', ''), params.get('garment_permitted_strain', 0.0))
    return scenario_task(params['scenario'], params['scene_origin_in_base'])
