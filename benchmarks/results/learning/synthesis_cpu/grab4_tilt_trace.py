"""Per-step trace of scripted grasps (no noise) on four GRAB objects without a demo: the object's lift and tilt
(angle of its z axis from vertical), the palm site's height above the object's base, the hand parts in contact
with it (of 6) and the arm's vertical slide ARTy; every 10 steps. Grasp: yaw 0, aligned, offset_y -2 cm, flex 1.5,
lift 1 cm, offset_z as listed.
  python grab4_tilt_trace.py [SOURCE NAME:Z,...]   (CPU, one core: ~6 min, mostly the compile; SOURCE: a mesh
  folder or "embedded"; default: the six cases below on .grab)"""
import sys
import numpy as np, jax, jax.numpy as jnp
from interrep_mjx.assets import load_objects
from interrep_mjx.envs import make_env
from interrep_mjx.demos import scripted
from interrep_mjx.demos.scripted import GraspParams
from script_variants import rollout
cases = [("waterbottle", 0.01), ("waterbottle", 0.05), ("spherelarge", 0.01), ("pyramidlarge", -0.01),
         ("flashlight", 0.03), ("piggybank", 0.03)]
source = ".grab"
if len(sys.argv) > 2:
    source, cases = sys.argv[1], [(c.split(":")[0], float(c.split(":")[1])) for c in sys.argv[2].split(",")]
names = sorted({c[0] for c in cases})
env = make_env("adroit_grasp", load_objects(None if source == "embedded" else source, names), {})
bank = list(env.bank.names)
ids = jnp.array([bank.index(c[0]) for c in cases], jnp.int32)
n = len(cases)
off = np.zeros((n, 3), np.float32); off[:, 1] = -0.02; off[:, 2] = [c[1] for c in cases]
p = GraspParams(offset=jnp.asarray(off), yaw=jnp.zeros(n), align=jnp.ones(n), flex=jnp.full(n, 1.5),
                lift=jnp.full(n, 0.01))
script = scripted.ScriptedGrasp(env)  # a variant's, where it runs this file

def outputs(nxt):
    return dict(pos=nxt.obs["object_pos"], quat=nxt.obs["object_quat"], palm=nxt.obs["fingertips"][:, -1],
                contacts=nxt.metrics["num_contacts_hand_object"], lift=nxt.metrics["lift_height"],
                arty=nxt.data.qpos[:, 1])

tr = jax.tree.map(np.asarray, jax.jit(lambda k: rollout(env, script, k, ids, p, outputs)[1])(jax.random.PRNGKey(0)))
w, x, y = tr["quat"][..., 0], tr["quat"][..., 1], tr["quat"][..., 2]
tilt = np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))  # object z axis vs world z
for j, c in enumerate(cases):
    print(c, f"height {100 * float(env.bank.extent[ids[j]][2]):.1f} cm")
    for t in range(0, env.horizon, 10):
        print(f"  t={t:3d} lift={100 * tr['lift'][t, j]:5.1f} cm tilt={tilt[t, j]:5.1f} deg "
              f"palm-base={100 * (tr['palm'][t, j, 2] - tr['pos'][t, j, 2]):5.1f} cm contacts={tr['contacts'][t, j]:.0f} "
              f"ARTy={tr['arty'][t, j]:.3f}")
