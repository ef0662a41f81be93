"""Learning A/B: train.py variants side by side on one machine (same seed, objects, demos and
wall-clock budget), then their BC checks and success curves in one summary.

  python benchmarks/learning.py --out benchmarks/results/learning_smoke_h100 --minutes 7 \\
      --variants default,std1,restart_done -- --feature state --num_envs 256 --demos DEMOS.npz

Every variant is a name of VARIANTS: train.py flags put after the shared ones (given after ``--``),
so a variant's flag wins. The runs start together, each with ``--max_minutes``; on a GPU they
share its memory in equal parts, on a CPU each takes a core of its own. Writes per variant
OUT/<variant>.log (its train log) and OUT/<variant>/ (config.json, metrics.jsonl, curves.png and
its latest checkpoint: ``--resume_from OUT`` continues every variant there; ``--init_from RUN`` starts the
others from RUN's checkpoint), and OUT/summary.json (device, commands, per variant: BC check, success per
iteration, final and best success) and OUT/curves.png (all variants). The learning smoke test of
docs/results.md is one such call (``--variants default`` on a few objects).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from interrep_mjx.platform import child_env

ROOT = Path(__file__).resolve().parents[1]

# variant -> train.py flags; each changes one thing from the defaults ("default"), except the features
VARIANTS = {
    "default": [],
    "std1": ["--init_std", "1,1"],                                      # mjrl's / the paper's initial std
    "std_mid": ["--init_std", "0.03,0.1"],
    "restart_done": ["--set", "train.restart_as_truncation=false"],     # a physics restart ends the episode
    "pooled_demo": ["--set", "train.demo_term=pooled"],                 # demo weight lambda * max(A), one mean
    "clip02": ["--set", "env.dist_clip=0.2"],                           # the flat reach term of before
    "overshoot": ["--set", "env.lift_overshoot=1.0"],                   # R_lift falls above the target height
    "value_short": ["--set", "train.vf_epochs=2", "--set", "train.vf_minibatch_size=12800"],  # 16 Adam steps
    "bc_paper": ["--bc_lr", "1e-5", "--bc_epochs", "200"],              # the paper's BC
    "delta_paper": ["--set", "train.npg_delta=0.05"],                   # mjrl's / the paper's NPG KL step
    "delta_big": ["--set", "train.npg_delta=0.2"],                      # x4 of the paper's (the default: x20)
    "delta_1": ["--set", "train.npg_delta=1.0"],                        # the hand envs' default, set explicitly
    "worlds_4096": ["--num_envs", "4096"],  # trajectories per update: past GRAB's NPG noise scale (~10^4, results.md)
    "train_proj": ["--set", "train.dapg_train_projection=true"],        # NPG moves the FC128 projections too
    "critic_state": ["--set", "train.value_state=true"],                # the value also reads the true state
    # the arm's delta action mapping, on demos made in it (same objects, seed and search as demos.npz)
    "arm_delta": ["--set", "env.arm_action=delta", "--demos", "benchmarks/results/learning/demos_delta.npz"],
    "proprio": ["--feature", "proprio"],
    "state": ["--feature", "state"],
    "interrep": ["--feature", "interrep"],
    "interrep_random": ["--feature", "interrep", "--encoder", "random"],  # a random-init ViT, whatever is shared
    "mvp_glo": ["--feature", "mvp_glo"],
}


def parse_args(argv=None) -> tuple[argparse.Namespace, list[str]]:
    argv = list(sys.argv[1:] if argv is None else argv)
    shared = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[:argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--variants", default="default", help=f"comma list of {', '.join(VARIANTS)}")
    p.add_argument("--minutes", type=float, required=True, help="wall-clock budget of every run (train.py --max_minutes)")
    p.add_argument("--mem_fraction", type=float, default=0.9,
                   help="GPU: the share of its memory all runs together take (equal parts)")
    p.add_argument("--grace", type=float, default=1.5, help="minutes past the budget before a run is killed")
    p.add_argument("--resume_from", default=None,
                   help="an earlier OUT (or its unpacked learning.tar.gz): variants that have a checkpoint there "
                        "continue from it (a chunk of a longer run)")
    p.add_argument("--init_from", default=None,
                   help="a run directory (or RUN:ITER): variants not resumed start from its checkpoint instead of BC "
                        "(train.py --init_from), e.g. a setting's A/B from a trained policy")
    args = p.parse_args(own)
    args.variant_list = [v for v in args.variants.split(",") if v]
    unknown = [v for v in args.variant_list if v not in VARIANTS]
    if unknown or not args.variant_list:
        p.error(f"--variants: unknown {unknown}; have {', '.join(VARIANTS)}")
    for flag in ("--out", "--max_minutes", "--resume"):
        if flag in shared:
            p.error(f"{flag} is set per variant by this script; leave it out of the shared train.py flags")
    return args, shared


def summarize(rows: list[dict]) -> dict:
    """BC check (iteration 0) and success per RL iteration of one run's metrics rows."""
    bc = next((r for r in rows if r["iteration"] == 0), {})
    it = [r for r in rows if "success_rate" in r]
    success = [r["success_rate"] for r in it]
    last = success[-3:]
    return dict(iterations=len(it), env_steps=it[-1].get("env_steps") if it else 0,
                bc={k: v for k, v in bc.items() if k.startswith("bc/")},
                success=success, return_=[r["episode_return"] for r in it],
                final_success=sum(last) / len(last) if last else None, best_success=max(success, default=None),
                physics_resets_mean=sum(r["physics_resets"] for r in it) / len(it) if it else None)


def main(argv=None) -> dict:
    args, shared = parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = out / "runs"
    procs, commands = {}, {}
    t0 = time.time()
    for i, name in enumerate(args.variant_list):
        run = runs_dir / name
        shutil.rmtree(run, ignore_errors=True)
        earlier = Path(args.resume_from) / name if args.resume_from else None
        resume = earlier is not None and (earlier / "checkpoints").is_dir()
        if resume:
            shutil.copytree(earlier, run)
        cmd = [sys.executable, str(ROOT / "train.py"), *shared, *VARIANTS[name], "--out", str(run),
               "--max_minutes", str(args.minutes),
               *(["--resume"] if resume else ["--init_from", args.init_from] if args.init_from else [])]
        commands[name] = cmd[1:]
        log = open(out / f"{name}.log", "w")
        env = child_env(i, len(args.variant_list), args.mem_fraction)
        procs[name] = (subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT), log)
        print(f"[learning] started {name}: {' '.join(cmd[1:])}", flush=True)
    deadline = t0 + 60 * (args.minutes + args.grace)
    codes = {}
    for name, (proc, log) in procs.items():
        try:
            codes[name] = proc.wait(timeout=max(deadline - time.time(), 1))
        except subprocess.TimeoutExpired:
            proc.kill()
            codes[name] = proc.wait()
        log.close()
        print(f"[learning] {name} exited {codes[name]} after {(time.time() - t0) / 60:.1f} min", flush=True)

    from interrep_mjx.rl.checkpoint import plot_curves, read_metrics
    results, curves = {}, {}
    for name in args.variant_list:
        run = runs_dir / name
        rows = read_metrics(run)
        curves[name] = rows
        results[name] = dict(exit_code=codes[name], command=commands[name], **summarize(rows))
        keep = out / name
        shutil.rmtree(keep, ignore_errors=True)
        keep.mkdir()
        for f in ("config.json", "metrics.jsonl", "curves.png"):
            if (run / f).is_file():
                shutil.copy(run / f, keep / f)
        steps = sorted(int(c.name) for c in (run / "checkpoints").glob("*") if c.name.isdigit()) \
            if (run / "checkpoints").is_dir() else []
        if steps:  # the latest checkpoint is all a resume reads
            shutil.copytree(run / "checkpoints" / str(steps[-1]), keep / "checkpoints" / str(steps[-1]))
        r = results[name]
        fs = "n/a" if r["final_success"] is None else f"{100 * r['final_success']:.1f} %"
        print(f"[learning] {name:14s} {r['iterations']:4d} iterations  BC {r['bc']}  final success {fs}", flush=True)
    shutil.rmtree(runs_dir, ignore_errors=True)
    plot_curves(out, curves, out / "curves.png")
    summary = dict(device=_device_line(out), minutes=args.minutes, shared_flags=shared, variants=results,
                   wall_s=time.time() - t0)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(f"[learning] wrote {out / 'summary.json'}", flush=True)
    return summary


def _device_line(out: Path) -> str:
    """The device the runs report in their logs ('device: ...' line of train.py)."""
    for log in sorted(out.glob("*.log")):
        for line in log.read_text().splitlines():
            if line.startswith("[train] device:"):
                return line[len("[train] device:"):].split(";")[0].strip()
    return "unknown"


if __name__ == "__main__":
    main()
