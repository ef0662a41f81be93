"""Why a trained grasp policy's episodes fail: each deterministic episode of ``eval.py`` sorted into one outcome.

  python benchmarks/failures.py runs/grasp_state_dapg --episodes 16
  python benchmarks/failures.py RUN --objects ../shared/objects/grab --episodes 8 --out failures_grab.json

The episodes are eval.py's (same seed, same placements, the run's first seed's policy, its mean action; with
--stochastic its sampled actions, on the same placements and pixel samples); marginal
episodes can still come out otherwise than in eval.py's table, whose program differs in floating-point order.
Every episode gets the first outcome that fits:
  success       the task's criterion (object within success_radius of its target for success_steps steps)
  no_grip       never two hand parts on the object at once
  not_lifted    gripped, but the object never rose 2 cm
  missed        lifted, but never within success_radius of the target
  dropped       reached the target, and the object ends below 2 cm
  too_late      reached the target and is still there at the end, too few steps to count
  drifted       reached the target, still lifted at the end, but off it
Per object: the count of each outcome, and the median of the episode's highest lift [m], its first step at the
target and its steps at the target. Physics restarts are counted apart (a restarted episode keeps its outcome).
Every failed episode is listed with its highest and final lift, its first step at the target and its steps there,
and with how the hand went up: the highest rise of the arm's vertical slide [m] and the mean number of hand parts
on the object over the steps with the hand 5 cm or more above its start (a hand that rose as in a success while
that count fell lost its grip). ``--set env.KEY=VALUE`` replays the run under another env setting (e.g.
``env.max_geom_pairs=-1``: exact contacts) on the same placements.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import _common
import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.cli.common import add_object_flags, check_object_flags
from interrep_mjx.envs.hands import hand_spec
from interrep_mjx.rl import checkpoint as ck
from interrep_mjx.rl.rollout import collect
from interrep_mjx.runs import load_run, object_overrides, parse_override

OUTCOMES = ("success", "no_grip", "not_lifted", "missed", "dropped", "too_late", "drifted")
LIFTED = 0.02  # [m]
RAISED = 0.05  # [m]: the hand's rise above which its grip is counted


def outcomes(metrics: dict, success: np.ndarray) -> dict:
    """Per-episode outcome and statistics from a rollout's metrics (name -> (T, B)) and final success (B,):
    dict(outcome (B,) str, max_lift, end_lift (B,) [m], first_near (B,) step or -1, near_steps (B,), restarts (B,))."""
    lift = np.asarray(metrics["lift_height"])
    near = np.asarray(metrics["reward/success"]) > 0
    grip = np.asarray(metrics["num_contacts_hand_object"]).max(0) >= 2
    near_steps = near.sum(0)
    first_near = np.where(near.any(0), near.argmax(0), -1)
    max_lift, end_lift, end_near = lift.max(0), lift[-1], near[-1]
    out = np.full(success.shape, "drifted", dtype=object)
    rules = [  # the last rule that fits wins, so the list runs from the least to the most specific outcome
        (near_steps > 0) & end_near, (near_steps > 0) & (end_lift < LIFTED), near_steps == 0,
        max_lift < LIFTED, ~grip, success > 0]
    for name, hit in zip(("too_late", "dropped", "missed", "not_lifted", "no_grip", "success"), rules):
        out[hit] = name
    return dict(outcome=out, max_lift=max_lift, end_lift=end_lift, first_near=first_near, near_steps=near_steps,
                restarts=np.asarray(metrics["physics_reset"]).sum(0))


def hand_lift(qpos: np.ndarray, contacts: np.ndarray, z_joint: int) -> dict:
    """How the hand went up in each episode: qpos (T, B, nq), contacts (T, B) hand parts on the object, z_joint
    the qpos index of the arm's vertical slide. dict(hand_rise_max (B,) [m], held_raised (B,): the mean
    contacts over the steps with the hand RAISED or more above its start, NaN where it never got there)."""
    rise = qpos[:, :, z_joint] - qpos[0, :, z_joint]
    raised = rise >= RAISED
    held = np.where(raised.any(0), (contacts * raised).sum(0) / np.maximum(raised.sum(0), 1), np.nan)
    return dict(hand_rise_max=rise.max(0), held_raised=held)


def add_episode_flags(p: argparse.ArgumentParser) -> None:
    """The flags of ``rollout``: the run, its objects, episodes per object, seed, checkpoint, noise."""
    p.add_argument("run", help="run directory written by train.py (a grasp task)")
    add_object_flags(p)
    p.add_argument("--episodes", type=int, default=16, help="episodes per object")
    p.add_argument("--seed", type=int, default=100, help="eval.py's --seed")
    p.add_argument("--iteration", type=int, default=None, help="that checkpoint (default: the latest)")
    p.add_argument("--stochastic", action="store_true",
                   help="sample the policy's actions (its mean plus its own noise, as in training) instead of "
                        "taking the mean: what the noise alone changes on the same placements")
    p.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE",
                   help="replay under another env setting (repeatable), e.g. --set env.max_geom_pairs=-1")
    p.add_argument("--encoder_dtype", choices=("float32", "bfloat16"), default=None,
                   help="the encoder's precision (default: the backend's, bf16 on a GPU and fp32 on a CPU)")


def rollout(p: argparse.ArgumentParser, args: argparse.Namespace, keep_state: bool = False):
    """eval.py's episodes of ``args`` (add_episode_flags): (loaded run, object names, object ids (B,),
    Transition (T, B, ...)); keep_state also records the env's true state (``Transition.priv``)."""
    run = Path(args.run)
    if not (run / "config.json").is_file():
        p.error(f"{run}: not a run directory (no config.json)")
    if args.episodes < 1:
        p.error("--episodes must be >= 1")
    check_object_flags(p, args)
    if not ck.saved_steps(run):
        raise SystemExit(f"{run}: no checkpoint yet")
    overrides = {**(object_overrides(args.objects, args.object_names) or {}),
                 **({"encoder_dtype": args.encoder_dtype} if args.encoder_dtype else {})}
    env_set = {}
    for item in args.set:
        try:
            target, path, value = parse_override(item)
        except ValueError as e:
            p.error(str(e))
        if target != "env":
            p.error(f"--set {item!r}: only env.KEY=VALUE changes a replay")
        env_set[path] = value
    args.env_set = env_set  # parsed, for the result
    if env_set:
        recorded = ck.read_config(run).get("overrides", {})
        overrides["overrides"] = {**recorded, "env": {**recorded.get("env", {}), **env_set}}
    loaded = load_run(run, overrides, log=lambda m: print(f"[{p.prog}] {m}"), iteration=args.iteration)
    env, observer, fns, aux, config = loaded["env"], loaded["observer"], loaded["fns"], loaded["aux"], loaded["config"]
    if not hasattr(env, "bank"):
        raise SystemExit(f"{run}: a {config['task']} run; the outcomes are those of the grasp tasks")
    r0 = jax.tree.map(lambda x: x[0], loaded["runners"])
    names = list(env.bank.names)
    ids = jnp.repeat(jnp.arange(len(names)), args.episodes)
    key = jax.random.split(jax.random.PRNGKey(args.seed), len(config["seeds"]))[0]  # eval.py's first seed
    roll = jax.jit(lambda params, norm: collect(env, observer, fns.nets, params, norm, key, ids.shape[0], ids,
                                                deterministic=not args.stochastic, aux=aux,
                                                keep_state=keep_state)[0])
    return loaded, names, np.asarray(ids), roll(r0.params, r0.norm)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_episode_flags(p)
    p.add_argument("--out", default=None, help="JSON output (default: RUN/failures_<objects>.json)")
    args = p.parse_args(argv)
    loaded, names, obj, trs = rollout(p, args)
    env, config, run = loaded["env"], loaded["config"], Path(args.run)
    ep = outcomes(trs.metrics, np.asarray(trs.success[-1]))
    z_joint = hand_spec(config["hand"])["arm_ik_joints"][2]  # qpos index of the arm's vertical slide
    up = hand_lift(np.asarray(trs.qpos), np.asarray(trs.metrics["num_contacts_hand_object"]), z_joint)
    rows = []
    for i, n in enumerate(names):
        m = obj == i
        reached = m & (ep["first_near"] >= 0)
        rows.append(dict(object=n, episodes=int(m.sum()), **{k: int((ep["outcome"][m] == k).sum()) for k in OUTCOMES},
                         median_max_lift=float(np.median(ep["max_lift"][m])),
                         median_first_near=float(np.median(ep["first_near"][reached])) if reached.any() else None,
                         median_near_steps=float(np.median(ep["near_steps"][reached])) if reached.any() else None,
                         restarts=int(ep["restarts"][m].sum())))
    total = {k: int((ep["outcome"] == k).sum()) for k in OUTCOMES}
    median = lambda v: float(np.nanmedian(v)) if np.isfinite(v).any() else None
    failed = [dict(object=names[obj[b]], episode=int(b % args.episodes), outcome=str(ep["outcome"][b]),
                   max_lift=float(ep["max_lift"][b]), end_lift=float(ep["end_lift"][b]),
                   first_near=int(ep["first_near"][b]), near_steps=int(ep["near_steps"][b]),
                   hand_rise_max=float(up["hand_rise_max"][b]), held_raised=median(up["held_raised"][b:b + 1]))
              for b in np.flatnonzero(ep["outcome"] != "success")]
    how = {k: dict(episodes=int(m.sum()), **{f: median(up[f][m]) for f in up})
           for k in OUTCOMES if (m := ep["outcome"] == k).any()}
    result = dict(device=_common.device_info(), run=str(run), iteration=loaded["iteration"],
                  feature=config["feature"], episodes=args.episodes, seed=args.seed,
                  stochastic=args.stochastic, horizon=env.horizon,
                  success_steps=int(env.config.success_steps), lifted_m=LIFTED, raised_m=RAISED,
                  env_set=args.env_set, total=total, hand_by_outcome=how, objects=rows, failed=failed)
    name = Path(args.objects).name if args.objects else "train_objects"
    path = Path(args.out) if args.out else run / f"failures_{name}.json"
    path.write_text(json.dumps(result, indent=2))
    head = "| object | " + " | ".join(OUTCOMES) + " | max lift [cm] | first at target | steps there |"
    print(head + "\n|" + "---|" * (len(OUTCOMES) + 4))
    for r in rows:
        fmt = lambda v: "-" if v is None else f"{v:.0f}"
        print(f"| {r['object']} | " + " | ".join(str(r[k]) for k in OUTCOMES) +
              f" | {100 * r['median_max_lift']:.1f} | {fmt(r['median_first_near'])} | {fmt(r['median_near_steps'])} |")
    print("| all | " + " | ".join(str(total[k]) for k in OUTCOMES) + " | | | |")
    for k, h in how.items():
        held = "-" if h["held_raised"] is None else f"{h['held_raised']:.2f}"
        print(f"{k}: {h['episodes']} episodes, median hand rise {100 * h['hand_rise_max']:.1f} cm, hand parts on the "
              f"object while raised {held}")
    print(f"wrote {path}")
    return result


if __name__ == "__main__":
    main()
