"""Scripted grasps with the hand pitched fingers-down (ARRx, joint 3, held; IK on the three slides) on the
GRAB objects without a demo, no noise: pitch x palm offset_y x offset_z grid (yaw 0, aligned, flex 1.5,
lift 2.5 cm). One world each. ARRx > 0 tips the fingers down (at +0.6 the fingertips sit 13 cm lower,
relative to the palm site, than at 0: C MuJoCo kinematics of scenes/adroit/adroit_grasp.xml).
  python grab7_pitch.py PART NPARTS   (CPU, one core per process)"""
import sys, time
import numpy as np, jax, jax.numpy as jnp
import interrep_mjx.demos.scripted as scripted
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from interrep_mjx.demos.kinematics import solve_site_ik
from interrep_mjx.demos.scripted import GraspParams

PITCH_JOINT, SLIDES = 3, np.array([0, 1, 2])
part, nparts = (int(a) for a in sys.argv[1:3])

class Pitched(scripted.ScriptedGrasp):
    """IK on the slides with the pitch joint held at the world's pitch (state.info["pitch"])."""
    def _ik(self, state, target, yaw, q_arm):
        model = self.env.bank.model(state.info["object_id"])
        qpos = state.data.qpos.at[: self._n_arm].set(q_arm).at[self._yaw_joint].set(yaw)
        qpos = qpos.at[PITCH_JOINT].set(state.info["pitch"])
        q, _ = solve_site_ik(model, state.data, self._palm_site, target, qpos, SLIDES,
                             self._lo[SLIDES], self._hi[SLIDES])
        return q[: self._n_arm]

names = ["cubemedium", "flashlight", "headphones", "piggybank", "pyramidlarge", "spherelarge", "waterbottle"]
env = make_env("adroit_grasp", load_objects(".grab", names), {})
bank = list(env.bank.names)
pitches, ys, zs = [0.25, 0.5, 0.75], [-0.04, -0.02], [0.0, 0.03]
grid = [(o, p, y, z) for o in bank for p in pitches for y in ys for z in zs][part::nparts]
n = len(grid)
ids = jnp.array([bank.index(g[0]) for g in grid], jnp.int32)
off = np.zeros((n, 3), np.float32); off[:, 1] = [g[2] for g in grid]; off[:, 2] = [g[3] for g in grid]
par = GraspParams(offset=jnp.asarray(off), yaw=jnp.zeros(n), align=jnp.ones(n), flex=jnp.full(n, 1.5),
                  lift=jnp.full(n, 0.025))
pitch = jnp.asarray([g[1] for g in grid], jnp.float32)
script = Pitched(env)

def run(k, i, p):
    k_reset, _ = jax.random.split(k)
    state = jax.vmap(env.reset)(jax.random.split(k_reset, i.shape[0]), i)
    state = state.replace(info=dict(state.info, pitch=pitch))
    plan = jax.vmap(script.plan)(state, p)
    toward = jax.vmap(env.action_toward)
    def body(carry, _):
        st, sc = carry
        sc, target = jax.vmap(script.act)(sc, st, p)
        nxt = jax.vmap(env.step)(st, toward(st.data.ctrl, target))
        nxt = nxt.replace(info=dict(nxt.info, pitch=pitch))
        return (nxt, sc), dict(lift=nxt.metrics["lift_height"])
    (final, _), traj = jax.lax.scan(body, (state, plan), None, length=env.horizon)
    return final, traj

t = time.time()
final, traj = jax.jit(run)(jax.random.PRNGKey(0), ids, par)
lift = np.asarray(traj["lift"]); succ = np.asarray(final.metrics["success"])
print(f"wall {time.time() - t:.0f} s, {n} rollouts")
for j, (o, p, y, z) in enumerate(grid):
    print(f"{o:13s} pitch={p:+.2f} y={y:+.3f} z={z:+.3f} lift_max={100 * lift[:, j].max():5.1f} cm "
          f"end={100 * lift[-1, j]:5.1f} cm success={succ[j] > 0}")
