"""point_reach: a 2-D point mass that must reach a random target. Pure JAX, no MJX.

A small, fast task with the same State interface as the grasp env, used to test
the RL algorithms on CPU in seconds. obs f_pro (6,) = [position, velocity,
target - position]; action (2,) in [-1, 1] = force; reward = -|target - position|;
success = within 5 cm of the target for the last 10 steps of the episode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections
from flax import struct

from interrep_mjx.envs.base import MjxEnv, State


@struct.dataclass
class PointData:
    pos: jax.Array
    vel: jax.Array

    @property
    def qpos(self) -> jax.Array:
        """(2,) the point's position: its joint positions, as an MJX Data's qpos."""
        return self.pos


def default_config() -> ml_collections.ConfigDict:
    return ml_collections.ConfigDict(dict(horizon=50, dt=0.05, damping=2.0, radius=0.05, hold_steps=10))


class PointReach(MjxEnv):
    def __init__(self, config: ml_collections.ConfigDict | None = None):
        self.config = config or default_config()
        self.horizon = int(self.config.horizon)
        self.action_size = 2
        self.num_objects = 1

    def _obs(self, d: PointData, target: jax.Array) -> dict:
        return dict(f_pro=jnp.concatenate([d.pos, d.vel, target - d.pos]))

    def reset(self, rng: jax.Array, object_id: jax.Array | None = None) -> State:
        k1, k2 = jax.random.split(rng)
        d = PointData(pos=jax.random.uniform(k1, (2,), minval=-1, maxval=1), vel=jnp.zeros(2))
        target = jax.random.uniform(k2, (2,), minval=-1, maxval=1)
        info = dict(target=target, step=jnp.zeros((), jnp.int32), near=jnp.zeros((), jnp.int32),
                    object_id=jnp.zeros((), jnp.int32))
        zero = jnp.zeros(())
        return State(d, self._obs(d, target), zero, zero, dict(success=zero), info)

    def step(self, state: State, action: jax.Array) -> State:
        cfg, d, info = self.config, state.data, state.info
        acc = jnp.clip(action, -1, 1) * 4.0 - cfg.damping * d.vel
        vel = d.vel + cfg.dt * acc
        d = PointData(pos=d.pos + cfg.dt * vel, vel=vel)
        dist = jnp.linalg.norm(info["target"] - d.pos)
        t = info["step"] + 1
        near = jnp.where(dist < cfg.radius, info["near"] + 1, 0)
        info = {**info, "step": t, "near": near}
        success = (near >= cfg.hold_steps).astype(jnp.float32)
        done = (t >= self.horizon).astype(jnp.float32)
        return state.replace(data=d, obs=self._obs(d, info["target"]), reward=-dist, done=done,
                             metrics=dict(success=success), info=info)
