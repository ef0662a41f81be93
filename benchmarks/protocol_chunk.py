"""Take one chunk of a resumable GPU job back into the repo: the files a `gpu_session.sh protocol`
(or `table1`) call returned become the tracked run state and its record.

    python benchmarks/protocol_chunk.py FILES_DIR [--note "fresh machine"]
    python benchmarks/protocol_chunk.py FILES_DIR --table1 [--state-dir benchmarks/results/table1]

protocol, under --protocol-dir (default benchmarks/results/protocol_512w):
  run.tar.gz        the returned run directory (latest checkpoint): the next chunk continues from it
  metrics.jsonl, config.json   copied out of the tarball; its curves.png goes to --curve
  train.log         the chunk's log appended under "=== chunk K (date, device[, note]) ==="
table1, under --state-dir (default benchmarks/results/table1):
  run.tar.gz, run_*.tar.gz   the run state (benchmarks/table1_state.py: every unfinished method's latest
                    checkpoint and its clone), less the demo files
  demos.npz, demos_expert.npz   taken out of the tarball where the chunk made them
  split.json, table1.{json,md}, curves.png, calls.json (each call's wall time) and each method's
                    metrics.jsonl, config.json, eval_*.json
  table1.log        the chunk's log, appended as above
and prints the progress (iterations, env steps). No jax or mujoco needed; refuses a chunk in which a run has
fewer iterations than the tracked one, unless the chunk says it left the run out (table1_state.KEPT): that run
keeps its tracked state.
"""

from __future__ import annotations

import argparse
import datetime
import io
import json
import re
import shutil
import sys
import tarfile
from pathlib import Path

import table1_state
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


def _append_record(record: Path, log: str, note: str, date: str | None) -> int:
    """Appends a chunk's log to record under "=== chunk K (date, device[, note]) ==="; returns K."""
    previous = record.read_text() if record.is_file() else ""
    k = previous.count("=== chunk ") + 1
    head = ", ".join(x for x in (date or datetime.date.today().isoformat(), device_of(log), note) if x)
    with open(record, "a") as f:
        f.write(f"=== chunk {k} ({head}) ===\n{log}")
    return k


def _returned(files_at: Path, log_name: str) -> tuple[Path, str]:
    tar_path = files_at / "run.tar.gz"
    if not tar_path.is_file():
        raise SystemExit(f"{tar_path}: no run.tar.gz (did the call finish? a call taken back returns nothing)")
    log_path = files_at / log_name
    return tar_path, log_path.read_text() if log_path.is_file() else ""


def _env_steps(config: bytes, iterations: int) -> int:
    cfg = json.loads(config)  # a null horizon: the env's own
    return iterations * int(cfg["num_envs"]) * int(cfg.get("horizon") or env_config(cfg).horizon)


def take_chunk(files_at: Path, protocol_dir: Path, curve: Path, note: str = "", date: str | None = None) -> dict:
    """Merges one returned protocol chunk into protocol_dir; returns the run's progress."""
    tar_path, log = _returned(files_at, "train.log")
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
    protocol_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(tar_path, tracked)
    (protocol_dir / "metrics.jsonl").write_bytes(metrics)
    (protocol_dir / "config.json").write_bytes(config)
    if png is not None:
        curve.parent.mkdir(parents=True, exist_ok=True)
        curve.write_bytes(png)
    k = _append_record(protocol_dir / "train.log", log, note, date)
    iters, steps = int(json.loads(config)["iters"]), _env_steps(config, done)
    return dict(chunk=k, iterations=done, of=iters, new_iterations=done - before, env_steps=steps,
                protocol_share=steps / PROTOCOL_ENV_STEPS, finished=done >= iters)


TABLE1_FILES = ("split.json", "table1.json", "table1.md", "curves.png", "calls.json")
DEMO_FILES = ("demos.npz", "demos_expert.npz")  # tracked on their own, once
RUN_FILES = re.compile(r"^(?:\./)?([^/]+)/(metrics\.jsonl|config\.json|eval_[^/]+\.json)$")


def _runs(tar: tarfile.TarFile) -> dict[str, dict[str, bytes]]:
    """{method: {file name: bytes}} of the run files (RUN_FILES) in a table1 tarball."""
    runs: dict[str, dict[str, bytes]] = {}
    for m in tar.getmembers():
        hit = RUN_FILES.match(m.name)
        if hit and m.isfile():
            runs.setdefault(hit.group(1), {})[hit.group(2)] = tar.extractfile(m).read()
    return {name: files for name, files in runs.items() if "metrics.jsonl" in files}


def take_table1_chunk(files_at: Path, state_dir: Path, note: str = "", date: str | None = None) -> dict:
    """Merges one returned `gpu_session.sh table1` chunk (run.tar.gz and the run_*.tar.gz of
    table1_state.pack) into state_dir; returns each method's progress."""
    tar_path, log = _returned(files_at, "table1.log")
    returned = table1_state.state_files(files_at)
    runs: dict[str, dict[str, bytes]] = {}
    for path in returned:
        with tarfile.open(path) as tar:
            runs.update(_runs(tar))
    tracked = table1_state.run_dirs(state_dir) if state_dir.is_dir() else []
    before = {d.name: table1_state.iterations(d) for d in tracked}
    done = {run: _iterations(f["metrics.jsonl"]) for run, f in runs.items()}
    with tarfile.open(tar_path) as tar:
        kept = json.loads(_member(tar, table1_state.KEPT) or b"{}")
    behind = {run: n for run, n in before.items() if done.get(run, 0) < n and run not in kept}
    if behind:
        raise SystemExit(f"{files_at}: " + ", ".join(f"{run} holds {done.get(run, 0)} iterations, the tracked run {n}"
                                                    for run, n in behind.items()) + ": refusing to go back")
    state_dir.mkdir(parents=True, exist_ok=True)
    with tarfile.open(tar_path) as tar:
        tops = {n: _member(tar, n) for n in TABLE1_FILES}
        demos = {n: _member(tar, n) for n in DEMO_FILES}
        buf = io.BytesIO()  # the tracked run.tar.gz: the returned one less the demo files and the KEPT record
        with tarfile.open(fileobj=buf, mode="w:gz") as out:
            for m in tar.getmembers():
                if m.name.removeprefix("./") not in DEMO_FILES + (table1_state.KEPT,):
                    out.addfile(m, tar.extractfile(m) if m.isfile() else None)
    for name, data in demos.items():
        if data is not None and not (state_dir / name).is_file():
            (state_dir / name).write_bytes(data)
    _replace_state_files(state_dir, set(kept))
    (state_dir / table1_state.MAIN).write_bytes(buf.getvalue())
    for path in returned[1:]:
        shutil.copyfile(path, state_dir / path.name)
    for name, data in tops.items():
        if data is not None:
            (state_dir / name).write_bytes(data)
    for run, files in runs.items():
        (state_dir / run).mkdir(exist_ok=True)
        for name, data in files.items():
            (state_dir / run / name).write_bytes(data)
    k = _append_record(state_dir / "table1.log", log, note, date)
    progress = {}
    for run, files in runs.items():
        cfg = json.loads(files["config.json"]) if "config.json" in files else {}
        progress[run] = dict(iterations=done[run], of=cfg.get("iters"),
                             env_steps=_env_steps(files["config.json"], done[run]) if cfg else None)
    table = json.loads(tops["table1.json"]) if tops["table1.json"] else {}
    new = sum(done.values()) - sum(n for run, n in before.items() if run not in kept)
    return dict(chunk=k, new_iterations=new, runs=progress, kept=kept, finished=bool(table.get("complete")))


def _replace_state_files(state_dir: Path, kept: set[str]) -> None:
    """Removes state_dir's run_*.tar.gz (a run finished since travels in run.tar.gz, the others come back anew)
    but the state of the ``kept`` runs: a file that holds kept runs only stays, a kept run's part of a file
    joined with another run moves to run_<run>.tar.gz."""
    moved: dict[str, list[tuple[tarfile.TarInfo, bytes | None]]] = {}
    owner = lambda m: m.name.removeprefix("./").split("/")[0]  # the run a member belongs to
    for old in table1_state.state_files(state_dir)[1:]:
        with tarfile.open(old) as tar:
            members = [(m, tar.extractfile(m).read() if m.isfile() else None) for m in tar.getmembers()]
        if members and all(owner(m) in kept for m, _ in members):
            continue
        for m, data in members:
            if owner(m) in kept:
                moved.setdefault(owner(m), []).append((m, data))
        old.unlink()
    for run, members in moved.items():
        with tarfile.open(state_dir / f"run_{run}.tar.gz", "w:gz") as out:
            for m, data in members:
                out.addfile(m, io.BytesIO(data) if data is not None else None)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files_at", type=Path, help="the folder the device call's files came back to")
    p.add_argument("--table1", action="store_true", help="a `gpu_session.sh table1` chunk (else protocol)")
    p.add_argument("--state-dir", type=Path, default=ROOT / "benchmarks/results/table1", help="with --table1")
    p.add_argument("--protocol-dir", type=Path, default=ROOT / "benchmarks/results/protocol_512w")
    p.add_argument("--curve", type=Path, default=ROOT / "docs/protocol_512w.png")
    p.add_argument("--note", default="", help="added to the chunk's header, e.g. 'warm machine'")
    args = p.parse_args(argv)
    out = (take_table1_chunk(args.files_at, args.state_dir, args.note) if args.table1
           else take_chunk(args.files_at, args.protocol_dir, args.curve, args.note))
    print(json.dumps(out), file=sys.stdout)
    return out


if __name__ == "__main__":
    main()
