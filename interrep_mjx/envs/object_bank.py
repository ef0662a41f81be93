"""Many objects in one compiled program: per-object MJX model fields, stacked.

Design (see docs/design-choices.md, "objects in a batch"): every object is
compiled into the same scene layout, with a fixed number of convex-hull slots
in the object body. Model fields that differ between objects (the hull convex
data in ``mesh_convex``, geom poses, body inertia, ...) are stacked on a
leading object axis; fields that are equal stay shared. ``model(object_id)``
gathers one object's fields, so a single-world step function becomes a
per-world-object step under ``jax.vmap``. Contact work per world is that of
``num_slots`` hulls, whatever the size of the object set: objects absent from a
world are simply not there. Unused slots of an object with fewer hulls are
copies of its last hull with a large negative margin (never active).

Convex-mesh arrays of different sizes are padded by repeating their last
element (vertex, face, polygon corner, edge): every collision test then sees
duplicates of existing candidates and returns exactly the same contact.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from interrep_mjx.assets.pipeline import ObjectAsset
from interrep_mjx.envs.scene import SceneSource, build_model, slot_geom_ids

DISABLED_MARGIN = -1.0e6  # contact active iff dist < margin: a slot with this never touches anything


def _pad_edge(arrays: Sequence[np.ndarray]) -> np.ndarray:
    shape = np.max([a.shape for a in arrays], axis=0)
    return np.stack([np.pad(a, [(0, s - n) for s, n in zip(shape, a.shape)], mode="edge") for a in arrays])


def _pad_rows(arrays: Sequence[np.ndarray], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Stacks (n_i, ...) arrays to (O, n, ...), zero-padded, with a (O, n) validity mask."""
    out = np.zeros((len(arrays), n) + arrays[0].shape[1:], dtype=np.float32)
    valid = np.zeros((len(arrays), n), dtype=bool)
    for i, a in enumerate(arrays):
        out[i, : len(a)] = a
        valid[i, : len(a)] = True
    return out, valid


def hull_planes(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Outward face planes of a convex hull, (F, 4): unit normal n and offset b with n.x <= b inside."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    centre = vertices.mean(0)
    b = np.einsum("fi,fi->f", n, tri[:, 0])
    flip = np.einsum("fi,i->f", n, centre) > b
    n[flip], b[flip] = -n[flip], -b[flip]
    return np.concatenate([n, b[:, None]], axis=1)


class ObjectBank:
    """Stacked per-object model fields and geometry of an object set.

    Attributes (O objects, K hull slots):
      names: object names, (O,).
      render_tris: (O, F, 3, 3) float32 render triangles, object frame, metres.
      render_valid: (O, F) bool.
      planes: (O, K, P, 4) hull face planes (object frame) for surface distance.
      plane_valid: (O, K, P) bool; slot_valid: (O, K) bool.
      extent: (O, 3) bounding-box size, metres.
    """

    def __init__(self, scene: SceneSource, objects: Sequence[ObjectAsset], num_slots: int,
                 friction: float = 1.0, options: dict | None = None,
                 numerics: dict | None = None, colors: np.ndarray | None = None,
                 object_body: str = "object"):
        if not objects:
            raise ValueError("an object bank needs at least one object")
        self.names = tuple(o.name for o in objects)
        self.num_slots = num_slots
        self.colors = np.asarray(colors if colors is not None else _palette(len(objects)), np.float32)
        self.mj_models = [build_model(scene, o, num_slots, friction, tuple(self.colors[i]), options,
                                      numerics, object_body)
                          for i, o in enumerate(objects)]
        self.slot_geoms = slot_geom_ids(self.mj_models[0], num_slots, object_body)
        models = []
        for obj, mj in zip(objects, self.mj_models):
            m = mjx.put_model(mj)  # before the margin edit: put_model rejects mesh margins
            mj.geom_margin[self.slot_geoms[obj.num_hulls:]] = DISABLED_MARGIN  # C MuJoCo too
            models.append(m.replace(geom_margin=jnp.asarray(mj.geom_margin, dtype=m.geom_margin.dtype)))
        self._stack_models(models)
        self.render_tris, self.render_valid = _pad_rows([o.render_triangles() for o in objects],
                                                        max(len(o.render_triangles()) for o in objects))
        self._stack_planes(objects)
        self.extent = np.stack([o.extent for o in objects]).astype(np.float32)

    @property
    def num_objects(self) -> int:
        return len(self.names)

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The compiled MuJoCo model of object 0 (topology shared by all)."""
        return self.mj_models[0]

    def _stack_models(self, models: list[mjx.Model]) -> None:
        models = [_align_static(m, models[0]) for m in models]
        flat = [jax.tree_util.tree_flatten_with_path(m) for m in models]
        if any(f[1] != flat[0][1] for f in flat):
            raise ValueError("objects compiled to different model structures; cannot batch them")
        self._treedef = flat[0][1]
        self._leaves, self._stacked, self.batched_fields = [], [], []
        for j, (path, leaf0) in enumerate(flat[0][0]):
            name = jax.tree_util.keystr(path)
            arrays = [np.asarray(f[0][j][1]) for f in flat]
            same_shape = all(a.shape == arrays[0].shape for a in arrays)
            if same_shape and all(np.array_equal(a, arrays[0]) for a in arrays):
                self._leaves.append(leaf0)
                self._stacked.append(False)
                continue
            if "mesh_convex" in name:
                stacked = _pad_edge(arrays)
            elif same_shape:
                stacked = np.stack(arrays)
            elif _unused_by_physics(name):
                self._leaves.append(leaf0)
                self._stacked.append(False)
                continue
            else:
                raise ValueError(f"model field {name} differs in shape between objects")
            self._leaves.append(jnp.asarray(stacked, dtype=jnp.asarray(leaf0).dtype))
            self._stacked.append(True)
            self.batched_fields.append(name)

    def _stack_planes(self, objects: Sequence[ObjectAsset]) -> None:
        per_obj = [[hull_planes(v, f) for v, f in zip(o.hull_vertices, o.hull_faces)] for o in objects]
        p = max(len(pl) for obj in per_obj for pl in obj)
        self.planes = np.zeros((len(objects), self.num_slots, p, 4), np.float32)
        self.plane_valid = np.zeros((len(objects), self.num_slots, p), bool)
        self.slot_valid = np.zeros((len(objects), self.num_slots), bool)
        for i, obj in enumerate(per_obj):
            for k, pl in enumerate(obj):
                self.planes[i, k, : len(pl)] = pl
                self.plane_valid[i, k, : len(pl)] = True
                self.slot_valid[i, k] = True

    def model(self, object_id: jax.Array) -> mjx.Model:
        """The MJX model of one object (a traced int is fine; vmap it for per-world objects)."""
        leaves = [leaf[object_id] if s else leaf for leaf, s in zip(self._leaves, self._stacked)]
        return jax.tree_util.tree_unflatten(self._treedef, leaves)


def _unused_by_physics(name: str) -> bool:
    """Ragged mesh tables (vertices, faces, graph, addresses, counts) and hfield bounds: MJX
    physics reads the per-geom convex data instead, and our renderer reads render_tris."""
    field = name.lstrip(".").split(".")[-1].split("[")[0]
    return (field.startswith(("mesh_", "nmesh")) or field.endswith("_sameframe")
            or field in ("_sizes", "geom_rbound_hfield"))


def _align_static(m, ref):
    """Copies ref's static (non-array) fields into m where they differ only in bookkeeping
    that MJX physics does not read; raises if any other static field differs."""
    updates = {}
    for f in dataclasses.fields(m):
        a, b = getattr(m, f.name), getattr(ref, f.name)
        if dataclasses.is_dataclass(a) and f.name != "mesh_convex":
            updates[f.name] = _align_static(a, b)
            continue
        if isinstance(a, jax.Array) or isinstance(a, (tuple, list)):
            continue  # pytree data: stacked by the caller
        same = (np.array_equal(a, b) if isinstance(a, np.ndarray) and np.shape(a) == np.shape(b)
                else not isinstance(a, np.ndarray) and a == b)
        if not same:
            if not _unused_by_physics(f.name):
                raise ValueError(f"static model field {f.name} differs between objects")
            updates[f.name] = b
    return m.replace(**updates)


def _palette(n: int) -> np.ndarray:
    """Distinct saturated colours, (n, 4) RGBA."""
    hues = (np.arange(n) * 0.61803398875) % 1.0
    rgb = np.stack([np.clip(np.abs((hues * 6 + k) % 6 - 3) - 1, 0, 1) for k in (0, 4, 2)], axis=1)
    rgb = 0.25 + 0.7 * rgb
    return np.concatenate([rgb, np.ones((n, 1))], axis=1)
