"""Batched rollouts (nested lax.scan) and generalised advantage estimation.

The visual feature is recomputed every ``render_every`` env steps (paper: a new
image every 5 steps): the outer scan runs over render ticks and calls the
visual pipeline (render -> encode -> feature) once per tick; the inner scan
steps all worlds ``render_every`` times with that feature held.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from interrep_mjx.progress import scan as scan_reported
from interrep_mjx.rl.networks import Networks, Normalizer, action_dist, log_prob


@dataclasses.dataclass(frozen=True)
class Observer:
    """Policy inputs of an env. visual: fn(data (B, ...), object_id (B,), key, aux) -> (B, vis_dim),
    or None for proprioception only; aux is the encoder's variables. privileged: the second input
    is the env's true state after f_pro (``obs["state"][pro_dim:]``, read at every step) instead of
    a visual feature (the ``state`` feature: a check of env and RL without vision)."""

    pro_dim: int
    vis_dim: int
    render_every: int = 5
    visual: Callable | None = None
    privileged: bool = False

    def pro(self, state) -> jax.Array:
        return state.obs["f_pro"]

    def priv(self, state) -> jax.Array:
        """The env's true state after f_pro, ``obs["state"][pro_dim:]``: the ``state`` feature, and the
        extra input of a value that reads it (``train.value_state``)."""
        return state.obs["state"][..., self.pro_dim:]

    def vis(self, state, key: jax.Array, aux=None) -> jax.Array:
        if self.privileged:
            return self.priv(state)
        if self.visual is None or self.vis_dim == 0:
            return jnp.zeros(state.obs["f_pro"].shape[:-1] + (0,))
        return self.visual(state.data, state.info["object_id"], key, aux)


class Transition(NamedTuple):
    pro: jax.Array       # (T, B, P)
    vis: jax.Array       # (T, B, V)
    action: jax.Array    # (T, B, A)
    log_prob: jax.Array  # (T, B)
    reward: jax.Array    # (T, B)
    done: jax.Array      # (T, B)
    success: jax.Array   # (T, B) episode success flag so far
    physics_reset: jax.Array  # (T, B) 1 where a world restarted (non-finite or diverged physics)
    metrics: dict        # name -> (T, B): the env's per-step metrics (reward terms, contacts, ...)
    qpos: jax.Array      # (T, B, nq) joint positions before the action (demos from a policy re-render them)
    priv: jax.Array | None = None  # (T, B, S) the env's true state (Observer.priv), where the value reads it


def shard_worlds(tree, mesh):
    """Constrains the leading (world) axis of every leaf to be split over the mesh's devices."""
    if mesh is None:
        return tree
    from jax.sharding import NamedSharding, PartitionSpec
    spec = NamedSharding(mesh, PartitionSpec(mesh.axis_names[0]))
    return jax.tree.map(lambda x: jax.lax.with_sharding_constraint(x, spec) if jnp.ndim(x) else x, tree)


class Starts(NamedTuple):
    """Given episode starts of B worlds (a grasp env's ``reset_to``): object_id (B,) int,
    xy (B, 2) [m], yaw (B,) [rad]."""

    object_id: jax.Array
    xy: jax.Array
    yaw: jax.Array


def collect(env, observer: Observer, nets: Networks, params: dict, norm: Normalizer, key: jax.Array,
            num_envs: int, object_ids: jax.Array | None = None, deterministic: bool = False, aux=None,
            mesh=None, starts: Starts | None = None, progress: str | None = None, progress_index=None,
            keep_state: bool = False):
    """One episode in each of num_envs worlds. Returns (Transition of (T, B, ...), final state).
    object_ids (B,): the worlds' objects (random placements); starts: their whole placements instead.
    keep_state: also record the env's true state (``Transition.priv``) for a value that reads it.
    mesh: optional 1-D device mesh; the worlds are split over its devices (data parallel),
    and XLA inserts the cross-device reductions the update needs. progress: label of progress lines
    on the CPU ('{}' filled by the traced progress_index), one per render tick at most
    (``progress.scan``); None: none."""
    horizon, every = env.horizon, observer.render_every
    if horizon % every:
        raise ValueError(f"horizon {horizon} must be a multiple of render_every {every}")
    k_reset, k_vis, k_roll = jax.random.split(key, 3)
    keys = jax.random.split(k_reset, num_envs)
    if starts is not None:
        state = jax.vmap(env.reset_to)(keys, *starts)
    elif object_ids is not None:
        state = jax.vmap(env.reset)(keys, object_ids)
    else:
        state = jax.vmap(env.reset)(keys)
    state = shard_worlds(state, mesh)
    vis = observer.vis(state, k_vis, aux)

    def env_step(carry, k):
        state, vis = carry
        pro = observer.pro(state)
        if observer.privileged:  # no image: the true state, fresh at every step
            vis = observer.vis(state, k, aux)
        mean, log_std = action_dist(nets, params, norm, pro, vis)
        noise = jnp.zeros_like(mean) if deterministic else jax.random.normal(k, mean.shape)
        action = mean + jnp.exp(log_std) * noise
        nxt = jax.vmap(env.step)(state, action)
        tr = Transition(pro, vis, action, log_prob(mean, log_std, action), nxt.reward, nxt.done,
                        nxt.metrics["success"], nxt.metrics.get("physics_reset", jnp.zeros_like(nxt.reward)),
                        nxt.metrics, state.data.qpos, observer.priv(state) if keep_state else None)
        return (nxt, vis), tr

    def tick(carry, k):
        k_steps, k_vis = jax.random.split(k)
        (state, _), trs = jax.lax.scan(env_step, carry, jax.random.split(k_steps, every))
        return (state, observer.vis(state, k_vis, aux)), trs

    (state, _), trs = scan_reported(tick, (state, vis), jax.random.split(k_roll, horizon // every), progress,
                                    lambda carry, _: carry[1].sum(), per_step=every, index=progress_index)
    trs = jax.tree.map(lambda x: x.reshape((horizon,) + x.shape[2:]), trs)
    return trs, state


def gae(reward: jax.Array, value: jax.Array, done: jax.Array, gamma: float, lam: float,
        truncated: jax.Array | None = None):
    """Advantages and returns (T, B) from reward, value, done (T, B); no bootstrap past the
    last step (episodes end at the horizon). truncated (T, B): 1 where an episode was cut short by
    something other than the task (a physics restart): that step bootstraps from its own state's
    value instead of ending with 0, so a restart is neither a free episode end nor a penalty."""
    boot = jnp.zeros_like(value) if truncated is None else truncated * value

    def body(carry, x):
        adv_next, v_next = carry
        r, v, d, b = x
        delta = r + gamma * (v_next * (1 - d) + b) - v
        adv = delta + gamma * lam * (1 - d) * adv_next
        return (adv, v), adv

    zeros = jnp.zeros_like(value[0])
    _, adv = jax.lax.scan(body, (zeros, zeros), (reward, value, done, boot), reverse=True)
    return adv, adv + value


def episode_metrics(trs: Transition) -> dict:
    """Per-iteration scalars: mean return, success rate (>= 50 steps near target), physics resets
    (count), and every env metric averaged over steps and worlds (``env/<name>``); for the
    lift height also its per-episode maximum, averaged over worlds (``env/lift_height_max``)."""
    out = dict(episode_return=trs.reward.sum(0).mean(), success_rate=trs.success[-1].mean(),
               physics_resets=trs.physics_reset.sum())
    for k, v in trs.metrics.items():
        out[f"env/{k}"] = v.mean()
    if "lift_height" in trs.metrics:
        out["env/lift_height_max"] = trs.metrics["lift_height"].max(0).mean()
    return out
