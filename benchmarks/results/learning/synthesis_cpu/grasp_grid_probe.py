"""The scripted grasp on the embedded objects that the synthesis could not hold (tall or large), over a
grid of palm height (offset_z) and depth (offset_y), flexion and the lift-goal feedforward (lift), all
under the synthesis's DART noise (0.01 arm, 0.05 hand), one world per grid point, 320 steps.

  python grasp_grid_probe.py cylinder_large,bottle     # one CPU core: ~4 min compile + ~8 s per world

lift_grid_cpu.txt: its output on this project's 2-core CPU machine (one core), jax 0.10.2, 2026-12-17.
"lift max": the object's highest lift above its start, "end": at step 320; 2.5-2.9 cm at the end is
the object lying on its side (the body origin is the lowest point of the upright object).
"""
import itertools
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.platform import pin_cpu_if_needed

pin_cpu_if_needed()
from interrep_mjx.assets import load_objects  # noqa: E402
from interrep_mjx.demos.scripted import GraspParams, jit_rollout  # noqa: E402
from interrep_mjx.envs import make_env  # noqa: E402

names = sys.argv[1].split(",")
env = make_env("adroit_grasp", load_objects(None, names))
grid = list(itertools.product([-0.02, 0.0], [-0.035, 0.005], [1.5, 1.8], [0.0, 0.025, 0.05]))  # dz, dy, flex, lift
x = np.tile(np.array(grid, np.float32), (len(names), 1))
ids = np.repeat(np.arange(len(names)), len(grid)).astype(np.int32)
n = len(x)
params = GraspParams(offset=jnp.stack([jnp.zeros(n), x[:, 1], x[:, 0]], 1), yaw=jnp.zeros(n), align=jnp.zeros(n),
                     flex=jnp.asarray(x[:, 2]), lift=jnp.asarray(x[:, 3]))
t0 = time.time()
final, traj = jit_rollout(env, 320, (0.01, 0.05))(jax.random.PRNGKey(0), jnp.asarray(ids), params)
lift, success = np.asarray(traj["lift"]), np.asarray(final.metrics["success"]) > 0
print(f"{time.time() - t0:.0f} s")
for i, name in enumerate(names):
    print(name, "extent", np.asarray(env.bank.extent)[i].round(3))
    for j, (dz, dy, flex, lf) in enumerate(grid):
        k = i * len(grid) + j
        print(f"  dz {dz:+.3f} dy {dy:+.3f} flex {flex:.1f} lift {lf:.3f}: lift max {100 * lift[:, k].max():5.1f} cm "
              f"at {lift[:, k].argmax():3d}, end {100 * lift[-1, k]:5.1f} cm, success {success[k]}")
