"""Forward kinematics, IK and joint-space servo control on the MJX model (pure JAX).

Shared by the scripted grasp generator and by retargeting (Eq. 5).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx


def site_positions(model: mjx.Model, data: mjx.Data, qpos: jax.Array, site_ids: jax.Array) -> jax.Array:
    """(S, 3) world positions [m] of sites for joint positions qpos (nq,)."""
    return mjx.kinematics(model, data.replace(qpos=qpos)).site_xpos[site_ids]


def body_positions(model: mjx.Model, data: mjx.Data, qpos: jax.Array, body_ids: jax.Array) -> jax.Array:
    """(B, 3) world positions [m] of bodies for joint positions qpos (nq,)."""
    return mjx.kinematics(model, data.replace(qpos=qpos)).xpos[body_ids]


def solve_site_ik(model: mjx.Model, data: mjx.Data, site_id: int, target: jax.Array, qpos: jax.Array,
                  free: np.ndarray, lo: jax.Array, hi: jax.Array, iters: int = 15,
                  damping: float = 1e-4) -> tuple[jax.Array, jax.Array]:
    """Damped least-squares IK: moves the joints ``free`` (static int indices into qpos) so that
    site ``site_id`` reaches ``target`` (3,); other joints stay at qpos. lo/hi: limits of the free
    joints. Returns (qpos (nq,), residual distance () [m])."""
    free = np.asarray(free)

    def pos(qf, q):
        return site_positions(model, data, q.at[free].set(qf), jnp.array([site_id]))[0]

    def body(q, _):
        qf = q[free]
        r = pos(qf, q) - target
        jac = jax.jacfwd(pos)(qf, q)  # (3, F)
        dq = -jnp.linalg.solve(jac.T @ jac + damping * jnp.eye(len(free)), jac.T @ r)
        return q.at[free].set(jnp.clip(qf + dq, lo, hi)), None

    q, _ = jax.lax.scan(body, qpos, None, length=iters)
    return q, jnp.linalg.norm(pos(q[free], q) - target)


def servo_ctrl(model: mjx.Model, data: mjx.Data, q_ref: jax.Array, act_joint_dof: jax.Array) -> jax.Array:
    """ctrl (nu,) that makes affine position actuators (force = g*ctrl + b1*q) hold q_ref (nu,)
    with gravity/bias compensation. No velocity feedback: the damping is the joints' own (the
    scenes' arm slides are damped near critically), so the ctrl, and a demonstration's action, is a
    function of positions alone, which a policy that sees joint positions can reproduce."""
    gain = model.actuator_gainprm[:, 0]
    stiff = -model.actuator_biasprm[:, 1]
    force = stiff * q_ref + data.qfrc_bias[act_joint_dof]
    return force / gain
