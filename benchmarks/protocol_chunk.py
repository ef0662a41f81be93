"""Take one protocol chunk back into the repo: the files a `gpu_session.sh protocol` call returned
(run.tar.gz, train.log) become the tracked run state and its record.

    python benchmarks/protocol_chunk.py /work/.device/N [--note "fresh machine"]

What it writes, under --protocol-dir (default benchmarks/results/protocol_512w):
  run.tar.gz        the returned run directory (latest checkpoint): the next chunk continues from it
  metrics.jsonl, config.json   copied out of the tarball; its curves.png goes to --curve
  train.log         the chunk's log appended under "=== chunk K (date, device[, note]) ==="
and prints the run's progress (iterations, env steps, share of the 14.4 M protocol).
No jax or mujoco needed; refuses a tarball with fewer iterations than the tracked one.
"""

from __future__ import annotations

import argparse
import datetime
import json
import re
import shutil
import sys
import tarfile
from pathlib import Path

from interrep_mjx.rl.checkpoint import completed_iterations
from interrep_mjx.runs import env_config

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL_ENV_STEPS = 14_400_000


def _member(tar: tarfile.TarFile, name: str) -> bytes | None:
    """The bytes of ``name`` in the tarball (stored as 'name' or './name'), or None."""
    for cand in (name, f"./{name}"):
        try:
            f = tar.extractfile(cand)
        except KeyError:
            continue
        if f is not None:
            return f.read()
    return None


def _iterations(metrics: bytes | None) -> int:
    rows = [] if metrics is None else [json.loads(line) for line in metrics.decode().splitlines() if line.strip()]
    return completed_iterations(rows)


def device_of(log: str) -> str:
    """The device name from train.py's '[train] device: NAME x 1 in ...' line ('unknown device' if none)."""
    m = re.search(r"\[train\] device: (.+?) x \d+ in", log)
    return m.group(1) if m else "unknown device"


def take_chunk(files_at: Path, protocol_dir: Path, curve: Path, note: str = "", date: str | None = None) -> dict:
    """Merges one returned chunk into protocol_dir; returns the run's progress."""
    tar_path, log_path = files_at / "run.tar.gz", files_at / "train.log"
    if not tar_path.is_file():
        raise SystemExit(f"{tar_path}: no run.tar.gz (did the call finish? a call taken back returns nothing)")
    with tarfile.open(tar_path) as tar:
        metrics, config, png = (_member(tar, n) for n in ("metrics.jsonl", "config.json", "curves.png"))
    if metrics is None or config is None:
        raise SystemExit(f"{tar_path}: not a run directory (no metrics.jsonl / config.json)")
    tracked = protocol_dir / "run.tar.gz"
    before = 0
    if tracked.is_file():
        with tarfile.open(tracked) as tar:
            before = _iterations(_member(tar, "metrics.jsonl"))
    done = _iterations(metrics)
    if done < before:
        raise SystemExit(f"{tar_path} holds {done} iterations, the tracked run {before}: refusing to go back")
    log = log_path.read_text() if log_path.is_file() else ""
    protocol_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(tar_path, tracked)
    (protocol_dir / "metrics.jsonl").write_bytes(metrics)
    (protocol_dir / "config.json").write_bytes(config)
    if png is not None:
        curve.parent.mkdir(parents=True, exist_ok=True)
        curve.write_bytes(png)
    record = protocol_dir / "train.log"
    previous = record.read_text() if record.is_file() else ""
    k = previous.count("=== chunk ") + 1
    date = date or datetime.date.today().isoformat()
    head = ", ".join(x for x in (date, device_of(log), note) if x)
    with open(record, "a") as f:
        f.write(f"=== chunk {k} ({head}) ===\n{log}")
    cfg = json.loads(config)
    iters, envs = int(cfg["iters"]), int(cfg["num_envs"])
    steps = done * envs * int(cfg.get("horizon") or env_config(cfg).horizon)  # null: the env's own horizon
    return dict(chunk=k, iterations=done, of=iters, new_iterations=done - before, env_steps=steps,
                protocol_share=steps / PROTOCOL_ENV_STEPS, finished=done >= iters)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files_at", type=Path, help="the folder the device call's files came back to")
    p.add_argument("--protocol-dir", type=Path, default=ROOT / "benchmarks/results/protocol_512w")
    p.add_argument("--curve", type=Path, default=ROOT / "docs/protocol_512w.png")
    p.add_argument("--note", default="", help="added to the chunk's header, e.g. 'warm machine'")
    args = p.parse_args(argv)
    out = take_chunk(args.files_at, args.protocol_dir, args.curve, args.note)
    print(json.dumps(out), file=sys.stdout)
    return out


if __name__ == "__main__":
    main()
