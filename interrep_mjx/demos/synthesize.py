"""Demos by batched grasp synthesis (demos/synthesis.py): a cross-entropy search over the scripted
grasp per object, every candidate of every object in one batch. Writes the demos (.npz) and, beside
them, OUT.synthesis.json: per object the final grasp's success rate, the candidates tried, the
score per round, and the command, device and wall time.

  python -m interrep_mjx.demos.synthesize --out demos.npz [--objects DIR] [--candidates 64 --rounds 4]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax

from interrep_mjx.demos.dataset import save_demos
from interrep_mjx.demos.synthesis import synthesize_demos


def parse_noise(p: argparse.ArgumentParser, value: str | None) -> tuple[float, float] | None:
    """--noise ARM,HAND -> (arm, hand) stds >= 0; None when not given; a parser error otherwise."""
    if not value:
        return None
    try:
        noise = tuple(float(v) for v in value.split(","))
    except ValueError:
        noise = ()
    if len(noise) != 2 or min(noise) < 0:
        p.error(f"--noise must be two numbers >= 0, ARM,HAND; got {value!r}")
    return noise


def main(argv=None) -> None:
    from interrep_mjx.assets import ObjectError, load_objects, parse_names
    from interrep_mjx.envs import HANDS, make_env

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="output .npz")
    p.add_argument("--hand", default="adroit", choices=sorted(HANDS))
    p.add_argument("--objects", default=None, help="folder of OBJ/STL meshes (default: embedded set)")
    p.add_argument("--object-names", default=None, help="comma list: only these objects of --objects")
    p.add_argument("--candidates", type=int, default=64, help="candidates per object and round")
    p.add_argument("--rounds", type=int, default=4)
    p.add_argument("--elite", type=float, default=0.2, help="fraction of candidates the search refits to")
    p.add_argument("--eval", type=int, default=32, help="rollouts of each object's final grasp")
    p.add_argument("--keep", type=int, default=16, help="demos kept per object")
    p.add_argument("--batch", type=int, default=4096, help="worlds per rollout call")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", default=None, help="ARM,HAND: DART action noise std of the rollouts (default none)")
    args = p.parse_args(argv)
    noise = parse_noise(p, args.noise)
    for flag in ("candidates", "rounds", "eval", "keep", "batch"):
        if getattr(args, flag) < 1:
            p.error(f"--{flag} must be >= 1")
    if not 0 < args.elite <= 1:
        p.error("--elite must be in (0, 1]")
    try:
        objects = load_objects(args.objects, parse_names(args.object_names))
    except ObjectError as e:
        p.error(str(e))
    env = make_env(f"{args.hand}_grasp", objects)
    log = lambda line: print(line, file=sys.stderr, flush=True)
    demos, report = synthesize_demos(env, args.seed, args.candidates, args.rounds, args.elite, args.keep, args.eval,
                                     args.batch, noise=noise, log=log)
    path = save_demos(args.out, demos)
    report.update(command="python -m interrep_mjx.demos.synthesize " + " ".join(sys.argv[1:] if argv is None else argv),
                  device=str(jax.devices()[0].device_kind), hand=args.hand, demos=len(demos))
    side = Path(str(path).removesuffix(".npz") + ".synthesis.json")
    side.write_text(json.dumps(report, indent=2))
    for name, r in report["objects"].items():
        print(f"{name:24s} final grasp {100 * r['success_rate']:5.1f} %  demos {r['demos']:3d}  "
              f"score by round {' '.join(f'{s:.2f}' for s in r['score_by_round'])}")
    print(f"wrote {len(demos)} demos to {path} and the report to {side}")


if __name__ == "__main__":
    main()
