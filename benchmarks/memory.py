"""Device memory of a training run's two programs, before running them: one chunk of training iterations
and the held-out evaluation, as XLA's buffer analysis of the compiled programs gives it (temporaries,
arguments, outputs), for each feature. What a run needs of a GPU, to share one among several
(``table1 --parallel``); on a CPU the analysis is of the CPU program (the same computation, other fusions).

  python benchmarks/memory.py --features interrep,mvp_glo_loc --eval_objects embedded --episodes 10 -- \\
      --hand adroit --objects .grab --object-names <the training names> --num_envs 80 --seeds 0,1,2 \\
      --image_size 224 --demos DEMOS.npz --checkpoint_every 5

Everything after ``--`` is train.py's flags (the run measured); --features replaces its --feature. The demo
arrays of the training program grow with the demos: their size is reported per demo.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import _common
import jax

from interrep_mjx.assets import parse_names


def parse_args(argv=None) -> tuple[argparse.Namespace, list[str]]:
    argv = list(sys.argv[1:] if argv is None else argv)
    split = argv.index("--") if "--" in argv else len(argv)
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--features", default="interrep", help="comma list of features")
    p.add_argument("--eval_objects", default="embedded", help="the held-out objects: a mesh folder or 'embedded'")
    p.add_argument("--eval_names", default=None, help="comma list of those objects (default: all)")
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes per object and seed")
    p.add_argument("--out", default=None, help="results folder (default benchmarks/results)")
    return p.parse_args(argv[:split]), argv[split + 1:]


def analysis(compiled) -> dict:
    """XLA's memory analysis of a compiled program, in GiB."""
    m = compiled.memory_analysis()
    gib = lambda b: round(b / 2**30, 4)
    return dict(temp_gib=gib(m.temp_size_in_bytes), argument_gib=gib(m.argument_size_in_bytes),
                output_gib=gib(m.output_size_in_bytes))


def measure(train_flags: list[str], feature: str, eval_objects: str, eval_names: str | None,
            episodes: int) -> dict:
    """The training chunk's and the evaluation's memory for one feature (train.py's flags, --feature set)."""
    from interrep_mjx.cli import evaluate, train
    from interrep_mjx.demos.dataset import load_demos
    from interrep_mjx.runs import build, init_runners, object_overrides

    args = train.parse_args(train_flags + ["--feature", feature])
    config = train.run_config(args)
    with tempfile.TemporaryDirectory() as run:
        t0 = time.time()
        env, observer, fns, demos, aux, _, _ = build(config, Path(run), print, fresh=True)
        runners, _ = init_runners(fns, observer, env, demos, aux, args.seed_list, 0, 0.0, print)
        chunk = min(args.checkpoint_every, args.iters)
        trained = analysis(train.chunk_program(fns, chunk).lower(runners, aux, chunk).compile())
        demo_bytes = sum(x.nbytes for x in jax.tree.leaves(demos)) if demos is not None else 0
        n_demos = len(load_demos(config["demos"])) if demos is not None and config["demos"] else 0
        trained.update(worlds=args.num_envs * len(args.seed_list), iterations=chunk, demos=n_demos,
                       demo_gib_per_demo=round(demo_bytes / max(n_demos, 1) / 2**30, 6))
        held_out = dict(config, **object_overrides(eval_objects, eval_names), no_demos=True)
        env, observer, fns, _, aux, _, _ = build(held_out, Path(run), print, fresh=True)
        runners, _ = init_runners(fns, observer, env, None, aux, args.seed_list, 0, 0.0, print)
        ids = jax.numpy.repeat(jax.numpy.arange(env.num_objects), episodes)
        keys = jax.random.split(jax.random.PRNGKey(0), len(args.seed_list))
        evaluated = analysis(evaluate.evaluation_program(fns, ids, aux).lower(runners, keys).compile())
        evaluated.update(worlds=len(ids) * len(args.seed_list), objects=env.num_objects, episodes=episodes)
        return dict(feature=feature, vis_dim=observer.vis_dim, train_chunk=trained, evaluation=evaluated,
                    seconds=round(time.time() - t0, 1))


def main(argv=None) -> dict:
    own, train_flags = parse_args(argv)
    rows = []
    for feature in parse_names(own.features):
        rows.append(measure(train_flags, feature, own.eval_objects, own.eval_names, own.episodes))
        r = rows[-1]
        print(f"[memory] {feature}: training chunk {r['train_chunk']['temp_gib']:.2f} GiB of temporaries at "
              f"{r['train_chunk']['worlds']} worlds, evaluation {r['evaluation']['temp_gib']:.2f} GiB at "
              f"{r['evaluation']['worlds']} worlds", flush=True)
    info = _common.device_info()
    payload = dict(device=info, train_flags=train_flags, eval_objects=own.eval_objects, features=rows)
    _common.write_json(f"memory_{_common.tag(info)}.json", payload, own.out)
    return payload


if __name__ == "__main__":
    main()
