"""Scripted grasps with the hand pitched fingers-down (ARRx, joint 3, held; IK on the three slides) on the
GRAB objects without a demo, no noise: pitch x palm offset_y x offset_z grid (yaw 0, aligned, flex 1.5,
lift 2.5 cm). One world each. ARRx > 0 tips the fingers down (at +0.6 the fingertips sit 13 cm lower,
relative to the palm site, than at 0: C MuJoCo kinematics of scenes/adroit/adroit_grasp.xml).
  python grab7_pitch.py PART NPARTS   (CPU, one core per process)"""
import sys
import numpy as np, jax, jax.numpy as jnp
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from script_variants import HARD7, grasp_batch, held_joint, lifts

part, nparts = (int(a) for a in sys.argv[1:3])
env = make_env("adroit_grasp", load_objects(".grab", HARD7), {})
bank = list(env.bank.names)
pitches, ys, zs = [0.25, 0.5, 0.75], [-0.04, -0.02], [0.0, 0.03]
grid = [(o, p, y, z) for o in bank for p in pitches for y in ys for z in zs][part::nparts]
n = len(grid)
ids, par = grasp_batch(bank, [(o, y, z) for o, _, y, z in grid], lift=0.025)
pitch = jnp.asarray([g[1] for g in grid], jnp.float32)
script = held_joint(3, "pitch", free=[0, 1, 2])(env)  # ARRx held, IK on the three slides

lift, succ, wall = lifts(env, script, ids, par, dict(pitch=pitch))  # pitch per world, in the state's info
print(f"wall {wall:.0f} s, {n} rollouts")
for j, (o, p, y, z) in enumerate(grid):
    print(f"{o:13s} pitch={p:+.2f} y={y:+.3f} z={z:+.3f} lift_max={100 * lift[:, j].max():5.1f} cm "
          f"end={100 * lift[-1, j]:5.1f} cm success={succ[j] > 0}")
