"""Batched RGB / depth / segmentation by ray casting, on device, in pure JAX.

What is drawn: every geom of the visible groups (0-2) of the scene — capsules,
spheres and boxes (the hand's collision primitives, the table) — plus the
world's object as its render triangles (<= 500, from the object bank).
Cylinders, planes, ellipsoids and other meshes in visible groups are refused
(``mjx.ray`` silently skips cylinders; we would rather say so).

Speed (see docs/design-choices.md): primitives are tested by a running-minimum
scan (no [rays, primitives] array), and the object's triangles are tested only
by the rays of a fixed-size pixel window around the object's projection.

Outputs for one world (vmap over worlds):
  rgb   (H, W, 3) float32 in [0, 1]: per-geom colour, Lambert with one light + ambient.
  depth (H, W) float32 [m]: distance along the camera's view axis (MuJoCo's depth
        convention); ``far`` where nothing is hit.
  seg   (H, W) int32 geom id (-1 background); label (H, W) int32: 0 background,
        1 hand, 2 object, 3 other (table).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from interrep_mjx.render.camera import Camera, camera_from_model, pixel_rays, project
from interrep_mjx.render.raycast import box_pass, capsule_pass, merge, triangle_pass

BACKGROUND, HAND, OBJECT, OTHER = 0, 1, 2, 3
VISIBLE_GROUPS = (0, 1, 2)


@dataclasses.dataclass(frozen=True)
class Look:
    """The visual look: a parameter of the renderer, not a constant."""

    light_dir: tuple[float, float, float] = (1.0, 1.0, -4.0)  # the scene's key light, world frame
    ambient: float = 0.35
    diffuse: float = 0.65
    background: tuple[float, float, float] = (0.20, 0.24, 0.30)
    far: float = 10.0  # depth of background pixels [m]


def _subtree(model: mujoco.MjModel, root: int) -> np.ndarray:
    inside = np.zeros(model.nbody, bool)
    inside[root] = True
    for b in range(1, model.nbody):  # parents come before children in MuJoCo
        inside[b] |= inside[model.body_parentid[b]]
    return inside


class Renderer:
    """Ray-cast renderer of a GraspEnv-style scene (one world per call; vmap for batches).

    Args:
      mj_model: the compiled scene (object slot geoms are not drawn; see object_tris).
      object_tris: (O, F, 3, 3) render triangles per object, object frame [m].
      object_valid: (O, F) bool. object_rgba: (O, 4).
      slot_geoms: ids of the object's hull geoms (seg reports the first one).
      object_body: body id of the object. hand_root: name of the hand's root body.
      width, height, camera: image size and MJCF camera name.
      window: object window size in pixels; default: the largest object's bounding sphere
        seen from min_depth (objects on the table or lifted 0.15 m stay >= 0.6 m from the
        paper's "fixed" camera; an object closer than min_depth is clipped to the window).
    """

    def __init__(self, mj_model: mujoco.MjModel, object_tris: np.ndarray, object_valid: np.ndarray,
                 object_rgba: np.ndarray, slot_geoms: np.ndarray, object_body: int,
                 width: int = 224, height: int = 224, camera: str = "fixed",
                 hand_root: str | None = "forearm", look: Look = Look(), window: int | None = None,
                 min_depth: float = 0.6):
        m = mj_model
        if np.asarray(object_tris).ndim != 4 or np.asarray(object_tris).shape[2:] != (3, 3):
            raise ValueError(f"object_tris must be (objects, F, 3, 3), got {np.shape(object_tris)}")
        self.camera: Camera = camera_from_model(m, camera, width, height)
        self.look = look
        visible = np.isin(m.geom_group, VISIBLE_GROUPS) & (m.geom_rgba[:, 3] > 0)
        types = m.geom_type
        caps = visible & np.isin(types, [mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE])
        boxes = visible & (types == mujoco.mjtGeom.mjGEOM_BOX)
        other = visible & ~caps & ~boxes
        if other.any():
            bad = [(m.geom(g).name or f"geom {g}", mujoco.mjtGeom(types[g]).name) for g in np.flatnonzero(other)]
            raise ValueError(f"renderer draws capsules, spheres and boxes (+ the object's triangles); "
                             f"unsupported visible geoms: {bad} — move them to group 3+ or use primitives")
        self.capsule_ids = np.flatnonzero(caps)
        self.box_ids = np.flatnonzero(boxes)
        if hand_root is None:
            hand = np.zeros(m.ngeom, bool)
        else:
            root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, hand_root)
            if root < 0:
                raise ValueError(f"no body named {hand_root!r} (hand_root)")
            hand = _subtree(m, root)[m.geom_bodyid]
        label = np.where(hand, HAND, OTHER)
        self.prim_ids = np.concatenate([self.capsule_ids, self.box_ids])
        self._prim_label = jnp.asarray(label[self.prim_ids], jnp.int32)
        self._prim_rgb = jnp.asarray(m.geom_rgba[self.prim_ids, :3], jnp.float32)
        self._cap_radius = jnp.asarray(m.geom_size[self.capsule_ids, 0], jnp.float32)
        is_sphere = types[self.capsule_ids] == mujoco.mjtGeom.mjGEOM_SPHERE
        self._cap_half = jnp.asarray(np.where(is_sphere, 0.0, m.geom_size[self.capsule_ids, 1]), jnp.float32)
        self._box_half = jnp.asarray(m.geom_size[self.box_ids], jnp.float32)
        self._tris = jnp.asarray(object_tris, jnp.float32)
        self._tri_valid = jnp.asarray(object_valid)
        self._obj_rgb = jnp.asarray(np.asarray(object_rgba)[:, :3], jnp.float32)
        self._obj_seg = int(slot_geoms[0])
        self.object_body = int(object_body)
        pts = np.asarray(object_tris).reshape(len(object_tris), -1, 3)
        lo = np.where(np.asarray(object_valid).repeat(3, 1)[..., None], pts, np.inf).min(1)
        hi = np.where(np.asarray(object_valid).repeat(3, 1)[..., None], pts, -np.inf).max(1)
        self._obj_centre = jnp.asarray((lo + hi) / 2, jnp.float32)          # (O, 3) object frame
        radius = float(np.linalg.norm(hi - lo, axis=1).max() / 2)
        if window is None:
            window = int(np.ceil(2 * radius * self.camera.focal / min_depth)) + 4
        self.window = int(min(window, width, height))
        self._light = -jnp.asarray(look.light_dir, jnp.float32) / np.linalg.norm(look.light_dir)
        self._rays, self._cos = pixel_rays(self.camera)

    @classmethod
    def for_env(cls, env, width: int = 224, height: int = 224, **kw) -> "Renderer":
        """Renderer of a GraspEnv's scene and object bank."""
        bank = env.bank
        return cls(env.mj_model, bank.render_tris, bank.render_valid, bank.colors, bank.slot_geoms,
                   env._object_body, width, height, **kw)

    def render(self, geom_xpos: jax.Array, geom_xmat: jax.Array, object_pos: jax.Array,
               object_mat: jax.Array, object_id: jax.Array):
        """One world. geom_xpos (ngeom, 3), geom_xmat (ngeom, 3, 3), object pose (3,), (3, 3).
        Returns rgb (H, W, 3), depth (H, W), seg (H, W), label (H, W)."""
        cam, h, w = self.camera, self.camera.height, self.camera.width
        ro = cam.pos
        rd = self._rays.reshape(-1, 3)
        # primitives: every pixel
        c = self.capsule_ids
        axis = geom_xmat[c][:, :, 2] * self._cap_half[:, None]
        hits = capsule_pass(ro, rd, geom_xpos[c] - axis, geom_xpos[c] + axis, self._cap_radius)
        b = self.box_ids
        hits = merge(hits, box_pass(ro, rd, geom_xpos[b], geom_xmat[b], self._box_half), len(c))
        t = hits.t.reshape(h, w)
        normal = hits.normal.reshape(h, w, 3)
        prim = hits.index.reshape(h, w)
        label = jnp.where(prim >= 0, self._prim_label[prim], BACKGROUND)
        seg = jnp.where(prim >= 0, jnp.asarray(self.prim_ids)[prim], -1)
        rgb = jnp.where((prim >= 0)[..., None], self._prim_rgb[prim], 0.0)
        # object: only the rays of a window around its projection
        win = self.window
        centre = object_pos + object_mat @ self._obj_centre[object_id]
        uv, _ = project(cam, centre)
        u0 = jnp.clip(jnp.round(uv[0] - win / 2), 0, w - win).astype(jnp.int32)
        v0 = jnp.clip(jnp.round(uv[1] - win / 2), 0, h - win).astype(jnp.int32)
        wrd, _ = pixel_rays(cam, u0, v0, win, win)
        tris = self._tris[object_id] @ object_mat.T + object_pos
        oh = triangle_pass(ro, wrd.reshape(-1, 3), tris, self._tri_valid[object_id])
        sl = lambda x: jax.lax.dynamic_slice(x, (v0, u0) + (0,) * (x.ndim - 2), (win, win) + x.shape[2:])
        put = lambda x, y: jax.lax.dynamic_update_slice(x, y, (v0, u0) + (0,) * (x.ndim - 2))
        closer = oh.t.reshape(win, win) < sl(t)
        t = put(t, jnp.where(closer, oh.t.reshape(win, win), sl(t)))
        normal = put(normal, jnp.where(closer[..., None], oh.normal.reshape(win, win, 3), sl(normal)))
        label = put(label, jnp.where(closer, OBJECT, sl(label)))
        seg = put(seg, jnp.where(closer, self._obj_seg, sl(seg)))
        rgb = put(rgb, jnp.where(closer[..., None], self._obj_rgb[object_id], sl(rgb)))
        # shading and depth
        hit = label != BACKGROUND
        lambert = jnp.maximum(jnp.einsum("hwc,c->hw", normal, self._light), 0.0)
        shade = self.look.ambient + self.look.diffuse * lambert
        rgb = jnp.where(hit[..., None], jnp.clip(rgb * shade[..., None], 0.0, 1.0),
                        jnp.asarray(self.look.background, jnp.float32))
        depth = jnp.where(hit, t * self._cos, self.look.far)
        return rgb, depth, seg, label

    def render_data(self, data, object_id: jax.Array):
        """Renders one world from its MJX data (geom poses) and object id."""
        b = self.object_body
        return self.render(data.geom_xpos, data.geom_xmat, data.xpos[b], data.xmat[b], object_id)
