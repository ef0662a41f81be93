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
from render import posed_states

PROTOCOL_ENV_STEPS = 900 * 80 * 200


def pipeline_rate(env, encoder, num_envs: int, feature: str = "interrep") -> dict:
    observer, _ = build_observer(env, feature, encoder)
    cfg = default_config()
    cfg.update(algo="dapg", use_demos=False, num_envs=num_envs, num_iters=1)
    fns = make_train(cfg, env, observer)
    params = init_params(fns.nets, jax.random.PRNGKey(0), observer.pro_dim, observer.vis_dim, env.action_size)
    runner = fns.init(jax.random.PRNGKey(1), params, Normalizer.identity(observer.pro_dim, observer.vis_dim),
                      encoder.variables)
    update = jax.jit(fns.update)
    first, best = _common.time_fn(lambda r: update(r)[1], runner, repeats=1)
    steps = num_envs * env.horizon
    return dict(feature=feature, num_envs=num_envs, horizon=env.horizon, compile_s=first - best,
                seconds_per_iteration=best, env_steps_per_s=steps / best, renders_per_s=steps / 5 / best)


def stage_split(res: dict, pipe: dict) -> dict:
    """Seconds per pipeline iteration by stage, from the stage benchmarks at the same batch."""
    n, steps = pipe["num_envs"], pipe["num_envs"] * pipe["horizon"]
    phys = [r for r in res["physics"] if r["batch"] == n]
    if not phys or res["render"]["batch"] != n or res["encoder"]["batch"] != n:
        return dict(note=f"no stage benchmark at batch {n}")
    s = dict(physics=steps / phys[0]["env_steps_per_s"], render=steps / 5 / res["render"]["images_per_s"],
             encoder=steps / 5 / res["encoder"]["images_per_s"])
    s["features_policy_update"] = max(pipe["seconds_per_iteration"] - sum(s.values()), 0.0)
    total = pipe["seconds_per_iteration"]
    return dict(num_envs=n, seconds=s, fraction={k: v / total for k, v in s.items()},
                dominant=max(s, key=s.get))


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
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    print(info)
    gpu = info["platform"] == "gpu"
    env = make_env("adroit_grasp", default_objects(), dict(horizon=args.horizon))
    res = dict(device=info, image=args.image, horizon=args.horizon, objects=list(env.bank.names))
    save = lambda: _common.write_json(f"throughput_{_common.tag(info)}.json", res, args.out)
    res["physics"] = [env_rate(env, int(b), 20) for b in args.batches.split(",")]
    print(res["physics"])
    save()
    ren = Renderer.for_env(env, args.image, args.image)
    pipe_envs = [int(v) for v in args.pipeline_envs.split(",")]
    b = max(pipe_envs)  # render / encoder at the pipeline's batch, so that stages add up
    states = posed_states(env, b)
    first, best = _common.time_fn(jax.jit(jax.vmap(ren.render_data)), states.data, states.info["object_id"])
    res["render"] = dict(batch=b, size=args.image, window=ren.window, compile_s=first - best,
                         images_per_s=b / best)
    print(res["render"])
    enc_kw = dict(dtype=jnp.bfloat16, attention="cudnn") if gpu else {}
    encoder = make_encoder("vit_s16", None, image_size=args.image, **enc_kw)
    x = jax.random.uniform(jax.random.PRNGKey(0), (b, args.image, args.image, 3))
    first, best = _common.time_fn(jax.jit(encoder.module.apply), encoder.variables, x)
    res["encoder"] = dict(batch=x.shape[0], dtype="bf16" if gpu else "fp32", compile_s=first - best,
                          images_per_s=x.shape[0] / best)
    print(res["encoder"])
    save()
    res["pipeline"] = []
    for n in pipe_envs:
        res["pipeline"].append(pipeline_rate(env, encoder, n))
        print(res["pipeline"][-1])
        save()
    res["stages"] = [stage_split(res, r) for r in res["pipeline"]]
    print(res["stages"])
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
