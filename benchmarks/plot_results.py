"""Plots of the recorded benchmark JSON (benchmarks/results/*.json) into docs/.

  python benchmarks/plot_results.py
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
DOCS = Path(__file__).resolve().parents[1] / "docs"


def main() -> None:
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    phys = json.loads((RESULTS / "physics_h200.json").read_text())
    rows = phys["sweeps"]["batch_default_solver"]
    axes[0].plot([r["batch"] for r in rows], [r["env_steps_per_s"] for r in rows], "o-",
                 label="MJX, 8 slots x 32 vertices (first model)")
    thr = json.loads((RESULTS / "throughput_h200.json").read_text())
    pipe = json.loads((RESULTS / "throughput_h200_pipeline256.json").read_text())
    rows = sorted(thr["physics"] + pipe["physics"], key=lambda r: r["batch"])
    axes[0].plot([r["batch"] for r in rows], [r["env_steps_per_s"] for r in rows], "s-", ms=8,
                 label="MJX, 4 x 16 + max_geom_pairs 4 (current)")
    cpu = phys["cpu_mujoco_sequential"]["env_steps_per_s"]
    axes[0].axhline(cpu, color="gray", ls="--", label="C MuJoCo, 1 core")
    roll = pipe["baseline_cpu_rollout"]
    axes[0].axhline(roll["env_steps_per_s"], color="black", ls=":",
                    label=f"mujoco.rollout, {roll['threads']} CPU threads")
    axes[0].set(xscale="log", yscale="log", xlabel="worlds", ylabel="env steps / s (5 physics steps)",
                title="physics (H200)")
    axes[0].legend(fontsize=7)
    ren = json.loads((RESULTS / "render_h200.json").read_text())["rows"]
    for size, mode in ((224, "object"), (84, "object"), (224, "full")):
        rr = [r for r in ren if r["size"] == size and r["window_mode"] == mode]
        axes[1].plot([r["batch"] for r in rr], [r["images_per_s"] for r in rr], "o-",
                     label=f"{size} px, window {rr[0]['window']} px" + (" (none)" if mode == "full" else ""))
    axes[1].plot([thr["render"]["batch"]], [thr["render"]["images_per_s"]], "s", ms=9,
                 label=f"224 px, window {thr['render']['window']} px")
    axes[1].set(xscale="log", yscale="log", xlabel="images per call", ylabel="images / s (RGB+depth+seg)",
                title="renderer (H200)")
    axes[1].legend(fontsize=7)
    enc = json.loads((RESULTS / "encoder_h200.json").read_text())["encoders"]
    for v in sorted({r["variant"] for r in enc}):
        rr = [r for r in enc if r["variant"] == v and "images_per_s" in r]
        axes[2].plot([r["batch"] for r in rr], [r["images_per_s"] for r in rr], "o-", label=v)
    axes[2].set(xscale="log", yscale="log", xlabel="batch", ylabel="forwards / s", title="encoders (H200)")
    axes[2].legend(fontsize=7)
    st = pipe["stages"][0]
    bottom = 0.0
    for stage, sec in st["seconds"].items():
        axes[3].bar([0], [sec], bottom=bottom, label=f"{stage} {100 * st['fraction'][stage]:.0f} %")
        bottom += sec
    axes[3].set(xticks=[0], xticklabels=[f"{st['num_envs']} worlds x {pipe['horizon']} steps"],
                ylabel="seconds per training iteration",
                title=f"pipeline (H200): {pipe['pipeline'][0]['env_steps_per_s'] / 1e3:.1f} K env steps/s")
    axes[3].legend(fontsize=7)
    fig.tight_layout()
    DOCS.mkdir(exist_ok=True)
    out = DOCS / "throughput_h200.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
