"""MuJoCo's own OpenGL renderer on the same scene and camera: the reference for our renderer."""

from __future__ import annotations

import mujoco
import numpy as np

from interrep_mjx.render.renderer import BACKGROUND, HAND, OBJECT, OTHER, _subtree


def mujoco_reference(mj: mujoco.MjModel, data: mujoco.MjData, object_geoms, size: int, camera: str = "fixed",
                     hand_root: str = "forearm") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rgb (size, size, 3) uint8, depth (size, size) [m] and labels (size, size) (BACKGROUND / HAND /
    OBJECT / OTHER) from ``mujoco.Renderer`` with the visible geom groups plus the object's hulls
    (group 3). object_geoms: geom ids labelled OBJECT. Raises RuntimeError when no OpenGL context
    (OSMesa / EGL) can start."""
    try:
        ref = mujoco.Renderer(mj, size, size)
    except Exception as e:
        raise RuntimeError(f"mujoco.Renderer cannot start here: {type(e).__name__}: {e}") from e
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = [1, 1, 1, 1, 0, 0]
    try:
        ref.update_scene(data, camera, scene_option=opt)
        rgb = ref.render().copy()
        ref.enable_depth_rendering()
        ref.update_scene(data, camera, scene_option=opt)
        depth = ref.render().copy()
        ref.disable_depth_rendering()
        ref.enable_segmentation_rendering()
        ref.update_scene(data, camera, scene_option=opt)
        seg = ref.render()[..., 0].copy()
    finally:
        ref.close()
    lab = np.where(_subtree(mj, mj.body(hand_root).id)[mj.geom_bodyid], HAND, OTHER)
    lab[np.asarray(object_geoms)] = OBJECT
    return rgb, depth, np.where(seg >= 0, lab[np.maximum(seg, 0)], BACKGROUND)
