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
from interrep_mjx.demos.generate import add_demo_flags, demo_env
from interrep_mjx.demos.synthesis import synthesize_demos


def main(argv=None) -> None:
    """python -m interrep_mjx.demos.synthesize; a bad input ends in one line on stderr (``run_cli``)."""
    from interrep_mjx.cli.common import run_cli
    run_cli("synthesize", _synthesize_main, argv)


def _synthesize_main(argv: list[str]) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--candidates", type=int, default=64, help="candidates per object and round")
    p.add_argument("--rounds", type=int, default=4)
    p.add_argument("--elite", type=float, default=0.2, help="fraction of candidates the search refits to")
    p.add_argument("--eval", type=int, default=32, help="rollouts of each object's final grasp")
    add_demo_flags(p, keep=16, batch=4096)
    args = p.parse_args(argv)
    if not 0 < args.elite <= 1:
        p.error(f"--elite must be in (0, 1], got {args.elite}")
    env, noise = demo_env(p, args, dict(candidates=1, rounds=1, eval=1))
    log = lambda line: print(line, file=sys.stderr, flush=True)
    demos, report = synthesize_demos(env, args.seed, args.candidates, args.rounds, args.elite, args.keep, args.eval,
                                     args.batch, noise=noise, log=log)
    path = save_demos(args.out, demos)
    report.update(command="python -m interrep_mjx.demos.synthesize " + " ".join(argv),
                  device=str(jax.devices()[0].device_kind), hand=args.hand, demos=len(demos))
    side = Path(str(path).removesuffix(".npz") + ".synthesis.json")
    side.write_text(json.dumps(report, indent=2))
    for name, r in report["objects"].items():
        print(f"{name:24s} final grasp {100 * r['success_rate']:5.1f} %  demos {r['demos']:3d}  "
              f"score by round {' '.join(f'{s:.2f}' for s in r['score_by_round'])}")
    print(f"wrote {len(demos)} demos to {path} and the report to {side}")


if __name__ == "__main__":
    main()
