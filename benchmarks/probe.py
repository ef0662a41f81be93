"""What a grasp policy's inputs tell about where the object is: linear probes on its own episodes.

  python benchmarks/probe.py collect RUN --episodes 8 --seed 500 --out a.npz
  python benchmarks/probe.py collect RUN --episodes 8 --seed 600 --out b.npz
  python benchmarks/probe.py fit a.npz b.npz --out probe.json

``collect`` runs eval.py's episodes of a trained grasp run (failures.py's flags) and keeps, at every render
tick (each ``render_every``-th step, when the visual feature is fresh), the policy's inputs f_pro (P,) and
f_vis (V,) and the true state: the object's offset from its target (target - object, m) and from the
palm (object - palm site, m). ``fit`` fits ridge regressions from the inputs to those
offsets on the first file's episodes (the ridge weight chosen on a half of them) and reports the held-out
RMS error [cm] and R^2 on the second file's, for f_pro alone, f_vis alone and both, one probe per phase: all
ticks, the first START_TICKS (the hand still far: does the feature see where the object is?), the ticks
before the object is lifted (< 2 cm up) and after. A linear probe is what the policy's frozen FC128
projection of f_vis can keep at best; the success shell is 3 cm.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import _common
import jax
import numpy as np

from failures import LIFTED, add_episode_flags, rollout

INPUTS = {"f_pro": ("pro",), "f_vis": ("vis",), "f_pro + f_vis": ("pro", "vis")}
TARGETS = {"target - object": "to_target", "object - palm": "to_hand"}
RIDGE = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3)  # x the sample count
START_TICKS = 3  # the "start" phase: the first render ticks, the hand still far (where is the object?)


def collect(argv: list[str]) -> dict:
    p = argparse.ArgumentParser(prog="probe.py collect", description="episodes -> inputs and true offsets (.npz)")
    add_episode_flags(p)
    p.add_argument("--out", required=True, help="output .npz")
    args = p.parse_args(argv)
    loaded, names, obj, trs = rollout(p, args, keep_state=True)
    every, env = loaded["observer"].render_every, loaded["env"]
    sites = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs["fingertips"].shape[0]  # tips + palm (last)
    priv = np.asarray(trs.priv)[::every]                 # (K, B, S): ticks x episodes; obs["state"] after f_pro:
    pos, to_target = priv[..., 0:3], priv[..., 7:10]     # object pos, quat, target - pos, sites (sites, 3), ...
    to_hand = pos - priv[..., 10 + 3 * (sites - 1):10 + 3 * sites]
    rise = np.asarray(trs.metrics["lift_height"])[::every]                # (K, B) [m] above the start
    data = dict(pro=np.asarray(trs.pro)[::every], vis=np.asarray(trs.vis)[::every], to_target=to_target,
                to_hand=to_hand, lifted=rise >= LIFTED, success=np.asarray(trs.success[-1]), object_id=obj)
    np.savez_compressed(args.out, **data, object_names=np.array(names), iteration=loaded["iteration"],
                        seed=args.seed, stochastic=args.stochastic, feature=loaded["config"]["feature"])
    print(f"[probe] {len(obj)} episodes x {data['pro'].shape[0]} ticks; success {100 * data['success'].mean():.1f} %; "
          f"wrote {args.out}")
    return data


def _flat(z, keys: tuple[str, ...]) -> np.ndarray:
    """(K * B, D): the named inputs of every tick of every episode, side by side."""
    x = np.concatenate([z[k] for k in keys], -1)
    return x.reshape(-1, x.shape[-1]).astype(np.float64)


def _ridge(x: np.ndarray, y: np.ndarray, lam: float) -> tuple[np.ndarray, ...]:
    """Weights of y (N, 3) on standardised x (N, D): (mean, std, W (D, 3), bias (3,))."""
    mu, sd = x.mean(0), np.maximum(x.std(0), 1e-6)
    xs = (x - mu) / sd
    w = np.linalg.solve(xs.T @ xs + lam * len(x) * np.eye(x.shape[1]), xs.T @ (y - y.mean(0)))
    return mu, sd, w, y.mean(0)


def _predict(model, x: np.ndarray) -> np.ndarray:
    mu, sd, w, b = model
    return (x - mu) / sd @ w + b


def _scores(y: np.ndarray, pred: np.ndarray) -> dict:
    err = pred - y
    return dict(rms_cm=[round(100 * float(v), 2) for v in np.sqrt((err ** 2).mean(0))],
                rms_norm_cm=round(100 * float(np.sqrt((err ** 2).sum(1).mean())), 2),
                r2=[round(float(v), 3) for v in 1 - (err ** 2).mean(0) / np.maximum(y.var(0), 1e-12)],
                spread_cm=[round(100 * float(v), 2) for v in y.std(0)])


def fit(argv: list[str]) -> dict:
    p = argparse.ArgumentParser(prog="probe.py fit", description="ridge probes: fit on one file, test on another")
    p.add_argument("train", help=".npz of probe.py collect (fit)")
    p.add_argument("test", help=".npz of probe.py collect (held out: other episodes, e.g. another seed)")
    p.add_argument("--out", default=None, help="JSON output")
    args = p.parse_args(argv)
    tr, te = np.load(args.train), np.load(args.test)
    half = tr["pro"].shape[1] // 2  # episodes of the train file: the ridge weight is chosen on its second half
    result = dict(device=_common.device_info(), train=args.train, test=args.test, feature=str(tr["feature"]),
                  iteration=int(tr["iteration"]), train_success=float(tr["success"].mean()),
                  test_success=float(te["success"].mean()), probes={})
    phases = {"all": lambda lifted: np.ones_like(lifted),        # each: lifted (K, B) -> the ticks it takes
              "start": lambda lifted: np.broadcast_to((np.arange(len(lifted)) < START_TICKS)[:, None], lifted.shape),
              "before lift": lambda lifted: ~lifted, "lifted": lambda lifted: lifted}

    def split(z, keys: tuple[str, ...], tkey: str, sl: slice = slice(None)):
        """(inputs (N, D), offsets (N, 3), lifted (K, B')) of a collect file's episodes sl."""
        sub = {k: z[k][:, sl] for k in (*keys, tkey, "lifted")}
        return _flat(sub, keys), _flat(sub, (tkey,)), sub["lifted"]

    for tname, tkey in TARGETS.items():
        for iname, keys in INPUTS.items():
            sets = [split(tr, keys, tkey, slice(0, half)), split(tr, keys, tkey, slice(half, None)),
                    split(tr, keys, tkey), split(te, keys, tkey)]  # ridge fit, its validation, final fit, test
            probe = result["probes"][f"{tname} | {iname}"] = {}
            for ph, select in phases.items():  # one probe per phase, fitted on that phase's ticks alone
                (xa, ya), (xb, yb), (xt, yt), (xs, ys) = [(x[m], y[m]) for x, y, lifted in sets
                                                          for m in [select(lifted).ravel()]]
                if min(len(xa), len(xb), len(xs)) < 10:
                    continue
                err = {lam: ((_predict(_ridge(xa, ya, lam), xb) - yb) ** 2).mean() for lam in RIDGE}
                lam = min(err, key=err.get)
                pred = _predict(_ridge(xt, yt, lam), xs)
                probe[ph] = dict(ridge=lam, samples=len(xs), **_scores(ys, pred))
    print("| offset | inputs | " + " | ".join(f"{ph}: RMS x/y/z [cm] (R^2 x/y/z)" for ph in phases) + " |")
    print("|---|---|" + "---|" * len(phases))
    for name, r in result["probes"].items():
        cells = [f"{'/'.join(f'{v:.1f}' for v in r[ph]['rms_cm'])} ({'/'.join(f'{v:.2f}' for v in r[ph]['r2'])})"
                 if ph in r else "-" for ph in phases]
        print(f"| {name} | " + " | ".join(cells) + " |")
    for t in TARGETS:
        r = result["probes"][f"{t} | f_pro"]
        print(f"spread (std x/y/z) of the held-out {t} [cm]: " +
              ", ".join(f"{ph} {'/'.join(f'{v:.1f}' for v in r[ph]['spread_cm'])}" for ph in phases if ph in r))
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2))
        print(f"wrote {args.out}")
    return result


def main(argv: list[str] | None = None) -> dict:
    import sys
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in ("collect", "fit"):
        raise SystemExit(__doc__ + "\nusage: probe.py {collect,fit} ...")
    return (collect if argv[0] == "collect" else fit)(argv[1:])


if __name__ == "__main__":
    main()
