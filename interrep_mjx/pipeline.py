"""Wiring of the whole path env -> render -> encoder -> feature -> policy inputs.

``build_observer`` gives the rollout's Observer for a grasp env and a feature type;
``demo_inputs`` turns a DemoSet into the (f_pro, f_vis, action) samples that BC and the
DAPG demo term use, rendering the demo states exactly as the rollouts do (a new image
every ``render_every`` steps, held in between).
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from interrep_mjx.demos.dataset import DemoSet
from interrep_mjx.features import is_privileged, make_visual_pipeline, uses_vision, visual_dim
from interrep_mjx.progress import Progress
from interrep_mjx.render import Renderer
from interrep_mjx.rl.rollout import Observer, Starts
from interrep_mjx.rl.train import Demos
from interrep_mjx.vision.encoder import Encoder


def build_observer(env, feature: str, encoder: Encoder | None, render_every: int = 5, m: int = 64,
                   n: int = 256, space: str = "image") -> tuple[Observer, Renderer | None]:
    """Observer (and renderer) for a GraspEnv: f_pro from the env, f_vis from render+encoder
    (or, for the ``state`` feature, the env's true state)."""
    if is_privileged(feature):
        state_dim = env.observation_size("state")
        return Observer(env.pro_size, state_dim - env.pro_size, render_every, None, privileged=True), None
    if not uses_vision(feature):
        return Observer(env.pro_size, 0, render_every, None), None
    if encoder is None:
        raise ValueError(f"feature {feature!r} needs an image encoder")
    renderer = Renderer.for_env(env, encoder.image_size, encoder.image_size)
    visual = make_visual_pipeline(feature, renderer, encoder.module.apply, m, n, space)
    return Observer(env.pro_size, visual_dim(feature, encoder.dim), render_every, visual), renderer


def demo_inputs(env, observer: Observer, demos: DemoSet, aux, key: jax.Array, batch: int = 256,
                progress: Callable[[str], None] | None = None) -> Demos:
    """Flattened demo samples: pro (N, P), vis (N, V), action (N, A) with N = demos x steps.
    progress: where a progress line ('demo features: images 256/320, ...') goes after each batch of
    rendered demo images (None: nowhere)."""
    d, t = demos.f_pro.shape[:2]
    every = observer.render_every
    pro = jnp.asarray(demos.f_pro.reshape(d * t, -1))
    act = jnp.asarray(demos.action.reshape(d * t, -1))
    starts = demo_starts(env, demos) if hasattr(env, "placement") else None
    if observer.privileged:  # a few demos at a time: all at once holds every world's kinematics (GBs)
        state = jax.jit(lambda q, o: jax.lax.map(lambda a: env.episode_observations(*a)["state"], (q, o),
                                                 batch_size=16))(jnp.asarray(demos.qpos), jnp.asarray(demos.object_id))
        return Demos(pro, state[..., observer.pro_dim:].reshape(d * t, -1), act, starts)
    if observer.visual is None or observer.vis_dim == 0:
        return Demos(pro, jnp.zeros((d * t, 0)), act, starts)
    ticks = np.arange(0, t, every)
    qpos = demos.qpos[:, ticks].reshape(-1, demos.qpos.shape[-1])      # (d * ticks, nq)
    ids = np.repeat(demos.object_id, len(ticks))
    data0 = env._data0

    @jax.jit
    def vis_of(q, oid, k):
        data = jax.vmap(lambda qq, o: mjx.kinematics(env.bank.model(o), data0.replace(qpos=qq)))(q, oid)
        return observer.visual(data, oid, k, aux)

    out = []
    said = Progress("demo features: images", len(ids), progress, every_s=0.0) if progress else None
    for i in range(0, len(ids), batch):
        q, o = qpos[i:i + batch], ids[i:i + batch]
        pad = batch - len(o)
        q = np.concatenate([q, np.repeat(q[:1], pad, 0)])
        o = np.concatenate([o, np.repeat(o[:1], pad, 0)])
        out.append(np.asarray(vis_of(jnp.asarray(q), jnp.asarray(o, jnp.int32), jax.random.fold_in(key, i)))[:batch - pad])
        if said:
            said(i + len(o) - pad)
    vis = np.concatenate(out).reshape(d, len(ticks), -1)
    vis = np.repeat(vis, every, axis=1)[:, :t]                            # hold for render_every steps
    return Demos(pro, jnp.asarray(vis.reshape(d * t, -1)), act, starts)


def demo_starts(env, demos: DemoSet) -> Starts:
    """The episode starts (object, placement) of a DemoSet's demos, for ``collect(starts=...)``."""
    return placed_starts(env, demos.object_id, demos.qpos[:, 0])


def placed_starts(env, object_id, qpos) -> Starts:
    """The episode starts of worlds with objects object_id (B,) at their placements in qpos (B, nq)."""
    xy, yaw = jax.vmap(env.placement)(jnp.asarray(qpos))
    return Starts(jnp.asarray(object_id, jnp.int32), xy, yaw)


def make_replay(env) -> Callable:
    """A jitted open-loop replay: (key, starts (Starts of D), actions (D, T, A), std (A,)) -> (success at the
    last step (D,), qpos before each step (D, T, nq)): each world reset to its start, then the actions plus
    Gaussian noise of std (zeros: none) in [-1, 1] action units."""
    def one(key, start, actions, std):
        k_reset, k_noise = jax.random.split(key)
        state = env.reset_to(k_reset, *start)
        noise = std * jax.random.normal(k_noise, actions.shape)
        final, qpos = jax.lax.scan(lambda s, a: (env.step(s, a), s.data.qpos), state, actions + noise)
        return final.metrics["success"] > 0, qpos

    run = jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None)))
    return lambda key, starts, actions, std: run(jax.random.split(key, starts.object_id.shape[0]), starts,
                                                 jnp.asarray(actions), jnp.asarray(std, jnp.float32))


def random_starts(env, key: jax.Array, n: int) -> Starts:
    """n random episode starts of a grasp env, its objects in turn (object i % num_objects), placed as
    ``env.reset`` places them: the same n starts for every policy evaluated with the same key."""
    ids = jnp.arange(n) % env.num_objects
    placed = jax.vmap(env.reset)(jax.random.split(key, n), ids)
    xy, yaw = jax.vmap(env.placement)(placed.data.qpos)
    return Starts(ids.astype(jnp.int32), xy, yaw)
