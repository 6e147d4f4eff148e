"""The clearance mpc_node adds for a tracked body that counts as still, applied in the offline evaluation.

With body tracking (perception_node's default) the planner receives a tracked body cloud; while the tracker
sees no motion above its noise floor, the planner plans around the captured cloud with its clearance grown by
the most a point near the grippers can move unseen (``BodyStateEstimator.planning_cloud``). The offline
evaluation with perception in the loop has no tracker: ``StillBodyObserver`` wraps its observer and grows each
observation's clearance by the same rule while the simulated body is still (a moving body is planned from the
simulator's body state offline, and there the node adds nothing either).
"""
import dataclasses

import numpy as np

from garment_insertion_ros.control.context import move_reach
from garment_insertion_ros.control.episode import ground_truth_body_state
from garment_insertion_ros.control.motion import BodyStateEstimator


class StillBodyObserver:
    def __init__(self, observe, config, scale=1.0):
        """``observe(env) -> Observation`` as run_episode takes it; ``config`` the control config; ``scale``:
        metres per observation unit (1 for the simulator's normalised clouds)."""
        self.observe = observe
        self.motion, self.scale = config['motion'], scale
        self.reach = move_reach(config['guard'], scale)
        self.bodies = None

    def __getattr__(self, name):      # the wrapped observer's stats, summary() and lost_result()
        if 'observe' not in self.__dict__:
            raise AttributeError(name)
        return getattr(self.__dict__['observe'], name)

    def __call__(self, env):
        obs = self.observe(env)
        state = ground_truth_body_state(env)
        if state is not None and not state.still:
            return obs
        if self.bodies is None or not np.array_equal(self.bodies.captured, obs.body):   # a new capture
            self.bodies = BodyStateEstimator.from_config(self.motion, self.scale)
            self.bodies.update(obs.body, 0.0)
        _, extra = self.bodies.planning_cloud(obs.body, obs.grippers,
                                               self.reach + obs.extra_clearance + obs.sample_gap)
        return dataclasses.replace(obs, extra_clearance=obs.extra_clearance + extra)
