"""Ray-primitive kernels and running-nearest-hit passes (pure JAX).

All rays start at one origin ``ro`` (3,) (the camera); ``rd`` (N, 3) are unit
directions. A pass returns per ray the nearest hit distance ``t`` (N,) (inf for
none), the hit primitive's index (N,) int32 (-1) and the unit normal (N, 3).
Passes loop over primitives with ``lax.scan`` and keep a running minimum, so no
[rays, primitives] array is ever materialised.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

_EPS = 1e-9


class Hits(NamedTuple):
    t: jax.Array       # (N,) distance along the ray [m], inf where nothing was hit
    index: jax.Array   # (N,) int32 index of the hit primitive (per pass), -1 where none
    normal: jax.Array  # (N, 3) unit surface normal (world frame)


def no_hits(n: int) -> Hits:
    return Hits(jnp.full((n,), jnp.inf), jnp.full((n,), -1, jnp.int32), jnp.zeros((n, 3)))


def merge(a: Hits, b: Hits, offset_b: int = 0) -> Hits:
    """Nearest of two hit sets; b's indices are shifted by offset_b."""
    closer = b.t < a.t
    return Hits(jnp.where(closer, b.t, a.t), jnp.where(closer, b.index + offset_b, a.index),
                jnp.where(closer[:, None], b.normal, a.normal))


def _safe(x):
    return jnp.where(jnp.abs(x) > _EPS, x, jnp.where(x >= 0, _EPS, -_EPS))


def ray_capsule(ro, rd, pa, pb, r):
    """t (N,) of rays vs the capsule with segment pa-pb (3,) and radius r (sphere if pa == pb)."""
    ba, oa = pb - pa, ro - pa
    baba, baoa, oaoa = ba @ ba, ba @ oa, oa @ oa
    bard, rdoa = rd @ ba, rd @ oa
    a = baba - bard * bard
    b = baba * rdoa - baoa * bard
    c = baba * oaoa - baoa * baoa - r * r * baba
    h = b * b - a * c
    t_body = (-b - jnp.sqrt(jnp.maximum(h, 0.0))) / _safe(a)
    y = baoa + t_body * bard
    body = (h >= 0) & (a > _EPS) & (y > 0) & (y < baba) & (t_body > 0)
    # spherical caps: the end nearer to where the ray meets the infinite cylinder
    use_b = (y >= baba) & (baba > _EPS)
    oc = jnp.where(use_b[:, None], ro - pb, oa[None, :])
    bc = jnp.einsum("ni,ni->n", rd, oc)
    cc = jnp.einsum("ni,ni->n", oc, oc) - r * r
    hc = bc * bc - cc
    t_cap = -bc - jnp.sqrt(jnp.maximum(hc, 0.0))
    cap = (hc >= 0) & (t_cap > 0)
    return jnp.where(body, t_body, jnp.where(cap, t_cap, jnp.inf))


def capsule_normal(p, pa, pb, r):
    ba = pb - pa
    s = jnp.clip(((p - pa) @ ba) / jnp.maximum(ba @ ba, _EPS), 0.0, 1.0)
    n = p - (pa + s[:, None] * ba)
    return n / jnp.maximum(jnp.linalg.norm(n, axis=-1, keepdims=True), _EPS)


def ray_box(ro, rd, centre, mat, half):
    """t (N,) and local normal axis of rays vs an oriented box (centre (3,), mat (3,3), half (3,))."""
    o = mat.T @ (ro - centre)
    d = rd @ mat
    inv = 1.0 / _safe(d)
    t1, t2 = (-half - o) * inv, (half - o) * inv
    tn, tf = jnp.minimum(t1, t2), jnp.maximum(t1, t2)
    t_near, t_far = tn.max(-1), tf.min(-1)
    hit = (t_far >= t_near) & (t_near > 0)
    axis = jnp.argmax(tn, axis=-1)
    n_local = -jnp.sign(jnp.take_along_axis(d, axis[:, None], -1)) * jax.nn.one_hot(axis, 3)
    return jnp.where(hit, t_near, jnp.inf), n_local @ mat.T


def ray_triangles(ro, rd, tri):
    """t (N, K) and unit normals (K, 3) of rays vs K triangles (K, 3, 3) (Moller-Trumbore)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    e1, e2 = b - a, c - a
    p = jnp.cross(rd[:, None, :], e2[None])                 # (N, K, 3)
    det = jnp.einsum("kc,nkc->nk", e1, p)
    inv = 1.0 / _safe(det)
    s = ro - a                                              # (K, 3)
    u = jnp.einsum("kc,nkc->nk", s, p) * inv
    q = jnp.cross(s, e1)                                    # (K, 3)
    v = jnp.einsum("nc,kc->nk", rd, q) * inv
    t = jnp.einsum("kc,kc->k", e2, q)[None] * inv
    hit = (jnp.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
    n = jnp.cross(e1, e2)
    n = n / jnp.maximum(jnp.linalg.norm(n, axis=-1, keepdims=True), _EPS)
    return jnp.where(hit, t, jnp.inf), n


def capsule_pass(ro, rd, pa, pb, radius) -> Hits:
    """Nearest capsule hits; pa, pb (C, 3) segment ends, radius (C,)."""
    def body(h, x):
        i, a, b, r = x
        t = ray_capsule(ro, rd, a, b, r)
        n = capsule_normal(ro + t[:, None] * rd, a, b, r)
        return merge(h, Hits(t, jnp.full_like(h.index, i), n)), None

    h, _ = jax.lax.scan(body, no_hits(rd.shape[0]), (jnp.arange(pa.shape[0]), pa, pb, radius))
    return h


def box_pass(ro, rd, centre, mat, half) -> Hits:
    """Nearest box hits; centre (B, 3), mat (B, 3, 3), half sizes (B, 3)."""
    def body(h, x):
        i, c, m, s = x
        t, n = ray_box(ro, rd, c, m, s)
        return merge(h, Hits(t, jnp.full_like(h.index, i), n)), None

    h, _ = jax.lax.scan(body, no_hits(rd.shape[0]), (jnp.arange(centre.shape[0]), centre, mat, half))
    return h


def triangle_pass(ro, rd, tris, valid, chunk: int = 16) -> Hits:
    """Nearest triangle hits; tris (F, 3, 3) with valid (F,) (F a multiple of chunk after padding).
    Normals face the camera."""
    f = tris.shape[0]
    pad = (-f) % chunk
    tris = jnp.concatenate([tris, jnp.zeros((pad, 3, 3), tris.dtype)])
    valid = jnp.concatenate([valid, jnp.zeros((pad,), bool)])
    tris = tris.reshape(-1, chunk, 3, 3)
    valid = valid.reshape(-1, chunk)

    def body(h, x):
        j, tri, ok = x
        t, n = ray_triangles(ro, rd, tri)
        t = jnp.where(ok[None], t, jnp.inf)
        k = jnp.argmin(t, axis=-1)
        tk = jnp.take_along_axis(t, k[:, None], -1)[:, 0]
        nk = n[k]
        nk = jnp.where((jnp.einsum("nc,nc->n", nk, rd) > 0)[:, None], -nk, nk)
        return merge(h, Hits(tk, (j * chunk + k).astype(jnp.int32), nk)), None

    h, _ = jax.lax.scan(body, no_hits(rd.shape[0]), (jnp.arange(tris.shape[0]), tris, valid))
    return h
