"""interrep-mjx: InterRep features and DAPG for dexterous grasping, batched on MJX/JAX.

Importing the package first pins a CPU-only process to one core and sets its XLA CPU
compile flags (see ``interrep_mjx.platform``); import it before running any jax code. It also drops
the "Failed to import warp" lines mujoco-mjx prints when its optional NVIDIA Warp backend is absent.

The stable research API (loaded on first use):
  make_env(name, objects=None, config=None)          single-world env; vmap reset/step
  default_objects(), load_object_dir(path)           object sets (ObjectAsset list)
  Renderer.for_env(env, width, height)               render_data(data, object_id) -> rgb, depth, seg, label
  make_encoder(kind, weights), encoder_from_fn(fn)   images (B, H, W, 3) -> tokens (B, T, C)
  interrep(tokens, label, depth, key, m, n)          f_inter of one image
  visual_feature(name, tokens, label, depth, key)    any of the paper's feature types
  make_train(config, env, observer, demos)           DAPG / PPO as pure jittable functions
  build_observer(env, feature, encoder)              env -> (f_pro, f_vis) for the policy
  load_run(run_dir)                                  config and restored runner states of a run
"""

from interrep_mjx.platform import pin_cpu_if_needed as _pin
from interrep_mjx.platform import quiet_warp_import as _quiet_warp_import
from interrep_mjx.platform import set_cpu_xla_flags as _set_cpu_xla_flags

_pin()
_set_cpu_xla_flags()
_quiet_warp_import()  # mujoco-mjx's "Failed to import warp" lines (its optional Warp backend)

__version__ = "0.1.0"

_API = {
    "make_env": "interrep_mjx.envs",
    "env_names": "interrep_mjx.envs",
    "default_objects": "interrep_mjx.assets",
    "load_object_dir": "interrep_mjx.assets",
    "process_mesh": "interrep_mjx.assets",
    "Renderer": "interrep_mjx.render",
    "make_encoder": "interrep_mjx.vision",
    "encoder_from_fn": "interrep_mjx.vision",
    "interrep": "interrep_mjx.features",
    "visual_feature": "interrep_mjx.features",
    "make_train": "interrep_mjx.rl",
    "default_train_config": ("interrep_mjx.rl", "default_config"),
    "build_observer": "interrep_mjx.pipeline",
    "load_run": "interrep_mjx.runs",
}

__all__ = sorted(_API)


def __getattr__(name):
    if name not in _API:
        raise AttributeError(f"module 'interrep_mjx' has no attribute {name!r}")
    import importlib
    target = _API[name]
    module, attr = target if isinstance(target, tuple) else (target, name)
    return getattr(importlib.import_module(module), attr)
