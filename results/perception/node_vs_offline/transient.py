"""Offline evaluation with the cloth's strain checked at every simulator step of a move (as the fake robot
checks it every control period), not only after settling: transient.py OBSERVATION SCENARIO TRIALS [SEED] [check]
check: flag a move whose transient strain passes the limit (else only record it)."""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.sim import world as W

obs_kind, scenario, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
check = 'check' in sys.argv[5:]
PEAKS = []

def move_grippers(self, targets, settle=True):
    start = self.gripper_positions()
    targets = np.asarray(targets, float)
    distance = float(np.max(np.linalg.norm(targets - start, axis=1)))
    move_steps = max(1, int(np.ceil(distance / (self.sim.move_speed * self.sim.time_step))))
    peak = 0.0
    for i in range(1, move_steps + 1):
        self._set_grippers(start + (targets - start) * (i / move_steps))
        self._step()
        peak = max(peak, self.max_strain())
    settle_steps, settled = self.settle() if settle else (0, False)
    strain = self.max_strain()
    PEAKS.append((peak, strain))
    flagged = not strain <= self.sim.strain_limit or (check and not peak <= self.sim.strain_limit)
    return W.MoveResult(blowup=flagged, sim_steps=move_steps + settle_steps, settle_steps=settle_steps,
                        settled=settled, max_strain=max(peak, strain) if check else strain,
                        contacts=self.contact_count())

W.ClothWorld.move_grippers = move_grippers
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, seed, observations=(obs_kind,), json_path=None)
a = np.array(PEAKS)
print('moves', len(a), 'peak during move: median %.3f p90 %.3f max %.3f; after settle: median %.3f p90 %.3f max %.3f' % (
    np.median(a[:, 0]), np.percentile(a[:, 0], 90), a[:, 0].max(), np.median(a[:, 1]), np.percentile(a[:, 1], 90), a[:, 1].max()))
print('moves whose peak passed 0.9x / 1.0x of the settled max:', int((a[:, 0] > a[:, 1]).sum()))
