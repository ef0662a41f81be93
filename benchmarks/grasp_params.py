"""Held-grasp rate of the scripted grasp vs its palm offset (how ``default_params`` was chosen).

Rolls out the scripted approach - close - lift for sphere_medium and box_small (the test
objects, 2 hull slots) with palm offsets (dy, dz) from the object centre, flexion 1.6, and counts
the worlds that keep the object above 8 cm for the 200 steps after the lift.

  python benchmarks/grasp_params.py [--reps 8]     # CPU: ~4 min
"""

from __future__ import annotations

import argparse

import _common
import jax
import jax.numpy as jnp

from interrep_mjx.assets import default_objects
from interrep_mjx.demos.scripted import GraspParams, held_after_lift, jit_rollout
from interrep_mjx.envs import make_env

OFFSETS = ((-0.01, -0.01), (-0.01, -0.015), (-0.02, -0.01))  # (dy, dz) [m]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int, default=8, help="worlds per offset and object")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    env = make_env("adroit_grasp", default_objects(names=("sphere_medium", "box_small")), dict(num_slots=2))
    rows = [(o, obj) for o in OFFSETS for obj in (0, 1) for _ in range(args.reps)]
    n = len(rows)
    params = GraspParams(offset=jnp.array([[0.0, dy, dz] for (dy, dz), _ in rows]), yaw=jnp.zeros(n),
                         align=jnp.zeros(n), flex=jnp.full(n, 1.6), lift=jnp.zeros(n))
    ids = jnp.array([obj for _, obj in rows], jnp.int32)
    _, traj = jit_rollout(env, 320)(jax.random.PRNGKey(args.seed), ids, params)
    held = held_after_lift(env, traj).reshape(len(OFFSETS), 2, args.reps)
    res = dict(device=info, reps=args.reps, seed=args.seed, flex=1.6, results=[
        dict(dy=dy, dz=dz, held_sphere=int(h[0].sum()), held_box=int(h[1].sum()), worlds=2 * args.reps)
        for (dy, dz), h in zip(OFFSETS, held)])
    for r in res["results"]:
        print(r)
    _common.write_json(f"grasp_params_{_common.tag(info)}.json", res, args.out)


if __name__ == "__main__":
    main()
