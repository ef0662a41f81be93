"""How much of DAPG's direction is signal: its gradient on independent batches from one checkpoint.

  python benchmarks/gradient_noise.py RUN --objects ../shared/objects/grab --object-names a,b,... --num_envs 80
  python benchmarks/gradient_noise.py RUN --num_envs 80 --batches 8 --out noise_embedded.json

K batches of N trajectories each, all from the same checkpoint (the run's first seed: its policy under its own
noise, its value, its normaliser; fresh objects and placements per batch, as in a training iteration), give K
DAPG directions (``TrainFns.gradients``): the surrogate's gradient g, its RL term's alone g_rl, and the NPG
directions x = F^-1 g of both (each batch's own Fisher; the step without its KL scaling). With the true
direction mu and the noise covariance Sigma_N of one batch's estimate, E[v_i . v_j] = |mu|^2 for i != j and
E[|v_i|^2] = |mu|^2 + tr(Sigma_N), where tr(Sigma_N) falls as 1/N. Per direction the result holds
  signal    |mu|^2, the mean of the K (K - 1) / 2 pairwise dot products
  noise     tr(Sigma_N), the mean squared norm less the signal
  b_noise   N tr(Sigma_N) / |mu|^2 in trajectories: the batch at which noise and signal are equal, the
            'simple noise scale' of McCandlish et al. 2018 (An Empirical Model of Large-Batch Training);
            null where no signal shows above the noise (signal <= 0)
  cos       the mean pairwise cosine of two batches' directions (1: every batch points the same way; near 0:
            a step is mostly noise), and cos_predicted_at: the cosine expected at other batch sizes,
            |mu|^2 / (|mu|^2 + tr(Sigma_N) N / M)
Parameter-space cosines depend on how the parameters are scaled; the held-out gain does not: held_out_gain is
mean_{i != j} g_j . s_i / mean_i g_i . s_i for the NPG steps s_i (surrogate and RL term alone), the first-order
gain of one batch's step on the other batches' objectives over the gain on its own. 1: a step's gain holds on
fresh trajectories; 0: it fits its own batch's noise only.
The same from the batches pooled by twos and fours (the mean of their directions, 2N and 4N trajectories) checks
that the noise falls as 1/N. ``--iteration_for_demos K`` evaluates the demo term's weight as at DAPG iteration K
(default: the checkpoint's own), which changes g and the NPG directions of the surrogate, not g_rl;
``--std_scale S`` measures the same policy means under S times the policy's noise (more exploration).

``--estimator train.KEY=VALUE[,train.KEY=VALUE]`` (repeatable) adds the RL direction of other advantage
estimators on the same trajectories (e.g. ``train.gae_lambda=0.8``): per estimator the noise of its NPG
direction and its held-out gain on the run's own estimator, mean_{i != j} g_j . s'_i / mean_i g_i . s_i with
g, s the run's RL gradient and step and s' the estimator's step (each step on its own batch's KL budget). The
run's estimator scores its own held-out gain; one that scores more gains more on fresh trajectories per step.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import _common
import jax
import numpy as np

from interrep_mjx.cli.common import add_object_flags, check_object_flags
from interrep_mjx.rl import checkpoint as ck
from interrep_mjx.rl.rollout import collect, episode_metrics
from interrep_mjx.rl import make_train
from interrep_mjx.runs import apply_overrides, load_run, object_overrides, parse_override

DIRECTIONS = ("g", "g_rl", "natural", "natural_rl")  # natural: F^-1 g, the NPG step without its KL scaling


def noise_scale(v: np.ndarray, n: int, at: tuple[int, ...] = (80, 512, 2048)) -> dict:
    """Signal, noise and noise scale of K directions v (K, P), each from a batch of n trajectories (module doc)."""
    k = v.shape[0]
    if k < 2:
        raise ValueError("noise_scale: needs at least 2 batches")
    gram = v @ v.T
    off = ~np.eye(k, dtype=bool)
    signal = float(gram[off].mean())
    noise = float(np.diag(gram).mean() - signal)
    norms = np.sqrt(np.diag(gram))
    cos = float((gram / np.outer(norms, norms))[off].mean())
    out = dict(batches=k, trajectories=n, signal=signal, noise=noise, cos=cos,
               b_noise=n * noise / signal if signal > 0 else None)
    if signal > 0:
        out["cos_predicted_at"] = {str(m): signal / (signal + noise * n / m) for m in at}
    return out


def held_out_gain(g: np.ndarray, s: np.ndarray, s_own: np.ndarray | None = None) -> float:
    """mean_{i != j} g_j . s_i / mean_i g_i . s_own_i for gradients g and steps s, s_own (K, P) of K batches
    (module doc); s_own: the steps whose own gain is the unit (default: s)."""
    cross = g @ s.T  # [j, i] = g_j . s_i
    own = np.einsum("ip,ip->i", g, s if s_own is None else s_own)
    off = ~np.eye(g.shape[0], dtype=bool)
    return float(cross[off].mean() / own.mean())


def parse_estimator(item: str) -> dict:
    """'train.gae_lambda=0.8,train.gamma=0.99' -> {'gae_lambda': 0.8, 'gamma': 0.99}; ValueError unless every
    entry is train.KEY=VALUE."""
    out = {}
    for entry in item.split(","):
        target, path, value = parse_override(entry)
        if target != "train":
            raise ValueError(f"--estimator {item!r}: only train.KEY=VALUE entries")
        out[path] = value
    return out


def pooled(v: np.ndarray, size: int) -> np.ndarray:
    """The means of consecutive groups of ``size`` rows of v (K, P): directions of batches ``size`` times larger."""
    groups = v.shape[0] // size
    return v[:groups * size].reshape(groups, size, -1).mean(1)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="run directory written by train.py (DAPG)")
    add_object_flags(p)
    p.add_argument("--iteration", type=int, default=None, help="that checkpoint (default: the latest)")
    p.add_argument("--num_envs", type=int, default=80, help="trajectories per batch (N)")
    p.add_argument("--batches", type=int, default=8, help="independent batches (K >= 2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--demos", default=None,
                   help="the run's demos (.npz), for the surrogate's demo term (default: none, so g = g_rl)")
    p.add_argument("--iteration_for_demos", type=int, default=None,
                   help="the demo term's weight as at this DAPG iteration (default: the checkpoint's)")
    p.add_argument("--std_scale", type=float, default=1.0,
                   help="multiply the policy's std by this (its exploration noise; the means stay)")
    p.add_argument("--estimator", action="append", default=[], metavar="train.KEY=VALUE[,...]",
                   help="another advantage estimator on the same trajectories (repeatable; module doc)")
    p.add_argument("--out", default=None, help="JSON output (default: RUN/gradient_noise_<objects>_<N>.json)")
    args = p.parse_args(argv)
    run = Path(args.run)
    if not (run / "config.json").is_file():
        p.error(f"{run}: not a run directory (no config.json)")
    if args.batches < 2 or args.num_envs < 1:
        p.error("--batches must be >= 2 and --num_envs >= 1")
    if not args.std_scale > 0:
        p.error("--std_scale must be > 0")
    if args.demos and not Path(args.demos).is_file():
        p.error(f"--demos: no such file: {args.demos}")
    try:
        estimators = {item: parse_estimator(item) for item in args.estimator}
    except ValueError as e:
        p.error(str(e))
    check_object_flags(p, args)
    if not ck.saved_steps(run):
        raise SystemExit(f"{run}: no checkpoint yet")
    if ck.read_config(run).get("algo", "dapg") != "dapg":
        p.error(f"{run}: not a DAPG run")
    overrides = object_overrides(args.objects, args.object_names)
    log = lambda m: print(f"[gradient_noise] {m}", flush=True)
    loaded = load_run(run, overrides, log=log, iteration=args.iteration, demos=args.demos)
    env, observer, fns = loaded["env"], loaded["observer"], loaded["fns"]
    runner = jax.tree.map(lambda x: x[0], loaded["runners"]).replace(aux=loaded["aux"])
    if args.std_scale != 1.0:
        params = {**runner.params, "log_std": runner.params["log_std"] + np.log(args.std_scale)}
        runner = runner.replace(params=params)
    if args.iteration_for_demos is not None:
        runner = runner.replace(iteration=np.asarray(args.iteration_for_demos, np.int32))
    others = {label: make_train(apply_overrides(loaded["train_config"].copy_and_resolve_references(), over,
                                                "train"), env, observer, loaded["demos"])
              for label, over in estimators.items()}

    @jax.jit
    def batch(runner, key):
        trs, _ = collect(env, observer, fns.nets, runner.params, runner.norm, key, args.num_envs, aux=runner.aux)
        d = fns.gradients(runner, trs)
        m = episode_metrics(trs)
        other = {label: fx.gradients(runner, trs) for label, fx in others.items()}
        return dict(g=d["g"], g_rl=d["g_rl"], step=d["step"], step_rl=d["step_rl"],
                    natural=d["step"] / d["step_size"], natural_rl=d["step_rl"] / d["step_size_rl"], w_demo=d["w_demo"],
                    explained_variance=d["explained_variance"], success_rate=m["success_rate"],
                    episode_return=m["episode_return"], physics_resets=m["physics_resets"],
                    **{f"step_rl {label}": o["step_rl"] for label, o in other.items()},
                    **{f"natural_rl {label}": o["step_rl"] / o["step_size_rl"] for label, o in other.items()})

    rows, vecs = [], {k: [] for k in DIRECTIONS + ("step", "step_rl") + tuple(
        f"{kind} {label}" for label in estimators for kind in ("step_rl", "natural_rl"))}
    for b in range(args.batches):
        t0 = time.perf_counter()
        out = jax.device_get(batch(runner, jax.random.fold_in(jax.random.PRNGKey(args.seed), b)))
        for k in vecs:
            vecs[k].append(np.asarray(out[k], np.float64))
        rows.append({k: float(out[k]) for k in ("success_rate", "episode_return", "explained_variance",
                                                "physics_resets", "w_demo")} | dict(seconds=time.perf_counter() - t0))
        log(f"batch {b + 1}/{args.batches}: success {100 * rows[-1]['success_rate']:.1f} %, return "
            f"{rows[-1]['episode_return']:.0f}, value EV {rows[-1]['explained_variance']:.2f}, "
            f"{rows[-1]['seconds']:.0f} s")
    n = args.num_envs
    scales = {}
    for k in DIRECTIONS:
        v = np.stack(vecs[k])
        scales[k] = {str(n * s): noise_scale(pooled(v, s), n * s) for s in (1, 2, 4) if args.batches // s >= 2}
    gains = {k: held_out_gain(np.stack(vecs[g]), np.stack(vecs[k])) for g, k in (("g", "step"), ("g_rl", "step_rl"))}
    g_rl, s_rl = np.stack(vecs["g_rl"]), np.stack(vecs["step_rl"])
    other_rows = {label: dict(
        overrides=over,
        noise={str(n * s): noise_scale(pooled(np.stack(vecs[f"natural_rl {label}"]), s), n * s)
               for s in (1, 2, 4) if args.batches // s >= 2},
        held_out_gain=held_out_gain(g_rl, np.stack(vecs[f"step_rl {label}"]), s_own=s_rl))
        for label, over in estimators.items()}
    result = dict(device=_common.device_info(), run=str(run), iteration=loaded["iteration"],
                  feature=loaded["config"]["feature"], objects=list(env.bank.names) if hasattr(env, "bank") else None,
                  num_envs=n, batches=args.batches, seed=args.seed, demos=args.demos,
                  iteration_for_demos=args.iteration_for_demos, std_scale=args.std_scale,
                  policy_std=float(np.exp(np.asarray(runner.params["log_std"])).mean()),
                  parameters=int(vecs["g"][0].shape[0]),
                  per_batch=rows, noise=scales, held_out_gain=gains, estimators=other_rows)
    name = Path(args.objects).name if args.objects else "train_objects"
    path = Path(args.out) if args.out else run / f"gradient_noise_{name}_{n}.json"
    path.write_text(json.dumps(result, indent=2))
    print("| direction | trajectories per batch | cos | b_noise (trajectories) | predicted cos at 80 / 512 / 2048 |")
    print("|---|---|---|---|---|")
    for k, per in scales.items():
        for size, s in per.items():
            pred = " / ".join(f"{c:.2f}" for c in s.get("cos_predicted_at", {}).values()) or "-"
            bn = "no signal" if s["b_noise"] is None else f"{s['b_noise']:.0f}"
            print(f"| {k} | {size} | {s['cos']:.3f} | {bn} | {pred} |")
    print(", ".join(f"held-out gain of the {k}: {v:.2f}" for k, v in gains.items()))
    for label, row in other_rows.items():
        bn = row["noise"][str(n)]["b_noise"]
        print(f"estimator {label}: held-out gain on the run's RL objective {row['held_out_gain']:.2f}, NPG noise scale "
              + ("no signal" if bn is None else f"{bn:.0f} trajectories"))
    print(f"wrote {path}")
    return result


if __name__ == "__main__":
    main()
