"""Scripted approach - close - lift grasps, run batched in the MJX env.

A grasp candidate is a few numbers (``GraspParams``): where the palm site goes
relative to the object centre (in the hand's yaw frame), the hand yaw relative
to the object's yaw, and how far the fingers flex. The script:
  reach   [0, t_descend):   palm site to 8 cm above the grasp point (IK),
  descend [t_descend, t_close): straight down to the grasp point,
  close   [t_close, t_lift):    fingers to the closed pose,
  lift    [t_lift, horizon):    palm to target - (object - palm at lift start), re-solved by IK,
                                plus a slow integral term on the object's position error, engaged
                                once the object is within phases["settle_radius"] of the target.
Arm joints are servoed with gravity compensation (``kinematics.servo_ctrl``); the
resulting ctrl is mapped back to the env's [-1, 1] actions.
"""

from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from interrep_mjx.demos.kinematics import servo_ctrl, solve_site_ik
from interrep_mjx.envs.base import State
from interrep_mjx.envs.grasp import GraspEnv
from interrep_mjx.envs.hands import HANDS
from interrep_mjx.progress import scan as scan_reported


@struct.dataclass
class GraspParams:
    """One grasp candidate. offset (3,) palm site - object centre [m], hand-yaw frame;
    yaw () hand yaw [rad], relative to the object's yaw where align is 1, absolute where 0;
    flex () finger flexion [rad]; lift () extra height of the lift goal [m], a feedforward for the arm's
    sag under the object's weight (the integral term removes the rest)."""

    offset: jax.Array
    yaw: jax.Array
    align: jax.Array
    flex: jax.Array
    lift: jax.Array


@struct.dataclass
class ScriptState:
    """Per-world script memory: arm joint targets (6,) per phase and the lift integral."""

    q_above: jax.Array
    q_grasp: jax.Array
    q_lift: jax.Array
    integral: jax.Array


def sample_params(rng: jax.Array, n: int) -> GraspParams:
    """n random candidates around the defaults that work for compact objects."""
    k1, k2, k3, k4 = jax.random.split(rng, 4)
    dy = jax.random.uniform(k1, (n,), minval=-0.035, maxval=0.0)
    dz = jax.random.uniform(k2, (n,), minval=-0.015, maxval=0.005)
    dx = jnp.zeros(n)
    k3, k5 = jax.random.split(k3)
    yaw = jax.random.choice(k3, jnp.array([0.0, np.pi / 2, np.pi / 4, -np.pi / 4]), (n,))
    align = jax.random.bernoulli(k5, 0.5, (n,)).astype(jnp.float32)
    flex = jax.random.uniform(k4, (n,), minval=1.0, maxval=1.5)
    return GraspParams(offset=jnp.stack([dx, dy, dz], 1), yaw=yaw * align, align=align, flex=flex,
                       lift=jnp.zeros(n))


def default_params() -> GraspParams:
    """The single candidate used by tests: palm site 1 cm behind and 1.5 cm below the centre, yaw 0
    (held 200 steps in 10/16 sphere + box worlds on CPU, against 7/16 at 1 cm below: benchmarks/grasp_params.py)."""
    # strong float32 leaves, as sample_params gives: batched, both trace to the same program
    return GraspParams(offset=jnp.array([0.0, -0.01, -0.015], jnp.float32), yaw=jnp.float32(0.0),
                       align=jnp.float32(0.0), flex=jnp.float32(1.6), lift=jnp.float32(0.0))


class ScriptedGrasp:
    """Batched scripted grasping policy for a GraspEnv (all methods act on one world)."""

    def __init__(self, env: GraspEnv):
        self.env = env
        hand = HANDS[env.config.hand]
        mj = env.mj_model
        self._ik_joints = np.asarray(hand["arm_ik_joints"])
        self._yaw_joint = hand["yaw_joint"]
        self._n_arm = hand["num_arm"]
        self._close_pose = hand["close_pose"]
        self._open_pose = jnp.asarray(hand.get("open_pose", np.zeros(mj.nu - hand["num_arm"])),
                                      jnp.float32)
        jnt = mj.actuator_trnid[:, 0]
        self._act_qpos = jnp.asarray(mj.jnt_qposadr[jnt])
        self._act_dof = jnp.asarray(mj.jnt_dofadr[jnt])
        rng = mj.jnt_range[jnt]
        self._lo, self._hi = jnp.asarray(rng[:, 0]), jnp.asarray(rng[:, 1])
        self._palm_site = int(env._site_ids[-1])
        self.phases = hand["phases"]
        # world directions (3, 3) of the three arm slides: the lift integral moves along them
        d = mujoco.MjData(mj)
        mujoco.mj_kinematics(mj, d)
        self._slide_axes = jnp.asarray(d.xaxis[:3])

    def _object_yaw(self, state: State) -> jax.Array:
        w, x, y, z = state.obs["object_quat"]
        return jnp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    def _hand_yaw(self, state: State, params: GraspParams) -> jax.Array:
        """Hand yaw: candidate yaw (+ object yaw, with its 180-degree symmetry, where aligned)."""
        yaw = params.align * self._object_yaw(state) + params.yaw
        yaw = (yaw + np.pi / 2) % np.pi - np.pi / 2
        return jnp.clip(yaw, -self.phases["max_yaw"], self.phases["max_yaw"])

    def _ik(self, state: State, target: jax.Array, yaw: jax.Array, q_arm: jax.Array) -> jax.Array:
        env = self.env
        model = env.bank.model(state.info["object_id"])
        qpos = state.data.qpos.at[: self._n_arm].set(q_arm).at[self._yaw_joint].set(yaw)
        free = self._ik_joints
        q, _ = solve_site_ik(model, state.data, self._palm_site, target, qpos, free,
                             self._lo[free], self._hi[free])
        return q[: self._n_arm]

    def plan(self, state: State, params: GraspParams) -> ScriptState:
        """Arm targets for reach and grasp, from the reset state of one world."""
        yaw = self._hand_yaw(state, params)
        c, s = jnp.cos(yaw), jnp.sin(yaw)
        off = params.offset
        offset = jnp.array([c * off[0] - s * off[1], s * off[0] + c * off[1], off[2]])
        centre = state.obs["object_pos"] + jnp.array([0.0, 0.0, 0.5]) * self._height(state)
        grasp = centre + offset
        above = grasp + jnp.array([0.0, 0.0, self.phases["approach_height"]])

        def solve(q, target):  # grasp from the reset pose, then above from grasp: one IK in the program
            q = self._ik(state, target, yaw, q)
            return q, q

        _, (q_grasp, q_above) = jax.lax.scan(solve, state.data.qpos[: self._n_arm], jnp.stack([grasp, above]))
        return ScriptState(q_above=q_above, q_grasp=q_grasp, q_lift=q_grasp, integral=jnp.zeros(3))

    def _height(self, state: State) -> jax.Array:
        return jnp.asarray(self.env.bank.extent)[state.info["object_id"], 2]

    def act(self, script: ScriptState, state: State, params: GraspParams) -> tuple[ScriptState, jax.Array]:
        """(new script state, absolute action (nu,) in [-1, 1]: mid + action x half range is the
        actuators' target) for the current env state of one world."""
        env, t, ph = self.env, state.info["step"], self.phases
        obj = state.obs["object_pos"]
        # lift start: palm goes to target - (object - palm), solved once
        palm = state.obs["fingertips"][-1]
        lift_goal = state.info["target_pos"] - (obj - palm) + jnp.array([0.0, 0.0, 1.0]) * params.lift
        yaw = script.q_grasp[self._yaw_joint]
        q_lift = jax.lax.cond(t == ph["t_lift"],
                              lambda: self._ik(state, lift_goal, yaw, script.q_grasp),
                              lambda: script.q_lift)
        err = state.info["target_pos"] - obj
        gain = ph["integral_gain"]
        settle = (t >= ph["t_lift"]) & (jnp.linalg.norm(err) < ph["settle_radius"])  # no wind-up on the way up
        integral = jnp.where(settle, script.integral + jnp.clip(gain * err, -0.002, 0.002),
                             script.integral)
        a = jnp.clip((t - ph["t_descend"]) / (ph["t_close"] - ph["t_descend"]), 0.0, 1.0)
        q_arm = jnp.where(t < ph["t_lift"], (1 - a) * script.q_above + a * script.q_grasp,
                          q_lift.at[:3].add(self._slide_axes @ integral))
        close = jnp.clip((t - ph["t_close"]) / (ph["t_lift"] - ph["t_close"]), 0.0, 1.0)
        closed = jnp.asarray(self._close_pose(params.flex), dtype=jnp.float32)
        q_hand = self._open_pose + close * (closed - self._open_pose)
        q_ref = jnp.clip(jnp.concatenate([q_arm, q_hand]), self._lo, self._hi)
        model = env.bank.model(state.info["object_id"])
        ctrl = servo_ctrl(model, state.data, q_ref, self._act_dof)
        action = jnp.clip((ctrl - env._ctrl_mid) / env._ctrl_half, -1.0, 1.0)
        return script.replace(q_lift=q_lift, integral=integral), action


def rollout(env: GraspEnv, script: ScriptedGrasp, rng: jax.Array, object_ids: jax.Array,
            params: GraspParams, steps: int | None = None, noise: tuple[float, float] | None = None,
            progress: str | None = None):
    """Batched scripted rollouts. object_ids (B,), params batched (B, ...). noise (arm, hand): the
    std of Gaussian noise added to the executed arm and hand actions (DART: the trajectory visits
    the states a noisy policy reaches, 'action' stays the script's clean action, its label there).
    The script's actions are absolute targets; 'action' is in the env's mapping (env.action_toward)
    and the noise is added to the target (with arm_action "delta" it does not accumulate).
    progress: label of progress lines on the CPU (``progress.scan``); None: none.

    Returns (final State (B, ...), per-step trajectory dict of (T, B, ...) arrays:
    'qpos', 'f_pro', 'state', 'action', 'reward', 'success', 'lift' (the object's height above its start, m))."""
    steps = steps or env.horizon
    b = object_ids.shape[0]
    k_reset, k_noise = jax.random.split(rng)
    state = jax.vmap(env.reset)(jax.random.split(k_reset, b), object_ids)
    plan = jax.vmap(script.plan)(state, params)
    std = env.per_part(*(noise or (0.0, 0.0)))
    toward = jax.vmap(env.action_toward)

    def body(carry, k):
        st, sc = carry
        sc, target = jax.vmap(script.act)(sc, st, params)  # absolute actions; in the env's mapping:
        action = toward(st.data.ctrl, target)
        executed = toward(st.data.ctrl, target + std * jax.random.normal(k, target.shape))
        nxt = jax.vmap(env.step)(st, executed)
        out = dict(qpos=st.data.qpos, f_pro=st.obs["f_pro"], state=st.obs["state"], action=action,
                   reward=nxt.reward, success=nxt.metrics["success"], lift=nxt.metrics["lift_height"])
        return (nxt, sc), out

    (state, _), traj = scan_reported(body, (state, plan), jax.random.split(k_noise, steps), progress,
                                     lambda _, out: out["reward"].mean())
    return state, traj


@functools.lru_cache(maxsize=16)
def jit_rollout(env: GraspEnv, steps: int | None = None, noise: tuple[float, float] | None = None,
                progress: str | None = None) -> Callable:
    """``rollout`` of env's scripted grasp, jitted: (rng, object_ids (B,), params (B, ...)) -> (final, traj).

    One jitted function per (env, steps), so every caller in a process (the demo generator, the
    tests, the benchmarks) shares its traced and compiled programs, one per batch size; other
    processes get the compiled ones from the persistent cache (``platform.enable_compilation_cache``)."""
    script = ScriptedGrasp(env)
    return jax.jit(lambda r, i, p: rollout(env, script, r, i, p, steps=steps, noise=noise, progress=progress))


LIFTED_BY = 120  # env step by which the scripted lift is done (rollouts of >= 320 steps hold for 200 more)


def object_heights(env: GraspEnv, traj: dict) -> np.ndarray:
    """(T, B) object z [m] of a ``rollout`` trajectory (obs["state"] = f_pro, object position, ...)."""
    return np.asarray(traj["state"][:, :, env.pro_size + 2])


def held_after_lift(env: GraspEnv, traj: dict, steps: int = 200, min_height: float = 0.08) -> np.ndarray:
    """(B,) bool: the object stayed above ``min_height`` for ``steps`` env steps after the lift."""
    return (object_heights(env, traj)[LIFTED_BY:LIFTED_BY + steps] > min_height).all(0)


def padded_batch(tree, sl: slice, batch: int):
    """The rows sl of every (N, ...) array of tree, padded to ``batch`` rows with copies of row 0 (every call of a
    batched program gets one shape, one compiled program)."""
    def take(x):
        part = x[sl]
        return jnp.concatenate([jnp.asarray(part), jnp.repeat(jnp.asarray(x[:1]), batch - len(part), 0)])
    return jax.tree.map(take, tree)


def rollouts_in_batches(run: Callable, key: jax.Array, object_ids: np.ndarray, inputs,
                        batch: int, keys: tuple[str, ...] = ("qpos", "f_pro", "action"),
                        progress: Callable[[int], None] | None = None) -> dict:
    """run(key, object_ids (B,), inputs (B, ...)) -> (final State, trajectory of (T, B, ...)), as
    ``jit_rollout``'s (inputs: GraspParams), over N worlds, ``batch`` per call (a short last batch is
    padded with copies of the first world: every call has one shape, one compiled program).

    Returns numpy arrays: the trajectory entries ``keys`` (N, T, ...), 'success' (N,) bool, and
    'lift_max', 'lift_end' (N,) the object's highest and last lift above its start [m]; progress(done)
    after each call (a ``progress.Progress`` of N)."""
    n = len(object_ids)
    out = {k: [] for k in (*keys, "success", "lift_max", "lift_end")}
    worlds = (np.asarray(object_ids, np.int32), inputs)
    for start in range(0, n, batch):
        sl = slice(start, start + batch)
        ids, par = padded_batch(worlds, sl, batch)
        final, traj = run(jax.random.fold_in(key, start), ids, par)
        m = len(object_ids[sl])
        for k in keys:
            out[k].append(np.asarray(traj[k]).swapaxes(0, 1)[:m])
        out["success"].append(np.asarray(final.metrics["success"])[:m] > 0)
        lift = np.asarray(traj["lift"])
        out["lift_max"].append(lift.max(0)[:m])
        out["lift_end"].append(lift[-1, :m])
        if progress:
            progress(min(start + batch, n))
    return {k: np.concatenate(v) for k, v in out.items()}
