"""Train a grasping policy: BC on demos, then DAPG (or PPO), with InterRep or a baseline feature.

  python train.py --hand adroit --num_envs 64                  # embedded objects, CPU is fine
  python train.py --hand allegro                               # Allegro protocol (4 train objects)
  python train.py --task drawer_open --hand adroit             # drawer opening, from scratch
  python train.py --feature mvp_glo --algo ppo --objects ../shared/objects/grab --iters 900
  python train.py --out runs/x --resume                        # continue an interrupted run
  python train.py ... --coordinator host0:1234 --num_processes 2 --process_id I   # on each host I

A run directory holds config.json, orbax checkpoints, metrics.jsonl and curves.png.
Ctrl-C saves a checkpoint at the end of the current chunk; a killed run resumes from
its last checkpoint and, with the same seed, repeats exactly the same iterations.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import time
from pathlib import Path
from typing import Any, NamedTuple

from interrep_mjx.assets import EMBEDDED, parse_names
from interrep_mjx.cli.common import add_debug_flag, check_ranges, locked, parse_run_ref, run_cli, undo_on_failure
from interrep_mjx.platform import enable_compilation_cache, gpu_expected, init_distributed, peak_memory_note
from interrep_mjx.progress import busy
from interrep_mjx.features.registry import FEATURES
from interrep_mjx.envs.hands import HANDS
from interrep_mjx.envs.scene import SCENES_DIR
from interrep_mjx.runs import (TASK_ENVS, TASKS_WITHOUT_DEMOS, bc_check, build, check_config, init_runners,
                              parse_override, physics_defaults, physics_for_resume, uses_objects)


# flags whose default depends on where the run is: the paper's protocol on a GPU; on a CPU (no GPU found)
# the README's main job in about 15 min on 2 cores (docs/results.md, "CPU"). A flag given wins; a resumed
# run keeps its own value of a flag not given. On a CPU, an Adroit grasp run on the embedded set clones the
# shipped expert demos (EXPERT_DEMOS: a learned state-feature policy's episodes under its own noise, 81 on
# CPU_OBJECTS; scenes/adroit/NOTICE.md) instead of searching scripted ones; --object-names (a hand whose
# protocol takes every object, Adroit, with the embedded set) or --demos given: no default demos. A CPU
# clone takes 150 BC epochs (at 16 worlds as good a clone as 300, 1.3 min sooner: docs/results.md, "CPU")
CPU_OBJECTS = "banana,box_small,sphere_medium,sphere_small,torus_medium,torus_small"
EXPERT_DEMOS = str(SCENES_DIR / "adroit" / "demos_expert.npz")
GPU_DEFAULTS = dict(iters=900, num_envs=64, image_size=224, checkpoint_every=10, demo_candidates=8,
                    object_names=None, demos=None, bc_epochs=300)
CPU_DEFAULTS = dict(iters=4, num_envs=16, image_size=64, checkpoint_every=1, demo_candidates=4,
                    object_names=CPU_OBJECTS, demos=EXPERT_DEMOS, bc_epochs=150)

# train.py flags that set the run's physics: (flag, env config key)
PHYSICS_FLAGS = (("timestep", "timestep"), ("frame_skip", "frame_skip"), ("solver_iterations", "iterations"),
                 ("ls_iterations", "ls_iterations"))


def _platform_help(what: str, key: str) -> str:
    return (f"{what} (default: {_shown(GPU_DEFAULTS[key], key)} on a GPU, {_shown(CPU_DEFAULTS[key], key)} "
            f"on a CPU)")


def _shown(value, key: str) -> str:
    """A platform default as the help and the log show it (None: every object, or demos searched)."""
    return str(value) if value is not None else "none" if key == "demos" else "all"


def cpu_defaults_line(keys: list[str]) -> str:
    """The log line of the CPU defaults a run took (``CPU_DEFAULTS`` keys), beside what a GPU takes."""
    flags = lambda values: ", ".join(f"--{k.replace('_names', '-names')} {_shown(values[k], k)}" for k in keys)
    return (f"CPU defaults (no GPU found; a flag given overrides them): {flags(CPU_DEFAULTS)}; "
            f"on a GPU: {flags(GPU_DEFAULTS)}")


def _protocol_objects(args) -> bool:
    """Whether the hand's grasp protocol names its train objects (Allegro: 4)."""
    from interrep_mjx.envs import default_config as default_env_config
    return bool(default_env_config(TASK_ENVS["grasp"].format(hand=args.hand)).train_objects)


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="grasp", choices=sorted(TASK_ENVS),
                   help="grasp-and-lift (paper), drawer_open (from scratch) or the tiny point_reach test task")
    p.add_argument("--hand", default="adroit", choices=sorted(HANDS))
    p.add_argument("--algo", default="dapg", choices=["dapg", "ppo"])
    p.add_argument("--feature", default="interrep", choices=FEATURES)
    p.add_argument("--objects", default=None, help="folder of OBJ/STL meshes, or 'embedded' (default)")
    p.add_argument("--object-names", dest="object_names", default=None,
                   help=_platform_help("comma list: train only on these objects of --objects", "object_names"))
    p.add_argument("--demos", default=None,
                   help=_platform_help("demo .npz (none: generated by scripted search, cached in the run dir)",
                                       "demos"))
    p.add_argument("--no-demos", action="store_true", help="DAPG from scratch (Eq. 10): no BC, no demo term")
    p.add_argument("--encoder", default="default",
                   help="encoder weights: orbax dir, compact .npz, .pth, 'default' (project weights) or 'random'")
    p.add_argument("--encoder-kind", default="vit_s16", choices=["vit_s16", "resnet50"])
    p.add_argument("--iters", type=int, default=None, help=_platform_help("RL iterations", "iters"))
    p.add_argument("--num_envs", "--num-envs", type=int, default=None,
                   help=_platform_help("trajectories per iteration", "num_envs"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seeds", default=None, help="comma list: several seeds in one compiled program")
    p.add_argument("--horizon", type=int, default=None, help="episode length (default: the task's)")
    p.add_argument("--image_size", "--image-size", type=int, default=None,
                   help=_platform_help("rendered image side, px", "image_size"))
    p.add_argument("--timestep", type=float, default=None, help="physics step, s (default: the env's)")
    p.add_argument("--frame_skip", "--frame-skip", type=int, default=None,
                   help="physics steps per env step (default: the env's)")
    p.add_argument("--solver_iterations", "--solver-iterations", type=int, default=None,
                   help="physics solver (Newton) iterations per substep (default: the env's)")
    p.add_argument("--ls_iterations", "--ls-iterations", type=int, default=None,
                   help="line-search iterations per solver iteration (default: the env's)")
    p.add_argument("--bc_epochs", type=int, default=None,
                   help=_platform_help("behaviour-cloning epochs (paper: 200 at lr 1e-5, which underfits: "
                                       "docs/design-choices.md)", "bc_epochs"))
    p.add_argument("--bc_lr", type=float, default=1e-3)
    p.add_argument("--bc_weight_decay", type=float, default=0.0, help="BC: AdamW's weight decay (0: Adam)")
    p.add_argument("--bc_vis_noise", type=float, default=0.0,
                   help="BC: Gaussian noise on f_vis, in the normaliser's stds (0: none)")
    p.add_argument("--no_bc_check", action="store_true",
                   help="skip the clone's closed-loop check at iteration 0 (bc/success_*; a separately compiled "
                        "rollout: minutes on a GPU); eval.py --iteration 0 measures the clone instead")
    p.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE|train.KEY=VALUE",
                   help="override one entry of the env's or the trainer's config (repeatable), e.g. "
                        "--set env.dist_clip=0.5 --set train.npg_delta=0.1; recorded in the run")
    p.add_argument("--init_std", default=None,
                   help="ARM,HAND: the policy's initial exploration std on arm and hand actions "
                        "(default: the env's, Adroit/Allegro grasp 0.01,0.05; mjrl and the paper: 1,1)")
    p.add_argument("--demo_candidates", type=int, default=None,
                   help=_platform_help("scripted candidates per object", "demo_candidates"))
    p.add_argument("--checkpoint_every", type=int, default=None,
                   help=_platform_help("iterations per compiled chunk, each followed by metrics, curves and a "
                                       "checkpoint", "checkpoint_every"))
    p.add_argument("--devices", type=int, default=None,
                   help="devices to split the worlds over (default: all visible)")
    p.add_argument("--coordinator", default=None,
                   help="host:port of process 0 for a multi-process (multi-host) run; with --num_processes, "
                        "--process_id. The run directory must be on a filesystem all processes share")
    p.add_argument("--num_processes", type=int, default=1)
    p.add_argument("--process_id", type=int, default=0)
    p.add_argument("--out", default=None, help="run directory (default: runs/<task>_<feature>_<algo>)")
    p.add_argument("--resume", action="store_true", help="continue from the run directory's last checkpoint")
    p.add_argument("--init_from", "--init-from", default=None, metavar="RUN[:ITER]",
                   help="a new run that starts from another run's checkpoint (the latest, or ITER) instead of BC: "
                        "its policy, value, normaliser, optimiser state and iteration count; the runs must agree "
                        "on everything but the --set overrides, --num_envs and the objects (an A/B of a setting "
                        "from a trained policy, or a policy fine-tuned on other objects)")
    p.add_argument("--max_minutes", "--max-minutes", type=float, default=None,
                   help="stop (checkpointed) after the first chunk that ends past this wall time")
    add_debug_flag(p)
    args = p.parse_args(argv)
    no_demos = ("--no-demos" if args.no_demos else f"--algo {args.algo}" if args.algo != "dapg"
                else f"the {args.task} task learns from scratch" if args.task in TASKS_WITHOUT_DEMOS else None)
    defaults = dict(GPU_DEFAULTS if gpu_expected() else CPU_DEFAULTS)
    if args.objects not in (None, EMBEDDED) or not uses_objects(args.task, args.hand) or _protocol_objects(args):
        defaults["object_names"] = None
    if defaults["object_names"] is None or args.object_names is not None or no_demos:
        defaults["demos"] = None  # the expert demos are of the default objects, for DAPG
    if no_demos:
        defaults["bc_epochs"] = GPU_DEFAULTS["bc_epochs"]  # nothing to clone: the CPU's shorter BC is moot
    args.cpu_defaults = [k for k, v in defaults.items() if getattr(args, k) is None and v != GPU_DEFAULTS[k]
                         and not gpu_expected()]
    for key, value in defaults.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    check_ranges(p, args, dict(num_envs=1, iters=1, checkpoint_every=1, demo_candidates=1, bc_epochs=0, num_processes=1,
                               devices=1, bc_weight_decay=0, bc_vis_noise=0, frame_skip=1, solver_iterations=1, ls_iterations=1),
                 ("bc_lr", "max_minutes", "timestep"), dict(image_size=16))
    if args.objects and args.objects != EMBEDDED and not Path(args.objects).is_dir():
        p.error(f"--objects: no such folder: {args.objects}")
    if (args.objects or args.object_names) and not uses_objects(args.task, args.hand):
        p.error(f"--objects, --object-names: the {args.task} task brings its own object")
    if args.demos and not Path(args.demos).is_file():
        p.error(f"--demos: no such file: {args.demos}")
    if args.demos and no_demos:
        p.error(f"--demos: this run uses no demos ({no_demos})")
    encoder = Path(args.encoder)
    if args.encoder not in ("default", "random") and not encoder.exists():
        p.error(f"--encoder: no such checkpoint: {args.encoder}")
    if encoder.is_file() and encoder.suffix not in (".pth", ".pt", ".npz"):
        p.error(f"--encoder {args.encoder}: expected a PyTorch .pth/.pt file, a compact .npz or an orbax "
                "checkpoint folder")
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        p.error(f"--out {args.out}: a file, not a run directory")
    try:
        args.seed_list = [int(s) for s in args.seeds.split(",")] if args.seeds else [args.seed]
    except ValueError:
        p.error(f"--seeds must be a comma list of integers, got {args.seeds!r}")
    if args.coordinator and not 0 <= args.process_id < args.num_processes:
        p.error(f"--process_id must be in [0, {args.num_processes}), got {args.process_id}")
    args.overrides = {}
    for item in args.set:
        try:
            target, path, value = parse_override(item)
        except ValueError as e:
            p.error(str(e))
        args.overrides.setdefault(target, {})[path] = value
    args.init_std_pair = None
    if args.init_std is not None:
        try:
            args.init_std_pair = [float(v) for v in args.init_std.split(",")]
        except ValueError:
            args.init_std_pair = []
        if len(args.init_std_pair) != 2 or not all(v > 0 for v in args.init_std_pair):
            p.error(f"--init_std must be two positive numbers ARM,HAND, got {args.init_std!r}")
    if args.task == "point_reach":
        args.feature = "proprio"
    if args.task in TASKS_WITHOUT_DEMOS:
        args.no_demos = True
    args.physics = physics_defaults(args.task, args.hand)  # recorded in the run: a resume keeps it
    for flag, key in PHYSICS_FLAGS:
        value = getattr(args, flag)
        if value is None:
            continue
        if not args.physics:
            p.error(f"--{flag}: the {args.task} task has no MJX solver")
        args.physics[key] = value
    args.out = Path(args.out or f"runs/{args.task}_{args.feature}_{args.algo}")
    args.init_run, args.init_iteration = None, None
    if args.init_from:
        args.init_run, args.init_iteration = parse_run_ref(p, "init_from", args.init_from)
    return args


def run_config(args) -> dict:
    return dict(task=args.task, hand=args.hand, algo=args.algo, feature=args.feature, objects=args.objects,
                object_names=parse_names(args.object_names), protocol_objects=True,
                demos=args.demos, no_demos=args.no_demos, encoder=args.encoder, encoder_kind=args.encoder_kind,
                iters=args.iters, num_envs=args.num_envs, seeds=args.seed_list, horizon=args.horizon,
                image_size=args.image_size, physics=args.physics, bc_epochs=args.bc_epochs, bc_lr=args.bc_lr,
                bc_weight_decay=args.bc_weight_decay, bc_vis_noise=args.bc_vis_noise,
                init_std=args.init_std_pair, **({"overrides": args.overrides} if args.overrides else {}),
                demo_candidates=args.demo_candidates, checkpoint_every=args.checkpoint_every,
                **({"cpu_defaults": args.cpu_defaults} if args.cpu_defaults else {}))


def progress_line(row: dict) -> str:
    """The train log's diagnostics of one metrics row: restarts, lift, reward terms (mean per step),
    policy std, value fit."""
    parts = [f"resets {row['physics_resets']:.0f}"]
    if "env/lift_height_max" in row:
        parts.append(f"lift max {100 * row['env/lift_height_max']:.1f} cm")
    parts += [f"{k[len('env/reward/'):]} {v:.3f}" for k, v in row.items()
              if k.startswith("env/reward/") and not k.endswith("_per_seed")]
    if "policy_std_arm" in row:
        parts.append(f"std arm/hand {row['policy_std_arm']:.3f}/{row['policy_std_hand']:.3f}")
    if "explained_variance" in row:
        parts.append(f"value EV {row['explained_variance']:.2f}")
    return "  ".join(parts)


def main(argv=None) -> int:
    """train.py; returns the iterations done. A bad input ends in one line on stderr (``run_cli``)."""
    return run_cli("train.py", _train, argv)


def _train(argv: list[str]) -> int:
    args = parse_args(argv)
    t_call = time.time()
    enable_compilation_cache()
    if args.coordinator:
        init_distributed(args.coordinator, args.num_processes, args.process_id)
    import jax

    primary = jax.process_index() == 0  # writes config, metrics and plots; every process checkpoints
    log = lambda msg: primary and print(f"[train] {msg}", flush=True)
    with locked(args.out) if primary else contextlib.nullcontext():
        with undo_on_failure(args.out) if primary else contextlib.nullcontext():
            started = _start(args, primary, log)
        if started.unchecked_clone is not None:  # outside the undo: a call stopped here keeps the clone
            _check_clone(args, started, primary, log)
        return _train_loop(args, started, primary, log, t_call)


class Started(NamedTuple):
    """What a run's set-up hands the training loop."""

    env: Any
    fns: Any
    runners: Any  # (seeds, ...)
    aux: Any
    iteration: int  # the last one done (0: none)
    env_steps: int  # the env steps taken by then (a fork: its source's)
    demos: Any
    unchecked_clone: dict | None  # metrics row 0 of a clone not yet checked closed loop, else None


def _start(args, primary: bool, log) -> Started:
    """Everything before the first chunk: checks, build, BC or restore. config.json (and a fresh
    start's metrics) is written last, once all of it succeeded."""
    import jax
    import numpy as np

    from interrep_mjx.rl import checkpoint as ck

    run_dir = args.out
    config = run_config(args)
    check_config(config)
    resume = ck.latest_step(run_dir) is not None
    forked = args.init_run is not None and not resume  # a resumed fork continues from its own checkpoint
    if args.resume and not (run_dir / "config.json").is_file():
        raise SystemExit(f"--resume: {run_dir} holds no run (no config.json); start it without --resume")
    if args.resume or forked:
        saved = ck.read_config(run_dir if args.resume else args.init_run)
        for key in args.cpu_defaults:  # the run's own value of a flag not given
            value = saved.get(key, getattr(args, key))
            setattr(args, key, ",".join(value) if key == "object_names" and value is not None else value)
        args.cpu_defaults = [k for k in args.cpu_defaults if getattr(args, k) == CPU_DEFAULTS[k]]
        config = run_config(args)
        overridden = any(getattr(args, flag) is not None for flag, _ in PHYSICS_FLAGS)
        config["physics"] = physics_for_resume(saved, config["physics"], overridden)
        if args.resume:
            ck.check_resume(saved, config)
            if "init_from" in saved:
                config["init_from"] = saved["init_from"]
        else:  # a fork may change what the runner does not depend on: the overrides, the worlds, the objects
            ck.check_resume(saved, config, tuple(k for k in ck.RESUME_KEYS if k not in ck.FORK_MAY_CHANGE),
                            verb=f"start from {args.init_run}")
    if args.resume and not resume:
        log(f"{run_dir} holds no checkpoint yet: starting from iteration 0")
    elif resume and not args.resume:
        raise SystemExit(f"{run_dir} already holds a run; pass --resume to continue it or another --out")
    log(f"device: {jax.devices()[0].device_kind} x {jax.device_count()} in {jax.process_count()} process(es); "
        f"run dir {run_dir}")
    if args.cpu_defaults:
        log(cpu_defaults_line(args.cpu_defaults))
    n_dev = args.devices or jax.device_count()
    if n_dev > jax.device_count():
        raise SystemExit(f"--devices {n_dev}: only {jax.device_count()} visible")
    if jax.process_count() > 1 and n_dev != jax.device_count():
        raise SystemExit("--devices: a multi-process run uses every device of every process")
    mesh = None
    if n_dev > 1:
        from jax.sharding import Mesh
        mesh = Mesh(np.array(jax.devices()[:n_dev]), ("worlds",))
        log(f"data parallel over {n_dev} devices ({args.num_envs // n_dev} worlds each)")
    env, observer, fns, demos, aux, _, _ = build(config, run_dir, log, mesh, progress=True, fresh=not resume,
                                                 record_encoder=primary)
    if config["algo"] == "dapg":
        log(f"NPG KL step {fns.npg_delta:g} (train.npg_delta; rl.train.npg_step_size)")
    bc_epochs = 0 if resume or forked or demos is None else args.bc_epochs  # a resume restores the BC'd policy
    runners, bc_loss = init_runners(fns, observer, env, demos, aux, args.seed_list, bc_epochs, args.bc_lr, log,
                                    progress=True, weight_decay=args.bc_weight_decay, vis_noise=args.bc_vis_noise)
    start = 0
    if resume:
        start, runners = ck.restore_state(run_dir, runners)
        log(f"resumed from iteration {start}")
    elif forked:
        start, runners = ck.restore_state(args.init_run, runners, args.init_iteration)
        config["init_from"] = dict(run=str(args.init_run), iteration=start)
        log(f"started from {args.init_run} at its iteration {start} (policy, value, normaliser, optimiser)")
    # iteration 0: the clone, closed loop; a call stopped during that check left checkpoint 0 and row 0 without it
    row0 = next((r for r in ck.read_metrics(run_dir) if r["iteration"] == 0), {}) if resume else {}
    check_clone = (not forked and not args.no_bc_check and demos is not None and demos.starts is not None
                   and start == 0 and "bc/success_demo_starts" not in row0)
    row0 = {"iteration": 0, **row0, **bc_loss}
    if primary:
        ck.write_config(run_dir, config)
        if resume:
            ck.truncate_metrics(run_dir, start)
        else:  # the metrics of an earlier start that made no checkpoint
            (run_dir / "metrics.jsonl").unlink(missing_ok=True)
            if bc_loss:
                ck.append_metrics(run_dir, [row0])
    if bc_epochs:  # checkpoint 0: the clone (a resume starts from it, eval.py --iteration 0 evaluates it)
        ck.save_state(run_dir, 0, runners)
    steps_per_iter = args.num_envs * env.horizon * len(args.seed_list)
    return Started(env, fns, runners, aux, start,
                   ck.env_steps_at(args.init_run if forked else run_dir, start, steps_per_iter), demos,
                   row0 if check_clone else None)


def _check_clone(args, started: Started, primary: bool, log) -> None:
    """Iteration 0: the clone's closed-loop, deterministic success (bc_check), added to metrics row 0."""
    import jax

    from interrep_mjx.rl import checkpoint as ck
    row0 = {**started.unchecked_clone, **bc_check(started.fns, started.env, started.runners, started.demos,
                                                   started.aux, args.num_envs,
                                                   jax.random.PRNGKey(args.seed_list[0] + 99), progress=True)}
    log(f"BC clone, deterministic: success {100 * row0['bc/success_demo_starts']:.1f}% from the demo "
        f"starts, {100 * row0['bc/success_random']:.1f}% at random placements")
    if primary:
        ck.truncate_metrics(args.out, -1)
        ck.append_metrics(args.out, [row0])


def chunk_program(fns, chunk: int):
    """The jitted program of one chunk of ``chunk`` training iterations of every seed:
    (runners (seeds, ...), aux (encoder variables), n_active) -> (runners, metrics (seeds, chunk)). Iterations at
    index >= n_active leave the runner as it is, so the last chunk stops exactly at --iters without compiling a
    second, shorter program."""
    import jax
    import jax.numpy as jnp

    @jax.jit
    def run_chunk(runners, aux, n_active):
        def one(r):
            r = r.replace(aux=aux)
            skipped = jax.tree.map(lambda x: jnp.zeros(x.shape, x.dtype), jax.eval_shape(fns.update, r)[1])
            step = lambda s, j: jax.lax.cond(j < n_active, fns.update, lambda s_: (s_, skipped), s)
            r, m = jax.lax.scan(step, r, jnp.arange(chunk))
            return r.replace(aux=None), m
        return jax.vmap(one)(runners)
    return run_chunk


def _train_loop(args, started: Started, primary: bool, log, t_call: float) -> int:
    """The RL iterations from started.iteration to --iters in compiled chunks, a checkpoint after each;
    Ctrl-C stops (checkpointed) at the end of the chunk. Returns the iterations done."""
    import jax
    import numpy as np
    from jax.experimental.multihost_utils import process_allgather

    from interrep_mjx.rl import checkpoint as ck

    run_dir, env, fns, runners, aux = args.out, started.env, started.fns, started.runners, started.aux
    start, steps_start = started.iteration, started.env_steps
    chunk = min(args.checkpoint_every, args.iters)
    run_chunk = chunk_program(fns, chunk)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True) or log("interrupt: saving at end of chunk"))
    steps_per_iter = args.num_envs * env.horizon * len(args.seed_list)
    it, t_start = start, time.time()
    out_of_time = lambda: args.max_minutes is not None and time.time() - t_call > 60 * args.max_minutes
    while it < args.iters and not stop["flag"] and not out_of_time():
        t0 = time.time()
        n = min(chunk, args.iters - it)
        with busy(f"iteration{'s' if n > 1 else ''} {it + 1}{f'-{it + n}' if n > 1 else ''}", log):
            runners, m = run_chunk(runners, aux, n)
            m = jax.tree.map(np.asarray, process_allgather(m, tiled=True))  # (seeds, chunk), global values
        dt = time.time() - t0
        rows = []
        for j in range(n):
            row = {"iteration": it + j + 1, "env_steps": steps_start + steps_per_iter * (it + j + 1 - start)}
            for k, v in m.items():
                row[k] = float(v[:, j].mean())
                row[f"{k}_per_seed"] = v[:, j].tolist()
            rows.append(row)
        it += n
        if primary:
            ck.append_metrics(run_dir, rows)
            ck.plot_curves(run_dir)
        ck.save_state(run_dir, it, runners)
        rate = steps_per_iter * n / dt
        eta = (args.iters - it) * dt / n
        last = rows[-1]
        log(f"iter {it}/{args.iters}  {rate:,.0f} env-steps/s  return {last['episode_return']:.2f}  "
            f"success {100 * last['success_rate']:.1f}%  {progress_line(last)}  ETA {eta / 60:.1f} min")
    done = "done" if it >= args.iters else "stopped (resume with --resume)"
    log(f"{done}: {it} iterations, {(time.time() - t_start) / 60:.1f} min this call{peak_memory_note()}; see {run_dir}")
    return it


if __name__ == "__main__":
    main()
