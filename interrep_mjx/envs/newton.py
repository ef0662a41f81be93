"""mjx.step with a Newton solve whose constraint force and Hessian come from one matrix product.

Same algorithm as MJX's Newton solver (MuJoCo's CGupdateConstraint / CGupdateGradient, the
same warm start, line search and stopping test), for pyramidal cones. Each Newton iteration
needs, from the dense constraint Jacobian J (nefc, nv), the constraint force
qfrc = J^T f (nv,) and the Hessian H = M + J^T diag(D * active) J (nv, nv). MJX forms them as
a matrix-vector and a matrix-matrix product; on the GPU, XLA turns the first into a reduction
over the constraint rows that, inside the solver loop, is the single longest kernel of the
physics step (benchmarks/profile_physics.py, docs/design-choices.md). Here both are the one
product J^T [D * active * J | f] (nv, nv + 1), at full fp32 precision (MJX's Hessian product
runs at the GPU's default TF32 there).

Models this module does not cover (other solvers or cones, RK4) step with plain ``mjx.step``.
The line search, the solver context and the cost scaling are MJX's own (``mujoco.mjx._src.solver``,
a private module; written against mujoco-mjx 3.17, and tests/test_env.py compares this solve
with MJX's on every run).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx
from mujoco.mjx._src import math as mjx_math
from mujoco.mjx._src import sensor, support
from mujoco.mjx._src import solver as mjx_solver
from mujoco.mjx._src.types import ConeType, DisableBit, IntegratorType, SolverType

_INTEGRATORS = {IntegratorType.EULER: mjx.euler, IntegratorType.IMPLICITFAST: mjx.implicit}


def covers(m: mjx.Model) -> bool:
    """True when `step` runs this module's solve for m (Newton, pyramidal cone, Euler or
    implicitfast); otherwise it is plain mjx.step."""
    return (m.opt.solver == SolverType.NEWTON and m.opt.cone == ConeType.PYRAMIDAL
            and m.opt.integrator in _INTEGRATORS)


def _has_frictionloss(m: mjx.Model) -> bool:
    impl = m._impl
    return bool((impl.dof_hasfrictionloss.any() or impl.tendon_hasfrictionloss.any())
                and not m.opt.disableflags & DisableBit.FRICTIONLOSS)


def _constraint(m: mjx.Model, d: mjx.Data, jaref: jax.Array):
    """Row states of the constraint cost at Jaref = J qacc - aref (nefc,): (active (nefc,) bool,
    force f (nefc,), constraint cost ()). Equality and friction-loss rows in their quadratic zone
    are always active; friction-loss rows in a linear zone give a constant force +-frictionloss."""
    impl = d._impl
    D = impl.efc_D
    active = (jaref < 0).at[: impl.ne + impl.nf].set(True)
    force = jnp.zeros_like(jaref)
    cost = 0.0
    if _has_frictionloss(m):
        f = impl.efc_frictionloss
        rf = f / (D + (D == 0.0) * mujoco.mjMINVAL)
        neg = (jaref <= -rf) & (f > 0)
        pos = (jaref >= rf) & (f > 0)
        active = active & ~neg & ~pos
        force = neg * f - pos * f
        cost = jnp.sum(neg * (-0.5 * rf * f - f * jaref) + pos * (-0.5 * rf * f + f * jaref))
    w = D * active
    return active, force - w * jaref, cost + 0.5 * jnp.sum(w * jaref * jaref)


def _gauss(d: mjx.Data, ma: jax.Array, qacc: jax.Array) -> jax.Array:
    """() Gauss cost 0.5 (M qacc - qfrc_smooth) . (qacc - qacc_smooth)."""
    return 0.5 * jnp.dot(ma - d.qfrc_smooth, qacc - d.qacc_smooth)


def _cost(m: mjx.Model, d: mjx.Data, qacc: jax.Array) -> jax.Array:
    """() total cost of qacc (nv,), for the warm start."""
    return _constraint(m, d, d._impl.efc_J @ qacc - d._impl.efc_aref)[2] + _gauss(d, support.mul_m(m, d, qacc), qacc)


def _update(m: mjx.Model, d: mjx.Data, ctx: mjx_solver.Context) -> mjx_solver.Context:
    """Constraint force, cost, gradient g and the Newton step H^-1 g at ctx.qacc."""
    J = d._impl.efc_J
    active, force, cost = _constraint(m, d, ctx.Jaref)
    rhs = jnp.concatenate([(d._impl.efc_D * active)[:, None] * J, force[:, None]], axis=1)
    jt_rhs = jnp.einsum("ev,ek->vk", J, rhs, precision=jax.lax.Precision.HIGHEST)  # (nv, nv + 1)
    qfrc = jt_rhs[:, -1]
    h = support.full_m(m, d) + jt_rhs[:, :-1]
    h = 0.5 * (h + h.T)
    grad = ctx.Ma - d.qfrc_smooth - qfrc
    mgrad = jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(h), grad)
    gauss = _gauss(d, ctx.Ma, ctx.qacc)
    return ctx.replace(qfrc_constraint=qfrc, efc_force=force, active=active, gauss=gauss,
                       cost=cost + gauss, prev_cost=ctx.cost, grad=grad, Mgrad=mgrad)


def solve(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """Sets d.qacc, d.qfrc_constraint and efc_force (after fwd_acceleration), as mjx's solve."""
    impl = d._impl
    qacc = d.qacc_smooth
    if not m.opt.disableflags & DisableBit.WARMSTART:
        qacc = jnp.where(_cost(m, d, d.qacc_warmstart) < _cost(m, d, d.qacc_smooth), d.qacc_warmstart, qacc)
    d = d.replace(qacc=qacc)
    zero = jnp.zeros(m.nv)
    ctx = mjx_solver.Context(
        qacc=qacc, qfrc_constraint=d.qfrc_constraint, Jaref=impl.efc_J @ qacc - impl.efc_aref,
        efc_force=impl.efc_force, Ma=support.mul_m(m, d, qacc), grad=zero, Mgrad=zero, search=zero,
        gauss=0.0, cost=jnp.inf, prev_cost=0.0, solver_niter=0, active=0.0, fri=0.0, dm=0.0, u=0.0, h=0.0)
    ctx = _update(m, d, ctx)
    ctx = ctx.replace(search=-ctx.Mgrad)

    def cond(ctx):
        improvement = mjx_solver._rescale(m, d, ctx.prev_cost - ctx.cost)
        gradient = mjx_solver._rescale(m, d, mjx_math.norm(ctx.grad))
        done = (ctx.solver_niter >= m.opt.iterations) | (improvement < m.opt.tolerance) | (gradient < m.opt.tolerance)
        return ~done

    def body(ctx):
        ctx = _update(m, d, mjx_solver._linesearch(m, d, ctx))
        return ctx.replace(search=-ctx.Mgrad, solver_niter=ctx.solver_niter + 1)

    ctx = body(ctx) if m.opt.iterations == 1 else jax.lax.while_loop(cond, body, ctx)
    return d.tree_replace({"qfrc_constraint": ctx.qfrc_constraint, "qacc": ctx.qacc, "_impl.efc_force": ctx.efc_force})


def step(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """One physics step: mjx.step with `solve` in place of MJX's solver where `covers(m)`."""
    if not covers(m):
        return mjx.step(m, d)
    d = sensor.sensor_pos(m, mjx.fwd_position(m, d))
    d = sensor.sensor_vel(m, mjx.fwd_velocity(m, d))
    d = mjx.fwd_acceleration(m, mjx.fwd_actuation(m, d))
    if d._impl.efc_J.size == 0:
        d = d.replace(qacc=d.qacc_smooth)
    else:
        d = sensor.sensor_acc(m, solve(m, d))
    return _INTEGRATORS[m.opt.integrator](m, d)


# env config ``newton_impl``: the physics step with MJX's own solver, or with this module's
STEPS = {"mjx": mjx.step, "gemm": step}
