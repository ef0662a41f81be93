"""Scripted grasps with the hand rolled about the forearm (ARRz, joint 5) on the GRAB objects without a demo,
no noise: roll x palm offset_z grid (yaw 0, aligned, offset_y -2 cm, flex 1.5, lift 2.5 cm). One world each.
  python grab7_roll.py   (CPU: ~11 min beside the test suite, mostly the compile)"""
import numpy as np, jax, jax.numpy as jnp
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from script_variants import HARD7, grasp_batch, held_joint, lifts

env = make_env("adroit_grasp", load_objects(".grab", HARD7), {})
bank = list(env.bank.names)
rolls, zs = [-0.7, -0.35, 0.35, 0.7], [0.01, 0.03]
grid = [(o, r, z) for o in bank for r in rolls for z in zs]
ids, p = grasp_batch(bank, [(o, -0.02, z) for o, _, z in grid], lift=0.025)
roll = jnp.asarray([g[1] for g in grid], jnp.float32)
script = held_joint(5, "roll")(env)  # ARRz, the roll about the forearm

lift, succ, wall = lifts(env, script, ids, p, dict(roll=roll))  # roll per world, in the state's info
print(f"wall {wall:.0f} s")
for j, (o, r, z) in enumerate(grid):
    print(f"{o:13s} roll={r:+.2f} z={z:+.3f} lift_max={100 * lift[:, j].max():5.1f} cm end={100 * lift[-1, j]:5.1f} cm success={succ[j] > 0}")
