"""Paper Table I: BC + DAPG with each feature type, several seeds, success on held-out objects.

  python -m interrep_mjx.experiments.table1 --objects ../shared/objects/grab --out runs/table1
  python -m interrep_mjx.experiments.table1 ... --max_minutes 9      # chunked: run again to go on
  python -m interrep_mjx.experiments.table1 ... --resnet50           # + the Fig. 4 ResNet-50 pair
  python -m interrep_mjx.experiments.table1 ... --expert_iters 40     # demos from a learned state expert
  python -m interrep_mjx.experiments.table1 ... --teacher RUN --expert_iters 20   # ... fine-tuned from RUN

Split: the meshes of --objects sorted by name, every fourth one (from the first) held out as the
unseen test set (GRAB's 40 -> 30 train / 10 test), unless --test_names names them; the embedded
procedural set is the second unseen set (the analogue of the paper's 3DNet column). All runs
share one demo file: batched grasp synthesis on the training objects (DART noise); with --expert_iters N,
a privileged ``state``-feature DAPG run of N iterations on those demos first (<out>/expert_state), whose
successful episodes under its own noise (``demos.expert --noisy``, --expert_keep per object) replace them,
except for the objects it never grasps (<out>/demos_expert.npz). --teacher RUN[:ITER]: a trained state run on
any objects (e.g. the embedded set's) that the expert starts from (``train.py --init_from``) for --expert_iters
more iterations on the training objects, instead of from the clone of the synthesised demos. --expert_only:
stop once <out>/demos_expert.npz is there (a chunk that needs no encoder).
Every stage is resumable: finished runs and evaluations are skipped, unfinished ones continue from their
checkpoints.
Each method's final checkpoint and its BC clone (checkpoint 0) are evaluated on the same held-out placements by
one compiled rollout (eval.py --extra_iterations 0); its runs skip train.py's own check of the clone.
--parallel N trains and evaluates up to N methods at once, each in a child process of the driver (on a GPU with
a share of its memory): their compilations overlap, and so do their rollouts where one alone leaves the GPU idle.
Writes <out>/table1.{json,md} (mean and 95 % interval over seeds, the wall time of every call by device, from
<out>/calls.json) and <out>/curves.png.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Iterator

from interrep_mjx.assets import EMBEDDED, parse_names
from interrep_mjx.assets.pipeline import MESH_SUFFIXES
from interrep_mjx.features.registry import FEATURES, PAPER_FEATURES

PAPER = {"interrep": (60.00, 66.30), "mvp_glo_loc": (61.30, 63.00), "mvp_obj": (49.33, 54.03),
         "mvp_glo": (47.30, 42.00), "proprio": (25.00, 23.56)}  # Table I: GRAB unseen, 3DNet


def split_objects(folder: Path, test_names: list[str] | None = None) -> tuple[list[str], list[str]]:
    """(train, test) mesh stems of a folder: every fourth stem in sorted order is test by default."""
    stems = sorted(p.stem for p in Path(folder).iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if len(stems) < 2:
        raise SystemExit(f"{folder}: need at least 2 meshes for a train/test split, found {len(stems)}")
    test = test_names if test_names is not None else stems[::4]
    unknown = set(test) - set(stems)
    if unknown:
        raise SystemExit(f"--test_names: not in {folder}: {sorted(unknown)}")
    train = [s for s in stems if s not in test]
    if not train:
        raise SystemExit("no training object left after the split")
    return train, list(test)


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--objects", required=True, help="folder of meshes to split (e.g. ../shared/objects/grab)")
    p.add_argument("--test_names", default=None, help="comma list of held-out stems (default: every 4th)")
    p.add_argument("--features", default=",".join(PAPER_FEATURES))
    p.add_argument("--resnet50", action="store_true", help="also InterRep and MvpGlo with ResNet-50 (Fig. 4)")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--iters", type=int, default=900)
    p.add_argument("--num_envs", type=int, default=80, help="trajectories per iteration (paper: 80)")
    p.add_argument("--horizon", type=int, default=None)
    p.add_argument("--image_size", type=int, default=224)
    p.add_argument("--encoder", default="default", help="the ViT-S/16's weights (default: the tracked MAE weights)")
    p.add_argument("--resnet50_encoder", default="default",
                   help="with --resnet50: its weights, e.g. torchvision's ImageNet .pth (default: none is shipped, "
                        "so a random init, said in the table)")
    p.add_argument("--bc_epochs", type=int, default=300)
    p.add_argument("--demos", default=None, help="demo .npz for all runs (default: generated into --out)")
    p.add_argument("--demo_candidates", type=int, default=64, help="synthesis candidates per object and round")
    p.add_argument("--demo_rounds", type=int, default=4, help="synthesis rounds")
    p.add_argument("--demo_keep", type=int, default=16,
                   help="synthesised demos kept per object (a clone's success rises with them: docs/results.md)")
    p.add_argument("--demo_eval", type=int, default=32, help="rollouts of each object's final synthesised grasp")
    p.add_argument("--demo_noise", default="0.01,0.05", help="ARM,HAND: the demos' DART noise std")
    p.add_argument("--expert_iters", type=int, default=0,
                   help="iterations of a state-feature expert whose demos join the synthesised ones (0: none)")
    p.add_argument("--teacher", default=None, metavar="RUN[:ITER]",
                   help="a trained state run (any objects) the expert starts from (needs --expert_iters)")
    p.add_argument("--expert_envs", type=int, default=512, help="the expert's worlds per iteration")
    p.add_argument("--expert_episodes", type=int, default=32, help="the expert's episodes per training object")
    p.add_argument("--expert_keep", type=int, default=8, help="the expert's demos kept per object")
    p.add_argument("--expert_only", action="store_true",
                   help="stop after the expert's demos, before any method (needs --expert_iters)")
    p.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE|train.KEY=VALUE",
                   help="train.py's --set for every method's run, not the expert's (repeatable), e.g. "
                        "--set train.npg_delta=0.05, the KL step for few worlds (docs/design-choices.md)")
    p.add_argument("--checkpoint_every", type=int, default=10)
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes per object and seed")
    p.add_argument("--no_second_set", action="store_true", help="skip the embedded procedural test set")
    p.add_argument("--max_minutes", type=float, default=None, help="stop after this wall time (resumable)")
    p.add_argument("--eval_minutes", type=float, default=0.0,
                   help="with --max_minutes: start an object set's evaluation only with this many minutes left "
                        "(one cut off is lost; the next call makes it)")
    p.add_argument("--parallel", type=int, default=1,
                   help="train and evaluate up to this many methods at once, each in a process of its own")
    p.add_argument("--mem_fraction", type=float, default=0.9,
                   help="with --parallel: the GPU memory share of all those processes together")
    p.add_argument("--only", default=None, help=argparse.SUPPRESS)  # a --parallel child: this one method
    p.add_argument("--out", default="runs/table1")
    args = p.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    args.objects = Path(args.objects)
    if not args.objects.is_dir():
        p.error(f"--objects: no such folder: {args.objects}")
    args.feature_list = parse_names(args.features) or []
    bad = set(args.feature_list) - set(FEATURES)
    if bad:
        p.error(f"--features: unknown {sorted(bad)}; choose from {','.join(FEATURES)}")
    if args.demos and not Path(args.demos).is_file():
        p.error(f"--demos: no such file: {args.demos}")
    if args.expert_only and args.expert_iters < 1:
        p.error("--expert_only: needs --expert_iters >= 1")
    args.teacher_run, args.teacher_iteration = None, None
    if args.teacher:
        if args.expert_iters < 1:
            p.error("--teacher: needs --expert_iters >= 1 (the teacher's own demos: python -m "
                    "interrep_mjx.demos.expert TEACHER --objects ... --mix SYNTH, then --demos)")
        from interrep_mjx.cli.common import parse_run_ref
        from interrep_mjx.rl.checkpoint import read_config, saved_steps
        run, it = parse_run_ref(p, "teacher", args.teacher)
        if read_config(run).get("feature") != "state":
            p.error(f"--teacher: {run} is not a state-feature run")
        steps = saved_steps(run)
        if not steps or (it is not None and it not in steps):
            p.error(f"--teacher: {run} holds no checkpoint{'' if it is None else f' {it}'}")
        args.teacher_run, args.teacher_iteration = run, steps[-1] if it is None else it  # ITER, else the latest
    args.out = Path(args.out)
    if args.parallel < 1:
        p.error("--parallel must be >= 1")
    if args.only is None and args.max_minutes is not None and args.eval_minutes >= args.max_minutes:
        p.error(f"--eval_minutes {args.eval_minutes:g} must be under --max_minutes {args.max_minutes:g}: "
                "no evaluation could start in any call")  # a --parallel child gets the time left instead
    if args.only is not None and args.only not in [m[0] for m in method_list(args)]:
        p.error(f"--only: {args.only} is not one of this table's methods")
    return args


def method_list(args) -> list[tuple[str, str, str]]:
    """(run name, feature, encoder kind) for every method of the table."""
    runs = [(f, f, "vit_s16") for f in args.feature_list]
    if args.resnet50:
        runs += [(f"{f}_resnet50", f, "resnet50") for f in ("interrep", "mvp_glo")]
    return runs


@contextlib.contextmanager
def recorded_call(out: Path, started: float) -> Iterator[dict]:
    """Appends this call (date, device, wall minutes, whether the table was complete: set the yielded dict's
    "complete"; the exit codes of its --parallel children: its "children", where set) to <out>/calls.json, the
    record of a chunked table's wall time, when the block ends, also by an error or a SIGTERM (a time limit's
    ``timeout``: the call then exits with code 143); the yielded dict's "calls" is then every call so far."""
    import datetime

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    record = dict(complete=False)
    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield record
    finally:
        signal.signal(signal.SIGTERM, previous)
        import jax
        path = out / "calls.json"
        calls = json.loads(path.read_text()) if path.is_file() else []
        calls.append(dict(date=datetime.date.today().isoformat(), device=str(jax.devices()[0].device_kind),
                          minutes=round((time.time() - started) / 60, 2), complete=record["complete"],
                          **({"children": record["children"]} if record.get("children") else {})))
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(calls, indent=2))
        record["calls"] = calls


def main(argv=None) -> dict:
    args = parse_args(argv)
    t0 = time.time()
    if args.only:  # a --parallel child: its parent records the call and writes the table
        return _run_table(args, t0)
    if args.parallel > 1:  # on a GPU the children take their shares of its memory, this process what it uses
        os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    with recorded_call(args.out, t0) as record:
        result = _run_table(args, t0, record.setdefault("children", {}))
        record["complete"] = result["complete"]
    calls = record["calls"]
    if "methods" in result:  # the table was (re)written: with the wall time of every call so far
        result.update(calls=len(calls), minutes_by_device=minutes_by_device(calls))
        write_table(args.out, result, result.pop("sets"))
    return result


def minutes_by_device(calls: list[dict]) -> dict[str, float]:
    """Total wall minutes of the recorded calls, per device."""
    totals: dict[str, float] = {}
    for c in calls:
        totals[c["device"]] = round(totals.get(c["device"], 0.0) + c["minutes"], 2)
    return totals


def _run_table(args, t0: float, children: dict | None = None) -> dict:
    """Every stage of the table within the time left; the result (with "methods" and "sets" where the
    stages got as far as the table)."""
    left = lambda: None if args.max_minutes is None else args.max_minutes - (time.time() - t0) / 60
    from interrep_mjx.rl.checkpoint import plot_curves, read_metrics

    train_names, test_names = split_objects(args.objects, parse_names(args.test_names))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "split.json").write_text(json.dumps(dict(objects=str(args.objects), train=train_names,
                                                         test=test_names), indent=2))
    print(f"[table1] {len(train_names)} train / {len(test_names)} test objects; split in {args.out / 'split.json'}")
    demos = Path(args.demos) if args.demos else args.out / "demos.npz"
    if args.expert_iters > 0 and (args.out / "demos_expert.npz").is_file():
        demos = args.out / "demos_expert.npz"  # made: the synthesised demos are not needed any more
    else:
        if not demos.is_file():
            from interrep_mjx.demos import synthesize
            synthesize.main(["--out", str(demos), "--objects", str(args.objects), "--object-names",
                             ",".join(train_names), "--candidates", str(args.demo_candidates), "--rounds",
                             str(args.demo_rounds), "--keep", str(args.demo_keep), "--eval", str(args.demo_eval),
                             "--noise", args.demo_noise])
        if args.expert_iters > 0:
            demos = expert_demos(args, train_names, demos, left)
            if demos is None:
                return dict(complete=False, stage="expert_state")
    if args.expert_only:
        print(f"[table1] --expert_only: the expert's demos are in {demos}; run without it for the methods")
        return dict(complete=False, stage="expert_only")
    evals = [("grab_test", str(args.objects), test_names)]
    evals += [] if args.no_second_set else [("procedural", EMBEDDED, None)]
    methods = method_list(args)
    if args.only:  # a child of a --parallel driver: this one method, no table
        advance_method(args, next(m for m in methods if m[0] == args.only), train_names, demos, evals, left)
        return dict(complete=False, stage=f"only {args.only}")
    todo = [m for m in methods if method_results(args.out / m[0], evals, args.iters) is None]
    if args.parallel > 1:
        run_children(args, [m[0] for m in todo], left, children)
    else:
        for method in todo:  # in order, each only once the one before is trained and evaluated
            if not advance_method(args, method, train_names, demos, evals, left):
                break
    table, clones = {}, {}  # per method and object set: the final checkpoint's evaluation, the clone's
    for name, _, _ in methods:
        got = method_results(args.out / name, evals, args.iters)
        if got is not None:
            table[name], clones[name] = got
    metrics = {name: read_metrics(args.out / name) for name, _, _ in methods
               if (args.out / name / "metrics.jsonl").is_file()}
    plot_curves(args.out, metrics, args.out / "curves.png")
    seeds = [int(s) for s in parse_names(args.seeds)]
    result = dict(split=dict(train=train_names, test=test_names), demos=str(demos), expert_iters=args.expert_iters,
                  teacher=args.teacher,
                  seeds=seeds, iters=args.iters,
                  num_envs=args.num_envs, episodes=args.episodes, complete=len(table) == len(methods),
                  methods={n: {s: dict(mean=e["mean"], ci95=e["ci95"]) for s, e in t.items()} for n, t in table.items()},
                  clones={n: {s: dict(mean=e["mean"], ci95=e["ci95"]) for s, e in t.items()}
                          for n, t in clones.items() if len(t) == len(evals)},
                  per_object={n: {s: {o["object"]: o["success"] for o in e["objects"]} for s, e in t.items()}
                              for n, t in table.items()},
                  encoders={n: e["source"] for n in table if (e := read_json(args.out / n / "encoder.json"))},
                  training={n: c for n, rows in metrics.items()
                            if (c := training_change(rows, args.num_envs)) is not None},
                  sets=[s for s, _, _ in evals])
    return result


def advance_method(args, method: tuple[str, str, str], train_names: list[str], demos: Path, evals: list[tuple],
                   left) -> bool:
    """Trains one method (name, feature, encoder kind) to --iters and evaluates it on every object set of
    evals ((name, objects, names)), each step only where it is not done yet and within the time left; its
    clone (checkpoint 0, where the run kept it) is evaluated on the same placements by the same compiled
    rollout. True when the method is complete."""
    from interrep_mjx.cli import evaluate
    from interrep_mjx.rl.checkpoint import saved_steps

    name, feature, kind = method
    run = args.out / name
    if iterations_done(run) < args.iters:
        if out_of_time(left, name):
            return False
        encoder = args.resnet50_encoder if kind == "resnet50" else args.encoder
        restart_if_other_encoder(run, encoder)
        train_run(args, run, train_names, demos, left, args.iters, args.num_envs,
                  ["--feature", feature, "--encoder-kind", kind, "--encoder", encoder, "--seeds", args.seeds,
                   "--image_size", str(args.image_size), "--no_bc_check"]
                  + [f for kv in args.set for f in ("--set", kv)])
    if iterations_done(run) < args.iters:
        print(f"[table1] {name}: {iterations_done(run)}/{args.iters} iterations; run again to continue")
        return False
    for set_name, folder, names in evals:
        saved = read_json(run / f"eval_{set_name}.json")
        if saved is not None and saved["iteration"] >= args.iters:
            continue
        if out_of_time(left, f"evaluating {name} on {set_name}", args.eval_minutes):
            return False
        flags = [str(run), "--objects", folder, "--episodes", str(args.episodes), "--name", set_name]
        flags += ["--extra_iterations", "0"] if 0 in saved_steps(run) else []
        evaluate.main(flags + (["--object-names", ",".join(names)] if names else []))
    return True


def method_results(run: Path, evals: list[tuple], iters: int) -> tuple[dict, dict] | None:
    """A method's saved evaluations per object set of evals: (its final checkpoint's, its clone's where
    made); None until every set is evaluated at iteration >= iters."""
    final, clones = {}, {}
    for set_name, _, _ in evals:
        saved = read_json(run / f"eval_{set_name}.json")
        if saved is None or saved["iteration"] < iters:
            return None
        final[set_name] = saved
        clone = read_json(run / f"eval_{set_name}_iter0.json")
        if clone is not None:
            clones[set_name] = clone
    return final, clones


def read_json(path: Path) -> dict | None:
    """The JSON file at path, None where there is none."""
    return json.loads(path.read_text()) if path.is_file() else None


def run_children(args, names: list[str], left, codes: dict | None = None) -> dict[str, int]:
    """Each method of names in a child process of this driver (the same flags and ``--only NAME``, with the time
    left when it starts as its --max_minutes), up to --parallel at once, sharing --mem_fraction of the GPU's
    memory (a CPU core each on a CPU). Returns every started child's exit code (also put in codes as each exits)."""
    from interrep_mjx.platform import run_side_by_side

    minutes = lambda: [] if left() is None else ["--max_minutes", str(left())]
    command = lambda name: [sys.executable, "-m", "interrep_mjx.experiments.table1", *args.argv, "--parallel", "1",
                            *minutes(), "--only", name]
    return run_side_by_side(names, command, args.parallel, args.mem_fraction, lambda name: not out_of_time(left, name),
                            codes)


def out_of_time(left, before: str, need: float = 0.0) -> bool:
    """Whether the call's time is up (left(): minutes left, None: no limit), or under ``need`` minutes are
    left; says so, naming what is next."""
    if left() is None or left() > need:
        return False
    print(f"[table1] out of time before {before}{f' (it needs {need:g} min)' if need else ''}; run the same "
          "command again to continue")
    return True


def train_run(args, run: Path, train_names: list[str], demos: Path, left, iters: int, num_envs: int,
              flags: list[str]) -> None:
    """train.py on the training objects into run (resumed where it has a config), within the time left."""
    from interrep_mjx.cli import train
    flags = flags + ["--objects", str(args.objects), "--object-names", ",".join(train_names), "--iters", str(iters),
                     "--num_envs", str(num_envs), "--bc_epochs", str(args.bc_epochs), "--checkpoint_every",
                     str(args.checkpoint_every), "--demos", str(demos), "--out", str(run)]
    flags += ["--horizon", str(args.horizon)] if args.horizon else []
    flags += ["--max_minutes", str(left())] if left() is not None else []
    train.main(flags + (["--resume"] if (run / "config.json").is_file() else []))


def restart_if_other_encoder(run: Path, encoder: str) -> None:
    """Removes a run that has no RL iteration yet (at most its BC clone, iteration 0) whose encoder.json
    differs from the weights at ``encoder`` (another pretraining, another weights file), so that it
    starts again with them; a run with iterations is kept (train.py refuses to resume it)."""
    from interrep_mjx.rl.checkpoint import CheckpointMismatch, check_encoder, read_config
    from interrep_mjx.runs import run_encoder

    if iterations_done(run) > 0 or not (run / "encoder.json").is_file():
        return
    weights = run_encoder(dict(read_config(run), encoder=encoder))
    try:
        check_encoder(run, weights.source, weights.variables)
    except CheckpointMismatch as e:
        print(f"[table1] {e}; {run.name} has no RL iteration yet: it starts again from BC")
        shutil.rmtree(run)


def iterations_done(run: Path) -> int:
    """Training iterations the run in ``run`` has finished (0: none, or no run there)."""
    from interrep_mjx.rl.checkpoint import completed_iterations, read_metrics
    return completed_iterations(read_metrics(run))


def finished_runs(out: str | Path) -> list[str]:
    """The run directories of <out> that no later call reads a checkpoint of: the methods in <out>/table1.json
    (trained and evaluated), and expert_state once <out>/demos_expert.npz holds its demos. A chunked table
    carries only the others' checkpoints."""
    out = Path(out)
    table = out / "table1.json"
    names = list(json.loads(table.read_text()).get("methods", {})) if table.is_file() else []
    return names + (["expert_state"] if (out / "demos_expert.npz").is_file() else [])


def expert_demos(args, train_names: list[str], demos: Path, left) -> Path | None:
    """The demo file with the state expert's demos (training it first, resumably, from BC on ``demos`` or
    from --teacher's checkpoint); None: out of time."""
    import numpy as np

    from interrep_mjx.demos.dataset import load_demos, merge_demos, save_demos
    from interrep_mjx.demos.expert import policy_demos
    from interrep_mjx.runs import load_run

    run, out = args.out / "expert_state", args.out / "demos_expert.npz"
    if out_of_time(left, "expert_state"):
        return None
    teacher = args.teacher_run
    start = 0 if teacher is None else args.teacher_iteration
    iters, fork = start + args.expert_iters, [] if teacher is None else ["--init_from", f"{teacher}:{start}"]
    if iterations_done(run) < iters:
        train_run(args, run, train_names, demos, left, iters, args.expert_envs, ["--feature", "state", *fork])
    if iterations_done(run) < iters:
        print(f"[table1] expert_state: {iterations_done(run)}/{iters} iterations; run again to continue")
        return None
    learned = policy_demos(load_run(run), args.expert_episodes, args.expert_keep, source=str(run), noisy=True)
    synth = load_demos(demos)
    covered = {learned.object_names[i] for i in learned.object_id}
    fallback = synth.subset(np.flatnonzero([synth.object_names[i] not in covered for i in synth.object_id]))
    parts = [d for d in (learned, fallback) if len(d)]  # objects the expert never grasps keep their synthesised demos
    save_demos(out, merge_demos(parts) if len(parts) > 1 else parts[0])
    print(f"[table1] demos: {len(learned)} from the expert ({len(covered)} objects), {len(fallback)} synthesised "
          f"for the {len({synth.object_names[i] for i in fallback.object_id})} objects it does not grasp; {out}")
    return out


def training_change(rows: list[dict], trajectories: int, window: int = 5) -> dict | None:
    """How DAPG moved a run's success under its noise on the training objects: the mean over its first and its
    last ``window`` RL iterations (of ``trajectories`` episodes each), and their difference, each as mean and
    95 % interval over seeds (%; one seed: the binomial interval, of the difference of two rates for the change),
    from the metrics rows' ``success_rate_per_seed``; None before 2 x window iterations."""
    from interrep_mjx.cli.evaluate import interval95
    import numpy as np

    per_seed = np.array([r["success_rate_per_seed"] for r in rows if r.get("iteration", 0) >= 1], float) * 100
    if len(per_seed) < 2 * window:
        return None
    first, last = per_seed[:window].mean(0), per_seed[-window:].mean(0)  # (seeds,)
    n = window * trajectories
    cell = lambda v: dict(zip(("mean", "ci95"), interval95(v, n)))
    change = cell(last - first)
    if len(first) == 1:
        p, q = first[0] / 100, last[0] / 100
        change["ci95"] = float(100 * 1.959964 * np.sqrt((p * (1 - p) + q * (1 - q)) / n))
    return dict(window=window, iterations=len(per_seed), first=cell(first), last=cell(last), change=change)


def write_table(out: Path, result: dict, sets: list[str]) -> None:
    """<out>/table1.json and a Markdown table (ours, with the paper's numbers beside them)."""
    (out / "table1.json").write_text(json.dumps(result, indent=2))
    lines = [f"Success (%) on unseen objects, mean ± 95 % interval over seeds {result['seeds']}, "
             f"{result['iters']} DAPG iterations x {result['num_envs']} trajectories, {result['episodes']} episodes "
             f"per object and seed" + ("" if result["complete"] else " (INCOMPLETE: not every method has finished)"),
             "", f"Wall time of the {result['calls']} call(s) so far: "
             + ", ".join(f"{m:.1f} min on {d}" for d, m in result["minutes_by_device"].items())]
    by_source: dict[str, list[str]] = {}
    for name, source in result.get("encoders", {}).items():
        by_source.setdefault(source, []).append(name)
    if by_source:
        lines += ["", "Encoder weights: " + "; ".join(f"{s} ({', '.join(n)})" for s, n in by_source.items())]
    lines += ["", "| method | " + " | ".join(sets) + " | average | paper (GRAB / 3DNet) |",
              "|---" * (len(sets) + 3) + "|"]
    for name, per_set in result["methods"].items():
        paper = PAPER.get(name)
        paper = f"{paper[0]:.1f} / {paper[1]:.1f}" if paper else "—"
        lines.append(f"{table_row(name, per_set, sets)} {paper} |")
    clones = result.get("clones", {})
    if clones:
        lines += ["", "Their BC clones (checkpoint 0, before any DAPG iteration) on the same placements, where "
                      "the run kept checkpoint 0 until its evaluation:", "",
                  "| method | " + " | ".join(sets) + " | average |", "|---" * (len(sets) + 2) + "|"]
        lines += [table_row(name, per_set, sets) for name, per_set in clones.items()]
    training = result.get("training", {})
    if training:
        w = next(iter(training.values()))["window"]
        lines += ["", f"DAPG on the training objects: success under the policy's noise (%), mean of the first and of "
                      f"the last {w} iterations, and the change, each mean ± 95 % interval over seeds:", "",
                  "| method | iterations | first | last | change |", "|---|---|---|---|---|"]
        lines += [f"| {n} | {t['iterations']} | " + " | ".join(f"{t[k]['mean']:.1f} ± {t[k]['ci95']:.1f}"
                                                          for k in ("first", "last", "change")) + " |"
                  for n, t in training.items()]
    print("\n".join(lines))
    lines += per_object_lines(result.get("per_object", {}), sets)
    (out / "table1.md").write_text("\n".join(lines) + "\n")


def table_row(name: str, per_set: dict, sets: list[str]) -> str:
    """A Markdown row: the method, mean ± 95 % interval per object set, their average."""
    vals = [per_set[s]["mean"] for s in sets]
    cells = [f"{per_set[s]['mean']:.1f} ± {per_set[s]['ci95']:.1f}" for s in sets]
    return f"| {name} | " + " | ".join(cells) + f" | {sum(vals) / len(vals):.1f} |"


def per_object_lines(per_object: dict, sets: list[str]) -> list[str]:
    """Markdown: one table per object set, a row per object, a column per method (success %, mean over seeds)."""
    lines = []
    for s in sets:
        methods = [m for m in per_object if s in per_object[m]]
        objects = sorted({o for m in methods for o in per_object[m][s]})
        if not objects:
            continue
        lines += ["", f"Per object, {s} (success %, mean over seeds):", "",
                  "| object | " + " | ".join(methods) + " |", "|---" * (len(methods) + 1) + "|"]
        lines += [f"| {o} | " + " | ".join(f"{per_object[m][s][o]:.0f}" if o in per_object[m][s] else "—"
                                          for m in methods) + " |" for o in objects]
    return lines


if __name__ == "__main__":
    main()
