"""A scripted grasp whose reach cannot knock a tall object over: the reach waypoint ("above") is solved with the
arm's three slides only (the pitch ARRx stays at its reset value, so the hand does not swing down on the way) and
sits at least CLEARANCE above the object's top; descend, close and lift are the stock script's.

  python grab7_clearreach.py trace [ARGS]       per-step trace of grab4_tilt_trace.py (its arguments)
  python grab7_clearreach.py synth ARGS...      demos.synthesize with this script (its flags)"""
import sys
import jax, jax.numpy as jnp, numpy as np
import interrep_mjx.demos.scripted as scripted
from interrep_mjx.demos.kinematics import solve_site_ik

CLEARANCE = 0.05  # m between the object's top and the palm site at the reach waypoint
SLIDES = np.array([0, 1, 2])


class ClearReach(scripted.ScriptedGrasp):
    def plan(self, state, params):
        base = super().plan(state, params)
        model = self.env.bank.model(state.info["object_id"])
        yaw = base.q_grasp[self._yaw_joint]
        grasp_z = state.obs["object_pos"][2] + 0.5 * self._height(state) + params.offset[2]
        top_z = state.obs["object_pos"][2] + self._height(state)
        rise = jnp.maximum(self.phases["approach_height"], top_z + CLEARANCE - grasp_z)
        # the grasp point, in the world: plan's offset rotated by the hand yaw
        c, s = jnp.cos(yaw), jnp.sin(yaw)
        off = params.offset
        centre = state.obs["object_pos"] + jnp.array([0.0, 0.0, 0.5]) * self._height(state)
        above = centre + jnp.array([c * off[0] - s * off[1], s * off[0] + c * off[1], off[2] + rise])
        qpos = state.data.qpos.at[self._yaw_joint].set(yaw)
        q, _ = solve_site_ik(model, state.data, self._palm_site, above, qpos, SLIDES,
                             self._lo[SLIDES], self._hi[SLIDES])
        return base.replace(q_above=q[: self._n_arm])


if __name__ == "__main__":
    from script_variants import main
    main(ClearReach)
