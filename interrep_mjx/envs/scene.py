"""Builds concrete MuJoCo models: a hand scene with one object in its slot.

The scene MJCF (``scenes/<hand>/*.xml``) holds the hand, the table, the camera
and an empty free body named ``object``. ``build_model`` fills that body with a
fixed number of convex hull geoms (``num_slots``): the object's own hulls, and
for objects with fewer pieces, copies of the last hull that the object bank
switches off (so every object compiles to the same model layout).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Union

import mujoco
import numpy as np

from interrep_mjx.assets.pipeline import ObjectAsset

SCENES_DIR = Path(__file__).resolve().parents[2] / "scenes"

# collision bits: hand geoms contype 1, object hulls contype 2 / conaffinity 1, table conaffinity 2
OBJECT_CONTYPE = 2
OBJECT_CONAFFINITY = 1
HULL_GROUP = 3


SceneSource = Union[str, Path, Callable[[], mujoco.MjSpec]]  # an MJCF file, or a fresh-spec builder


def scene_path(name: str) -> Path:
    """Path of a scene MJCF shipped in scenes/ (e.g. 'adroit/adroit_grasp.xml')."""
    path = SCENES_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"scene file not found: {path}")
    return path


def scene_digest(path: str | Path) -> str:
    """A short hash of a scene: every MJCF file in the scene file's folder (the hand, its
    actuation, the arm's damping). Demonstrations record it; replayed in another model their
    actions would not do the same."""
    import hashlib
    h = hashlib.sha256()
    for f in sorted(Path(path).parent.glob("*.xml")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def load_spec(scene: SceneSource) -> mujoco.MjSpec:
    """A fresh, editable MjSpec of a scene file or of a scene builder."""
    return scene() if callable(scene) else mujoco.MjSpec.from_file(str(scene))


def attach_task(hand_scene: str | Path, task_scene: str | Path, body: str, prefix: str
                ) -> Callable[[], mujoco.MjSpec]:
    """Scene builder: the hand scene with its free object body replaced by ``body`` of the task
    scene (and its subtree), attached to the world with names prefixed by ``prefix``."""
    def build() -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(str(hand_scene))
        spec.delete(spec.body("object"))
        task = mujoco.MjSpec.from_file(str(task_scene))
        part = task.body(body)
        if part is None:
            raise ValueError(f"{task_scene}: no body named {body!r}")
        spec.worldbody.add_frame().attach_body(part, prefix, "")
        return spec
    return build


def principal_inertia(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3) inertia -> (diagonal (3,), quaternion (4,) of the principal frame)."""
    evals, evecs = np.linalg.eigh(inertia)
    if np.linalg.det(evecs) < 0:
        evecs[:, 0] = -evecs[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, evecs.ravel())
    return evals, quat


def build_model(scene: SceneSource, obj: ObjectAsset, num_slots: int, friction: float = 1.0,
                rgba: tuple[float, float, float, float] = (0.85, 0.25, 0.2, 1.0),
                options: dict | None = None, numerics: dict | None = None,
                object_body: str = "object") -> mujoco.MjModel:
    """Compiles the scene with ``obj`` in the object slot.

    Args:
      scene: path of the scene MJCF, or a builder of its MjSpec (``attach_task``).
      obj: processed object; at most ``num_slots`` hulls.
      num_slots: number of hull geoms in the slot (fixed per env).
      friction: sliding friction of the object (paper: 1).
      options: MjOption attributes to set (solver, iterations, ...).
      numerics: MJCF <numeric> entries (e.g. MJX's max_contact_points).
    """
    if obj.num_hulls > num_slots:
        raise ValueError(f"object {obj.name!r} has {obj.num_hulls} hulls > {num_slots} slots")
    spec = load_spec(scene)
    body = spec.body(object_body)
    if body is None:
        raise ValueError(f"{scene}: no body named {object_body!r}")
    body.explicitinertial = True
    body.mass = obj.mass
    body.ipos = obj.com
    body.inertia, body.iquat = principal_inertia(obj.inertia)
    for k in range(num_slots):
        i = min(k, obj.num_hulls - 1)
        spec.add_mesh(name=f"{object_body}_hull_{k}", uservert=obj.hull_vertices[i].ravel().tolist(),
                      userface=obj.hull_faces[i].ravel().tolist())
        body.add_geom(name=f"{object_body}_hull_{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                      meshname=f"{object_body}_hull_{k}", contype=OBJECT_CONTYPE,
                      conaffinity=OBJECT_CONAFFINITY, group=HULL_GROUP, margin=0.0,
                      friction=[friction, 0.005, 0.0001], rgba=list(rgba))
    for key, value in (options or {}).items():
        setattr(spec.option, key, value)
    for key, value in (numerics or {}).items():
        spec.add_numeric(name=key, data=[float(value)])
    try:
        return spec.compile()
    except ValueError as e:
        raise ValueError(f"object {obj.name!r} ({obj.source}): MuJoCo could not compile it: {e}") from e


def slot_geom_ids(model: mujoco.MjModel, num_slots: int, object_body: str = "object") -> np.ndarray:
    """Geom ids of the object's hull slots, (num_slots,) int."""
    return np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{object_body}_hull_{k}")
                     for k in range(num_slots)])
