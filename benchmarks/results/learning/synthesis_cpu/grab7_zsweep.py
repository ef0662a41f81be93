"""Scripted grasp on hard GRAB objects, no noise: palm offset_z x offset_y sweep (yaw 0, aligned, flex 1.5,
lift 1 cm). Prints each rollout's highest and last lift and success.

  python grab7_zsweep.py NAMES Z_VALUES Y_VALUES [KEY=VALUE,...]   (comma lists; one world per grid point, one
  batch; the optional last argument overrides env config entries, e.g. max_geom_pairs=-1)"""
import os, sys, time
import numpy as np, jax, jax.numpy as jnp
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from interrep_mjx.demos.scripted import GraspParams, jit_rollout, rollouts_in_batches
names = sys.argv[1].split(",")
zs = [float(v) for v in sys.argv[2].split(",")]
ys = [float(v) for v in sys.argv[3].split(",")]
overrides = dict(kv.split("=") for kv in sys.argv[4].split(",")) if len(sys.argv) > 4 else {}
env = make_env("adroit_grasp", load_objects(".grab", names), {k: int(v) for k, v in overrides.items()})
ext = np.asarray(env.bank.extent)
names = list(env.bank.names)  # object ids index the bank's order
grid = [(i, z, y) for i in range(len(names)) for z in zs for y in ys]
ids = np.array([g[0] for g in grid], np.int32)
n = len(grid)
x = np.zeros((n, 3), np.float32); x[:, 1] = [g[2] for g in grid]; x[:, 2] = [g[1] for g in grid]
p = GraspParams(offset=jnp.asarray(x), yaw=jnp.zeros(n), align=jnp.ones(n), flex=jnp.full(n, 1.5), lift=jnp.full(n, 0.01))
t = time.time()
out = rollouts_in_batches(jit_rollout(env), jax.random.PRNGKey(0), ids, p, n, keys=("qpos",))
print("wall", time.time() - t)
for k, (i, z, y) in enumerate(grid):
    print(f"{names[i]:13s} h={ext[i,2]*100:4.1f} z={z:+.3f} y={y:+.3f} lift_max={out['lift_max'][k]*100:5.1f}cm end={out['lift_end'][k]*100:5.1f} succ={out['success'][k]}")
