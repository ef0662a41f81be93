"""Embodied retargeting of human hand keypoints to the robot (paper Eq. 5), in JAX.

Per frame t, minimise over the robot joint angles q_t (the 6 arm DoF included):

    sum_i Huber_0.02( k * v_i^H  -  v_i^R(q_t) )  +  4e-3 * ||q_t - q_{t-1}||^2

with v = vectors palm -> fingertips, palm -> middle joints and palm -> object, k the
human-to-robot scale (per hand: 1.2 Adroit, 1.5 Allegro), joint limits respected by projection, warm
started from the previous frame's solution (a ``lax.scan`` over frames); sequences are
solved in batch with ``jax.vmap``. Robot vectors come from MJX forward kinematics.

Human input (.npz layout, see ``load_human_sequence``):
  keypoints  (T, 21, 3) float, metres, world frame, in this order:
             0 wrist; 1-4 thumb (MCP, PIP, DIP, tip); 5-8 index; 9-12 middle;
             13-16 ring; 17-20 little  (4 per finger: MCP, PIP, DIP, tip)
  object_pos (T, 3) float, metres   (object centre)
  object_quat (T, 4) float, w x y z (optional)
The palm point is the mean of the wrist and the five MCP joints.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import optax

from interrep_mjx.demos.kinematics import body_positions, site_positions

MANO_TIPS = (4, 8, 12, 16, 20)          # thumb, index, middle, ring, little
MANO_MIDDLE = (2, 6, 10, 14, 18)        # PIP joints
MANO_PALM = (0, 1, 5, 9, 13, 17)        # wrist + MCPs

# robot keypoints of the human fingers they match (``fingers``: indices into thumb, index,
# middle, ring, little; a 4-finger hand drops the little finger), and the default scale k
HAND_KEYPOINTS = {
    "adroit": dict(tips=("S_thtip", "S_fftip", "S_mftip", "S_rftip", "S_lftip"),
                   middle=("thmiddle", "ffmiddle", "mfmiddle", "rfmiddle", "lfmiddle"), palm="palm",
                   fingers=(0, 1, 2, 3, 4), scale=1.2),
    "allegro": dict(tips=("S_thtip", "S_fftip", "S_mftip", "S_rftip"),
                    middle=("th_medial", "ff_medial", "mf_medial", "rf_medial"), palm="palm",
                    fingers=(0, 1, 2, 3), scale=1.5),
}


@dataclasses.dataclass(frozen=True)
class RetargetConfig:
    scale: float | None = None  # k: human vectors are scaled by this (None: the hand's default)
    huber_delta: float = 0.02   # metres
    smooth: float = 4e-3
    steps: int = 300            # Adam steps per frame
    lr: float = 0.01
    object_weight: float = 1.0


def human_vectors(keypoints: jax.Array, object_pos: jax.Array, fingers=(0, 1, 2, 3, 4)) -> jax.Array:
    """(2F + 1, 3): palm->F tips, palm->F middle joints, palm->object for one frame (F fingers)."""
    palm = keypoints[jnp.array(MANO_PALM)].mean(0)
    tips, mid = (jnp.array([idx[f] for f in fingers]) for idx in (MANO_TIPS, MANO_MIDDLE))
    return jnp.concatenate([keypoints[tips] - palm, keypoints[mid] - palm, (object_pos - palm)[None]])


class Retargeter:
    """Eq. 5 for one hand model (an env's MJX model)."""

    def __init__(self, env, config: RetargetConfig = RetargetConfig()):
        mj = env.mj_model
        hand = HAND_KEYPOINTS[env.config.hand]
        self.config = config
        self.scale = config.scale or hand["scale"]
        self._fingers = tuple(hand["fingers"])
        self.env = env
        self.nq_robot = env.num_pro
        self._tips = jnp.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, s) for s in hand["tips"]])
        self._mid = jnp.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in hand["middle"]])
        self._palm = jnp.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, hand["palm"])])
        lo, hi = mj.jnt_range[: self.nq_robot].T
        self.lo, self.hi = jnp.asarray(lo), jnp.asarray(hi)
        self._model = env.bank.model(0)
        self._data = env._data0
        self._qpos0 = env._qpos0

    def keypoints(self, q: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        """Robot palm (3,), tips (F, 3), middle joints (F, 3) for robot joints q (nq_robot,)."""
        qpos = self._qpos0.at[: self.nq_robot].set(q)
        tips = site_positions(self._model, self._data, qpos, self._tips)
        bodies = body_positions(self._model, self._data, qpos, jnp.concatenate([self._palm, self._mid]))
        return bodies[0], tips, bodies[1:]

    def robot_vectors(self, q: jax.Array, object_pos: jax.Array) -> jax.Array:
        palm, tips, mid = self.keypoints(q)
        return jnp.concatenate([tips - palm, mid - palm, (object_pos - palm)[None]])

    def frame_loss(self, q, q_prev, target_vectors, object_pos, smooth):
        cfg = self.config
        r = self.robot_vectors(q, object_pos) - self.scale * target_vectors
        w = jnp.ones(r.shape[0]).at[-1].set(cfg.object_weight)
        huber = optax.losses.huber_loss(jnp.linalg.norm(r, axis=-1), delta=cfg.huber_delta)
        return jnp.sum(w * huber) + smooth * jnp.sum((q - q_prev) ** 2)

    def solve_sequence(self, keypoints: jax.Array, object_pos: jax.Array, q_init: jax.Array) -> jax.Array:
        """(T, nq_robot) joint angles for keypoints (T, 21, 3) and object_pos (T, 3), warm-started.

        Human and robot share the world frame and the object: the robot's palm -> object vector
        must equal k times the human's, so a larger robot hand stands further from the object."""
        cfg = self.config
        opt = optax.adam(optax.cosine_decay_schedule(cfg.lr, cfg.steps, alpha=0.01))  # settles, no ringing
        targets = jax.vmap(lambda k, o: human_vectors(k, o, self._fingers))(keypoints, object_pos)

        def frame(q_prev, x):
            tv, op, smooth = x

            def step(carry, _):
                q, st = carry
                g = jax.grad(self.frame_loss)(q, q_prev, tv, op, smooth)
                upd, st = opt.update(g, st, q)
                return (jnp.clip(optax.apply_updates(q, upd), self.lo, self.hi), st), None

            (q, _), _ = jax.lax.scan(step, (q_prev, opt.init(q_prev)), None, length=cfg.steps)
            return q, q

        # frame 0 has no previous frame: no smoothness term, q_init is only its starting point
        smooth = jnp.full(targets.shape[0], cfg.smooth).at[0].set(0.0)
        _, qs = jax.lax.scan(frame, q_init, (targets, object_pos, smooth))
        return qs


def load_human_sequence(path: str | Path) -> dict:
    """Reads the documented .npz layout; raises ValueError naming the file on bad content."""
    path = Path(path)
    try:
        z = np.load(path)
        kp, op = np.asarray(z["keypoints"], np.float32), np.asarray(z["object_pos"], np.float32)
    except Exception as e:
        raise ValueError(f"{path}: not a human keypoint sequence ({type(e).__name__}: {e})") from e
    if kp.ndim != 3 or kp.shape[1:] != (21, 3) or op.shape != (kp.shape[0], 3):
        raise ValueError(f"{path}: keypoints must be (T, 21, 3) and object_pos (T, 3), got {kp.shape}, {op.shape}")
    out = dict(keypoints=kp, object_pos=op)
    if "object_quat" in z:
        out["object_quat"] = np.asarray(z["object_quat"], np.float32)
    return out
