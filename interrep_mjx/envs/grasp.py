"""Grasp-and-relocate: lift an object 0.15 m above its start (paper Sec. IV-A).

One env class serves every hand (``envs/hands.py``). Every world may hold a
different object of the object set (see ``object_bank``).

Protocol (paper): object x ~ U[-0.05, 0.05] m, y ~ U[-0.05, 0] m, yaw ~ U[-pi, pi];
target = start + (0, 0, 0.15) m; actions in [-1, 1] -> ctrl = mid + a * half_range;
frame skip 5 (0.01 s per env step); horizon 200; success: the object within
3 cm of the target for >= 50 steps of the episode.
Allegro protocol (``allegro_config``): object mass 0.03 kg, horizon 60, success for
more than 10 steps within 3 cm; same reward.

Reward (the paper gives only R = 0.1 R_dis + R_lift + R_succ; formulas are ours):
  R_dis  = -sum_{p in fingertips + palm} min(d_surf(p), dist_clip)   [m, <= 0; dist_clip 0.5]
  R_lift = gate * (0.5 + 10 * (clip(h, 0, 0.15) - lift_overshoot * max(h - 0.15, 0)))   [0 or <= 2]
           h = z - z_start; gate = 1 if at least two hand parts (fingers, palm) touch the object;
           lift_overshoot (default 0: flat above the target) makes lifting past the target cost
  R_succ = success_bonus (10) while |object - target| < 3 cm
d_surf is the exact distance from a point to the surface of the object's convex pieces
(0 inside a piece).
"""

from __future__ import annotations

from typing import Sequence

import jax
import jax.numpy as jnp
import ml_collections
import numpy as np
from mujoco import mjx

from interrep_mjx.assets.pipeline import ObjectAsset
from interrep_mjx.envs.base import State
from interrep_mjx.envs.hands import HandObjectEnv, hand_config

# the paper's 4 Allegro training objects, as rough bounding-box proportions (sorted sides /
# longest side; our estimates of everyday objects) for picking the closest shapes of another set
ALLEGRO_TRAIN_OBJECTS = {"apple": (1.0, 0.95, 0.9), "banana": (1.0, 0.25, 0.2),
                         "camera": (1.0, 0.65, 0.5), "stamp": (1.0, 0.75, 0.7)}


def default_config() -> ml_collections.ConfigDict:
    """Every knob of the grasp env (the paper's Adroit protocol by default)."""
    cfg = hand_config()
    cfg.update(dict(
        horizon=200,
        init_x=(-0.05, 0.05),
        init_y=(-0.05, 0.0),
        init_yaw=(-np.pi, np.pi),
        target_height=0.15,
        success_steps=50,
        success_bonus=10.0,
        lift_overshoot=0.0,       # R_lift's slope above the target height, per its slope below (0: flat)
        reward_config=dict(scales=dict(dist=0.1, lift=1.0, success=1.0)),
        train_objects={},         # name -> proportions: train on the closest shapes ({}: all)
    ))
    return cfg


def allegro_config() -> ml_collections.ConfigDict:
    """The paper's Allegro protocol: 0.03 kg objects, horizon 60, success after > 10 steps."""
    cfg = default_config()
    cfg.update(hand="allegro", object_mass=0.03, horizon=60, success_steps=11,
               train_objects=ALLEGRO_TRAIN_OBJECTS)
    return cfg


def _quat_yaw(yaw: jax.Array) -> jax.Array:
    return jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)])


class GraspEnv(HandObjectEnv):
    """Batched-by-vmap grasp-and-relocate env over an object set (observations: see
    ``HandObjectEnv``; the object is a free body)."""

    def __init__(self, objects: Sequence[ObjectAsset], config: ml_collections.ConfigDict | None = None):
        super().__init__(objects, config or default_config())
        mj = self.mj_model
        self._obj_qpos = int(mj.jnt_qposadr[mj.body_jntadr[self._object_body]])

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
        object_id = jnp.asarray(object_id, jnp.int32)
        start = jnp.array([xy[0], xy[1], 0.0])
        a = self._obj_qpos
        qpos = self._qpos0.at[a:a + 3].set(start).at[a + 3:a + 7].set(_quat_yaw(yaw))
        return self._first_state(self.bank.model(object_id), qpos, self._episode_info(rng, object_id, start))

    def placement(self, qpos: jax.Array) -> tuple[jax.Array, jax.Array]:
        """The object's placement in joint positions qpos (nq,) (e.g. an episode's first):
        (xy (2,) [m], yaw () [rad]), as ``reset_to`` takes it."""
        a = self._obj_qpos
        w, z = qpos[a + 3], qpos[a + 6]
        return qpos[a:a + 2], 2.0 * jnp.arctan2(z, w)

    def _episode_info(self, rng: jax.Array, object_id: jax.Array, start: jax.Array) -> dict:
        return dict(rng=rng, object_id=object_id, start_pos=start,
                    target_pos=start + jnp.array([0.0, 0.0, self.config.target_height]))

    def episode_observations(self, qpos: jax.Array, object_id: jax.Array) -> dict:
        """Observations (T, ...) along one recorded episode: qpos (T, nq) joint positions (e.g. a
        demonstration's), object_id () int; the episode's start is qpos[0]'s object position."""
        start = qpos[0, self._obj_qpos:self._obj_qpos + 3]
        info = self._episode_info(jax.random.PRNGKey(0), jnp.asarray(object_id, jnp.int32), start)
        return jax.vmap(lambda q: self.observe_at(q, info))(qpos)

    def _object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        a = self._obj_qpos
        return data.qpos[a:a + 3], data.qpos[a + 3:a + 7]

    def _task_metrics(self, data: mjx.Data, info: dict) -> dict:
        return dict(lift_height=data.qpos[self._obj_qpos + 2] - info["start_pos"][2])

    def _reward_terms(self, data: mjx.Data, info: dict, obs: dict, contacts: jax.Array) -> dict:
        cfg = self.config
        gate = (contacts.sum() >= 2).astype(jnp.float32)
        rise = obs["object_pos"][2] - info["start_pos"][2]
        over = jnp.maximum(rise - cfg.target_height, 0.0)
        height = jnp.clip(rise, 0.0, cfg.target_height) - cfg.lift_overshoot * over
        near = jnp.linalg.norm(obs["object_pos"] - info["target_pos"]) < cfg.success_radius
        return dict(dist=self._reward_reach(data, info, obs), lift=gate * (0.5 + 10.0 * height),
                    success=cfg.success_bonus * near.astype(jnp.float32))
