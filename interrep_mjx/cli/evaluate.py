"""Evaluate a trained run: per-object success table (paper Table I style), JSON + Markdown.

  python eval.py runs/grasp_interrep_dapg --episodes 10
  python eval.py runs/grasp_interrep_dapg --objects ../shared/objects/grab --episodes 10 --gif out.gif

Every object is tried ``--episodes`` times per seed with the deterministic policy (the
mean action); success = the task's criterion (Adroit grasp: the object within 3 cm of its
target for >= 50 steps). The table gives the mean and a 95 % interval: over seeds with several seeds,
binomial over the episodes (normal approximation) with one.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from interrep_mjx.cli.common import add_debug_flag, add_object_flags, check_object_flags, run_cli
from interrep_mjx.platform import enable_compilation_cache, peak_memory_note


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="run directory written by train.py")
    add_object_flags(p)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=100)
    p.add_argument("--iteration", type=int, default=None,
                   help="evaluate this checkpoint (0: the BC clone, kept by every run that cloned demos; "
                        "default: the latest)")
    p.add_argument("--extra_iterations", default="", metavar="N[,M...]",
                   help="also evaluate these checkpoints (e.g. 0: the clone) on the same placements with the same "
                        "compiled rollout; each writes eval_<name>_iter<N>.json; the result's 'extra' lists them")
    p.add_argument("--gif", default=None, help="also write a GIF of one rollout per object")
    p.add_argument("--name", default=None, help="name of the evaluation (default: the objects folder)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    if not (Path(args.run) / "config.json").is_file():
        p.error(f"{args.run}: not a run directory (no config.json)")
    check_object_flags(p, args)
    if args.episodes < 1:
        p.error("--episodes must be >= 1")
    try:
        args.extra = [int(i) for i in args.extra_iterations.split(",") if i.strip()]
    except ValueError:
        p.error(f"--extra_iterations: a comma list of checkpoint numbers, not {args.extra_iterations!r}")
    if args.gif and not Path(args.gif).resolve().parent.is_dir():
        p.error(f"--gif: no such folder: {Path(args.gif).parent}")
    return args


def interval95(rates, episodes: int) -> tuple[float, float]:
    """(mean, half-width of its 95 % interval) of success rates in %, one per seed.

    Several seeds: the t-interval over seeds. One seed: the binomial interval over its ``episodes``
    trials (normal approximation), so a single run still says how far its rate can be trusted.
    """
    import numpy as np
    from scipy import stats
    v = np.asarray(rates, float)
    if len(v) < 2:
        p = float(v.mean()) / 100
        return 100 * p, float(100 * 1.959964 * np.sqrt(p * (1 - p) / episodes))
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))


def main(argv=None) -> dict:
    """eval.py; returns the result table. A bad input ends in one line on stderr (``run_cli``)."""
    return run_cli("eval.py", _evaluate, argv)


def _evaluate(argv: list[str]) -> dict:
    args = parse_args(argv)
    enable_compilation_cache()
    import jax
    import jax.numpy as jnp
    import numpy as np

    from interrep_mjx.rl import checkpoint as ck
    from interrep_mjx.runs import load_run, object_overrides, uses_objects

    run = Path(args.run)
    saved = ck.read_config(run)
    if args.objects and not uses_objects(saved["task"], saved["hand"]):
        raise SystemExit(f"--objects: the {saved['task']} task of {run} brings its own object")
    steps = ck.saved_steps(run)
    if not steps:
        raise SystemExit(f"{run}: no checkpoint yet (it is saved at the end of the run's first chunk)")
    for it in ([] if args.iteration is None else [args.iteration]) + args.extra:
        if it not in steps:
            flag = "--iteration" if it == args.iteration else "--extra_iterations"
            raise SystemExit(f"{flag} {it}: {run} holds checkpoints {steps}")
    overrides = object_overrides(args.objects, args.object_names)
    loaded = load_run(run, overrides, log=lambda m: print(f"[eval] {m}"), iteration=args.iteration)
    config, env, observer, fns = loaded["config"], loaded["env"], loaded["observer"], loaded["fns"]
    runners, aux = loaded["runners"], loaded["aux"]
    names = list(env.bank.names) if hasattr(env, "bank") else ["point"]
    ids = jnp.repeat(jnp.arange(len(names)), args.episodes)
    evaluate = evaluation_program(fns, ids, aux)
    keys = jax.random.split(jax.random.PRNGKey(args.seed), len(config["seeds"]))
    name = args.name or (Path(args.objects).name if args.objects else "train_objects")
    result = write_result(run, name + ("" if args.iteration is None else f"_iter{args.iteration}"), config,
                          loaded["iteration"], names, args.episodes, np.asarray(evaluate(runners, keys)[0]))
    extra = []
    for it in args.extra:  # the same placements (keys) through the same compiled rollout
        _, other = ck.restore_state(run, runners, it)
        extra.append(write_result(run, f"{name}_iter{it}", config, it, names, args.episodes,
                                  np.asarray(evaluate(other, keys)[0])))
    result["extra"] = extra
    if args.gif:
        write_gif(env, fns, runners, aux, names, Path(args.gif), observer)
    return result


def evaluation_program(fns, ids, aux):
    """The jitted deterministic evaluation of every seed: (runners (seeds, ...), keys (seeds, 2)) -> (success,
    return), each (seeds, episodes); ids (episodes,): the object of each episode."""
    import jax
    return jax.jit(jax.vmap(lambda r, k: fns.evaluate(r.params, r.norm, k, ids, aux)))


def write_result(run: Path, name: str, config: dict, step: int, names: list[str], episodes: int,
                 success) -> dict:
    """The result of one checkpoint's evaluation (success: (seeds, objects * episodes) of 0/1), written to
    <run>/eval_<name>.json and .md and printed."""
    per_obj = success.reshape(len(config["seeds"]), len(names), episodes).mean(-1)  # (seeds, O)
    rows = []
    for i, n in enumerate(names):
        m, h = interval95(100 * per_obj[:, i], episodes)
        rows.append(dict(object=n, success=m, ci95=h))
    mean, half = interval95(100 * per_obj.mean(1), episodes * len(names))
    result = dict(run=str(run), iteration=step, feature=config["feature"], algo=config["algo"],
                  seeds=config["seeds"], episodes=episodes, objects=rows, mean=mean, ci95=half)
    (run / f"eval_{name}.json").write_text(json.dumps(result, indent=2))
    md = ["| object | success (%) |", "|---|---|"]
    md += [f"| {r['object']} | {r['success']:.1f} ± {r['ci95']:.1f} |" for r in rows]
    md += [f"| **mean** | **{mean:.1f} ± {half:.1f}** |"]
    (run / f"eval_{name}.md").write_text(
        f"{config['feature']} / {config['algo']}, iteration {step}, seeds {config['seeds']}, "
        f"{episodes} episodes per object and seed\n\n" + "\n".join(md) + "\n")
    print("\n".join(md))
    print(f"wrote {run / f'eval_{name}.json'} and .md{peak_memory_note()}")
    return result


def write_gif(env, fns, runners, aux, names, path: Path, observer, size: int = 160):
    """One deterministic rollout per object (first seed), every 4th env step."""
    import jax
    import jax.numpy as jnp
    import numpy as np
    from PIL import Image

    from interrep_mjx.render import Renderer
    from interrep_mjx.rl.networks import action_dist

    r0 = jax.tree.map(lambda x: x[0], runners)
    ren = Renderer.for_env(env, size, size)
    render = jax.jit(jax.vmap(ren.render_data))
    step = jax.jit(jax.vmap(env.step))
    vis_fn = jax.jit(lambda s, k: observer.vis(s, k, aux))
    act = jax.jit(lambda pro, vis: action_dist(fns.nets, r0.params, r0.norm, pro, vis)[0])
    ids = jnp.arange(len(names))
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), len(names)), ids)
    frames, vis = [], vis_fn(state, jax.random.PRNGKey(1))
    for t in range(env.horizon):
        if t % observer.render_every == 0:
            vis = vis_fn(state, jax.random.PRNGKey(t))
        state = step(state, act(state.obs["f_pro"], vis))
        if t % 4 == 0:
            rgb = np.asarray(render(state.data, ids)[0])
            frames.append(Image.fromarray((np.concatenate(list(rgb), 1) * 255).astype(np.uint8)))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=80, loop=0)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
