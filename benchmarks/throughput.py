"""End-to-end throughput: physics, renders, encoder and the full training pipeline, against the
original one-world-at-a-time way and MuJoCo's multi-threaded CPU rollout, in one run.

(a) physics env-steps/s, (b) renders/s, (c) encoder forwards/s, (d) full DAPG iteration
env-steps/s (physics + render every 5 steps + encoder + InterRep + policy + NPG update),
each with compile time apart from steady state. Baselines: (1) CPU MuJoCo mj_step one world
at a time + mujoco.Renderer every 5 steps + the ViT at batch 1 (the original pipeline);
(2) mujoco.rollout on all CPU cores (physics only); (3) MJX with the stock Adroit solver
settings (Newton, 20 iterations, 50 line-search steps); (4) MuJoCo Playground's LEAP env is
not run: Playground fetches MuJoCo Menagerie at run time and the GPU machine is offline.
Stages: the pipeline's seconds per iteration are split into physics, rendering and encoder
(each timed alone at the pipeline's batch and scaled to one iteration's calls) and the rest
(features, policy, GAE, NPG update). From (d), the paper protocol (900 iterations x 80
trajectories x 200 steps = 14.4 M env steps) is timed.

  python benchmarks/throughput.py                                      # GPU
  python benchmarks/throughput.py --batches 2 --pipeline-envs 2 --image 64 --horizon 10   # CPU smoke
"""

from __future__ import annotations

import argparse
import os
import time

import _common
import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from interrep_mjx.assets import default_objects
from interrep_mjx.envs import make_env
from interrep_mjx.pipeline import build_observer
from interrep_mjx.render import Renderer
from interrep_mjx.rl import Normalizer, default_config, make_train
from interrep_mjx.rl.networks import init_params
from interrep_mjx.vision import make_encoder
from physics import SETTINGS, env_rate

PROTOCOL_ENV_STEPS = 900 * 80 * 200


def pipeline_rate(env, encoder, num_envs: int, feature: str = "interrep") -> dict:
    observer, _ = build_observer(env, feature, encoder)
    cfg = default_config()
    cfg.update(algo="dapg", use_demos=False, num_envs=num_envs, num_iters=1)
    fns = make_train(cfg, env, observer)
    params = init_params(fns.nets, jax.random.PRNGKey(0), observer.pro_dim, observer.vis_dim, env.action_size,
                         fns.log_std0)
    runner = fns.init(jax.random.PRNGKey(1), params, Normalizer.identity(observer.pro_dim, observer.vis_dim),
                      encoder.variables)
    update = jax.jit(fns.update)
    first, best = _common.time_fn(lambda r: update(r)[1], runner, repeats=1)
    steps = num_envs * env.horizon
    return dict(feature=feature, num_envs=num_envs, horizon=env.horizon, compile_s=first - best,
                seconds_per_iteration=best, env_steps_per_s=steps / best, renders_per_s=steps / 5 / best,
                # the 14.4 M env steps in iterations of num_envs trajectories
                protocol_minutes_same_env_steps=PROTOCOL_ENV_STEPS / (steps / best) / 60,
                # the paper's 900 iterations, each num_envs (paper: 80) trajectories
                protocol_minutes_900_iterations=900 * best / 60)


def render_rate(env, ren, n: int, size: int) -> dict:
    """Renders/s at batch n, on reset worlds (hand at its start pose above the object)."""
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), n))
    first, best = _common.time_fn(jax.jit(jax.vmap(ren.render_data)), states.data, states.info["object_id"])
    return dict(batch=n, size=size, window=ren.window, compile_s=first - best, images_per_s=n / best)


def encoder_rate(encoder, n: int, size: int) -> dict:
    x = jax.random.uniform(jax.random.PRNGKey(0), (n, size, size, 3))
    first, best = _common.time_fn(jax.jit(encoder.module.apply), encoder.variables, x)
    return dict(batch=n, dtype=jnp.dtype(encoder.module.dtype).name, compile_s=first - best, images_per_s=n / best)


def stage_split(physics: dict, render: dict, encoder: dict, pipe: dict) -> dict:
    """Seconds per pipeline iteration by stage: physics, rendering and encoder timed alone at the
    pipeline's batch and scaled to one iteration's calls; the rest (features, policy, GAE,
    NPG update) is what the pipeline takes beyond them."""
    n, steps = pipe["num_envs"], pipe["num_envs"] * pipe["horizon"]
    s = dict(physics=steps / physics["env_steps_per_s"], render=steps / 5 / render["images_per_s"],
             encoder=steps / 5 / encoder["images_per_s"])
    total = pipe["seconds_per_iteration"]
    s["features_policy_update"] = max(total - sum(s.values()), 0.0)
    return dict(num_envs=n, seconds_per_iteration=total, seconds=s,
                fraction={k: v / total for k, v in s.items()}, dominant=max(s, key=s.get))


def original_pipeline_rate(env, encoder_b1, steps: int = 50) -> dict:
    """CPU MuJoCo, one world, mujoco.Renderer every 5 env steps, ViT at batch 1."""
    mj = env.mj_model
    d = mujoco.MjData(mj)
    try:
        ren = mujoco.Renderer(mj, encoder_b1.image_size, encoder_b1.image_size)
    except Exception as e:
        return dict(error=f"mujoco.Renderer unavailable: {type(e).__name__}: {e}")
    fwd = jax.jit(lambda v, x: encoder_b1.module.apply(v, x))
    rng = np.random.default_rng(0)
    lo, hi = mj.actuator_ctrlrange.T
    ren.update_scene(d, "fixed")
    jax.block_until_ready(fwd(encoder_b1.variables, jnp.asarray(ren.render()[None] / 255.0, jnp.float32)))
    t0 = time.perf_counter()
    for t in range(steps):
        if t % 5 == 0:
            ren.update_scene(d, "fixed")
            img = ren.render()
            ren.enable_segmentation_rendering()
            ren.update_scene(d, "fixed")
            ren.render()
            ren.disable_segmentation_rendering()
            jax.block_until_ready(fwd(encoder_b1.variables, jnp.asarray(img[None] / 255.0, jnp.float32)))
        d.ctrl[:] = rng.uniform(lo, hi)
        for _ in range(env.config.frame_skip):
            mujoco.mj_step(mj, d)
    dt = time.perf_counter() - t0
    ren.close()
    return dict(env_steps_per_s=steps / dt, note="1 world; RGB + segmentation every 5 steps; ViT batch 1")


def cpu_rollout_rate(env, worlds: int = 256, nstep: int = 100) -> dict:
    """mujoco.rollout over all CPU cores (physics only)."""
    from mujoco import rollout
    mj = env.mj_model
    threads = os.cpu_count() or 1
    datas = [mujoco.MjData(mj) for _ in range(threads)]
    state = np.zeros((mujoco.mj_stateSize(mj, mujoco.mjtState.mjSTATE_FULLPHYSICS),))
    mujoco.mj_getState(mj, datas[0], state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    init = np.tile(state, (worlds, 1))
    lo, hi = mj.actuator_ctrlrange.T
    ctrl = np.random.default_rng(0).uniform(lo, hi, (worlds, nstep, mj.nu))
    rollout.rollout(mj, datas, init, ctrl[:, :2])
    t0 = time.perf_counter()
    rollout.rollout(mj, datas, init, ctrl)
    dt = time.perf_counter() - t0
    rate = worlds * nstep / dt
    return dict(threads=threads, physics_steps_per_s=rate, env_steps_per_s=rate / env.config.frame_skip)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default="1024,8192")
    p.add_argument("--pipeline-envs", default="256,1024")
    p.add_argument("--image", type=int, default=224)
    p.add_argument("--horizon", type=int, default=200)
    p.add_argument("--no-baselines", action="store_true", help="stages and pipeline only (A/B runs)")
    p.add_argument("--setting", default="default", choices=list(SETTINGS),
                   help="solver setting of the env (benchmarks/physics.py SETTINGS)")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    print(info)
    gpu = info["platform"] == "gpu"
    env = make_env("adroit_grasp", default_objects(), dict(horizon=args.horizon, **SETTINGS[args.setting]))
    res = dict(device=info, image=args.image, horizon=args.horizon, objects=list(env.bank.names),
               setting=dict(SETTINGS[args.setting], name=args.setting, newton_impl=env.config.newton_impl))
    save = lambda: _common.write_json(f"throughput_{_common.tag(info)}.json", res, args.out)
    pipe_envs = [int(v) for v in args.pipeline_envs.split(",") if v]  # "" -> the physics stage alone
    batches = sorted({int(b) for b in args.batches.split(",")} | set(pipe_envs))
    res["physics"] = []
    for b in batches:
        res["physics"].append(env_rate(env, b, 20))
        print(res["physics"][-1])
        save()
    ren = Renderer.for_env(env, args.image, args.image)
    enc_kw = dict(dtype=jnp.bfloat16, attention="cudnn") if gpu else {}
    encoder = make_encoder("vit_s16", None, image_size=args.image, **enc_kw)
    res["pipeline"], res["render"], res["encoder"], res["stages"] = [], [], [], []
    for n in pipe_envs:  # every stage at the pipeline's own batch, so that the stages add up
        res["render"].append(render_rate(env, ren, n, args.image))
        res["encoder"].append(encoder_rate(encoder, n, args.image))
        res["pipeline"].append(pipeline_rate(env, encoder, n))
        phys = next(r for r in res["physics"] if r["batch"] == n)
        res["stages"].append(stage_split(phys, res["render"][-1], res["encoder"][-1], res["pipeline"][-1]))
        for k in ("render", "encoder", "pipeline", "stages"):
            print(k, res[k][-1])
        save()
    if args.no_baselines:
        save()
        return
    best_rate = max(r["env_steps_per_s"] for r in res["pipeline"])
    res["protocol_minutes_estimate"] = PROTOCOL_ENV_STEPS / best_rate / 60
    res["baseline_original"] = original_pipeline_rate(env, make_encoder("vit_s16", None, image_size=args.image))
    res["baseline_cpu_rollout"] = cpu_rollout_rate(env)
    save()
    stock = make_env("adroit_grasp", default_objects(), dict(horizon=args.horizon, **SETTINGS["stock_newton20_ls50"]))
    res["baseline_mjx_stock_solver"] = env_rate(stock, res["physics"][-1]["batch"], 20)
    res["baseline_playground_leap"] = dict(error="not run: Playground downloads MuJoCo Menagerie at run time; "
                                                 "the benchmark machine has no network")
    orig = res["baseline_original"].get("env_steps_per_s")
    res["ratios"] = dict(
        pipeline_vs_original=best_rate / orig if orig else None,
        physics_vs_cpu_rollout=res["physics"][-1]["env_steps_per_s"] / res["baseline_cpu_rollout"]["env_steps_per_s"],
        physics_vs_mjx_stock_solver=res["physics"][-1]["env_steps_per_s"]
        / res["baseline_mjx_stock_solver"]["env_steps_per_s"])
    print({k: res[k] for k in ("protocol_minutes_estimate", "baseline_original", "baseline_cpu_rollout",
                               "baseline_mjx_stock_solver", "ratios")})
    save()


if __name__ == "__main__":
    main()
