"""The scripted grasp over a grid of its parameters: held-grasp rate, success and lift per grid point.

Rolls out the scripted approach - close - lift (320 env steps) for each object at every combination
of palm offset (dy, dz) from the object centre, flexion and lift-goal feedforward, ``--reps`` worlds
each, optionally under DART noise on the actions. Per grid point and object it reports the worlds
that keep the object above 8 cm for the 200 steps after the lift ("held"), the env's success, and the
object's mean highest and last lift above its start.

  python benchmarks/grasp_params.py [--reps 8]     # how default_params was chosen; CPU: ~4 min
  python benchmarks/grasp_params.py --objects cylinder_large,bottle --slots 4 --reps 1 --noise 0.01,0.05 \\
      --offsets=-0.035:-0.02,-0.035:0,0.005:-0.02,0.005:0 --flex 1.5,1.8 --lift 0,0.025,0.05 --name grasp_grid
      # the objects the synthesis could not hold, under its DART noise; CPU: ~4 min + ~8 s per world

An end lift of 2.5-2.9 cm for the bottle is the object lying on its side (the body origin is the lowest
point of the upright object).
"""

from __future__ import annotations

import argparse
import itertools

import _common
import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.assets import default_objects
from interrep_mjx.demos.scripted import GraspParams, held_after_lift, jit_rollout
from interrep_mjx.envs import make_env

STEPS = 320


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def offsets(text: str) -> list[tuple[float, float]]:
    """'dy:dz,dy:dz,...' [m] -> [(dy, dz), ...]."""
    pairs = [tuple(float(v) for v in p.split(":")) for p in text.split(",")]
    if any(len(p) != 2 for p in pairs):
        raise argparse.ArgumentTypeError(f"--offsets takes dy:dz pairs, got {text!r}")
    return pairs


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--objects", default="sphere_medium,box_small", help="embedded object names")
    p.add_argument("--slots", type=int, default=2, help="hull slots of the env (the objects' max hulls)")
    p.add_argument("--offsets", type=offsets, default=offsets("-0.01:-0.01,-0.01:-0.015,-0.02:-0.01"),
                   help="palm offsets dy:dz [m] from the object centre")
    p.add_argument("--flex", type=floats, default=[1.6], help="finger flexion targets")
    p.add_argument("--lift", type=floats, default=[0.0], help="lift-goal feedforward heights [m]")
    p.add_argument("--noise", type=floats, default=None, help="DART noise std: arm,hand (default: none)")
    p.add_argument("--reps", type=int, default=8, help="worlds per grid point and object")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--name", default="grasp_params", help="result file name stem")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    names = args.objects.split(",")
    env = make_env("adroit_grasp", default_objects(names=names), dict(num_slots=args.slots))
    grid = list(itertools.product(args.offsets, args.flex, args.lift))
    rows = [(g, obj) for g in grid for obj in range(len(names)) for _ in range(args.reps)]
    n = len(rows)
    params = GraspParams(offset=jnp.array([[0.0, dy, dz] for ((dy, dz), _, _), _ in rows]), yaw=jnp.zeros(n),
                         align=jnp.zeros(n), flex=jnp.array([f for (_, f, _), _ in rows]),
                         lift=jnp.array([lf for (_, _, lf), _ in rows]))
    ids = jnp.array([obj for _, obj in rows], jnp.int32)
    noise = tuple(args.noise) if args.noise else None
    final, traj = jit_rollout(env, STEPS, noise)(jax.random.PRNGKey(args.seed), ids, params)
    shape = (len(grid), len(names), args.reps)
    held = held_after_lift(env, traj).reshape(shape)
    success = (np.asarray(final.metrics["success"]) > 0).reshape(shape)
    lift = np.asarray(traj["lift"])
    lift_max, lift_end = lift.max(0).reshape(shape), lift[-1].reshape(shape)
    results = [dict(dy=dy, dz=dz, flex=flex, lift=lf, object=name, worlds=args.reps, held=int(held[g, o].sum()),
                    success=int(success[g, o].sum()), lift_max_cm=round(100 * float(lift_max[g, o].mean()), 2),
                    lift_end_cm=round(100 * float(lift_end[g, o].mean()), 2))
               for g, ((dy, dz), flex, lf) in enumerate(grid) for o, name in enumerate(names)]
    for r in results:
        print(r)
    res = dict(device=info, command=vars(args) | dict(noise=noise), steps=STEPS, results=results)
    _common.write_json(f"{args.name}_{_common.tag(info)}.json", res, args.out)


if __name__ == "__main__":
    main()
