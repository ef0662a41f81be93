"""Object pipeline: mesh -> repair -> convex decomposition -> MJX-sized hulls.

``process_mesh`` turns any triangle mesh into an :class:`ObjectAsset`: the mesh
is repaired with trimesh, scaled so that its longest side fits the hand,
decomposed into convex pieces with CoACD, and every piece is reduced to at most
``max_hull_vertices`` vertices (MJX's SAT collisions stay fast below ~32).
Mass properties (uniform density, total mass ``mass``) come from the hulls.
Results are cached on disk, keyed by mesh content and every parameter.

Object frame convention: the bounding-box centre is at x = y = 0 and the lowest
point at z = 0, so an object at rest on the table has its body at z = 0.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import NamedTuple, Sequence

import ml_collections
import numpy as np
import trimesh

from interrep_mjx.files import atomic_savez

PIPELINE_VERSION = 2
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")
_log = logging.getLogger(__name__)


class ObjectError(ValueError):
    """A mesh that cannot become an object; the message names the file."""


def default_config() -> ml_collections.ConfigDict:
    """Every knob of the object pipeline."""
    return ml_collections.ConfigDict(dict(
        decompose=True,          # CoACD; False: one convex hull per connected component
        coacd_threshold=0.08,    # CoACD concavity threshold
        max_hulls=4,             # pieces per object (the env's fixed slot count)
        max_hull_vertices=16,    # vertices per piece (SAT cost grows with faces x edges)
        extent_range=(0.04, 0.16),  # longest bounding-box side after scaling, metres
        mass=0.5,                # kg (paper)
        cache_dir="",            # "" -> $INTERREP_MJX_CACHE or ~/.cache/interrep_mjx
    ))


@dataclasses.dataclass(frozen=True)
class ObjectAsset:
    """A processed object, in its object frame (metres, kg).

    hulls: per piece, vertices (V_i, 3) and triangle faces (F_i, 3).
    com: (3,) centre of mass; inertia: (3, 3) about the centre of mass.
    """

    name: str
    hull_vertices: tuple[np.ndarray, ...]
    hull_faces: tuple[np.ndarray, ...]
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    scale: float
    extent: np.ndarray  # (3,) bounding-box size after scaling
    source: str

    @property
    def num_hulls(self) -> int:
        return len(self.hull_vertices)

    def with_mass(self, mass: float) -> "ObjectAsset":
        """The same object with total mass ``mass`` [kg] (same density distribution)."""
        return dataclasses.replace(self, mass=float(mass), inertia=self.inertia * (mass / self.mass))

    def render_triangles(self) -> np.ndarray:
        """(F, 3, 3) triangle corners of all hulls, object frame (the render mesh)."""
        return np.concatenate([v[f] for v, f in zip(self.hull_vertices, self.hull_faces)])


def _cache_dir(cfg: ml_collections.ConfigDict) -> Path:
    root = cfg.cache_dir or os.environ.get("INTERREP_MJX_CACHE") or Path.home() / ".cache" / "interrep_mjx"
    path = Path(root) / "objects"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _cache_key(mesh: trimesh.Trimesh, cfg: ml_collections.ConfigDict) -> str:
    params = {k: cfg[k] for k in ("decompose", "coacd_threshold", "max_hulls", "max_hull_vertices",
                                  "extent_range", "mass")}
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(json.dumps(params, sort_keys=True, default=list).encode())
    h.update(str(PIPELINE_VERSION).encode())
    return h.hexdigest()[:24]


def load_mesh(path: str | os.PathLike) -> trimesh.Trimesh:
    """Reads a mesh file into one Trimesh; raises ObjectError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ObjectError(f"{path}: no such mesh file")
    try:
        loaded = trimesh.load(path, force="mesh", process=True)
    except Exception as e:  # trimesh raises many types on bad files
        raise ObjectError(f"{path}: unreadable mesh ({type(e).__name__}: {e})") from e
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ObjectError(f"{path}: empty mesh (no triangles)")
    return loaded


def _repair(mesh: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    mesh = mesh.copy()
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise ObjectError(f"{name}: empty mesh (only degenerate triangles)")
    if not np.isfinite(mesh.vertices).all():
        raise ObjectError(f"{name}: mesh has non-finite vertices")
    trimesh.repair.fix_normals(mesh)
    if not mesh.is_watertight:
        trimesh.repair.fill_holes(mesh)
        if not mesh.is_watertight:
            _log.info("%s: not watertight after repair; CoACD's manifold pre-processing remeshes it", name)
    return mesh


def _scale_to_hand(mesh: trimesh.Trimesh, name: str, extent_range: Sequence[float]) -> float:
    ext = mesh.extents
    if not np.all(np.isfinite(ext)) or ext.min() < 1e-5:
        raise ObjectError(f"{name}: degenerate scale (bounding box {np.round(ext, 6).tolist()} m)")
    lo, hi = extent_range
    return float(np.clip(ext.max(), lo, hi) / ext.max())


def _reduce_vertices(points: np.ndarray, k: int) -> np.ndarray:
    """Farthest-point subset of at most k hull vertices (deterministic)."""
    hull = trimesh.convex.convex_hull(points).vertices
    if len(hull) <= k:
        return np.asarray(hull)
    chosen = [int(np.argmax(np.linalg.norm(hull - hull.mean(0), axis=1)))]
    dist = np.linalg.norm(hull - hull[chosen[0]], axis=1)
    for _ in range(k - 1):
        chosen.append(int(np.argmax(dist)))
        dist = np.minimum(dist, np.linalg.norm(hull - hull[chosen[-1]], axis=1))
    return np.asarray(hull[chosen])


def _pieces(mesh: trimesh.Trimesh, cfg: ml_collections.ConfigDict) -> list[np.ndarray]:
    if cfg.decompose:
        import coacd
        coacd.set_log_level("error")
        parts = coacd.run_coacd(
            coacd.Mesh(mesh.vertices, mesh.faces), threshold=cfg.coacd_threshold,
            max_convex_hull=cfg.max_hulls, decimate=True, max_ch_vertex=cfg.max_hull_vertices, seed=0)
        return [np.asarray(v, dtype=np.float64) for v, _ in parts]
    return [np.asarray(c.vertices) for c in mesh.split(only_watertight=False)]


def _mass_properties(hulls: list[trimesh.Trimesh], mass: float) -> tuple[np.ndarray, np.ndarray]:
    volumes = np.array([h.volume for h in hulls])
    density = mass / volumes.sum()
    com = sum(v * h.center_mass for v, h in zip(volumes, hulls)) / volumes.sum()
    inertia = np.zeros((3, 3))
    for v, h in zip(volumes, hulls):
        m = density * v
        d = h.center_mass - com
        inertia += density * h.moment_inertia + m * (d @ d * np.eye(3) - np.outer(d, d))
    return com, inertia


def process_mesh(mesh: trimesh.Trimesh, name: str, cfg: ml_collections.ConfigDict | None = None,
                 source: str = "") -> ObjectAsset:
    """Mesh (metres) -> ObjectAsset, cached on disk. Raises ObjectError on bad input."""
    cfg = cfg or default_config()
    label = source or name
    mesh = _repair(mesh, label)
    key = _cache_key(mesh, cfg)
    cached = _cache_dir(cfg) / f"{key}.npz"
    if cached.is_file():
        return _load_cached(cached, name, source)

    scale = _scale_to_hand(mesh, label, cfg.extent_range)
    mesh.apply_scale(scale)

    hulls = []
    for pts in _pieces(mesh, cfg):
        if len(pts) < 4:
            continue
        hull = trimesh.convex.convex_hull(_reduce_vertices(pts, cfg.max_hull_vertices))
        if hull.volume > 1e-9:
            hulls.append(hull)
    if not hulls:
        raise ObjectError(f"{label}: convex decomposition produced no solid piece")
    if len(hulls) > cfg.max_hulls:
        raise ObjectError(f"{label}: {len(hulls)} convex pieces, more than max_hulls={cfg.max_hulls}")
    # frame convention on the reduced hulls (what collides and renders), not on the raw mesh
    pts = np.concatenate([h.vertices for h in hulls])
    lo, hi = pts.min(0), pts.max(0)
    for h in hulls:
        h.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    com, inertia = _mass_properties(hulls, cfg.mass)
    asset = ObjectAsset(
        name=name, hull_vertices=tuple(np.asarray(h.vertices) for h in hulls),
        hull_faces=tuple(np.asarray(h.faces) for h in hulls), mass=float(cfg.mass), com=com,
        inertia=inertia, scale=scale, extent=np.asarray(mesh.extents), source=source)
    _save_cached(cached, asset)
    return asset


def _save_cached(path: Path, a: ObjectAsset) -> None:
    arrays = {f"v{i}": v for i, v in enumerate(a.hull_vertices)}
    arrays.update({f"f{i}": f for i, f in enumerate(a.hull_faces)})
    atomic_savez(path, com=a.com, inertia=a.inertia, mass=a.mass, scale=a.scale, extent=a.extent,
                 n=a.num_hulls, **arrays)


def _load_cached(path: Path, name: str, source: str) -> ObjectAsset:
    z = np.load(path)
    n = int(z["n"])
    return ObjectAsset(
        name=name, hull_vertices=tuple(z[f"v{i}"] for i in range(n)),
        hull_faces=tuple(z[f"f{i}"] for i in range(n)), mass=float(z["mass"]), com=z["com"],
        inertia=z["inertia"], scale=float(z["scale"]), extent=z["extent"], source=source)


def _folder_meshes(path: str | os.PathLike, names: Sequence[str] | None) -> list[tuple[str, trimesh.Trimesh, str]]:
    """(stem, mesh, file) of every mesh file of a folder, sorted by name; ``names`` filters stems."""
    path = Path(path)
    if not path.is_dir():
        raise ObjectError(f"{path}: no such object folder")
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if names is not None:
        wanted = set(names)
        missing = wanted - {p.stem for p in files}
        if missing:
            raise ObjectError(f"{path}: no mesh for {sorted(missing)}")
        files = [p for p in files if p.stem in wanted]
    if not files:
        raise ObjectError(f"{path}: no mesh files ({', '.join(MESH_SUFFIXES)})")
    return [(p.stem, load_mesh(p), str(p)) for p in files]


def _embedded_meshes(names: Sequence[str] | None) -> list[tuple[str, trimesh.Trimesh, str]]:
    """(name, mesh, "procedural:name") of the embedded procedural set; ``names`` selects a subset."""
    from interrep_mjx.assets.procedural import default_object_meshes
    meshes = default_object_meshes()
    if names is not None:
        unknown = set(names) - set(meshes)
        if unknown:
            raise ObjectError(f"unknown default objects {sorted(unknown)}; have {sorted(meshes)}")
        meshes = {k: meshes[k] for k in names}
    return [(k, m, f"procedural:{k}") for k, m in meshes.items()]


def _process(items: list[tuple[str, trimesh.Trimesh, str]], cfg: ml_collections.ConfigDict | None) -> list[ObjectAsset]:
    return [process_mesh(mesh, name, cfg, source=source) for name, mesh, source in items]


def load_object_dir(path: str | os.PathLike, cfg: ml_collections.ConfigDict | None = None,
                    names: Sequence[str] | None = None) -> list[ObjectAsset]:
    """Processes every mesh file of a folder (sorted by name); ``names`` filters stems."""
    return _process(_folder_meshes(path, names), cfg)


def default_objects(cfg: ml_collections.ConfigDict | None = None,
                    names: Sequence[str] | None = None) -> list[ObjectAsset]:
    """The embedded procedural object set, processed (``names`` selects a subset)."""
    return _process(_embedded_meshes(names), cfg)


EMBEDDED = "embedded"


class MeshShape(NamedTuple):
    """What ``closest_shapes`` compares: a name and a bounding box (3,) in any unit."""

    name: str
    extent: np.ndarray


def load_objects(spec: str | os.PathLike | None, names: Sequence[str] | None = None,
                 cfg: ml_collections.ConfigDict | None = None,
                 closest_to: dict[str, Sequence[float]] | None = None) -> list[ObjectAsset]:
    """Objects named by a CLI/config value: None or "embedded" -> the procedural set, else a
    folder of meshes; ``names`` keeps only those stems (in the folder's sorted order).

    closest_to: {wanted name: proportions (3,)}: only the ``closest_shapes`` pick among them, in
    the wanted order, chosen on the raw meshes so that only the picked ones are processed.
    """
    items = _embedded_meshes(names) if spec is None or str(spec) == EMBEDDED else _folder_meshes(spec, names)
    if closest_to:
        shapes = [MeshShape(name, _repair(mesh, source).extents) for name, mesh, source in items]
        by_name = {item[0]: item for item in items}
        items = [by_name[s.name] for s in closest_shapes(shapes, closest_to)]
    return _process(items, cfg)


def closest_shapes(objects: Sequence[ObjectAsset | MeshShape], wanted: dict[str, Sequence[float]]) -> list:
    """For each wanted name, the object of that name, else the not-yet-chosen object whose
    bounding-box proportions (sorted sides / longest side, (3,)) are closest to the wanted ones."""
    shape = lambda o: np.sort(o.extent)[::-1] / o.extent.max()
    left = list(range(len(objects)))
    chosen = []
    for name, proportions in wanted.items():
        if not left:
            break
        same = [i for i in left if objects[i].name == name]
        best = same[0] if same else min(
            left, key=lambda i: float(np.linalg.norm(shape(objects[i]) - np.asarray(proportions))))
        left.remove(best)
        chosen.append(objects[best])
    return chosen


def parse_names(text: str | None) -> list[str] | None:
    """"a,b,c" -> ["a", "b", "c"]; None or "" -> None (all objects)."""
    return [n.strip() for n in text.split(",") if n.strip()] if text else None
