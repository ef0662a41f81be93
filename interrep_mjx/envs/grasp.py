"""Grasp-and-relocate: lift an object 0.15 m above its start (paper Sec. IV-A).

One env class serves every hand; a hand is a scene plus the names of its
fingertip/palm sites and finger geoms (``HANDS``). Every world may hold a
different object of the object set (see ``object_bank``).

Protocol (paper): object x ~ U[-0.05, 0.05] m, y ~ U[-0.05, 0] m, yaw ~ U[-pi, pi];
target = start + (0, 0, 0.15) m; actions in [-1, 1] -> ctrl = mid + a * half_range;
frame skip 5 (0.01 s per env step); horizon 200; success: the object within
3 cm of the target for >= 50 steps of the episode.

Reward (the paper gives only R = 0.1 R_dis + R_lift + R_succ; formulas are ours):
  R_dis  = -sum_{p in 5 fingertips + palm} min(d_surf(p), 0.2)         [m, <= 0]
  R_lift = gate * (0.5 + 10 * clip(z - z_start, 0, 0.15))                 [0 or 0.5..2]
           gate = 1 if at least two hand parts (5 fingers, palm) touch the object
  R_succ = success_bonus (10) while |object - target| < 3 cm
d_surf is the exact distance from a point to the surface of the object's convex pieces
(0 inside a piece).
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
from interrep_mjx.envs.base import MjxEnv, State, finite, step_physics
from interrep_mjx.envs.geometry import distance_to_triangles, inside_convex_pieces
from interrep_mjx.envs.object_bank import ObjectBank
from interrep_mjx.envs.scene import scene_path

HANDS = {
    "adroit": dict(
        scene="adroit/adroit_grasp.xml",
        tip_sites=("S_fftip", "S_mftip", "S_rftip", "S_lftip", "S_thtip"),
        palm_site="S_grasp",
        parts=(("ff", ("C_ff",)), ("mf", ("C_mf",)), ("rf", ("C_rf",)), ("lf", ("C_lf",)),
               ("th", ("C_th",)), ("palm", ("C_palm", "C_wrist"))),
        num_pro=30,
        # scripted grasps (demos/scripted.py): arm joints moved by IK, the yaw joint, extra
        # damping for the arm servo, and the hand's closed pose as a function of flexion f
        arm_ik_joints=(0, 1, 2, 3),   # ARTx, ARTy, ARTz, ARRx
        yaw_joint=4,                  # ARRy turns the hand about world z
        arm_kd=(40.0, 40.0, 40.0, 0.0, 0.0, 0.0),
        close_pose=lambda f: [0, 0] + [0, .8 * f, f, .6 * f] * 3 + [0, 0, .8 * f, f, .6 * f]
        + [.9, 1.1, .15, .4, -.4],
    ),
}

SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}


def default_config() -> ml_collections.ConfigDict:
    """Every knob of the grasp env (paper protocol by default)."""
    return ml_collections.ConfigDict(dict(
        hand="adroit",
        num_slots=4,              # convex pieces per object (object pipeline's max_hulls)
        friction=1.0,
        timestep=0.002,
        frame_skip=5,
        horizon=200,
        solver="newton",
        iterations=4,             # see benchmarks/results/physics_*.json and the held-grasp test
        ls_iterations=8,
        max_contact_points=-1,    # MJX numeric; -1 keeps every candidate contact
        max_geom_pairs=4,         # MJX numeric: per collision group, test only the k closest pairs
        init_x=(-0.05, 0.05),
        init_y=(-0.05, 0.0),
        init_yaw=(-np.pi, np.pi),
        target_height=0.15,
        success_radius=0.03,
        success_steps=50,
        success_bonus=10.0,
        dist_clip=0.2,
        reward_config=dict(scales=dict(dist=0.1, lift=1.0, success=1.0)),
    ))


def _quat_yaw(yaw: jax.Array) -> jax.Array:
    return jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)])


class GraspEnv(MjxEnv):
    """Batched-by-vmap grasp-and-relocate env over an object set.

    Observations (``state.obs``):
      f_pro (P,) hand/arm joint positions (P = 30 for Adroit), rad / m.
      object_pos (3,), object_quat (4,), target_pos (3,) world frame, m.
      fingertips (6, 3) five fingertips + palm site, world frame, m.
      contacts (6,) 1.0 where finger ff/mf/rf/lf/th or the palm touches the object.
      state (P + 3 + 4 + 3 + 18 + 6,) all of the above, for state-based policies.
    The renderer reads ``state.data.geom_xpos`` / ``geom_xmat`` and ``info['object_id']``.
    """

    def __init__(self, objects: Sequence[ObjectAsset], config: ml_collections.ConfigDict | None = None):
        self.config = cfg = config or default_config()
        if cfg.hand not in HANDS:
            raise ValueError(f"unknown hand {cfg.hand!r}; have {sorted(HANDS)}")
        if cfg.solver not in SOLVERS:
            raise ValueError(f"unknown solver {cfg.solver!r}; have {sorted(SOLVERS)}")
        hand = HANDS[cfg.hand]
        options = dict(timestep=cfg.timestep, solver=SOLVERS[cfg.solver], iterations=cfg.iterations,
                       ls_iterations=cfg.ls_iterations)
        numerics = {k: cfg[k] for k in ("max_contact_points", "max_geom_pairs") if cfg[k] > 0}
        self.bank = ObjectBank(str(scene_path(hand["scene"])), objects, cfg.num_slots, cfg.friction,
                               options, numerics)
        mj = self.bank.mj_model
        self.mj_model = mj
        self.horizon = int(cfg.horizon)
        self.action_size = mj.nu
        self.num_pro = hand["num_pro"]
        lo, hi = mj.actuator_ctrlrange.T
        self._ctrl_mid, self._ctrl_half = jnp.asarray((lo + hi) / 2), jnp.asarray((hi - lo) / 2)
        name = lambda obj, n: mujoco.mj_name2id(mj, obj, n)
        self._site_ids = jnp.array([name(mujoco.mjtObj.mjOBJ_SITE, s) for s in
                                    (*hand["tip_sites"], hand["palm_site"])])
        self._object_body = name(mujoco.mjtObj.mjOBJ_BODY, "object")
        self._obj_qpos = int(mj.jnt_qposadr[mj.body_jntadr[self._object_body]])
        self._obj_qvel = int(mj.jnt_dofadr[mj.body_jntadr[self._object_body]])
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
        self._qpos0 = jnp.asarray(mj.qpos0)
        pairs, group, self._num_capped = _capped_pair_groups(mj, cfg.max_geom_pairs)
        self._capped_pairs, self._capped_group = jnp.asarray(pairs), jnp.asarray(group)

    @property
    def num_objects(self) -> int:
        return self.bank.num_objects

    # ----------------------------------------------------------------- reset / step
    def reset(self, rng: jax.Array, object_id: jax.Array | None = None) -> State:
        """New episode in one world; object_id () int, random when None."""
        cfg = self.config
        rng, k_obj, kx, ky, kyaw = jax.random.split(rng, 5)
        if object_id is None:
            object_id = jax.random.randint(k_obj, (), 0, self.num_objects)
        x = jax.random.uniform(kx, (), minval=cfg.init_x[0], maxval=cfg.init_x[1])
        y = jax.random.uniform(ky, (), minval=cfg.init_y[0], maxval=cfg.init_y[1])
        yaw = jax.random.uniform(kyaw, (), minval=cfg.init_yaw[0], maxval=cfg.init_yaw[1])
        return self.reset_to(rng, object_id, jnp.stack([x, y]), yaw)

    def reset_to(self, rng: jax.Array, object_id: jax.Array, xy: jax.Array, yaw: jax.Array) -> State:
        """New episode with a given placement: object_id () int, xy (2,) [m] on the table,
        yaw () [rad] (e.g. to replay a demonstration's start or evaluate on fixed poses)."""
        cfg = self.config
        object_id = jnp.asarray(object_id, jnp.int32)
        start = jnp.array([xy[0], xy[1], 0.0])
        a = self._obj_qpos
        qpos = self._qpos0.at[a:a + 3].set(start).at[a + 3:a + 7].set(_quat_yaw(yaw))
        model = self.bank.model(object_id)
        data = self._data0.replace(qpos=qpos, ctrl=self._ctrl_mid)
        data = mjx.kinematics(model, data)  # positions only: nothing touches at reset
        info = dict(rng=rng, object_id=object_id, step=jnp.zeros((), jnp.int32),
                    start_pos=start, target_pos=start + jnp.array([0.0, 0.0, cfg.target_height]),
                    qpos_start=qpos, success_count=jnp.zeros((), jnp.int32))
        contacts = jnp.zeros(len(self.part_names))
        obs = self._observe(data, info, contacts)
        zero = jnp.zeros(())
        metrics = self._metrics(data, info, self._reward_terms(data, info, obs, contacts), contacts,
                                nan=zero)
        return State(data=data, obs=obs, reward=zero, done=zero, metrics=metrics, info=info)

    def step(self, state: State, action: jax.Array) -> State:
        """One env step (frame_skip physics steps) in one world; action (nu,) in [-1, 1]."""
        cfg = self.config
        info = state.info
        model = self.bank.model(info["object_id"])
        ctrl = self._ctrl_mid + jnp.clip(action, -1.0, 1.0) * self._ctrl_half
        data = step_physics(model, state.data, ctrl, cfg.frame_skip)
        ok = finite(data)
        data = jax.lax.cond(ok, lambda d: d, lambda d: self._restart(d, info), data)
        a = self._obj_qpos
        near = jnp.linalg.norm(data.qpos[a:a + 3] - info["target_pos"]) < cfg.success_radius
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
        metrics = self._metrics(data, info, terms, contacts, nan=(~ok).astype(jnp.float32),
                                n_active=n_active, pairs_over=pairs_over)
        return state.replace(data=data, obs=obs, reward=reward, done=done, metrics=metrics, info=info)

    def _restart(self, data: mjx.Data, info: dict) -> mjx.Data:
        """A world whose physics went non-finite restarts from its episode's start pose."""
        zeros = lambda x: jnp.zeros_like(x)
        return data.replace(qpos=info["qpos_start"], qvel=zeros(data.qvel), qacc=zeros(data.qacc),
                            qacc_warmstart=zeros(data.qacc_warmstart), act=zeros(data.act),
                            ctrl=self._ctrl_mid, xpos=jnp.nan_to_num(data.xpos),
                            site_xpos=jnp.nan_to_num(data.site_xpos),
                            geom_xpos=jnp.nan_to_num(data.geom_xpos),
                            geom_xmat=jnp.nan_to_num(data.geom_xmat),
                            xquat=jnp.nan_to_num(data.xquat))

    # ----------------------------------------------------------------- observations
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
        a = self._obj_qpos
        obs = dict(
            f_pro=data.qpos[: self.num_pro],
            object_pos=data.qpos[a:a + 3],
            object_quat=data.qpos[a + 3:a + 7],
            target_pos=info["target_pos"],
            fingertips=data.site_xpos[self._site_ids],
            contacts=contacts,
        )
        obs["state"] = jnp.concatenate([obs["f_pro"], obs["object_pos"], obs["object_quat"],
                                        obs["target_pos"] - obs["object_pos"],
                                        obs["fingertips"].ravel(), contacts])
        return jax.tree.map(jnp.nan_to_num, obs)

    # ----------------------------------------------------------------- reward
    def _reward_terms(self, data: mjx.Data, info: dict, obs: dict, contacts: jax.Array) -> dict:
        """Named, unscaled reward terms (scaled by config.reward_config.scales)."""
        return dict(
            dist=self._reward_dist(data, info, obs),
            lift=self._reward_lift(obs, info, contacts),
            success=self._reward_success(obs, info),
        )

    def _reward_dist(self, data, info, obs) -> jax.Array:
        d = self.surface_distance(obs["fingertips"], data, info["object_id"])
        return -jnp.minimum(d, self.config.dist_clip).sum()

    def _reward_lift(self, obs, info, contacts) -> jax.Array:
        gate = (contacts.sum() >= 2).astype(jnp.float32)
        height = jnp.clip(obs["object_pos"][2] - info["start_pos"][2], 0.0, self.config.target_height)
        return gate * (0.5 + 10.0 * height)

    def _reward_success(self, obs, info) -> jax.Array:
        near = jnp.linalg.norm(obs["object_pos"] - info["target_pos"]) < self.config.success_radius
        return self.config.success_bonus * near.astype(jnp.float32)

    def _metrics(self, data, info, terms, contacts, nan, n_active=None, pairs_over=None) -> dict:
        cfg = self.config
        metrics = {f"reward/{k}": v for k, v in terms.items()}
        metrics["success"] = (info["success_count"] >= cfg.success_steps).astype(jnp.float32)
        metrics["lift_height"] = data.qpos[self._obj_qpos + 2] - info["start_pos"][2]
        metrics["num_contacts_hand_object"] = contacts.sum()
        metrics["nan_reset"] = nan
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
