"""The paper's feature types by name, and the batched visual-observation pipeline.

Names (paper -> code): Proprio -> proprio, MvpGlo -> mvp_glo, MvpObj -> mvp_obj,
MvpGloLoc -> mvp_glo_loc, InterRep -> interrep. Every type includes f_pro; the
visual part (None for proprio) is:
  mvp_glo:     f_g = tokens[0]                          (C,)
  mvp_obj:     mean of the tokens of all object patches (C,)
  mvp_glo_loc: [f_g, f_inter]                           (2C,)
  interrep:    f_inter                                  (C,)
and, not from the paper, ``state``: the env's true state (``obs["state"]`` after f_pro), no image.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from interrep_mjx.features.interrep import interrep, object_patch_mean

PAPER_NAMES = {"Proprio": "proprio", "MvpGlo": "mvp_glo", "MvpObj": "mvp_obj",
               "MvpGloLoc": "mvp_glo_loc", "InterRep": "interrep"}
PAPER_FEATURES = tuple(PAPER_NAMES.values())
# not one of the paper's methods: f_pro + the env's true state (object pose, target offset, fingertips,
# contacts), the privileged sanity check that tells env and RL faults apart from vision faults
STATE = "state"
FEATURES = PAPER_FEATURES + (STATE,)


def check_feature(name: str) -> str:
    name = PAPER_NAMES.get(name, name)
    if name not in FEATURES:
        raise ValueError(f"unknown feature {name!r}; have {list(FEATURES)} (or {list(PAPER_NAMES)})")
    return name


def uses_vision(name: str) -> bool:
    return check_feature(name) not in ("proprio", STATE)


def is_privileged(name: str) -> bool:
    """True for the ``state`` feature (no image: the policy reads the env's true state)."""
    return check_feature(name) == STATE


def visual_dim(name: str, token_dim: int) -> int:
    """Length of the visual part of a paper feature (0 for proprio)."""
    return {"proprio": 0, "mvp_glo": token_dim, "mvp_obj": token_dim,
            "mvp_glo_loc": 2 * token_dim, "interrep": token_dim}[check_feature(name)]


def visual_feature(name: str, tokens: jax.Array, label: jax.Array, depth: jax.Array, key: jax.Array,
                   m: int = 64, n: int = 256, space: str = "image", focal: float | None = None) -> jax.Array:
    """The visual part of feature ``name`` for one image: (visual_dim,)."""
    name = check_feature(name)
    inter = lambda: interrep(tokens, label, depth, key, m, n, space, focal)
    if name == "mvp_glo":
        return tokens[0]
    if name == "mvp_obj":
        return object_patch_mean(tokens, label)
    if name == "mvp_glo_loc":
        return jnp.concatenate([tokens[0], inter()])
    if name == "interrep":
        return inter()
    return jnp.zeros((0,), tokens.dtype)


def make_visual_pipeline(name: str, renderer, encode: Callable, m: int = 64, n: int = 256,
                         space: str = "image") -> Callable:
    """Batched env data -> visual features.

    encode(variables, images (B, H, W, 3)) -> tokens (B, T, C) (e.g. ``Encoder.module.apply``).
    Returns fn(data (B, ...), object_id (B,), key, variables) -> (B, D): render
    (renderer.render_data) -> encode -> feature, all on device in one program. The encoder
    variables are an argument (not a constant baked into the compiled program)."""
    name = check_feature(name)
    focal = renderer.camera.focal

    def fn(data, object_id, key, variables):
        if name == "proprio":  # nothing to render
            return jnp.zeros((object_id.shape[0], 0))
        rgb, depth, _, label = jax.vmap(renderer.render_data)(data, object_id)
        tokens = encode(jax.lax.stop_gradient(variables), rgb)
        keys = jax.random.split(key, rgb.shape[0])
        return jax.vmap(lambda t, lb, d, k: visual_feature(name, t, lb, d, k, m, n, space, focal))(
            tokens, label, depth, keys)

    return fn
