"""Is MAE pretraining reproducible? Two pretrainings of the same seed and steps, side by side on one
device, with XLA's deterministic GPU ops (and whatever else XLA_FLAGS holds): their loss curves and
weights, bit for bit, and the weights' fingerprint (the one ``encoder.json`` checks on resume) against
an earlier run's (another machine).

A run that resumes on a fresh machine has to pretrain its encoder again (the weights are not shipped):
it can only continue where the pretraining gives the same weights there.

  python benchmarks/mae_determinism.py --steps 300 [--expect benchmarks/results/mae_determinism_h100.json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import _common
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DETERMINISTIC = "--xla_gpu_deterministic_ops=true"  # added to XLA_FLAGS (gpu_session.sh: + DET_FLAGS)


def pretrain_cmd(steps: int, batch: int, seed: int, out: Path) -> list[str]:
    return [sys.executable, "-m", "interrep_mjx.vision.pretrain", "--bf16", "--steps", str(steps), "--batch",
            str(batch), "--seed", str(seed), "--out", str(out)]


def weights_summary(path: Path) -> dict:
    """sha256 of the weights' bytes (leaf order) and their per-leaf [mean, RMS] fingerprint."""
    import jax

    from interrep_mjx.rl.checkpoint import weights_fingerprint
    from interrep_mjx.vision import make_encoder
    variables = make_encoder("vit_s16", path).variables
    h = hashlib.sha256()
    for leaf in jax.tree.leaves(variables):
        h.update(np.asarray(leaf, np.float32).tobytes())
    return dict(sha256=h.hexdigest(), fingerprint=weights_fingerprint(variables))


def max_rel_diff(a, b) -> float:
    """Largest |a - b| / |a| over two fingerprints."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / (np.abs(a) + 1e-12)))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--work", default="/tmp/mae_determinism", help="folder for the two pretrainings")
    p.add_argument("--expect", default=None, help="an earlier result JSON: compare its weights too")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    work = Path(args.work)
    env = dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " " + DETERMINISTIC).strip(),
               XLA_PYTHON_CLIENT_MEM_FRACTION="0.4")
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    procs = [subprocess.Popen(pretrain_cmd(args.steps, args.batch, args.seed, work / f"run{i}"), cwd=ROOT, env=env,
                              stdout=open(work / f"run{i}.log", "w"), stderr=subprocess.STDOUT) for i in (0, 1)]
    codes = [proc.wait() for proc in procs]
    if any(codes):
        raise SystemExit(f"a pretraining failed (exit codes {codes}); logs in {work}/run*.log")
    runs = []
    for i in (0, 1):
        curve = json.loads((work / f"run{i}_loss_curve.json").read_text())
        runs.append(dict(loss=curve["loss"], **weights_summary(work / f"run{i}")))
    res = dict(device=info, steps=args.steps, batch=args.batch, seed=args.seed, xla_flags=env["XLA_FLAGS"],
               seconds=round(time.time() - t0, 1), loss_equal=runs[0]["loss"] == runs[1]["loss"],
               loss_last=[r["loss"][-1] for r in runs], weights_equal=runs[0]["sha256"] == runs[1]["sha256"],
               fingerprint_max_rel_diff=max_rel_diff(runs[0]["fingerprint"], runs[1]["fingerprint"]),
               sha256=runs[0]["sha256"], fingerprint=runs[0]["fingerprint"])
    if args.expect:
        old = json.loads(Path(args.expect).read_text())
        res["expect"] = dict(file=args.expect, device=old["device"]["device"], weights_equal=old["sha256"] == res["sha256"],
                             fingerprint_max_rel_diff=max_rel_diff(runs[0]["fingerprint"], old["fingerprint"]))
    print({k: v for k, v in res.items() if k not in ("fingerprint", "device")})
    _common.write_json(f"mae_determinism_{_common.tag(info)}.json", res, args.out)


if __name__ == "__main__":
    main()
