"""Pinhole camera with MuJoCo's conventions.

MuJoCo camera frame: x right, y up, the camera looks along -z; ``fovy`` is the
vertical field of view in degrees. Image row 0 is the top row, pixel centres at
half-integers, as ``mujoco.Renderer`` returns them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct


@struct.dataclass
class Camera:
    """pos (3,) world [m]; mat (3, 3) columns = camera x, y, z axes in world; fovy [deg]."""

    pos: jax.Array
    mat: jax.Array
    fovy: float = struct.field(pytree_node=False)
    width: int = struct.field(pytree_node=False)
    height: int = struct.field(pytree_node=False)

    @property
    def focal(self) -> float:
        """Focal length in pixels (vertical)."""
        return 0.5 * self.height / np.tan(np.deg2rad(self.fovy) / 2)


def camera_from_model(model: mujoco.MjModel, name: str, width: int, height: int) -> Camera:
    """The fixed camera ``name`` of a model (world-fixed cameras only), at width x height."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if cam < 0:
        raise ValueError(f"no camera named {name!r} in the model")
    if model.cam_bodyid[cam] != 0:
        raise ValueError(f"camera {name!r} is attached to a moving body; only world cameras are supported")
    if width < 1 or height < 1:
        raise ValueError(f"bad image size {width}x{height}")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # camera poses come from mj_camlight
    return Camera(pos=jnp.asarray(data.cam_xpos[cam], jnp.float32),
                  mat=jnp.asarray(data.cam_xmat[cam].reshape(3, 3), jnp.float32),
                  fovy=float(model.cam_fovy[cam]), width=int(width), height=int(height))


def pixel_rays(camera: Camera, u0: jax.Array | int = 0, v0: jax.Array | int = 0,
               w: int | None = None, h: int | None = None) -> tuple[jax.Array, jax.Array]:
    """World ray directions (h, w, 3), unit, for the pixel window starting at column u0, row v0,
    and the cosine between each ray and the view axis (h, w) (depth = distance * cosine)."""
    w = camera.width if w is None else w
    h = camera.height if h is None else h
    u = jnp.arange(w) + u0 + 0.5
    v = jnp.arange(h) + v0 + 0.5
    x = (u - camera.width / 2) / camera.focal
    y = (camera.height / 2 - v) / camera.focal
    local = jnp.stack(jnp.broadcast_arrays(x[None, :], y[:, None], -jnp.ones((h, w))), -1)
    norm = jnp.linalg.norm(local, axis=-1, keepdims=True)
    return (local / norm) @ camera.mat.T, 1.0 / norm[..., 0]


def project(camera: Camera, points: jax.Array) -> tuple[jax.Array, jax.Array]:
    """World points (..., 3) -> pixel coordinates (..., 2) as (u, v), and depth (...,) [m]."""
    local = (points - camera.pos) @ camera.mat
    depth = -local[..., 2]
    safe = jnp.where(depth > 1e-6, depth, 1e-6)
    u = camera.width / 2 + camera.focal * local[..., 0] / safe
    v = camera.height / 2 - camera.focal * local[..., 1] / safe
    return jnp.stack([u, v], -1), depth
