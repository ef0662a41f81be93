"""Per-step trace of scripted grasps (no noise) on three GRAB objects without a demo: the object's lift, the arm
slides ARTz (forward, along the forearm) and ARTy (up), the pitch ARRx and the mean finger flexion; every 10 steps.
  python grab3_lift_trace.py   (CPU: ~5 min, mostly the compile)"""
import sys, numpy as np, jax, jax.numpy as jnp
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from interrep_mjx.demos.scripted import GraspParams, ScriptedGrasp, rollout
names = ["cubemedium", "piggybank", "flashlight"]
env = make_env("adroit_grasp", load_objects(".grab", names), {})
bank = list(env.bank.names)
cases = [("cubemedium", 0.01, 0.01), ("cubemedium", 0.01, 0.05), ("piggybank", 0.03, 0.01), ("piggybank", 0.03, 0.05),
         ("flashlight", 0.03, 0.01), ("flashlight", 0.03, 0.05)]
ids = jnp.array([bank.index(c[0]) for c in cases], jnp.int32)
n = len(cases)
off = np.zeros((n, 3), np.float32); off[:, 1] = -0.02; off[:, 2] = [c[1] for c in cases]
p = GraspParams(offset=jnp.asarray(off), yaw=jnp.zeros(n), align=jnp.ones(n), flex=jnp.full(n, 1.5),
                lift=jnp.asarray([c[2] for c in cases], jnp.float32))
script = ScriptedGrasp(env)
def run(k):
    final, traj = rollout(env, script, k, ids, p)
    return traj
traj = jax.jit(run)(jax.random.PRNGKey(0))
st = np.asarray(traj["state"]); q = np.asarray(traj["qpos"]); lift = np.asarray(traj["lift"])
pro = env.pro_size
for j, c in enumerate(cases):
    print(c)
    for t in range(0, 200, 10):
        print(f"  t={t:3d} obj_z={st[t, j, pro + 2]:.3f} lift={lift[t, j]:.3f} ARTz={q[t, j, 2]:+.3f} ARTy={q[t, j, 1]:+.3f} ARRx={q[t, j, 3]:+.3f} fingers(mean)={q[t, j, 6:30].mean():+.2f}")
