"""Shared helpers of the benchmark scripts: device facts, timing, JSON output."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Callable

import interrep_mjx  # noqa: F401  (CPU pin before jax starts)
import jax

RESULTS = Path(__file__).resolve().parent / "results"


def device_info() -> dict:
    dev = jax.devices()[0]
    info = dict(platform=dev.platform, device=dev.device_kind, num_devices=jax.device_count(),
                jax=jax.__version__, python=platform.python_version(), host=platform.node(),
                date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
    if os.environ.get("XLA_FLAGS"):
        info["xla_flags"] = os.environ["XLA_FLAGS"]
    try:
        import mujoco
        info["mujoco"] = mujoco.__version__
    except ImportError:
        pass
    if dev.platform == "gpu":
        try:
            info["nvidia_smi"] = subprocess.run(
                ["nvidia-smi", "--query-gpu=name,memory.total,driver_version", "--format=csv,noheader"],
                capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            pass
    return info


def time_fn(fn: Callable, *args, repeats: int = 3) -> tuple[float, float]:
    """(compile+first-run seconds, best steady-state seconds) of a jitted fn(*args)."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return first, best


def write_json(name: str, payload: dict, out_dir: str | Path | None = None) -> Path:
    out = Path(out_dir) if out_dir else RESULTS
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    path.write_text(json.dumps(payload, indent=2, default=float))
    print(f"wrote {path}")
    return path


def tag(info: dict) -> str:
    """Short device tag for file names: cpu, h100, h200, ..."""
    kind = info["device"].lower()
    for t in ("h100", "h200", "a100"):
        if t in kind:
            return t
    return info["platform"]
