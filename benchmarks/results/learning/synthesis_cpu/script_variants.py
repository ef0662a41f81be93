"""Shared by the scripted-grasp diagnostics in this folder: a noise-free batched rollout that carries extra
per-world inputs of a script variant in the env state's info, and the command line of a variant script."""
import runpy
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import interrep_mjx.demos.scripted as scripted
from interrep_mjx.demos.kinematics import solve_site_ik
from interrep_mjx.demos.scripted import GraspParams

HARD7 = ["cubemedium", "flashlight", "headphones", "piggybank", "pyramidlarge", "spherelarge", "waterbottle"]


def held_joint(joint: int, key: str, free=None) -> type:
    """A ScriptedGrasp whose IK holds arm joint ``joint`` at each world's state.info[key] and moves the
    joints ``free`` (default: the script's own IK joints)."""
    class Held(scripted.ScriptedGrasp):
        def _ik(self, state, target, yaw, q_arm):
            model = self.env.bank.model(state.info["object_id"])
            qpos = state.data.qpos.at[: self._n_arm].set(q_arm).at[self._yaw_joint].set(yaw)
            qpos = qpos.at[joint].set(state.info[key])
            f = self._ik_joints if free is None else np.asarray(free)
            q, _ = solve_site_ik(model, state.data, self._palm_site, target, qpos, f, self._lo[f], self._hi[f])
            return q[: self._n_arm]
    return Held


def grasp_batch(bank: list, rows: list, lift: float):
    """(object ids (B,), GraspParams (B, ...)) of rows (object name, palm offset_y, offset_z) [m]: yaw 0,
    aligned, flex 1.5, the lift feedforward ``lift`` [m]."""
    n = len(rows)
    off = np.zeros((n, 3), np.float32)
    off[:, 1], off[:, 2] = [r[1] for r in rows], [r[2] for r in rows]
    ids = jnp.array([bank.index(r[0]) for r in rows], jnp.int32)
    return ids, GraspParams(offset=jnp.asarray(off), yaw=jnp.zeros(n), align=jnp.ones(n), flex=jnp.full(n, 1.5),
                            lift=jnp.full(n, lift))


def rollout(env, script, key, object_ids, params, outputs, info=None):
    """Scripted rollouts of env.horizon steps, no noise: (final State (B, ...), outputs(next state) per step
    (T, B, ...)). info: extra per-world arrays (B,) kept in state.info (e.g. a held joint's value)."""
    info = info or {}
    state = jax.vmap(env.reset)(jax.random.split(jax.random.split(key)[0], object_ids.shape[0]), object_ids)
    state = state.replace(info=dict(state.info, **info))
    plan = jax.vmap(script.plan)(state, params)
    toward = jax.vmap(env.action_toward)

    def body(carry, _):
        st, sc = carry
        sc, target = jax.vmap(script.act)(sc, st, params)
        nxt = jax.vmap(env.step)(st, toward(st.data.ctrl, target))
        nxt = nxt.replace(info=dict(nxt.info, **info))
        return (nxt, sc), outputs(nxt)

    (final, _), traj = jax.lax.scan(body, (state, plan), None, length=env.horizon)
    return final, traj


def lifts(env, script, ids, params, info):
    """One jitted batch of ``rollout``: (object lift (T, B) [m], success (B,) bool, wall [s])."""
    t = time.time()
    run = jax.jit(lambda k: rollout(env, script, k, ids, params, lambda s: dict(lift=s.metrics["lift_height"]), info))
    final, traj = run(jax.random.PRNGKey(0))
    return np.asarray(traj["lift"]), np.asarray(final.metrics["success"]) > 0, time.time() - t


def main(variant: type) -> None:
    """``python X.py trace [ARGS]``: grab4_tilt_trace.py (its arguments) with the variant script;
    ``python X.py ARGS``: demos.synthesize (its flags) with it."""
    scripted.ScriptedGrasp = variant
    if sys.argv[1] == "trace":
        sys.argv = sys.argv[:1] + sys.argv[2:]
        runpy.run_path(str(Path(__file__).with_name("grab4_tilt_trace.py")), run_name="__main__")
    else:
        from interrep_mjx.demos import synthesize
        synthesize.main(sys.argv[1:])
