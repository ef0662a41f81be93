"""Synthesis (demos.synthesize's flags) with the lift re-solved by the arm's three slides only, the grasp's pitch kept:
  python grab7_slidelift.py --out X.npz --objects .grab --object-names ... (as demos.synthesize)
  python grab7_slidelift.py trace [ARGS]   per-step trace of grab4_tilt_trace.py (its arguments) with this lift"""
import sys, json
import jax, numpy as np
import interrep_mjx.demos.scripted as scripted
from interrep_mjx.demos.kinematics import solve_site_ik

class SlideLift(scripted.ScriptedGrasp):
    def _ik(self, state, target, yaw, q_arm, free=None):
        env = self.env
        model = env.bank.model(state.info["object_id"])
        qpos = state.data.qpos.at[: self._n_arm].set(q_arm).at[self._yaw_joint].set(yaw)
        free = self._ik_joints if free is None else free
        q, _ = solve_site_ik(model, state.data, self._palm_site, target, qpos, free, self._lo[free], self._hi[free])
        return q[: self._n_arm]

    def act(self, script, state, params):
        slides = np.asarray(self._ik_joints[:3])
        orig = self._ik
        self._ik = lambda st, tg, yw, qa: orig(st, tg, yw, qa, free=slides)
        try:
            return super().act(script, state, params)
        finally:
            self._ik = orig

if __name__ == "__main__":
    from script_variants import main
    main(SlideLift)
