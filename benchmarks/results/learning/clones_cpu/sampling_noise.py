"""How much of the InterRep feature's change is sampling noise: demo features with two sampling keys.

  python benchmarks/results/learning/clones_cpu/sampling_noise.py [IMAGE_SIZE]   (from the repository root)
"""
import sys, time
import interrep_mjx  # pins core
import jax, jax.numpy as jnp, numpy as np
from interrep_mjx.assets import process_objects, select_objects
from interrep_mjx.demos.dataset import load_demos
from interrep_mjx.envs import make_env
from interrep_mjx.pipeline import build_observer, demo_inputs
from interrep_mjx.runs import check_demos
from interrep_mjx.vision import make_encoder
from interrep_mjx.rl.networks import Normalizer

size = int(sys.argv[1]) if len(sys.argv) > 1 else 64
path = "benchmarks/results/learning/demos.npz"
ds = load_demos(path)
names = sorted({str(ds.object_names[i]) for i in ds.object_id})
env = make_env("adroit_grasp", process_objects(select_objects(None, names)), None)
ds = check_demos(ds, path, env)
idx = np.arange(0, len(ds), 4)[:12]
ds = ds.subset(idx)
enc = make_encoder("vit_s16", None, image_size=size)
obs, _ = build_observer(env, "interrep", enc, 5)
t0 = time.time()
a = demo_inputs(env, obs, ds, enc.variables, jax.random.PRNGKey(7))
b = demo_inputs(env, obs, ds, enc.variables, jax.random.PRNGKey(8))
print("render+encode x2", time.time() - t0, "s; samples", a.vis.shape)
norm = Normalizer.fit(a.pro, a.vis)
na = (a.vis - norm.vis_mean) / norm.vis_std
nb = (b.vis - norm.vis_mean) / norm.vis_std
T = ds.f_pro.shape[1]
na = np.asarray(na).reshape(len(idx), T, -1)[:, ::5]; nb = np.asarray(nb).reshape(len(idx), T, -1)[:, ::5]
key_noise = np.sqrt(((na - nb) ** 2).mean(-1))           # (d, ticks) RMS per dim, normalized units
step = np.sqrt(((na[:, 1:] - na[:, :-1]) ** 2).mean(-1))  # consecutive ticks, same key stream
raw = np.asarray(a.vis).reshape(len(idx), T, -1)[:, ::5]; rawb = np.asarray(b.vis).reshape(len(idx), T, -1)[:, ::5]
rel = np.linalg.norm(raw - rawb, axis=-1) / np.linalg.norm(raw, axis=-1)
print(f"normalized RMS per dim: key-to-key {key_noise.mean():.3f} (t=0: {key_noise[:, 0].mean():.3f}), "
      f"tick-to-tick {step.mean():.3f}; spread over demos 1.0 by construction")
print(f"raw relative diff key-to-key: mean {rel.mean():.4f}, max {rel.max():.4f}")
print("norm vis_std: min %.4f median %.4f, share at floor %.2f" % (float(norm.vis_std.min()), float(jnp.median(norm.vis_std)), float((norm.vis_std <= 0.0501).mean())))
