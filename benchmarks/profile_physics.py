"""Where a physics step's time goes on the device: kernels, their count, and idle gaps.

The pipeline's dominant stage is physics, and at the training batch (256 worlds) it is
latency-bound: its time per step hardly grows with the batch. This script tells whether that
latency is kernel work (a few long kernels) or launch overhead (many short kernels with the
device idle between them), which decides the fix.

1. Time per env step at each --batches (random actions, the grasp env), fitted as
   t(N) = fixed + per_world * N: the fixed part is the latency the batch does not amortise.
2. A jax.profiler trace of --trace-steps env steps at --trace-batch worlds, read back from its
   Perfetto JSON: device kernels per env step, device busy time / kernel span, the kernel-time
   histogram and the kernels with the most total time; device-to-host copies (a while loop
   whose trip count is data-dependent reads its predicate back every iteration).

  python benchmarks/profile_physics.py                        # GPU
  python benchmarks/profile_physics.py --batches 1,2 --trace-batch 2 --trace-steps 2   # CPU smoke
"""

from __future__ import annotations

import argparse
import collections
import gzip
import json
import shutil
import tempfile
import time
from pathlib import Path

import _common
import jax
import numpy as np

from interrep_mjx.assets import default_objects
from interrep_mjx.envs import make_env
from physics import env_rate, random_rollout


def latency_fit(rows: list[dict]) -> dict:
    """Least-squares t(N) = fixed + per_world * N over rows of {batch, seconds, steps} [s / env step]."""
    n = np.array([r["batch"] for r in rows], float)
    t = np.array([r["seconds"] / r["steps"] for r in rows])
    if len(rows) < 2:
        return dict(fixed_ms=float(t[0] * 1e3), per_world_us=None)
    per, fixed = np.polyfit(n, t, 1)
    return dict(fixed_ms=float(fixed * 1e3), per_world_us=float(per * 1e6))


def track_names(trace: dict) -> tuple[dict, dict]:
    """({pid: process name}, {(pid, tid): thread name}) from a trace's metadata events."""
    meta = [e for e in trace["traceEvents"] if e.get("ph") == "M"]
    procs = {e["pid"]: e["args"]["name"] for e in meta if e.get("name") == "process_name"}
    threads = {(e["pid"], e["tid"]): e["args"]["name"] for e in meta if e.get("name") == "thread_name"}
    return procs, threads


def device_events(trace: dict) -> tuple[list[dict], list[dict]]:
    """(kernel events, copy events) on the accelerator's stream tracks of a Chrome/Perfetto
    trace; the derived "XLA Ops" / "XLA Modules" lines repeat the kernels and are skipped.
    Both lists are empty on CPU, where XLA runs on host threads."""
    procs, threads = track_names(trace)
    device_pids = {p for p, n in procs.items() if "/device:" in n and "CPU" not in n.upper()}
    streams = {k for k, n in threads.items() if k[0] in device_pids and "stream" in n.lower()}
    events = [e for e in trace["traceEvents"] if e.get("ph") == "X" and (e.get("pid"), e.get("tid")) in streams]
    is_copy = lambda e: "memcpy" in e["name"].lower()
    return [e for e in events if not is_copy(e)], [e for e in events if is_copy(e)]


def busy_time(events: list[dict]) -> float:
    """Union of the events' [ts, ts + dur) intervals, microseconds."""
    total, end = 0.0, -np.inf
    for e in sorted(events, key=lambda e: e["ts"]):
        s, f = e["ts"], e["ts"] + e.get("dur", 0.0)
        if f > end:
            total += f - max(s, end)
            end = f
    return total


def trace_summary(trace: dict, wall_s: float, env_steps: int, top: int = 15) -> dict:
    """Kernel counts, busy fraction and top kernels of one traced run of `env_steps` env steps."""
    kernels, copies = device_events(trace)
    procs, threads = track_names(trace)
    out = dict(wall_s=wall_s, env_steps=env_steps, device_kernels=len(kernels),
               tracks=sorted({f"{procs.get(p, p)} / {n}" for (p, _), n in threads.items()})[:40])
    if not kernels:
        out["note"] = "no device tracks in the trace (CPU run): kernel figures need a GPU"
        return out
    dur = np.array([e.get("dur", 0.0) for e in kernels])
    span = (max(e["ts"] + e.get("dur", 0.0) for e in kernels) - min(e["ts"] for e in kernels)) / 1e6
    by_name = collections.defaultdict(lambda: [0, 0.0])
    for e in kernels:
        by_name[e["name"]][0] += 1
        by_name[e["name"]][1] += e.get("dur", 0.0)
    ranked = sorted(by_name.items(), key=lambda kv: -kv[1][1])[:top]
    copy_names = collections.Counter(e["name"] for e in copies)
    busy = busy_time(kernels) / 1e6
    out.update(
        kernels_per_env_step=len(kernels) / env_steps,
        device_span_s=span,
        device_busy_s=busy,
        busy_fraction_of_span=busy / span,
        kernel_us=dict(mean=float(dur.mean()), median=float(np.median(dur)),
                       p90=float(np.percentile(dur, 90)),
                       share_under_10us=float((dur < 10).mean()),
                       time_share_under_10us=float(dur[dur < 10].sum() / dur.sum())),
        copies=len(copies), copies_per_env_step=len(copies) / env_steps,
        copy_kinds=dict(copy_names.most_common(5)),
        top_kernels=[dict(name=n[:160], count=c, total_ms=t / 1e3, per_env_step_us=t / env_steps)
                     for n, (c, t) in ranked])
    return out


def traced_run(run, state, log_dir: str, keep: str | None = None) -> tuple[float, dict]:
    """Runs `run` once under jax.profiler (already compiled); (wall s, parsed Perfetto trace).
    With `keep` (a folder), the trace file is copied there as profile_trace.json.gz."""
    jax.block_until_ready(run(state))
    with jax.profiler.trace(log_dir, create_perfetto_trace=True):
        t0 = time.perf_counter()
        jax.block_until_ready(run(state))
        wall = time.perf_counter() - t0
    files = sorted(Path(log_dir).rglob("perfetto_trace.json.gz"))
    if not files:
        raise RuntimeError(f"jax.profiler wrote no perfetto_trace.json.gz under {log_dir}")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(files[-1], Path(keep) / "profile_trace.json.gz")
    with gzip.open(files[-1], "rt") as f:
        return wall, json.load(f)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default="64,256,1024", help="comma list: batches of the latency fit")
    p.add_argument("--steps", type=int, default=20, help="env steps per timed run")
    p.add_argument("--trace-batch", type=int, default=256)
    p.add_argument("--trace-steps", type=int, default=5)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    batches = [int(b) for b in args.batches.split(",")]
    if min(batches + [args.trace_batch, args.steps, args.trace_steps]) < 1:
        p.error("batches and step counts must be >= 1")

    info = _common.device_info()
    print(info)
    env = make_env("adroit_grasp", default_objects())
    rows = []
    for b in batches:
        rows.append(env_rate(env, b, args.steps))
        print("rate", rows[-1])
    fit = latency_fit(rows)
    print("latency fit", fit)
    run, state = random_rollout(env, args.trace_batch, args.trace_steps)
    with tempfile.TemporaryDirectory() as log_dir:
        wall, trace = traced_run(run, state, log_dir, keep=args.out)
    summary = trace_summary(trace, wall, args.trace_steps)
    summary.update(batch=args.trace_batch, frame_skip=env.config.frame_skip)
    print("trace", json.dumps(summary, indent=1))
    _common.write_json(f"profile_physics_{_common.tag(info)}.json",
                       dict(device=info, rates=rows, latency_fit=fit, trace=summary), args.out)


if __name__ == "__main__":
    main()
