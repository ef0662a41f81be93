"""Records training runs side by side: their metrics and configs into benchmarks/results/ and
one plot of success rate and return vs iteration into docs/.

  python benchmarks/compare_runs.py --name drawer_cpu InterRep=runs/drawer_cpu_interrep MvpGlo=runs/drawer_cpu_mvp_glo
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from _common import RESULTS
from interrep_mjx.rl.checkpoint import plot_curves, read_metrics

DOCS = Path(__file__).resolve().parents[1] / "docs"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--name", required=True, help="prefix of the recorded files")
    p.add_argument("runs", nargs="+", help="LABEL=RUN_DIR")
    args = p.parse_args(argv)
    runs = {}
    for item in args.runs:
        label, _, path = item.partition("=")
        run = Path(path)
        if not (run / "metrics.jsonl").is_file():
            p.error(f"{path}: no metrics.jsonl")
        runs[label] = [r for r in read_metrics(run) if "success_rate" in r]  # not the BC check's row 0
        stem = f"{args.name}_{label.lower()}"
        shutil.copy(run / "metrics.jsonl", RESULTS / f"{stem}_metrics.jsonl")
        shutil.copy(run / "config.json", RESULTS / f"{stem}_config.json")
        r = runs[label]
        print(f"{label:10s} {len(r)} iterations: return {r[0]['episode_return']:.2f} -> {r[-1]['episode_return']:.2f}, "
              f"success {100 * r[0]['success_rate']:.1f} -> {100 * r[-1]['success_rate']:.1f} %")
    out = plot_curves(DOCS, runs, DOCS / f"{args.name}.png")
    summary = {label: dict(iterations=len(r), first=r[0], last=r[-1]) for label, r in runs.items()}
    (RESULTS / f"{args.name}_summary.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
