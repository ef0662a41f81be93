"""Run directories: JSON config, orbax checkpoints of the runner state, JSONL metrics, plots.

run_dir/
  config.json          every setting of the run (CLI flags + env and train configs)
  checkpoints/<iter>/  orbax checkpoints (the encoder variables are not stored: they are
                       rebuilt from config['encoder'])
  encoder.json         the encoder's source and a fingerprint of its weights: a resume or an
                       evaluation with other weights (pretrained again, a missing folder) is refused
  metrics.jsonl        one line per iteration (mean over seeds and the per-seed values); a run that
                       cloned demos starts with a line of iteration 0 (BC losses, the clone's success)
  curves.png           success rate, return and reward terms vs iteration (paper Fig. 2 style)
"""

from __future__ import annotations

import gc
import json
import os
import sys
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.quiet_orbax import quiet_orbax

# settings that change array shapes or the meaning of a run: a resume must match them
RESUME_KEYS = ("task", "hand", "algo", "feature", "encoder", "encoder_kind", "image_size", "num_envs", "seeds",
               "horizon", "objects", "object_names", "no_demos", "physics", "overrides")
# what a run started from another's checkpoint (train.py --init_from) may change: no network input or
# parameter depends on them (the features see an object, never its identity)
FORK_MAY_CHANGE = ("overrides", "num_envs", "objects", "object_names")


class CheckpointMismatch(ValueError):
    pass


def write_config(run_dir: Path, config: dict) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    tmp = run_dir / "config.json.tmp"
    tmp.write_text(json.dumps(config, indent=2, default=str))
    os.replace(tmp, run_dir / "config.json")


def read_config(run_dir: Path) -> dict:
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise CheckpointMismatch(f"{run_dir}: no config.json (not a run directory)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise CheckpointMismatch(f"{path}: corrupt config ({e})") from e


def check_resume(saved: dict, now: dict, keys: tuple[str, ...] = RESUME_KEYS, verb: str = "resume") -> None:
    """CheckpointMismatch unless the configs ``saved`` (a run's) and ``now`` agree on ``keys``."""
    diff = [f"{k}: checkpoint {saved.get(k)!r} vs now {now.get(k)!r}" for k in keys
            if json.dumps(saved.get(k), default=str) != json.dumps(now.get(k), default=str)]
    if diff:
        raise CheckpointMismatch(f"cannot {verb}, the run was made with other settings: " + "; ".join(diff))


def weights_fingerprint(variables: Any) -> list[list[float]]:
    """Per leaf of a pytree, in its flattening order: [mean, RMS] in float64. Equal to ~1e-6 for the same
    weights on any backend (a random init differs by rounding across CPU and GPU), far apart for others."""
    leaves = [np.asarray(x, np.float64) for x in jax.tree.leaves(variables)]
    return [[float(x.mean()), float(np.sqrt((x * x).mean()))] for x in leaves]


def check_encoder(run_dir: Path, source: str, variables: Any, fresh: bool = False, write: bool = False) -> None:
    """Compares the encoder's weights with the run's encoder.json (rtol 1e-4 per entry) and raises
    CheckpointMismatch if they differ. fresh: a new run, whose weights replace any earlier file; write:
    write encoder.json where it is missing or fresh (a run from before the file gets one on resume)."""
    path = Path(run_dir) / "encoder.json"
    now = weights_fingerprint(variables)
    if path.is_file() and not fresh:
        saved = json.loads(path.read_text())
        old = np.asarray(saved["fingerprint"])
        if old.shape != np.shape(now) or not np.allclose(old, now, rtol=1e-4, atol=1e-7):
            raise CheckpointMismatch(
                f"{run_dir}: the encoder's weights ({source}) are not those the run was trained with "
                f"({saved['source']}); pass the same weights (a new pretraining gives other weights)")
    elif write:
        Path(run_dir).mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(dict(source=source, fingerprint=now)))


def _manager(run_dir: Path):
    """The run's checkpoints: the last 3, and step 0 (a run's BC'd policy, which ``eval.py --iteration 0``
    compares against) kept for good: orbax never deletes a step divisible by keep_period."""
    import orbax.checkpoint as ocp
    with quiet_orbax():  # it reads every step's metadata
        return ocp.CheckpointManager(Path(run_dir).resolve() / "checkpoints",
                                     options=ocp.CheckpointManagerOptions(max_to_keep=3, keep_period=2 ** 62,
                                                                          create=True))


def _pack(tree: Any) -> Any:
    """Orbax refuses zero-size arrays (e.g. the visual normaliser of a Proprio run): store a
    one-element stand-in; _unpack restores the real (empty) leaf from the target structure."""
    return jax.tree.map(lambda x: np.zeros((1,), np.asarray(x).dtype) if np.size(x) == 0 else x, tree)


def _unpack(tree: Any, like: Any) -> Any:
    """The restored tree with like's empty leaves, and each leaf placed as like's: orbax returns arrays
    committed to a device where fresh ones are not, and the two lower to different programs (so a resumed
    run would never find its chunk program in jax's persistent compilation cache)."""
    def leaf(x, ref):
        if np.size(ref) == 0:
            return ref
        if isinstance(ref, jax.Array) and not ref.committed:
            return jnp.asarray(np.asarray(x))
        return x
    return jax.tree.map(leaf, tree, like)


def save_state(run_dir: Path, step: int, state: Any) -> None:
    """Checkpoint ``step``; one of that step already there (unreadable, left by a resume that fell back
    past it) is replaced."""
    import orbax.checkpoint as ocp
    mngr = _manager(run_dir)
    if step in mngr.all_steps():
        mngr.delete(step)
    mngr.save(step, args=ocp.args.StandardSave(_pack(state)), force=True)
    mngr.wait_until_finished()
    mngr.close()


def saved_steps(run_dir: Path) -> list[int]:
    """The iterations a run holds checkpoints of, ascending."""
    if not (Path(run_dir) / "checkpoints").is_dir():
        return []
    mngr = _manager(run_dir)
    steps = sorted(mngr.all_steps())
    mngr.close()
    return steps


def latest_step(run_dir: Path) -> int | None:
    steps = saved_steps(run_dir)
    return steps[-1] if steps else None


def restore_state(run_dir: Path, like: Any, step: int | None = None) -> tuple[int, Any]:
    """Restores the latest (or given) checkpoint into the structure of ``like``. Without a given step,
    a checkpoint that cannot be restored is reported in one line on stderr and the next older one is
    tried; CheckpointMismatch when none can."""
    import orbax.checkpoint as ocp
    if latest_step(run_dir) is None:
        raise CheckpointMismatch(f"{run_dir}: no checkpoint to resume from")
    mngr = _manager(run_dir)
    try:
        steps = sorted(mngr.all_steps(), reverse=True) if step is None else [step]
        abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, _pack(like))
        for i, s in enumerate(steps):
            with quiet_orbax():
                try:
                    return s, _unpack(mngr.restore(s, args=ocp.args.StandardRestore(abstract)), like)
                except Exception as e:
                    cause = f"{type(e).__name__}: {' '.join(str(e).split())[:300]}"
                gc.collect()  # the futures of the failed restore, whose errors orbax never read, while its logs are off
            broken = f"{run_dir}: checkpoint {s} is corrupt or does not match this model ({cause})"
            if i + 1 == len(steps):
                raise CheckpointMismatch(broken)
            print(f"{broken}; falling back to checkpoint {steps[i + 1]}", file=sys.stderr, flush=True)
    finally:
        mngr.close()


def append_metrics(run_dir: Path, rows: list[dict]) -> None:
    with open(Path(run_dir) / "metrics.jsonl", "a") as f:
        for r in rows:
            f.write(json.dumps(r, default=float) + "\n")


def read_metrics(run_dir: Path) -> list[dict]:
    path = Path(run_dir) / "metrics.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []


def completed_iterations(rows: list[dict]) -> int:
    """RL iterations a run's metric rows record: the last row's iteration (a row 0, the BC check,
    is not an iteration)."""
    return max((int(r["iteration"]) for r in rows), default=0)


def env_steps_at(run_dir: Path, iteration: int, steps_per_iter: int) -> int:
    """The env steps a run had taken by ``iteration``: its metrics row's, else steps_per_iter x iteration
    (a run whose worlds changed on the way, e.g. one started from another's checkpoint, counts its own)."""
    row = next((r for r in read_metrics(run_dir) if r["iteration"] == iteration and "env_steps" in r), None)
    return int(row["env_steps"]) if row else steps_per_iter * iteration


def truncate_metrics(run_dir: Path, last_iteration: int) -> None:
    """Drops metric lines after the checkpoint a resume restarts from."""
    rows = [r for r in read_metrics(run_dir) if r["iteration"] <= last_iteration]
    path = Path(run_dir) / "metrics.jsonl"
    if path.exists():
        path.write_text("".join(json.dumps(r, default=float) + "\n" for r in rows))


def plot_curves(run_dir: Path, runs: dict[str, list[dict]] | None = None, out: Path | None = None) -> Path | None:
    """Success rate, return and the reward terms (``env/reward/<term>``, mean per env step) vs
    iteration; runs: label -> metric rows (default: this run). Rows without an iteration's
    rollout metrics (the BC check of iteration 0) are left out."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    runs = runs or {Path(run_dir).name: read_metrics(run_dir)}
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.6))
    for label, rows in runs.items():
        rows = [r for r in rows if "success_rate" in r]
        if not rows:
            continue
        it = [r["iteration"] for r in rows]
        for ax, key, scale in ((axes[0], "success_rate", 100.0), (axes[1], "episode_return", 1.0)):
            per = np.array([r.get(f"{key}_per_seed", [r[key]]) for r in rows]) * scale
            ax.plot(it, per.mean(1), label=label)
            if per.shape[1] > 1:
                ax.fill_between(it, per.min(1), per.max(1), alpha=0.2)
        for term in sorted(k for k in rows[0] if k.startswith("env/reward/") and not k.endswith("_per_seed")):
            name = term[len("env/reward/"):]
            axes[2].plot(it, [r[term] for r in rows], label=name if len(runs) == 1 else f"{label}: {name}")
    axes[0].set(xlabel="iteration", ylabel="success rate (%)", ylim=(0, None))
    axes[1].set(xlabel="iteration", ylabel="episode return")
    axes[2].set(xlabel="iteration", ylabel="reward term, mean per step (unscaled)", yscale="symlog")
    axes[0].legend(fontsize=8)
    if axes[2].get_legend_handles_labels()[0]:  # tasks without named reward terms leave it empty
        axes[2].legend(fontsize=7)
    fig.tight_layout()
    out = Path(out) if out else Path(run_dir) / "curves.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
