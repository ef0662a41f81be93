"""Scripted grasps with the hand rolled about the forearm (ARRz, joint 5) on the GRAB objects without a demo,
no noise: roll x palm offset_z grid (yaw 0, aligned, offset_y -2 cm, flex 1.5, lift 2.5 cm). One world each.
  python grab7_roll.py   (CPU: ~11 min beside the test suite, mostly the compile)"""
import time
import numpy as np, jax, jax.numpy as jnp
import interrep_mjx.demos.scripted as scripted
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from interrep_mjx.demos.kinematics import solve_site_ik
from interrep_mjx.demos.scripted import GraspParams, rollouts_in_batches

ROLL_JOINT = 5

class Rolled(scripted.ScriptedGrasp):
    """IK with the roll joint held at the world's roll (state.info["roll"])."""
    def _ik(self, state, target, yaw, q_arm):
        model = self.env.bank.model(state.info["object_id"])
        roll = state.info["roll"]
        qpos = state.data.qpos.at[: self._n_arm].set(q_arm).at[self._yaw_joint].set(yaw).at[ROLL_JOINT].set(roll)
        free = self._ik_joints
        q, _ = solve_site_ik(model, state.data, self._palm_site, target, qpos, free, self._lo[free], self._hi[free])
        return q[: self._n_arm]

names = ["cubemedium", "flashlight", "headphones", "piggybank", "pyramidlarge", "spherelarge", "waterbottle"]
env = make_env("adroit_grasp", load_objects(".grab", names), {})
bank = list(env.bank.names)
rolls, zs = [-0.7, -0.35, 0.35, 0.7], [0.01, 0.03]
grid = [(o, r, z) for o in bank for r in rolls for z in zs]
n = len(grid)
ids = jnp.array([bank.index(g[0]) for g in grid], jnp.int32)
off = np.zeros((n, 3), np.float32); off[:, 1] = -0.02; off[:, 2] = [g[2] for g in grid]
p = GraspParams(offset=jnp.asarray(off), yaw=jnp.zeros(n), align=jnp.ones(n), flex=jnp.full(n, 1.5),
                lift=jnp.full(n, 0.025))
roll = jnp.asarray([g[1] for g in grid], jnp.float32)
script = Rolled(env)

def run(k, i, par):
    # the roll goes in through the reset state's info, set per world after reset
    b = i.shape[0]
    k_reset, k_noise = jax.random.split(k)
    state = jax.vmap(env.reset)(jax.random.split(k_reset, b), i)
    state = state.replace(info=dict(state.info, roll=roll))
    plan = jax.vmap(script.plan)(state, par)
    toward = jax.vmap(env.action_toward)
    def body(carry, _):
        st, sc = carry
        sc, target = jax.vmap(script.act)(sc, st, par)
        nxt = jax.vmap(env.step)(st, toward(st.data.ctrl, target))
        nxt = nxt.replace(info=dict(nxt.info, roll=roll))
        return (nxt, sc), dict(lift=nxt.metrics["lift_height"], success=nxt.metrics["success"])
    (final, _), traj = jax.lax.scan(body, (state, plan), None, length=env.horizon)
    return final, traj

t = time.time()
final, traj = jax.jit(run)(jax.random.PRNGKey(0), ids, p)
lift = np.asarray(traj["lift"]); succ = np.asarray(final.metrics["success"])
print(f"wall {time.time() - t:.0f} s")
for j, (o, r, z) in enumerate(grid):
    print(f"{o:13s} roll={r:+.2f} z={z:+.3f} lift_max={100 * lift[:, j].max():5.1f} cm end={100 * lift[-1, j]:5.1f} cm success={succ[j] > 0}")
