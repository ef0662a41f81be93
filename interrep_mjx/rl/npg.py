"""Natural policy gradient pieces (mjrl's NPG, used by DAPG): conjugate gradient, Fisher-vector
products through jvp/vjp of the mean KL, and the normalised step size."""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp


def conjugate_gradient(matvec: Callable[[jax.Array], jax.Array], b: jax.Array, iters: int = 10,
                       tol: float = 1e-10) -> jax.Array:
    """Approximate x with matvec(x) = b for symmetric positive-definite matvec (fixed iterations)."""
    def body(carry, _):
        x, r, p, rr = carry
        ap = matvec(p)
        alpha = rr / jnp.maximum(p @ ap, 1e-30)
        x_new, r_new = x + alpha * p, r - alpha * ap
        rr_new = r_new @ r_new
        p_new = r_new + (rr_new / jnp.maximum(rr, 1e-30)) * p
        done = rr < tol
        keep = lambda new, old: jnp.where(done, old, new)
        return (keep(x_new, x), keep(r_new, r), keep(p_new, p), keep(rr_new, rr)), None

    x0 = jnp.zeros_like(b)
    (x, *_), _ = jax.lax.scan(body, (x0, b, b, b @ b), None, length=iters)
    return x


def fisher_vector_product(kl_fn: Callable[[jax.Array], jax.Array], theta: jax.Array,
                          damping: float) -> Callable[[jax.Array], jax.Array]:
    """v -> (F + damping I) v, F = Hessian of the mean KL(pi_theta_old || pi_theta) at theta_old
    (the Fisher information): a jvp of the KL gradient (forward-over-reverse)."""
    grad_kl = jax.grad(kl_fn)

    def fvp(v):
        return jax.jvp(grad_kl, (theta,), (v,))[1] + damping * v
    return fvp


def npg_step(g: jax.Array, fvp: Callable, delta: float, cg_iters: int) -> tuple[jax.Array, dict]:
    """Natural gradient step: x = F^-1 g by CG, alpha = sqrt(2 delta / g.x); returns alpha x."""
    x = conjugate_gradient(fvp, g, cg_iters)
    gx = g @ x
    alpha = jnp.sqrt(2 * delta / jnp.maximum(gx, 1e-20))
    return alpha * x, dict(step_size=alpha, g_dot_x=gx, grad_norm=jnp.linalg.norm(g))
