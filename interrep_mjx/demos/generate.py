"""Demo generation without human data: batched scripted grasp search, keep the successes.

For every object, ``candidates`` grasp candidates (palm offset, hand yaw, flexion;
see demos/scripted.py) are rolled out in the batched env at once; the rollouts
that meet the env's success criterion become demonstrations.

  python -m interrep_mjx.demos.generate --out demos.npz [--objects DIR] [--candidates 32]
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

import jax
import numpy as np

from interrep_mjx.demos.dataset import DemoSet, save_demos
from interrep_mjx.demos.scripted import default_params, jit_rollout, rollouts_in_batches, sample_params
from interrep_mjx.progress import Progress, busy
from interrep_mjx.runs import action_mapping_of, hand_scene_digest, physics_of


def demo_meta(env, generator: str, success_rate: dict, candidates: int,
              noise: tuple[float, float] | None, **extra) -> dict:
    """The meta of a demo set made in env: hand, horizon, physics, action mapping and scene (checked
    when a run loads it), the generator, per-object success rates, candidates per object, DART noise
    and ``extra``."""
    return dict(hand=env.config.hand, horizon=env.horizon, generator=generator,
                candidates_per_object=candidates, success_rate=success_rate, physics=physics_of(env.config),
                action_mapping=action_mapping_of(env.config), scene=hand_scene_digest(env.config.hand),
                noise=None if noise is None else dict(arm=float(noise[0]), hand=float(noise[1])), **extra)


def generate_demos(env, key: jax.Array, candidates: int = 16, keep: int = 8, batch: int = 1024,
                   steps: int | None = None, verbose: bool = True, noise: tuple[float, float] | None = None
                   ) -> DemoSet:
    """Scripted-grasp search over all objects of env; returns the successful rollouts
    (at most ``keep`` per object, ``steps`` long, default the horizon) and per-object
    success rates in meta. noise (arm, hand): DART action noise of the rollouts (see
    ``scripted.rollout``; the recorded actions are the clean ones), recorded in meta. verbose: progress
    lines, on the CPU also from inside the compiled rollouts (a program jax's persistent cache skips)."""
    n_obj = env.num_objects
    ids = np.repeat(np.arange(n_obj), candidates)
    k_params, k_roll = jax.random.split(key)
    params = sample_params(k_params, len(ids))
    first = jax.tree.map(lambda d, p: p.at[::candidates].set(d), default_params(), params)  # one default each
    batch = min(batch, len(ids))
    run = jit_rollout(env, steps, None if noise is None else tuple(map(float, noise)),
                      f"[demos] {batch} scripted rollouts, step" if verbose else None)
    progress = Progress("[demos] rollouts", len(ids), every_s=0.0) if verbose else None
    with busy("[demos] scripted grasp search") if verbose else contextlib.nullcontext():
        cat = rollouts_in_batches(run, k_roll, ids, first, batch, progress=progress)
    rates = {name: float(cat["success"][ids == i].mean()) for i, name in enumerate(env.bank.names)}
    chosen = np.concatenate([np.flatnonzero(cat["success"] & (ids == i))[:keep] for i in range(n_obj)])
    meta = demo_meta(env, "scripted_grasp_search", rates, candidates, noise)
    return DemoSet(list(env.bank.names), ids[chosen].astype(np.int32), cat["qpos"][chosen],
                   cat["f_pro"][chosen], cat["action"][chosen], cat["success"][chosen], meta)


def main(argv=None) -> None:
    """python -m interrep_mjx.demos.generate; a bad input ends in one line on stderr (``run_cli``)."""
    from interrep_mjx.cli.common import run_cli
    run_cli("generate", _generate_main, argv)


def add_demo_flags(p: argparse.ArgumentParser, keep: int, batch: int) -> None:
    """The flags every demo generator shares (--out, --hand, --objects, --object-names, --keep,
    --batch, --seed, --noise, --arm_action, --arm_delta_scale, --debug); ``demo_env`` checks them."""
    from interrep_mjx.cli.common import add_debug_flag
    from interrep_mjx.envs import HANDS
    from interrep_mjx.envs.hands import ARM_ACTIONS

    p.add_argument("--out", required=True, help="output .npz")
    p.add_argument("--hand", default="adroit", choices=sorted(HANDS))
    p.add_argument("--objects", default=None, help="folder of OBJ/STL meshes (default: embedded set)")
    p.add_argument("--object-names", default=None, help="comma list: only these objects of --objects")
    p.add_argument("--keep", type=int, default=keep, help="demos kept per object")
    p.add_argument("--batch", type=int, default=batch, help="worlds per rollout call")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", default=None, help="ARM,HAND: DART action noise std of the rollouts (default none)")
    p.add_argument("--arm_action", default="absolute", choices=ARM_ACTIONS,
                   help="the env's arm action mapping the demos' actions are in (a run using them needs the same)")
    p.add_argument("--arm_delta_scale", type=float, default=None,
                   help="with --arm_action delta: target step per unit action, in half ranges (env default)")
    add_debug_flag(p)


def demo_env(p: argparse.ArgumentParser, args: argparse.Namespace, at_least: dict[str, int]):
    """(grasp env of the flags' hand and objects, noise (arm, hand) or None), after checking the
    shared flags and ``at_least`` (flag -> minimum); a bad one is a parser error."""
    from interrep_mjx.assets import ObjectError, load_objects, parse_names
    from interrep_mjx.cli.common import check_ranges
    from interrep_mjx.envs import make_env

    check_ranges(p, args, dict(keep=1, batch=1, **at_least))
    if Path(args.out).is_dir():
        p.error(f"--out {args.out}: a folder, not a .npz file")
    noise = None
    if args.noise:
        try:
            noise = tuple(float(v) for v in args.noise.split(","))
        except ValueError:
            noise = ()
        if len(noise) != 2 or not all(v >= 0 for v in noise):
            p.error(f"--noise must be two numbers >= 0, ARM,HAND; got {args.noise!r}")
    mapping = dict(arm_action=args.arm_action)
    if args.arm_delta_scale is not None:
        if args.arm_action != "delta" or not args.arm_delta_scale > 0:
            p.error(f"--arm_delta_scale needs --arm_action delta and a value > 0, got {args.arm_delta_scale}")
        mapping["arm_delta_scale"] = args.arm_delta_scale
    try:
        objects = load_objects(args.objects, parse_names(args.object_names))
    except ObjectError as e:
        p.error(str(e))
    return make_env(f"{args.hand}_grasp", objects, mapping), noise


def _generate_main(argv: list[str]) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--candidates", type=int, default=16, help="grasp candidates per object")
    add_demo_flags(p, keep=8, batch=1024)
    args = p.parse_args(argv)
    env, noise = demo_env(p, args, dict(candidates=1))
    demos = generate_demos(env, jax.random.PRNGKey(args.seed), args.candidates, args.keep, args.batch, noise=noise)
    path = save_demos(args.out, demos)
    for name, rate in demos.meta["success_rate"].items():
        print(f"{name:24s} scripted success {100 * rate:5.1f} %")
    print(f"wrote {len(demos)} demos to {path}")


if __name__ == "__main__":
    main()
