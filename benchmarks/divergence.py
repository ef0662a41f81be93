"""How often the grasp env's physics diverges, per solver setting.

Worlds of the 19 default objects (world i holds object i mod 19) run 200-step episodes under
temporally correlated random actions, a = clip(0.8 a + 0.6 N(0, 1), -1, 1); every physics
reset (non-finite state, or |qvel| above the env's max_qvel) is counted per object.

--trace follows one divergence instead: the first world to reset under the default setting
(same actions, drawn on the host) is replayed alone from 12 env steps before, under each
setting, and its object's angular speed is printed per env step.

  python benchmarks/divergence.py --settings default,newton5_ls4 --episodes 8     # ~15 min per setting, CPU
  python benchmarks/divergence.py --trace --settings default,newton4_ls4,newton5_ls4,stock_newton20_ls50,cg4_ls8
"""

from __future__ import annotations

import argparse
import collections
import time

import _common
import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.assets import default_objects
from interrep_mjx.envs import make_env
from physics import SETTINGS


def reset_rate(env, worlds: int, episodes: int, horizon: int = 200) -> dict:
    """Physics resets of `episodes` x `worlds` episodes of `horizon` env steps."""
    ids = jnp.arange(worlds) % env.num_objects

    @jax.jit
    def episode(key):
        k0, k1 = jax.random.split(key)
        s = jax.vmap(env.reset)(jax.random.split(k0, worlds), ids)

        def body(c, k):
            s, a = c
            a = jnp.clip(0.8 * a + 0.6 * jax.random.normal(k, a.shape), -1, 1)
            s = jax.vmap(env.step)(s, a)
            return (s, a), s.metrics["physics_reset"]
        _, resets = jax.lax.scan(body, (s, jnp.zeros((worlds, env.action_size))), jax.random.split(k1, horizon))
        return resets.sum(0)

    t0, per_obj = time.perf_counter(), np.zeros(env.num_objects)
    for e in range(episodes):
        np.add.at(per_obj, np.asarray(ids), np.asarray(episode(jax.random.PRNGKey(100 + e))))
        print(f"  episode {e + 1}/{episodes}: {per_obj.sum():.0f} resets so far", flush=True)
    steps = worlds * horizon * episodes
    return dict(worlds=worlds, horizon=horizon, episodes=episodes, env_steps=steps, resets=float(per_obj.sum()),
                resets_per_million_env_steps=float(per_obj.sum() / steps * 1e6),
                per_object={n: float(v) for n, v in zip(env.bank.names, per_obj) if v},
                seconds=time.perf_counter() - t0)


def trace_first_divergence(objects, names: list[str], worlds: int, steps: int = 200, back: int = 12,
                           ahead: int = 10) -> dict:
    """The first world to reset under the default setting, replayed under each named setting:
    object angular speed [rad/s] per env step from `back` steps before the reset to `ahead` after."""
    env = make_env("adroit_grasp", objects, dict(SETTINGS["default"]))
    ids = jnp.arange(worlds) % env.num_objects
    rng, a, acts = np.random.default_rng(0), np.zeros((worlds, env.action_size), np.float32), []
    for _ in range(steps):
        a = np.clip(0.8 * a + 0.6 * rng.normal(size=a.shape), -1, 1).astype(np.float32)
        acts.append(a)
    vstep = jax.jit(jax.vmap(env.step))
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), worlds), ids)
    recent = collections.deque([(0, state)], maxlen=back + 1)  # (env steps taken, states)
    for t in range(steps):
        state = vstep(state, jnp.asarray(acts[t]))
        hit = np.nonzero(np.asarray(state.metrics["physics_reset"]))[0]
        if hit.size:
            break
        recent.append((t + 1, state))
    else:
        return dict(worlds=worlds, steps=steps, found=False)
    w, (t0, before) = int(hit[0]), recent[0]
    start = jax.tree.map(lambda x: x[w:w + 1], before)
    out = dict(worlds=worlds, found=True, world=w, object=env.bank.names[int(ids[w])], reset_at_step=t + 1,
               replay_from_step=t0, angular_speed={})
    for name in names:
        e = make_env("adroit_grasp", objects, dict(SETTINGS[name]))
        step, s, speeds = jax.jit(jax.vmap(e.step)), start, []
        for k in range(t0, min(steps, t + 1 + ahead)):
            s = step(s, jnp.asarray(acts[k][w:w + 1]))
            reset = float(s.metrics["physics_reset"][0]) > 0
            speeds.append("reset" if reset else round(float(jnp.linalg.norm(s.data.qvel[0, -3:])), 1))
        out["angular_speed"][name] = speeds
        print(name, speeds, flush=True)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--settings", default="default,newton5_ls4", help=f"comma list of {list(SETTINGS)}")
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--trace", action="store_true", help="replay the first divergence under each setting")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    names = args.settings.split(",")
    unknown = [n for n in names if n not in SETTINGS]
    if unknown or args.worlds < 1 or args.episodes < 1:
        p.error(f"unknown settings {unknown}" if unknown else "--worlds and --episodes must be >= 1")
    info = _common.device_info()
    if args.trace:
        res = dict(device=info, trace=trace_first_divergence(default_objects(), names, args.worlds))
        _common.write_json(f"divergence_trace_{_common.tag(info)}.json", res, args.out)
        return
    res = dict(device=info, rates=[])
    for name in names:
        print(name, SETTINGS[name], flush=True)
        env = make_env("adroit_grasp", default_objects(), dict(SETTINGS[name]))
        res["rates"].append(dict(setting=name, **SETTINGS[name], max_qvel=env.config.max_qvel,
                                 **reset_rate(env, args.worlds, args.episodes)))
        print(res["rates"][-1], flush=True)
        _common.write_json(f"divergence_{_common.tag(info)}.json", res, args.out)


if __name__ == "__main__":
    main()
