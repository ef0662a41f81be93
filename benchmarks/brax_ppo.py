"""brax PPO (through interrep_mjx.rl.brax_ppo) beside our PPO: same env, worlds, seed and env-step
budget, state observations; throughput and deterministic success of each, in one JSON.

  python benchmarks/brax_ppo.py --env adroit_grasp --num_envs 512 --steps 5000000 \\
      --out benchmarks/results/<gpu>/brax_ppo.json
  python benchmarks/brax_ppo.py --env point_reach --num_envs 64 --steps 200000 --out /tmp/brax_ppo.json  # CPU

Ours: ``make_train`` with algo=ppo and the ``state`` feature (train.py --algo ppo --feature state),
budget // (num_envs x horizon) iterations, compiled ahead (compile_s) and then run (run_s).
brax: ``train_brax_ppo`` (``ppo_defaults``: our PPO's discount, GAE lambda, learning rate, clip,
epochs, minibatches, grad norm and layer sizes; brax's short unrolls and tanh-Gaussian policy) for
at least our env steps, in --epochs compiled epochs: its first epoch holds the compile, so its
env_steps_per_s is that of the later epochs. Both throughputs count env steps of training (rollouts
plus updates). Deterministic success: --eval_worlds episodes of each final policy in our env,
the same objects and placements for both, success as our ``TrainFns.evaluate``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import _common
import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.envs import make_env
from interrep_mjx.rl import default_config, make_train
from interrep_mjx.rl.rollout import Observer


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="adroit_grasp", help="a registered env with obs 'state' (or point_reach)")
    p.add_argument("--num_envs", "--num-envs", type=int, default=512, help="parallel worlds of both")
    p.add_argument("--steps", type=int, default=5_000_000, help="env-step budget of each")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=4, help="brax: compiled epochs (>= 2 gives a compile-free rate)")
    p.add_argument("--eval_worlds", "--eval-worlds", type=int, default=None, help="default: --num_envs")
    p.add_argument("--horizon_as", default="truncation", choices=["truncation", "termination"],
                   help="brax: how the horizon ends an episode (see interrep_mjx.rl.brax_ppo)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="env config override (e.g. num_slots=2 for a quick CPU compile); VALUE as JSON")
    p.add_argument("--only", choices=["ours", "brax"], default=None, help="run one side only")
    p.add_argument("--out", required=True, help="JSON path")
    args = p.parse_args(argv)
    if args.num_envs < 1 or args.steps < 1 or args.epochs < 1:
        p.error("--num_envs, --steps and --epochs must be >= 1")
    args.overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            args.overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            args.overrides[key] = value
    return args


def observer_of(env) -> Observer:
    """The ``state`` feature's inputs (f_pro, then the rest of obs["state"]), or f_pro alone."""
    shapes = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs
    if "state" not in shapes:
        return Observer(shapes["f_pro"].shape[-1], 0)
    pro = shapes["f_pro"].shape[-1]
    return Observer(pro, shapes["state"].shape[-1] - pro, privileged=True)


def run_ours(env, args, eval_ids, k_eval) -> dict:
    per_iter = args.num_envs * env.horizon
    cfg = default_config()
    cfg.update(algo="ppo", num_envs=args.num_envs, num_iters=max(1, round(args.steps / per_iter)))
    fns = make_train(cfg, env, observer_of(env))
    key = jax.random.PRNGKey(args.seed)
    t0 = time.perf_counter()
    train = jax.jit(fns.train).lower(key).compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    runner, m = jax.block_until_ready(train(key))
    run_s = time.perf_counter() - t0
    success, ret = jax.jit(fns.evaluate)(runner.params, runner.norm, k_eval, eval_ids)
    steps = cfg.num_iters * per_iter
    return dict(algo="interrep_mjx PPO (make_train algo=ppo, feature state)", env_steps=steps,
                iterations=cfg.num_iters, compile_s=compile_s, run_s=run_s, wall_s=compile_s + run_s,
                env_steps_per_s=steps / run_s, env_steps_per_s_incl_compile=steps / (compile_s + run_s),
                train_success_rate_last=float(m["success_rate"][-1]),
                train_return_last=float(m["episode_return"][-1]),
                eval=dict(worlds=int(eval_ids.shape[0]), success_rate=float(np.mean(success)),
                          return_mean=float(np.mean(ret))))


def run_brax(env, args, steps, eval_ids, k_eval) -> dict:
    from interrep_mjx.rl.brax_ppo import BraxEnv, evaluate_brax_policy, ppo_defaults, train_brax_ppo

    marks = []  # (env steps, seconds since the start) after each epoch
    t0 = time.perf_counter()
    make_policy, params, _ = train_brax_ppo(
        env, None, num_timesteps=steps, num_envs=args.num_envs, seed=args.seed, horizon_as=args.horizon_as,
        num_evals=args.epochs + 1, progress_fn=lambda s, _: marks.append((int(s), time.perf_counter() - t0)))
    wall_s = time.perf_counter() - t0
    out = jax.jit(lambda p: evaluate_brax_policy(env, make_policy, p, k_eval, eval_ids.shape[0],
                                                 object_ids=eval_ids))(params)
    done = marks[-1][0]
    (s1, t1), (s2, t2) = (marks[0], marks[-1]) if len(marks) > 1 else ((0, 0.0), marks[-1])
    settings = {k: v for k, v in ppo_defaults(env, args.num_envs).items() if k != "network_factory"}
    return dict(algo="brax.training.agents.ppo.train via interrep_mjx.rl.brax_ppo", env_steps=done,
                epochs=len(marks), wall_s=wall_s, first_epoch_s=marks[0][1],
                env_steps_per_s=(s2 - s1) / (t2 - t1), env_steps_per_s_incl_compile=done / wall_s,
                steady_rate_from="epochs 2.." if len(marks) > 1 else "epoch 1 (compile included)",
                obs_key=BraxEnv(env).obs_key, horizon_as=args.horizon_as,
                settings=dict(settings, hidden=(256, 256)),
                eval=dict(worlds=int(eval_ids.shape[0]), success_rate=float(np.mean(out["success"])),
                          return_mean=float(np.mean(out["return"]))))


def main(argv=None) -> dict:
    args = parse_args(argv)
    env = make_env(args.env, config=args.overrides or None)
    n_eval = args.eval_worlds or args.num_envs
    eval_ids = jnp.arange(n_eval, dtype=jnp.int32) % getattr(env, "num_objects", 1)
    k_eval = jax.random.PRNGKey(args.seed + 1000)
    result = dict(device=_common.device_info(), command=" ".join([sys.executable, *sys.argv]), env=args.env,
                  env_overrides=args.overrides, num_envs=args.num_envs, horizon=env.horizon, seed=args.seed,
                  budget_steps=args.steps)
    steps = args.steps
    if args.only != "brax":
        result["ours"] = run_ours(env, args, eval_ids, k_eval)
        steps = result["ours"]["env_steps"]  # brax gets at least the same env steps
        print(f"ours: {result['ours']['env_steps']:,} steps, {result['ours']['env_steps_per_s']:,.0f} env-steps/s, "
              f"eval success {result['ours']['eval']['success_rate']:.3f}", flush=True)
    if args.only != "ours":
        result["brax"] = run_brax(env, args, steps, eval_ids, k_eval)
        print(f"brax: {result['brax']['env_steps']:,} steps, {result['brax']['env_steps_per_s']:,.0f} env-steps/s, "
              f"eval success {result['brax']['eval']['success_rate']:.3f}", flush=True)
    out = Path(args.out)
    _common.write_json(out.name, result, out.parent)
    return result


if __name__ == "__main__":
    main()
