"""Demonstrations from a trained policy (a learned expert, e.g. a run of the ``state`` feature):
its episodes that meet the env's success criterion, at random placements of every object of the run.
They are closed-loop demos, one per successful episode. By default the episodes are deterministic
(the mean action); with --noisy the expert acts under its own exploration noise and each step's
label is its mean action there (DART: demos that show how to come back from the states a noisy
policy reaches).

  python -m interrep_mjx.demos.expert RUN --out demos.npz [--episodes 32 --keep 16] [--noisy] [--mix other.npz ...]

``--objects DIR [--object-names a,b]``: the expert's episodes on other objects than its own (e.g. a
policy trained on the embedded objects, tried on GRAB's); only the objects it grasps get demos.

``--mix`` adds other demo sets (e.g. synthesised ones) to the file; each demo keeps its source.
"""

from __future__ import annotations

import argparse
import sys

import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.demos.dataset import DemoSet, load_demos, merge_demos, save_demos
from interrep_mjx.demos.generate import demo_meta
from interrep_mjx.demos.scripted import rollouts_in_batches
from interrep_mjx.progress import Progress
from interrep_mjx.rl.networks import action_dist
from interrep_mjx.rl.rollout import collect
from interrep_mjx.rl.train import std_metrics


def policy_demos(loaded: dict, episodes: int = 32, keep: int = 16, seed: int = 0, batch: int = 256,
                 source: str = "", noisy: bool = False, log=print) -> DemoSet:
    """The successful episodes of a loaded run (``runs.load_run``; its first seed), at most ``keep``
    per object, from ``episodes`` per object: deterministic, or with ``noisy`` under the policy's own
    noise, labelled with its mean action at each visited state. meta records the run (``source``, its
    directory), its feature and iteration, the per-object success rates and, with ``noisy``, the
    policy's mean noise std on the arm and hand actions."""
    env, observer, fns, aux = loaded["env"], loaded["observer"], loaded["fns"], loaded["aux"]
    runner = jax.tree.map(lambda x: x[0], loaded["runners"])
    names = list(env.bank.names)
    ids = np.repeat(np.arange(len(names)), episodes)

    def run(key, object_ids, _):
        trs, final = collect(env, observer, fns.nets, runner.params, runner.norm, key, object_ids.shape[0],
                             object_ids, deterministic=not noisy, aux=aux)
        label = action_dist(fns.nets, runner.params, runner.norm, trs.pro, trs.vis)[0] if noisy else trs.action
        return final, dict(qpos=trs.qpos, f_pro=trs.pro, action=jnp.clip(label, -1.0, 1.0),
                           lift=trs.metrics["lift_height"])

    progress = Progress("policy demos: episodes", len(ids), log, every_s=0.0)
    out = rollouts_in_batches(jax.jit(run), jax.random.PRNGKey(seed), ids, jnp.zeros(len(ids)),
                              min(batch, len(ids)), progress=progress)
    rates = {n: float(out["success"][ids == i].mean()) for i, n in enumerate(names)}
    chosen = np.concatenate([np.flatnonzero(out["success"] & (ids == i))[:keep] for i in range(len(names))])
    config = loaded["config"]
    std = std_metrics(runner.params["log_std"], env.num_arm)
    noise = (float(std["policy_std_arm"]), float(std["policy_std_hand"])) if noisy else None
    meta = demo_meta(env, "policy", rates, episodes, noise, policy=dict(
        run=source, feature=config["feature"], algo=config["algo"], iteration=int(loaded["iteration"])))
    return DemoSet(names, ids[chosen].astype(np.int32), out["qpos"][chosen], out["f_pro"][chosen],
                   out["action"][chosen], out["success"][chosen], meta)


def main(argv=None) -> None:
    """python -m interrep_mjx.demos.expert; a bad input ends in one line on stderr (``run_cli``)."""
    from interrep_mjx.cli.common import run_cli
    run_cli("expert", _expert_main, argv)


def _expert_main(argv: list[str]) -> None:
    from interrep_mjx.cli.common import add_debug_flag, add_object_flags, check_object_flags, check_ranges
    from interrep_mjx.runs import load_run, object_overrides

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="run directory written by train.py (a grasp task)")
    p.add_argument("--out", required=True, help="output .npz")
    p.add_argument("--episodes", type=int, default=32, help="deterministic episodes per object")
    p.add_argument("--keep", type=int, default=16, help="demos kept per object")
    p.add_argument("--batch", type=int, default=256, help="worlds per rollout call")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noisy", action="store_true", help="act under the policy's noise, label with its mean")
    p.add_argument("--mix", nargs="*", default=[], help="demo files to merge with the policy's demos")
    add_object_flags(p)
    add_debug_flag(p)
    args = p.parse_args(argv)
    check_ranges(p, args, dict(episodes=1, keep=1, batch=1))
    check_object_flags(p, args)
    log = lambda m: print(f"[expert] {m}", file=sys.stderr, flush=True)
    others = [load_demos(f) for f in args.mix]  # a bad file fails before the run is built
    loaded = load_run(args.run, object_overrides(args.objects, args.object_names), log=log)
    if not hasattr(loaded["env"], "bank"):
        p.error(f"{args.run}: a {loaded['config']['task']} run; policy demos need a grasp task")
    demos = policy_demos(loaded, args.episodes, args.keep, args.seed, args.batch, source=args.run,
                         noisy=args.noisy, log=log)
    for name, rate in demos.meta["success_rate"].items():
        print(f"{name:24s} policy success {100 * rate:5.1f} %")
    if others:
        demos = merge_demos([demos, *others])
    path = save_demos(args.out, demos)
    counts = dict(zip(*np.unique(demos.sources(), return_counts=True)))
    print(f"wrote {len(demos)} demos to {path} ({', '.join(f'{k}: {v}' for k, v in counts.items())})")


if __name__ == "__main__":
    main()
