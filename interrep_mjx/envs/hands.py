"""Hands, and the env machinery every hand-object task shares.

A hand is a scene plus names (``HANDS``): fingertip and palm sites, the geoms of
each hand part (for contact flags), and what the scripted grasp needs. A task
(grasp-and-lift, drawer opening) subclasses ``HandObjectEnv``, which owns the
object bank, the action mapping, physics stepping with NaN restarts, contact
bookkeeping, the fingertip-to-object surface distance and the observation layout;
the task says where the object starts, where its goal is, and how it is rewarded.
"""

from __future__ import annotations

from typing import Sequence

import jax
import jax.numpy as jnp
import ml_collections
import mujoco
import numpy as np
from mujoco import mjx

from interrep_mjx.assets.pipeline import ObjectAsset
from interrep_mjx.envs import newton
from interrep_mjx.envs.base import MjxEnv, State, physics_ok, step_physics
from interrep_mjx.envs.geometry import distance_to_triangles, inside_convex_pieces
from interrep_mjx.envs.object_bank import ObjectBank
from interrep_mjx.envs.scene import SceneSource, scene_path

# Scripted-grasp timing (env steps) for the 200-step Adroit protocol; see demos/scripted.py.
# settle_radius: the lift integral runs within it of the target [m] (docs/design-choices.md, "Demonstrations").
ADROIT_PHASES = dict(t_descend=25, t_close=45, t_lift=70, approach_height=0.08, integral_gain=0.04,
                     settle_radius=0.1, max_yaw=0.4)

HANDS = {
    "adroit": dict(
        scene="adroit/adroit_grasp.xml",
        tip_sites=("S_fftip", "S_mftip", "S_rftip", "S_lftip", "S_thtip"),
        palm_site="S_grasp",
        parts=(("ff", ("C_ff",)), ("mf", ("C_mf",)), ("rf", ("C_rf",)), ("lf", ("C_lf",)),
               ("th", ("C_th",)), ("palm", ("C_palm", "C_wrist"))),
        num_pro=30,
        num_arm=6,                    # the first 6 actuators move the arm (3 slides, 3 hinges), the rest the hand
        # scripted grasps (demos/scripted.py): arm joints moved by IK, the yaw joint, the hand's
        # closed pose as a function of flexion f (and its open pose, default 0) and the script's timing
        arm_ik_joints=(0, 1, 2, 3),   # ARTx, ARTy, ARTz, ARRx
        yaw_joint=4,                  # ARRy turns the hand about world z
        close_pose=lambda f: [0, 0] + [0, .8 * f, f, .6 * f] * 3 + [0, 0, .8 * f, f, .6 * f]
        + [.9, 1.1, .15, .4, -.4],
        phases=ADROIT_PHASES,
    ),
    "allegro": dict(
        scene="allegro/allegro_grasp.xml",
        tip_sites=("S_fftip", "S_mftip", "S_rftip", "S_thtip"),
        palm_site="S_grasp",
        parts=(("ff", ("C_ff",)), ("mf", ("C_mf",)), ("rf", ("C_rf",)), ("th", ("C_th",)),
               ("palm", ("C_palm",))),
        num_pro=22,
        home=dict(thj0=0.8),          # the thumb's opposition joint has range [0.263, 1.396]
        num_arm=6,
        arm_ik_joints=(0, 1, 2),      # world-aligned slides ARTx, ARTy, ARTz
        yaw_joint=5,                  # ARRz turns the hand about world z
        # per finger (ab/adduction, 3 flexions); thumb: opposition, rotation, 2 flexions
        close_pose=lambda f: [0, .7 * f, .8 * f, .6 * f] * 3 + [1.3, .3 + .3 * f, .6 * f, .6 * f],
        open_pose=[0.0] * 12 + [1.3, 0.0, 0.0, 0.0],  # thumb opposed before the close: no sweep
        # the Allegro protocol has a 60-step horizon: the same script, about 2.3x faster; its 0.03 kg
        # objects do not slip in the hand, and its demos were made with the lift integral within 5 cm
        phases=dict(ADROIT_PHASES, t_descend=8, t_close=16, t_lift=32, settle_radius=0.05),
    ),
}

SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}


def hand_spec(name: str) -> dict:
    """The ``HANDS`` entry of a hand; a clear error for an unknown name."""
    if name not in HANDS:
        raise ValueError(f"unknown hand {name!r}; have {sorted(HANDS)}")
    return HANDS[name]


def hand_config() -> ml_collections.ConfigDict:
    """The knobs every hand-object env shares (physics, action mapping, distance shaping)."""
    return ml_collections.ConfigDict(dict(
        hand="adroit",
        num_slots=4,              # convex pieces per object (object pipeline's max_hulls)
        friction=1.0,
        object_mass=-1.0,         # kg; > 0 overrides every object's mass (Allegro protocol: 0.03)
        timestep=0.002,           # s per physics step; x frame_skip = the 10 ms control step (2 x 5 ms
        frame_skip=5,             # is 2.7x faster on CPU but diverges 8x as often in training: design-choices)
        integrator="euler",
        solver="newton",
        iterations=4,             # see benchmarks/results/physics_*.json and the held-grasp test
        ls_iterations=8,
        newton_impl="gemm",       # envs/newton.py: MJX's Newton solve, force and Hessian in one product ("mjx": MJX's own)
        max_qvel=500.0,           # m/s or rad/s, any dof: above it the physics diverged, the world restarts
        max_contact_points=-1,    # MJX numeric; -1 keeps every candidate contact
        max_geom_pairs=4,         # MJX numeric: per collision group, test only the k closest pairs
        success_radius=0.03,
        dist_clip=0.5,            # m; the fingertips start ~0.21 m from the object: a 0.2 clip left no gradient
        # the initial exploration std on (arm, hand) actions in [-1, 1] of a policy cloned from demos
        # (rl.train.initial_log_std; from scratch it is 1): the actions are absolute position targets,
        # 0.05 of an arm action moves the palm's target ~3 cm, and a grasp needs ~1 cm
        # (docs/design-choices.md, "Grasp learning")
        init_action_std=(0.01, 0.05),
        # DAPG's NPG KL step for a policy that starts at init_action_std (rl.train.npg_step_size): at
        # that std the paper's 0.05 moves the arm's mean ~6e-4 per update; 1.0 learns faster (A/B in
        # docs/results.md)
        npg_delta=1.0,
        # the arm's action mapping: "absolute" (the paper's: an arm action is its actuator's position
        # target) or "delta" (each step moves the arm's target by arm_delta_scale x half its range x
        # the action, clipped to the range; the hand stays absolute). Under "delta" f_pro also holds
        # the arm's current targets: the action moves them, so the policy must see them.
        arm_action="absolute",
        arm_delta_scale=0.05,
    ))

ARM_ACTIONS = ("absolute", "delta")


class HandObjectEnv(MjxEnv):
    """A hand, an object from an object set, a goal for the object (one world; vmap for batches).

    Observations (``state.obs``), P = the hand's joint count (30 Adroit, 22 Allegro),
    K = fingertips + palm (6 Adroit, 5 Allegro), C = hand parts:
      f_pro (P,) hand/arm joint positions, rad / m; with arm_action "delta" (P + num_arm,): then the
        arm's actuator targets follow, in action units ((ctrl - mid) / half range, in [-1, 1]).
      object_pos (3,), object_quat (4,), target_pos (3,) world frame, m.
      fingertips (K, 3) fingertip and palm sites, world frame, m.
      contacts (C,) 1.0 where a part (fingers, palm) touches the object.
      + the task's own entries (``_task_obs``).
      state: all of the above concatenated, for state-based policies.
    The renderer reads ``state.data.geom_xpos`` / ``geom_xmat`` and ``info['object_id']``.

    Subclasses implement ``reset``, ``_object_pose``, ``_reward_terms`` and may add
    ``_task_obs`` / ``_task_metrics`` entries or change ``_world_model``.
    """

    object_body = "object"  # the scene body that the object bank fills with the object's hulls

    def __init__(self, objects: Sequence[ObjectAsset], config: ml_collections.ConfigDict,
                 scene: SceneSource | None = None):
        self.config = cfg = config
        hand = hand_spec(cfg.hand)
        if cfg.solver not in SOLVERS:
            raise ValueError(f"unknown solver {cfg.solver!r}; have {sorted(SOLVERS)}")
        if cfg.newton_impl not in newton.STEPS:
            raise ValueError(f"unknown newton_impl {cfg.newton_impl!r}; have {sorted(newton.STEPS)}")
        if cfg.arm_action not in ARM_ACTIONS:
            raise ValueError(f"unknown arm_action {cfg.arm_action!r}; have {list(ARM_ACTIONS)}")
        if not cfg.arm_delta_scale > 0:
            raise ValueError(f"arm_delta_scale must be > 0, got {cfg.arm_delta_scale}")
        if cfg.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {cfg.integrator!r}; have {sorted(INTEGRATORS)}")
        if cfg.object_mass > 0:
            objects = [o.with_mass(cfg.object_mass) for o in objects]
        options = dict(timestep=cfg.timestep, integrator=INTEGRATORS[cfg.integrator], solver=SOLVERS[cfg.solver],
                       iterations=cfg.iterations, ls_iterations=cfg.ls_iterations)
        numerics = {k: cfg[k] for k in ("max_contact_points", "max_geom_pairs") if cfg[k] > 0}
        self.bank = ObjectBank(scene or str(scene_path(hand["scene"])), objects, cfg.num_slots,
                               cfg.friction, options, numerics, object_body=self.object_body)
        mj = self.bank.mj_model
        self.mj_model = mj
        self.horizon = int(cfg.horizon)
        self.action_size = mj.nu
        self.num_pro = hand["num_pro"]
        self.num_arm = hand["num_arm"]  # actions [:num_arm] move the arm, the rest the hand
        self.pro_size = self.num_pro + (self.num_arm if cfg.arm_action == "delta" else 0)  # len(f_pro)
        lo, hi = mj.actuator_ctrlrange.T
        self._ctrl_mid, self._ctrl_half = jnp.asarray((lo + hi) / 2), jnp.asarray((hi - lo) / 2)
        self._ctrl_lo, self._ctrl_hi = jnp.asarray(lo), jnp.asarray(hi)
        name = lambda obj, n: mujoco.mj_name2id(mj, obj, n)
        self._site_ids = jnp.array([name(mujoco.mjtObj.mjOBJ_SITE, s) for s in
                                    (*hand["tip_sites"], hand["palm_site"])])
        self._object_body = name(mujoco.mjtObj.mjOBJ_BODY, self.object_body)
        # geom -> hand part index (or -1); object slot geoms flagged
        part_of = np.full(mj.ngeom, -1, np.int32)
        for i, (_, prefixes) in enumerate(hand["parts"]):
            for g in range(mj.ngeom):
                if mj.geom(g).name.startswith(prefixes):
                    part_of[g] = i
        self.part_names = tuple(p for p, _ in hand["parts"])
        self._part_of = jnp.asarray(part_of)
        is_obj = np.zeros(mj.ngeom, bool)
        is_obj[self.bank.slot_geoms] = True
        self._is_object_geom = jnp.asarray(is_obj)
        self._planes = jnp.asarray(self.bank.planes)
        self._plane_valid = jnp.asarray(self.bank.plane_valid)
        self._slot_valid = jnp.asarray(self.bank.slot_valid)
        self._tris = jnp.asarray(self.bank.render_tris)
        self._tri_valid = jnp.asarray(self.bank.render_valid)
        self._data0 = mjx.make_data(mj)
        qpos0 = mj.qpos0.copy()
        for joint, value in hand.get("home", {}).items():  # start poses inside the joint limits
            qpos0[mj.jnt_qposadr[name(mujoco.mjtObj.mjOBJ_JOINT, joint)]] = value
        self._qpos0 = jnp.asarray(qpos0)
        pairs, group, self._num_capped = _capped_pair_groups(mj, cfg.max_geom_pairs)
        self._capped_pairs, self._capped_group = jnp.asarray(pairs), jnp.asarray(group)

    @property
    def num_objects(self) -> int:
        return self.bank.num_objects

    def observation_size(self, key: str) -> int:
        """Length of observation entry ``key`` (e.g. "state")."""
        return int(jax.eval_shape(self.reset, jax.random.PRNGKey(0)).obs[key].shape[-1])

    # ----------------------------------------------------------------- task hooks
    def _object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """The object's position (3,) [m] and quaternion (4,) in the world frame."""
        raise NotImplementedError

    def _reward_terms(self, data: mjx.Data, info: dict, obs: dict, contacts: jax.Array) -> dict:
        """Named, unscaled reward terms (scaled by config.reward_config.scales)."""
        raise NotImplementedError

    def _task_obs(self, data: mjx.Data, info: dict) -> dict:
        """Extra observation entries of the task (appended to ``state``)."""
        return {}

    def _task_metrics(self, data: mjx.Data, info: dict) -> dict:
        return {}

    def _world_model(self, info: dict) -> mjx.Model:
        """The MJX model of one world (its object's fields gathered from the bank)."""
        return self.bank.model(info["object_id"])

    # ----------------------------------------------------------------- reset / step
    def _first_state(self, model: mjx.Model, qpos: jax.Array, info: dict) -> State:
        """The State of a new episode at joint positions qpos (nq,); info holds the task's
        bookkeeping (rng, object_id, target_pos, ...); step, qpos_start, success_count are added."""
        data = self._data0.replace(qpos=qpos, ctrl=self._ctrl_mid)
        data = mjx.kinematics(model, data)  # positions only: nothing touches at reset
        info = dict(info, step=jnp.zeros((), jnp.int32), qpos_start=qpos,
                    success_count=jnp.zeros((), jnp.int32))
        contacts = jnp.zeros(len(self.part_names))
        obs = self._observe(data, info, contacts)
        zero = jnp.zeros(())
        metrics = self._metrics(data, info, self._reward_terms(data, info, obs, contacts), contacts,
                                reset=zero)
        return State(data=data, obs=obs, reward=zero, done=zero, metrics=metrics, info=info)

    def step(self, state: State, action: jax.Array) -> State:
        """One env step (frame_skip physics steps) in one world; action (nu,) in [-1, 1]."""
        cfg = self.config
        info = state.info
        model = self._world_model(info)
        ctrl = self.ctrl_from_action(state.data.ctrl, action)
        data = step_physics(model, state.data, ctrl, cfg.frame_skip, newton.STEPS[cfg.newton_impl])
        ok = physics_ok(data, cfg.max_qvel)
        data = jax.lax.cond(ok, lambda d: d, lambda d: self._restart(d, info), data)
        pos, _ = self._object_pose(data)
        near = jnp.linalg.norm(pos - info["target_pos"]) < cfg.success_radius
        info = {**info, "step": info["step"] + 1,
                "success_count": info["success_count"] + (near & ok).astype(jnp.int32)}
        contacts, n_active = self._contacts(data)
        pairs_over = self._pairs_overflow(model, data)
        obs = self._observe(data, info, contacts)
        terms = self._reward_terms(data, info, obs, contacts)
        scales = cfg.reward_config.scales
        reward = sum(scales[k] * v for k, v in terms.items())
        reward = jnp.where(ok, reward, 0.0)
        done = ((info["step"] >= self.horizon) | ~ok).astype(jnp.float32)
        metrics = self._metrics(data, info, terms, contacts, reset=(~ok).astype(jnp.float32),
                                n_active=n_active, pairs_over=pairs_over)
        return state.replace(data=data, obs=obs, reward=reward, done=done, metrics=metrics, info=info)

    def ctrl_from_action(self, ctrl: jax.Array, action: jax.Array) -> jax.Array:
        """The actuator targets (nu,) of an action (nu,) in [-1, 1], given the world's current
        targets ctrl (nu,): mid + action x half range, and with arm_action "delta" the arm's
        targets moved from ctrl instead (config.arm_delta_scale x half range x action)."""
        a = jnp.clip(action, -1.0, 1.0)
        absolute = self._ctrl_mid + a * self._ctrl_half
        if self.config.arm_action == "absolute":
            return absolute
        n = self.num_arm
        arm = ctrl[:n] + self.config.arm_delta_scale * self._ctrl_half[:n] * a[:n]
        return absolute.at[:n].set(jnp.clip(arm, self._ctrl_lo[:n], self._ctrl_hi[:n]))

    def action_toward(self, ctrl: jax.Array, target: jax.Array) -> jax.Array:
        """The action (nu,) in [-1, 1] whose targets come closest to those of the absolute action
        ``target`` (nu,) from the current targets ctrl (nu,): ``target`` itself for the absolute
        mapping; for "delta" the arm's step toward it, clipped (a jump takes several steps)."""
        target = jnp.clip(target, -1.0, 1.0)
        if self.config.arm_action == "absolute":
            return target
        n = self.num_arm
        want = self._ctrl_mid[:n] + target[:n] * self._ctrl_half[:n]
        step = (want - ctrl[:n]) / (self.config.arm_delta_scale * self._ctrl_half[:n])
        return target.at[:n].set(jnp.clip(step, -1.0, 1.0))

    def _restart(self, data: mjx.Data, info: dict) -> mjx.Data:
        """A world whose physics went non-finite or diverged restarts from its episode's start pose."""
        zeros = lambda x: jnp.zeros_like(x)
        return data.replace(qpos=info["qpos_start"], qvel=zeros(data.qvel), qacc=zeros(data.qacc),
                            qacc_warmstart=zeros(data.qacc_warmstart), act=zeros(data.act),
                            ctrl=self._ctrl_mid, xpos=jnp.nan_to_num(data.xpos),
                            xmat=jnp.nan_to_num(data.xmat),
                            site_xpos=jnp.nan_to_num(data.site_xpos),
                            geom_xpos=jnp.nan_to_num(data.geom_xpos),
                            geom_xmat=jnp.nan_to_num(data.geom_xmat),
                            xquat=jnp.nan_to_num(data.xquat))

    # ----------------------------------------------------------------- observations
    def observe_at(self, qpos: jax.Array, info: dict) -> dict:
        """The observation of one world at joint positions qpos (nq,) at rest, with its episode's
        info (object_id, target_pos, ...): a full forward pass, collisions included (contacts)."""
        data = mjx.forward(self._world_model(info), self._data0.replace(qpos=qpos, ctrl=self._ctrl_mid))
        return self._observe(data, info, self._contacts(data)[0])

    def _contacts(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """(n_parts,) float contact flags hand part <-> object, and () active contact count."""
        c = data._impl.contact
        active = c.dist < c.includemargin
        g1, g2 = c.geom[:, 0], c.geom[:, 1]
        part = jnp.where(self._is_object_geom[g2], self._part_of[g1], self._part_of[g2])
        hand_obj = active & (self._is_object_geom[g1] ^ self._is_object_geom[g2]) & (part >= 0)
        onehot = jax.nn.one_hot(part, len(self.part_names)) * hand_obj[:, None]
        return (onehot.sum(0) > 0).astype(jnp.float32), active.sum()

    def _pairs_overflow(self, model: mjx.Model, data: mjx.Data) -> jax.Array:
        """() 1.0 when a collision group capped by max_geom_pairs had more pairs within contact
        range (bounding spheres closer than the pair's margin) than the cap: MJX then collided only
        the cap's closest pairs and may have dropped contacts."""
        if self._num_capped == 0:
            return jnp.zeros(())
        g1, g2 = self._capped_pairs[:, 0], self._capped_pairs[:, 1]
        gap = jnp.linalg.norm(data.geom_xpos[g2] - data.geom_xpos[g1], axis=-1)
        gap = gap - model.geom_rbound[g1] - model.geom_rbound[g2]
        near = gap < jnp.maximum(model.geom_margin[g1], model.geom_margin[g2])
        count = jax.ops.segment_sum(near.astype(jnp.int32), self._capped_group, self._num_capped)
        return (count > self.config.max_geom_pairs).any().astype(jnp.float32)

    def surface_distance(self, points: jax.Array, data: mjx.Data, object_id: jax.Array) -> jax.Array:
        """(N,) distance [m] from world points (N, 3) to the object's surface (0 inside it)."""
        pos, mat = data.xpos[self._object_body], data.xmat[self._object_body]
        local = (points - pos) @ mat  # world -> object frame
        d = distance_to_triangles(local, self._tris[object_id], self._tri_valid[object_id])
        inside = inside_convex_pieces(local, self._planes[object_id], self._plane_valid[object_id],
                                      self._slot_valid[object_id])
        return jnp.where(inside, 0.0, d)

    def _observe(self, data: mjx.Data, info: dict, contacts: jax.Array) -> dict:
        pos, quat = self._object_pose(data)
        obs = dict(f_pro=self._proprio(data), object_pos=pos, object_quat=quat,
                   target_pos=info["target_pos"], fingertips=data.site_xpos[self._site_ids],
                   contacts=contacts)
        extra = self._task_obs(data, info)
        obs["state"] = jnp.concatenate([obs["f_pro"], pos, quat, obs["target_pos"] - pos,
                                        obs["fingertips"].ravel(), contacts,
                                        *[jnp.ravel(v) for v in extra.values()]])
        obs.update(extra)
        return jax.tree.map(jnp.nan_to_num, obs)

    def _proprio(self, data: mjx.Data) -> jax.Array:
        """f_pro (pro_size,): the joint positions, and under the delta arm mapping the arm's targets."""
        joints = data.qpos[: self.num_pro]
        if self.config.arm_action == "absolute":
            return joints
        n = self.num_arm
        return jnp.concatenate([joints, (data.ctrl[:n] - self._ctrl_mid[:n]) / self._ctrl_half[:n]])

    def _reward_reach(self, data: mjx.Data, info: dict, obs: dict) -> jax.Array:
        """-sum over fingertips and palm of the clipped distance to the object's surface [m, <= 0]."""
        d = self.surface_distance(obs["fingertips"], data, info["object_id"])
        return -jnp.minimum(d, self.config.dist_clip).sum()

    def _metrics(self, data, info, terms, contacts, reset, n_active=None, pairs_over=None) -> dict:
        cfg = self.config
        metrics = {f"reward/{k}": v for k, v in terms.items()}
        metrics["success"] = (info["success_count"] >= cfg.success_steps).astype(jnp.float32)
        metrics.update(self._task_metrics(data, info))
        metrics["num_contacts_hand_object"] = contacts.sum()
        metrics["physics_reset"] = reset  # 1 where the physics went non-finite or diverged
        # contact-buffer overflow: MJX's JAX path has a static slot for every candidate contact;
        # with max_contact_points set, saturation means deeper contacts may have been dropped.
        cap = cfg.max_contact_points
        active = jnp.zeros(()) if n_active is None else n_active.astype(jnp.float32)
        metrics["contacts_active"] = active
        metrics["contact_overflow"] = (active >= cap).astype(jnp.float32) if cap > 0 else jnp.zeros(())
        metrics["geom_pairs_overflow"] = jnp.zeros(()) if pairs_over is None else pairs_over
        return metrics


def _capped_pair_groups(mj: mujoco.MjModel, cap: int) -> tuple[np.ndarray, np.ndarray, int]:
    """MJX's collision groups (geom types, mesh ids) with more candidate pairs than max_geom_pairs
    ``cap``, which MJX truncates to the cap's closest pairs: (pairs (P, 2) geom ids, group (P,)
    index, number of groups). Mirrors mjx collision_driver's grouping; planes are never capped."""
    from mujoco.mjx._src.collision_driver import geom_pairs
    if cap <= 0:
        return np.zeros((0, 2), np.int32), np.zeros(0, np.int32), 0
    groups: dict[tuple, list] = {}
    no_cap = {int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD)}
    for g1, g2, _ in geom_pairs(mj):
        types = (int(mj.geom_type[g1]), int(mj.geom_type[g2]))
        if not set(types) & no_cap:
            groups.setdefault(types + (int(mj.geom_dataid[g1]), int(mj.geom_dataid[g2])), []).append((g1, g2))
    big = [v for v in groups.values() if len(v) > cap]
    pairs = np.array([p for v in big for p in v], np.int32).reshape(-1, 2)
    return pairs, np.repeat(np.arange(len(big)), [len(v) for v in big]).astype(np.int32), len(big)
