"""The state clone's inputs, normaliser, initial weights and first 3 BC losses (Adam 1e-3) in one .npz, to
compare two checkouts:  PYTHONPATH=<checkout> python bc_inputs_probe.py out.npz  (from the repository root)."""
import sys, numpy as np, jax
from interrep_mjx.assets import load_objects
from interrep_mjx.demos.bc import behaviour_clone
from interrep_mjx.demos.dataset import load_demos, remap_objects
from interrep_mjx.envs import make_env
from interrep_mjx.pipeline import build_observer, demo_inputs, demo_starts
from interrep_mjx.rl import Normalizer, make_networks
from interrep_mjx.rl.networks import init_params
raw = load_demos("benchmarks/results/learning/demos.npz")
names = sorted({raw.object_names[i] for i in raw.object_id})
env = make_env("adroit_grasp", load_objects(None, names))
demos = remap_objects(raw, list(env.bank.names)); demos = demos.subset(np.arange(len(demos)))
demos.qpos, demos.f_pro, demos.action = (x[:, :env.horizon] for x in (demos.qpos, demos.f_pro, demos.action))
starts = demo_starts(env, demos)
observer, _ = build_observer(env, "state", None)
samples = demo_inputs(env, observer, demos, None, jax.random.PRNGKey(7))
nets = make_networks(env.action_size)
norm = Normalizer.fit(samples.pro, samples.vis)
p0 = init_params(nets, jax.random.PRNGKey(0), observer.pro_dim, observer.vis_dim, env.action_size)
params, losses = jax.jit(lambda p: behaviour_clone(nets, p, norm, samples, jax.random.PRNGKey(1), 3, 64, 1e-3))(p0)
out = dict(pro=np.asarray(samples.pro), vis=np.asarray(samples.vis), action=np.asarray(samples.action),
           losses=np.asarray(losses), **{f"s{i}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(starts))},
           **{f"n{i}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(norm))},
           **{f"p{i}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(p0))})
np.savez(sys.argv[1], **out)
print({k: v.shape for k, v in out.items()}, out["losses"])
