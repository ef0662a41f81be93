"""The tracked state of a chunked Table I run, in files small enough to travel one at a time.

    python3 benchmarks/table1_state.py merge STATE_DIR WORK     # the tracked state -> a machine's work dir
    python3 benchmarks/table1_state.py pack WORK OUT [--finished a,b] [--skip demos.npz,...] [--tracked STATE_DIR]

The state is ``run.tar.gz`` (the driver's files and every run directory that no later chunk resumes) and one
``run_<method>.tar.gz`` per run that still holds checkpoints (its latest, and 0, the BC clone the driver
evaluates at the end), or two (``run_<method>.clone.tar.gz`` holding checkpoint 0) where one would exceed
MAX_FILE_BYTES; where that makes more than MAX_FILES files, the smallest is joined with the largest that fits
beside it in MAX_FILE_BYTES, until few enough are left (a file's name says which it holds; ``merge`` reads the runs
from the files' contents). A chunk brings back MAX_TOTAL_BYTES of state at most: an unfinished run whose record
(iterations and evaluation files) equals the tracked one (``--tracked``) does not travel, nor, smallest first, the
runs that no longer fit; ``run.tar.gz`` lists both in KEPT, and ``protocol_chunk.py`` keeps their tracked state
(the rest of a run left out stays in the machine's work directory, where a later chunk on it continues).
``merge`` takes, per run directory, whichever of the tracked and the work copy has more
iterations, so a state can reach a machine over several copies (``gpu_session.sh table1_stage``). It refuses
to leave a run behind the tracked record (``STATE_DIR/<run>/metrics.jsonl``): a run left out of the copies
would otherwise start again from its clone. Standard library only: it also runs where nothing is installed.
"""

from __future__ import annotations

import argparse
import io
import json
import shutil
import sys
import tarfile
import tempfile
from pathlib import Path

MAIN = "run.tar.gz"
MAX_FILE_BYTES = 15 * 2**20
MAX_FILES = 7  # state files a chunk brings back beside its log (8 files in all)
MAX_TOTAL_BYTES = 63 * 2**20  # all of them together (a call brings back 64 MiB, its log included)
KEPT = "kept.json"  # in run.tar.gz: {run: its iterations here} of the unfinished runs the chunk leaves out
CLONE = "0"  # the checkpoint of the BC clone


def iterations(run_dir: Path) -> int:
    """RL iterations in a run directory's metrics.jsonl (its last row's; 0 without one)."""
    path = run_dir / "metrics.jsonl"
    if not path.is_file():
        return 0
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return max((int(r["iteration"]) for r in rows), default=0)


def run_dirs(root: Path) -> list[Path]:
    """The run directories (with a metrics.jsonl or config.json) directly under root."""
    return sorted(p for p in root.iterdir() if p.is_dir() and any((p / f).is_file() for f in
                                                                   ("metrics.jsonl", "config.json")))


def state_files(state_dir: Path) -> list[Path]:
    """The state's tarballs in state_dir: run.tar.gz first, then the per-run ones."""
    main = [state_dir / MAIN] if (state_dir / MAIN).is_file() else []
    return main + sorted(state_dir.glob("run_*.tar.gz"))


def merge(state_dir: Path, work: Path, partial: bool = False) -> dict[str, int]:
    """Unpacks state_dir's tarballs into work, run by run where the tarball's copy is further on (at as many
    iterations: the two copies' files together; top-level files where the tarball's runs are, in all, at least
    as far); returns {run: iterations} of work. Unless
    ``partial`` (a copy of some of the files), a run of the tracked record that work lacks is an error."""
    work.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        carried = Path(tmp)
        for f in state_files(state_dir):
            with tarfile.open(f) as tar:
                tar.extractall(carried, filter="data")
        runs, here = run_dirs(carried), run_dirs(work)  # each entry below is another name: ``here`` stays true
        ahead = sum(map(iterations, runs)) >= sum(map(iterations, here))
        (carried / KEPT).unlink(missing_ok=True)  # a record of the chunk that packed it, not state
        for src in carried.iterdir():
            dst = work / src.name
            if src in runs and dst in here and iterations(dst) == iterations(src):
                shutil.copytree(src, dst, dirs_exist_ok=True)  # the same run in two files: a clone file
                continue
            if src in runs and dst.exists() and iterations(dst) > iterations(src):
                continue
            if src not in runs and not (ahead or not dst.exists()):
                continue
            if dst.is_dir():
                shutil.rmtree(dst)
            elif dst.exists():
                dst.unlink()
            shutil.move(str(src), dst)
    done = {d.name: iterations(d) for d in run_dirs(work)}
    behind = {} if partial else {d.name: n for d in run_dirs(state_dir) if (n := iterations(d)) > done.get(d.name, 0)}
    if behind:
        raise SystemExit("the tracked record is ahead of what reached this machine for "
                         + ", ".join(f"{k} ({v} iterations, here {done.get(k, 0)})" for k, v in behind.items())
                         + f": the state files that hold them ({', '.join(f'run_{k}.tar.gz' for k in behind)}) "
                           "did not reach it; stage them first (gpu_session.sh table1_stage)")
    return done


def _checkpoints(run: Path) -> list[str]:
    ckpt = run / "checkpoints"
    return sorted((p.name for p in ckpt.iterdir() if p.name.isdigit()), key=int) if ckpt.is_dir() else []


def _tar(path: Path, root: Path, names: list[str], extra: dict[str, bytes] | None = None) -> None:
    """path: a tarball of root's names, plus extra {name: bytes}."""
    with tarfile.open(path, "w:gz") as tar:
        for name in names:
            tar.add(root / name, arcname=name)
        for name, data in (extra or {}).items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))


def _record(run_dir: Path) -> tuple[int, list[str]]:
    """A run's progress as its record shows it: (iterations, its evaluation files)."""
    return iterations(run_dir), sorted(p.name for p in run_dir.glob("eval_*.json"))


def pack(work: Path, out: Path, finished: set[str] = frozenset(), skip: set[str] = frozenset(),
         tracked: Path | None = None) -> list[Path]:
    """Writes work's state to out: run.tar.gz with the top-level files (less ``skip``) and the finished runs
    less their checkpoints, run_<run>.tar.gz for each other run with its latest checkpoint and checkpoint 0,
    at most MAX_TOTAL_BYTES in all; the unfinished runs left out (unchanged from ``tracked``'s record, or over
    the limit) are listed in run.tar.gz's KEPT. Returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    main: list[str] = []
    per_run: dict[str, list[Path]] = {}
    kept: dict[str, int] = {}
    runs = run_dirs(work)
    for entry in sorted(work.iterdir()):
        name = entry.name
        if name in skip or name == KEPT:
            continue
        if entry not in runs:
            main.append(name)
            continue
        files = [f"{name}/{p.name}" for p in sorted(entry.iterdir()) if p.name != "checkpoints"]
        ckpts = [] if name in finished else _checkpoints(entry)
        if not ckpts:
            main += files
            continue
        if tracked is not None and (tracked / name).is_dir() and _record(entry) == _record(tracked / name):
            kept[name] = iterations(entry)  # the tracked state is this run's
            continue
        keep = sorted({ckpts[-1]} | ({CLONE} & set(ckpts)), key=int)
        path = out / f"run_{name}.tar.gz"
        _tar(path, work, files + [f"{name}/checkpoints/{c}" for c in keep])
        per_run[name] = [path]
        if path.stat().st_size > MAX_FILE_BYTES and len(keep) == 2:
            _tar(path, work, files + [f"{name}/checkpoints/{keep[-1]}"])
            clone = out / f"run_{name}.clone.tar.gz"  # with the run's files: it merges as the same run
            _tar(clone, work, files + [f"{name}/checkpoints/{CLONE}"])
            per_run[name].append(clone)
    _tar(out / MAIN, work, main, {KEPT: json.dumps(kept).encode()})
    room = MAX_TOTAL_BYTES - (out / MAIN).stat().st_size - 4096  # the KEPT entries still to come
    written = []
    size = lambda name: sum(f.stat().st_size for f in per_run[name])
    for name in sorted(per_run, key=size):
        if size(name) <= room:
            room -= size(name)
            written += per_run[name]
            continue
        print(f"table1 state: WARNING: {name} ({size(name) / 2**20:.1f} MiB) does not fit the "
              f"{MAX_TOTAL_BYTES / 2**20:.0f} MiB a chunk brings back: its tracked state stays, this chunk's "
              "stays in the work directory (a later chunk on this machine continues from it)", file=sys.stderr)
        for f in per_run[name]:
            f.unlink()
        kept[name] = iterations(work / name)
    _tar(out / MAIN, work, main, {KEPT: json.dumps(kept).encode()})
    return [out / MAIN] + sorted(_join_smallest(written, MAX_FILES - 1))


def _join_smallest(files: list[Path], limit: int) -> list[Path]:
    """files, joined two at a time while there are more than limit: the smallest with the largest other that fits
    MAX_FILE_BYTES beside it (into run_<first>.<second>.tar.gz, named after the two it replaces); warns where
    none fits."""
    files = list(files)
    size = lambda f: f.stat().st_size
    while len(files) > limit:
        a = min(files, key=size)
        fits = [f for f in files if f != a and size(a) + size(f) <= MAX_FILE_BYTES]
        if not fits:
            print(f"table1 state: WARNING: {len(files) + 1} state files, more than the {limit + 1} a call returns, "
                  "and no two of them fit one file; run fewer methods at once", file=sys.stderr)
            break
        b = max(fits, key=size)
        stem = lambda f: f.name.removeprefix("run_").removesuffix(".tar.gz")
        joined = a.with_name(f"run_{stem(a)}.{stem(b)}.tar.gz")
        with tarfile.open(joined, "w:gz") as out:
            for part in (a, b):
                with tarfile.open(part) as tar:
                    for m in tar.getmembers():
                        out.addfile(m, tar.extractfile(m) if m.isfile() else None)
        a.unlink()
        b.unlink()
        files = [f for f in files if f not in (a, b)] + [joined]
    return files


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("merge", help="the tracked state in STATE_DIR -> WORK")
    m.add_argument("state_dir", type=Path)
    m.add_argument("work", type=Path)
    m.add_argument("--partial", action="store_true", help="STATE_DIR holds some of the state's files (staging)")
    k = sub.add_parser("pack", help="WORK's state -> OUT")
    k.add_argument("work", type=Path)
    k.add_argument("out", type=Path)
    k.add_argument("--finished", default="", help="comma list: runs no later chunk resumes (no checkpoints kept)")
    k.add_argument("--skip", default="", help="comma list: top-level files not to pack (tracked on their own)")
    k.add_argument("--tracked", type=Path, default=None,
                   help="the tracked state's directory: a run whose record equals its own there is not packed")
    args = p.parse_args(argv)
    if args.cmd == "merge":
        done = merge(args.state_dir, args.work, args.partial)
        print(f"table1 state: {sum(done.values())} iterations over all runs ("
              + ", ".join(f"{k} {v}" for k, v in done.items()) + ")")
    else:
        files = pack(args.work, args.out, set(filter(None, args.finished.split(","))),
                     set(filter(None, args.skip.split(","))), args.tracked)
        for f in files:
            print(f"table1 state: {f.name} {f.stat().st_size / 2**20:.1f} MiB", file=sys.stdout)


if __name__ == "__main__":
    main()
