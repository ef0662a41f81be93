"""Environment base: the flax.struct State and the single-world env interface.

Modelled on MuJoCo Playground: ``reset(rng) -> State`` and
``step(state, action) -> State`` act on ONE world and are pure; batch them with
``jax.vmap`` and roll them out with ``jax.lax.scan``.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
from flax import struct
from mujoco import mjx

Observation = dict[str, jax.Array]


@struct.dataclass
class State:
    """One world.

    data: MJX physics data. obs: named observation arrays (see each env).
    reward: () float32. done: () float32 (1 at the last step of an episode).
    metrics: named () floats logged per step. info: bookkeeping arrays.
    """

    data: mjx.Data
    obs: Observation
    reward: jax.Array
    done: jax.Array
    metrics: dict[str, jax.Array]
    info: dict[str, Any]


class MjxEnv:
    """Interface of every env in the registry. The first ``num_arm`` actions move an arm (0: none)."""

    action_size: int
    horizon: int
    num_arm: int = 0

    def per_part(self, arm: float, hand: float) -> jax.Array:
        """(action_size,) vector of ``arm`` on the arm's actions and ``hand`` on the rest (e.g. noise stds)."""
        return jnp.concatenate([jnp.full(self.num_arm, arm, jnp.float32),
                                jnp.full(self.action_size - self.num_arm, hand, jnp.float32)])

    def reset(self, rng: jax.Array, object_id: jax.Array | None = None) -> State:
        raise NotImplementedError

    def step(self, state: State, action: jax.Array) -> State:
        raise NotImplementedError


def step_physics(model: mjx.Model, data: mjx.Data, ctrl: jax.Array, n_substeps: int,
                 step: Callable[[mjx.Model, mjx.Data], mjx.Data] = mjx.step) -> mjx.Data:
    """Applies ctrl and runs n_substeps physics steps (the env's frame skip) of `step`."""
    data = data.replace(ctrl=ctrl)

    def body(d, _):
        return step(model, d), None

    data, _ = jax.lax.scan(body, data, None, length=n_substeps)
    return data


def physics_ok(data: mjx.Data, max_qvel: float) -> jax.Array:
    """() bool: qpos, qvel and qacc are finite and no |qvel| exceeds max_qvel [m/s or rad/s].

    A solve that diverges (e.g. a hard finger-object impact at few solver iterations) passes any
    physical speed a few env steps before it overflows to NaN; the speed bound ends it there."""
    finite = jnp.isfinite(data.qpos).all() & jnp.isfinite(data.qvel).all() & jnp.isfinite(data.qacc).all()
    return finite & (jnp.abs(data.qvel).max() <= max_qvel)
