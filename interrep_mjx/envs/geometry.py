"""Point-to-object distances on device (exact, for convex-piece objects)."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def closest_point_on_triangle(p: jax.Array, a: jax.Array, b: jax.Array, c: jax.Array) -> jax.Array:
    """Closest point to p (3,) on triangle (a, b, c) (each (3,)); Ericson, RTCD 5.1.5."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    safe = lambda x: jnp.where(jnp.abs(x) > 1e-20, x, 1e-20)
    # interior (barycentric), then edges, then vertices: later conditions take priority
    denom = safe(va + vb + vc)
    q = a + ab * (vb / denom) + ac * (vc / denom)
    q = jnp.where((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
                  b + (c - b) * ((d4 - d3) / safe((d4 - d3) + (d5 - d6))), q)
    q = jnp.where((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * (d2 / safe(d2 - d6)), q)
    q = jnp.where((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * (d1 / safe(d1 - d3)), q)
    q = jnp.where((d6 >= 0) & (d5 <= d6), c, q)
    q = jnp.where((d3 >= 0) & (d4 <= d3), b, q)
    q = jnp.where((d1 <= 0) & (d2 <= 0), a, q)
    return q


def distance_to_triangles(points: jax.Array, tris: jax.Array, valid: jax.Array) -> jax.Array:
    """(N,) min distance from points (N, 3) to triangles (F, 3, 3) where valid (F,) is True."""
    def one(p):
        q = jax.vmap(closest_point_on_triangle, in_axes=(None, 0, 0, 0))(p, tris[:, 0], tris[:, 1], tris[:, 2])
        d = jnp.linalg.norm(q - p, axis=-1)
        return jnp.where(valid, d, jnp.inf).min()
    return jax.vmap(one)(points)


def inside_convex_pieces(points: jax.Array, planes: jax.Array, plane_valid: jax.Array,
                         slot_valid: jax.Array) -> jax.Array:
    """(N,) bool: point inside any convex piece. planes (K, P, 4) (n, b) with n.x <= b inside."""
    signed = jnp.einsum("kpi,ni->nkp", planes[..., :3], points) - planes[None, ..., 3]
    signed = jnp.where(plane_valid[None], signed, -jnp.inf).max(-1)
    return ((signed <= 0) & slot_valid[None]).any(-1)
