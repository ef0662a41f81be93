"""Drawer opening (paper Sec. IV-C.3, Fig. 7; MetaWorld's drawer-open as the model).

A cabinet stands in front of the hand (``scenes/drawer/drawer.xml``, attached to the
hand's grasp scene in place of the free object); its drawer slides on a joint toward
the hand. The drawer handle is "the object": the object bank holds its hulls, so
contacts, the reach reward, the renderer's object segmentation and InterRep see it.

Protocol: cabinet x ~ U[-0.05, 0.05] m (so the policy has to find the handle), drawer
closed at reset; target = the handle's closed position pulled open by 0.12 m; success:
the handle within 3 cm of the target for >= 10 steps; horizon 100; trained from scratch
(no BC, no demo term: Eq. 10).

Reward (ours; the paper gives none):
  R_reach = -sum_{p in fingertips + palm} min(d_surf(p, handle), 0.5)      [m, <= 0]
  R_pull  = 2 * clip(opening / 0.12, 0, 1)                                  [0..2]
  R_succ  = success_bonus (10) while |handle - target| < 3 cm
  R = 0.5 R_reach + R_pull + R_succ
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections
import mujoco
from mujoco import mjx

from interrep_mjx.assets.pipeline import ObjectAsset, default_config as object_config, process_mesh
from interrep_mjx.assets.procedural import drawer_handle
from interrep_mjx.envs.base import State
from interrep_mjx.envs.hands import HandObjectEnv, hand_config, hand_spec
from interrep_mjx.envs.scene import attach_task, scene_path

PREFIX = "drawer/"


def default_config() -> ml_collections.ConfigDict:
    cfg = hand_config()
    cfg.update(dict(
        horizon=100,
        cabinet_x=(-0.05, 0.05),   # cabinet offset along x [m]
        open_distance=0.12,        # handle travel to the target [m] (slide range 0.16)
        success_steps=10,
        success_bonus=10.0,
        dist_clip=0.5,             # the hand starts 0.15-0.3 m from the handle: keep a gradient there
        reward_config=dict(scales=dict(dist=0.5, pull=1.0, success=1.0)),
    ))
    return cfg


def handle_asset() -> ObjectAsset:
    """The drawer handle as an object asset (3 box hulls, true size, 0.1 kg)."""
    cfg = object_config()
    cfg.update(decompose=False, extent_range=(0.01, 1.0), mass=0.1)
    return process_mesh(drawer_handle(), "drawer_handle", cfg, source="procedural:drawer_handle")


class DrawerEnv(HandObjectEnv):
    """Open the drawer with any hand of ``hands.HANDS`` (config.hand). Observations: those of
    ``HandObjectEnv`` (the object = the handle) plus opening (1,) [m]."""

    object_body = PREFIX + "handle"

    def __init__(self, config: ml_collections.ConfigDict | None = None):
        cfg = config or default_config()
        scene = attach_task(scene_path(hand_spec(cfg.hand)["scene"]), scene_path("drawer/drawer.xml"),
                            "cabinet", PREFIX)
        super().__init__([handle_asset()], cfg, scene)
        mj = self.mj_model
        self._slide = int(mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + "slide")])
        self._cabinet = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, PREFIX + "cabinet")
        d = mujoco.MjData(mj)
        mujoco.mj_kinematics(mj, d)
        self._handle_closed = jnp.asarray(d.xpos[self._object_body])  # cabinet at offset 0
        self._cabinet_pos0 = jnp.asarray(mj.body_pos[self._cabinet])

    def _world_model(self, info: dict) -> mjx.Model:
        model = self.bank.model(info["object_id"])
        pos = model.body_pos.at[self._cabinet].set(self._cabinet_pos0 + info["cabinet_offset"])
        return model.replace(body_pos=pos)

    def reset(self, rng: jax.Array, object_id: jax.Array | None = None) -> State:
        """New episode in one world: drawer closed, cabinet shifted along x at random."""
        cfg = self.config
        rng, kx = jax.random.split(rng)
        x = jax.random.uniform(kx, (), minval=cfg.cabinet_x[0], maxval=cfg.cabinet_x[1])
        offset = jnp.array([x, 0.0, 0.0])
        start = self._handle_closed + offset
        info = dict(rng=rng, object_id=jnp.zeros((), jnp.int32), cabinet_offset=offset, start_pos=start,
                    target_pos=start - jnp.array([0.0, cfg.open_distance, 0.0]))
        return self._first_state(self._world_model(info), self._qpos0, info)

    def _object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        return data.xpos[self._object_body], data.xquat[self._object_body]

    def _opening(self, data: mjx.Data) -> jax.Array:
        return -data.qpos[self._slide]

    def _task_obs(self, data: mjx.Data, info: dict) -> dict:
        return dict(opening=self._opening(data)[None])

    def _task_metrics(self, data: mjx.Data, info: dict) -> dict:
        return dict(opening=self._opening(data))

    def _reward_terms(self, data: mjx.Data, info: dict, obs: dict, contacts: jax.Array) -> dict:
        cfg = self.config
        progress = jnp.clip(self._opening(data) / cfg.open_distance, 0.0, 1.0)
        near = jnp.linalg.norm(obs["object_pos"] - info["target_pos"]) < cfg.success_radius
        return dict(dist=self._reward_reach(data, info, obs), pull=2.0 * progress,
                    success=cfg.success_bonus * near.astype(jnp.float32))
