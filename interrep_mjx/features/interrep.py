"""InterRep and the paper's baseline features, as pure jittable functions of one image.

Inputs per image: tokens (T, C) from an encoder (token 0 global, tokens 1.. a
G x G grid, row-major), the renderer's label map (H, W) (1 hand, 2 object) and
depth (H, W) [m]. vmap over images for batches.

InterRep (paper Eq. 3-4): sample m hand pixels P_r and n object pixels P_o
(fixed-size sampling with validity masks); for each hand pixel take the
nearest object pixel p_o* = argmin ||P_o - P_r||; f_inter = mean of the tokens
of the patches holding the p_o* (patch index 1 + (v // s) * G + (u // s), with
s = H / G: 16 px on a 224 image with ViT-S/16); if no hand or no object pixel
is visible, f_inter = f_g = tokens[0]. The distance is measured either in
image space (pixels, ``space="image"``, the paper's Eq. 3) or between the
back-projected 3-D points (metres, ``space="3d"``, using depth and the focal
length in pixels).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

HAND_LABEL, OBJECT_LABEL = 1, 2


def sample_pixels(key: jax.Array, mask: jax.Array, n: int) -> tuple[jax.Array, jax.Array]:
    """n distinct pixels drawn uniformly from a (H, W) bool mask, without Python loops.

    Returns uv (n, 2) int32 (column u, row v) and valid (n,) bool (False where the mask
    holds fewer than n pixels)."""
    h, w = mask.shape
    scores = jnp.where(mask.ravel(), jax.random.gumbel(key, (h * w,)), -jnp.inf)
    top, idx = jax.lax.top_k(scores, n)
    return jnp.stack([idx % w, idx // w], -1).astype(jnp.int32), jnp.isfinite(top)


def back_project(uv: jax.Array, depth: jax.Array, focal: float) -> jax.Array:
    """Pixels uv (N, 2) with view-axis depth -> camera-frame points (N, 3) [m]."""
    h, w = depth.shape
    z = depth[uv[:, 1], uv[:, 0]]
    x = (uv[:, 0] + 0.5 - w / 2) / focal * z
    y = (h / 2 - uv[:, 1] - 0.5) / focal * z
    return jnp.stack([x, y, -z], -1)


def nearest(hand_pts: jax.Array, obj_pts: jax.Array, obj_valid: jax.Array) -> jax.Array:
    """(m,) index of the nearest valid object point for each hand point (Eq. 3)."""
    d = jnp.sum((hand_pts[:, None, :] - obj_pts[None, :, :]) ** 2, -1)
    return jnp.argmin(jnp.where(obj_valid[None], d, jnp.inf), axis=1)


def patch_index(uv: jax.Array, image_size: int, grid: int) -> jax.Array:
    """Token index 1 + (v // s) * G + (u // s) of pixels uv (N, 2); s = image_size / G."""
    s = image_size // grid
    return 1 + (uv[:, 1] // s) * grid + (uv[:, 0] // s)


def _grid(tokens: jax.Array) -> int:
    g = int(round((tokens.shape[0] - 1) ** 0.5))
    if g * g != tokens.shape[0] - 1:
        raise ValueError(f"tokens must be 1 global + a square grid, got {tokens.shape[0]}")
    return g


def interrep(tokens: jax.Array, label: jax.Array, depth: jax.Array, key: jax.Array, m: int = 64,
             n: int = 256, space: str = "image", focal: float | None = None) -> jax.Array:
    """f_inter (C,) of one image (see module doc). tokens (T, C); label, depth (H, W)."""
    h, w = label.shape
    if h != w:
        raise ValueError(f"square images only, got {h}x{w}")
    k1, k2 = jax.random.split(key)
    hand_uv, hand_ok = sample_pixels(k1, label == HAND_LABEL, m)
    obj_uv, obj_ok = sample_pixels(k2, label == OBJECT_LABEL, n)
    if space == "image":
        hp, op = hand_uv.astype(jnp.float32), obj_uv.astype(jnp.float32)
    elif space == "3d":
        if focal is None:
            raise ValueError("space='3d' needs the camera's focal length in pixels")
        hp, op = back_project(hand_uv, depth, focal), back_project(obj_uv, depth, focal)
    else:
        raise ValueError(f"space must be 'image' or '3d', got {space!r}")
    star = obj_uv[nearest(hp, op, obj_ok)]                        # (m, 2) p_o*
    idx = patch_index(star, h, _grid(tokens))
    weights = hand_ok.astype(tokens.dtype)
    f_inter = (tokens[idx] * weights[:, None]).sum(0) / jnp.maximum(weights.sum(), 1.0)
    visible = hand_ok.any() & obj_ok.any()
    return jnp.where(visible, f_inter, tokens[0])


def object_patch_mean(tokens: jax.Array, label: jax.Array) -> jax.Array:
    """MvpObj: mean token (C,) over every patch holding an object pixel (f_g if none)."""
    g = _grid(tokens)
    h = label.shape[0]
    s = h // g
    occupied = (label[: g * s, : g * s] == OBJECT_LABEL).reshape(g, s, g, s).any((1, 3)).ravel()
    wts = occupied.astype(tokens.dtype)
    mean = (tokens[1:] * wts[:, None]).sum(0) / jnp.maximum(wts.sum(), 1.0)
    return jnp.where(occupied.any(), mean, tokens[0])
