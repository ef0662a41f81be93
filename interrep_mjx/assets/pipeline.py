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
import os
import sys
import time
from pathlib import Path
from typing import NamedTuple, Sequence

import ml_collections
import numpy as np
import trimesh

from interrep_mjx.assets.stability import rest_tilt
from interrep_mjx.files import atomic_savez

PIPELINE_VERSION = 3
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")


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
        max_faces=20_000,        # larger meshes are refused: CoACD takes ~2 min for 20 K faces on a CPU core
        mass=0.5,                # kg (paper)
        max_rest_tilt=45.0,      # deg: hulls that tilt more in 1 s on the table alone are cut again, keeping the footprint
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
                                  "extent_range", "mass", "max_rest_tilt")}
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(json.dumps(params, sort_keys=True, default=list).encode())
    h.update(str(PIPELINE_VERSION).encode())
    return h.hexdigest()[:24]


def _note(msg: str) -> None:
    """One line on stderr about the objects being loaded."""
    print(f"[objects] {msg}", file=sys.stderr, flush=True)


def load_mesh(path: str | os.PathLike) -> trimesh.Trimesh:
    """Reads a mesh file into one Trimesh; raises ObjectError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ObjectError(f"{path}: no such mesh file")
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many types on bad files
        raise ObjectError(f"{path}: unreadable mesh ({type(e).__name__}: {e})") from e
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ObjectError(f"{path}: empty mesh (no triangles)")
    bad = int((~np.isfinite(loaded.vertices).all(1)).sum())
    if bad:  # trimesh's processing would drop them silently and leave holes
        raise ObjectError(f"{path}: {bad} of {len(loaded.vertices)} vertices are NaN or infinite")
    loaded.process()
    return loaded


def _close_small_holes(mesh: trimesh.Trimesh) -> None:
    """Closes, in place, every hole whose boundary is a loop of 3 or 4 edges (what
    ``trimesh.repair.fill_holes`` does, without networkx). Larger holes are left to CoACD's remeshing."""
    once = trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)
    after = dict(mesh.edges[once].tolist())  # boundary vertex -> the next one along the boundary
    if len(after) != len(once):  # a vertex on two holes: not simple loops
        return
    new, seen = [], set()
    for start in after:
        if start in seen:
            continue
        loop = [start]
        while len(loop) <= 4 and after.get(loop[-1]) not in (start, None):
            loop.append(after[loop[-1]])
        seen.update(loop)
        if after.get(loop[-1]) == start and len(loop) in (3, 4):
            a, b, c, *d = loop[::-1]  # against the boundary's direction: the winding of the faces around it
            new += [[a, b, c]] + ([[c, d[0], a]] if d else [])
    if new:
        mesh.faces = np.vstack([mesh.faces, new])


def _repair(mesh: trimesh.Trimesh, name: str, cfg: ml_collections.ConfigDict) -> trimesh.Trimesh:
    """Merged vertices, no degenerate triangles, small holes closed, outward normals; raises
    ObjectError for meshes the pipeline cannot take (empty, non-finite, flat, over cfg.max_faces)."""
    mesh = mesh.copy()
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise ObjectError(f"{name}: empty mesh (only degenerate triangles)")
    if not np.isfinite(mesh.vertices).all():
        raise ObjectError(f"{name}: mesh has non-finite vertices")
    if mesh.extents.min() < 1e-5:
        raise ObjectError(f"{name}: degenerate scale (bounding box {np.round(mesh.extents, 6).tolist()} m)")
    if cfg.decompose and len(mesh.faces) > cfg.max_faces:
        raise ObjectError(f"{name}: {len(mesh.faces):,} triangles, more than the limit of {cfg.max_faces:,} "
                          "(max_faces) for convex decomposition; decimate the mesh first "
                          "(e.g. Blender's Decimate modifier)")
    if not mesh.is_watertight:
        _close_small_holes(mesh)
    if mesh.is_winding_consistent:
        trimesh.repair.fix_inversion(mesh)  # an inside-out closed mesh; inconsistent ones CoACD remeshes
    return mesh


def _scale_to_hand(mesh: trimesh.Trimesh, name: str, extent_range: Sequence[float]) -> float:
    """The factor that brings the longest side into extent_range (metres); says so where it is not 1."""
    ext = mesh.extents
    lo, hi = extent_range
    longest = np.clip(ext.max(), lo, hi)
    if longest != ext.max():
        _note(f"{name}: longest side {ext.max():.4g} m is outside {lo}-{hi} m (extent_range): "
              f"scaled by {longest / ext.max():.4g} to {longest:.4g} m")
    return float(longest / ext.max())


FOOTPRINT_TOL = 0.002  # m: a piece's vertices this close to the object's lowest point are its footprint


def _farthest_points(x: np.ndarray, k: int, chosen: list[int]) -> list[int]:
    """Indices of a farthest-point subset of the rows of x (N, D), grown from ``chosen`` (or, if
    empty, from the row farthest from the mean) to at most k rows (deterministic)."""
    chosen = list(chosen) or [int(np.argmax(np.linalg.norm(x - x.mean(0), axis=1)))]
    dist = np.min([np.linalg.norm(x - x[i], axis=1) for i in chosen], axis=0)
    while len(chosen) < min(k, len(x)):
        chosen.append(int(np.argmax(dist)))
        dist = np.minimum(dist, np.linalg.norm(x - x[chosen[-1]], axis=1))
    return chosen


def _reduce_vertices(points: np.ndarray, k: int, floor_z: float | None = None) -> np.ndarray:
    """Farthest-point subset of at most k hull vertices (deterministic). floor_z: the object's lowest
    z; given, the subset starts from the farthest points (at most k / 3) of the piece's footprint
    (its vertices within FOOTPRINT_TOL of floor_z), which the object stands on."""
    hull = np.asarray(trimesh.convex.convex_hull(points).vertices)
    if len(hull) <= k:
        return hull
    seed = []
    if floor_z is not None:
        foot = np.flatnonzero(hull[:, 2] < floor_z + FOOTPRINT_TOL)
        if len(foot):
            seed = [int(foot[i]) for i in _farthest_points(hull[foot, :2], max(3, k // 3), [])]
    return hull[_farthest_points(hull, k, seed)]


def _hulls(pieces: list[np.ndarray], k: int, keep_footprint: bool) -> list[trimesh.Trimesh]:
    """Convex hulls of at most k vertices of the pieces (V_i, 3) with 4 or more points and a volume."""
    pieces = [p for p in pieces if len(p) >= 4]
    floor_z = min(float(p[:, 2].min()) for p in pieces) if keep_footprint and pieces else None
    hulls = [trimesh.convex.convex_hull(_reduce_vertices(p, k, floor_z)) for p in pieces]
    return [h for h in hulls if h.volume > 1e-9]


def _pieces(mesh: trimesh.Trimesh, cfg: ml_collections.ConfigDict, decimate: bool = True) -> list[np.ndarray]:
    """Convex pieces (V_i, 3) of the mesh: CoACD's (each cut to max_hull_vertices by CoACD where
    ``decimate``, else as CoACD made it), or the mesh's connected components."""
    if cfg.decompose:
        import coacd
        coacd.set_log_level("error")
        parts = coacd.run_coacd(
            coacd.Mesh(mesh.vertices, mesh.faces), threshold=cfg.coacd_threshold,
            max_convex_hull=cfg.max_hulls, decimate=decimate, max_ch_vertex=cfg.max_hull_vertices, seed=0)
        return [np.asarray(v, dtype=np.float64) for v, _ in parts]
    return [np.asarray(c.vertices) for c in mesh.split(only_watertight=False)]


def _framed(hulls: list[trimesh.Trimesh], label: str, cfg: ml_collections.ConfigDict) -> list[trimesh.Trimesh]:
    """The hulls, checked and moved to the object frame convention (bounding-box centre at x = y = 0,
    lowest point at z = 0) on the reduced hulls (what collides and renders), not on the raw mesh."""
    if not hulls:
        raise ObjectError(f"{label}: convex decomposition produced no solid piece")
    if len(hulls) > cfg.max_hulls:
        raise ObjectError(f"{label}: {len(hulls)} convex pieces, more than max_hulls={cfg.max_hulls}")
    pts = np.concatenate([h.vertices for h in hulls])
    lo, hi = pts.min(0), pts.max(0)
    for h in hulls:
        h.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return hulls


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
    return _process_repaired(_repair(mesh, source or name, cfg), name, cfg, source)


def _cache_file(mesh: trimesh.Trimesh, cfg: ml_collections.ConfigDict) -> Path:
    return _cache_dir(cfg) / f"{_cache_key(mesh, cfg)}.npz"


def _process_repaired(mesh: trimesh.Trimesh, name: str, cfg: ml_collections.ConfigDict, source: str,
                      say=_note) -> ObjectAsset:
    """process_mesh of a ``_repair``-ed mesh; say()s how long each object not in the cache took."""
    label = source or name
    cached = _cache_file(mesh, cfg)
    scale = _scale_to_hand(mesh, label, cfg.extent_range)
    if cached.is_file():
        return _load_cached(cached, name, source)
    t0 = time.time()
    remeshed = cfg.decompose and not mesh.is_watertight
    mesh = mesh.copy()
    mesh.apply_scale(scale)

    def solid(pieces: list[np.ndarray], keep_footprint: bool):
        """(hulls in the object frame, com, inertia, rest tilt [deg]) of the pieces."""
        hulls = _framed(_hulls(pieces, cfg.max_hull_vertices, keep_footprint), label, cfg)
        com, inertia = _mass_properties(hulls, cfg.mass)
        return hulls, com, inertia, rest_tilt([h.vertices for h in hulls], com, inertia, cfg.mass)

    hulls, com, inertia, tilt = solid(_pieces(mesh, cfg), False)
    footprint = ""
    if tilt > cfg.max_rest_tilt:  # it topples by itself: cut the pieces again, keeping their footprint
        kept = solid(_pieces(mesh, cfg, decimate=False), True)
        footprint = f"; it toppled ({tilt:.0f} deg in 1 s), with the footprint kept {kept[3]:.0f} deg"
        if kept[3] <= cfg.max_rest_tilt:
            hulls, com, inertia, tilt = kept
    asset = ObjectAsset(
        name=name, hull_vertices=tuple(np.asarray(h.vertices) for h in hulls),
        hull_faces=tuple(np.asarray(h.faces) for h in hulls), mass=float(cfg.mass), com=com,
        inertia=inertia, scale=scale, extent=np.asarray(mesh.extents), source=source)
    _save_cached(cached, asset)
    say(f"{label}: {len(hulls)} convex pieces in {time.time() - t0:.1f} s{footprint}"
          + (" (not watertight: CoACD remeshed it first)" if remeshed else ""))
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


Meshes = list[tuple[str, trimesh.Trimesh, str]]  # (name, mesh, source) of each object


def _checked(items: Meshes, cfg: ml_collections.ConfigDict) -> Meshes:
    """Every (name, mesh, source) with its mesh ``_repair``-ed: all are checked before any is decomposed."""
    return [(name, _repair(mesh, source, cfg), source) for name, mesh, source in items]


def process_objects(selected: Meshes, cfg: ml_collections.ConfigDict | None = None) -> list[ObjectAsset]:
    """The objects of ``select_objects``, processed (convex decomposition, cached). Those not in the
    cache are decomposed in helper processes, one per usable core (``_decompose_all``)."""
    cfg = cfg or default_config()
    todo = [item for item in selected if not _cache_file(item[1], cfg).is_file()]
    if todo:
        _decompose_all(todo, cfg, len(selected))
    return [_process_repaired(mesh, name, cfg, source) for name, mesh, source in selected]


def _decompose_all(todo: Meshes, cfg: ml_collections.ConfigDict, of: int) -> None:
    """Decomposes the (name, mesh, source) items into the cache, in spawned processes (they run no
    jax, so each takes a core of its own, beside a jax process pinned to one), with a progress line
    per object and at least every ``progress.SILENCE_S`` seconds."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from interrep_mjx.platform import usable_cores
    from interrep_mjx.progress import SILENCE_S, Progress

    cores = usable_cores()[:len(todo)]
    _note(f"{len(todo)} of {of} objects are not in the cache ({_cache_dir(cfg)}): convex decomposition, seconds "
          f"to minutes each, in {len(cores)} process(es)")
    ctx = multiprocessing.get_context("spawn")
    free = ctx.Queue()
    for core in cores:
        free.put(core)
    progress = Progress("[objects]", len(todo), every_s=0.0)
    with ProcessPoolExecutor(len(cores), mp_context=ctx, initializer=_take_core, initargs=(free,)) as pool:
        pending = {pool.submit(_decompose_one, item, cfg): item[2] or item[0] for item in todo}
        while pending:
            done, _ = wait(pending, timeout=SILENCE_S, return_when=FIRST_COMPLETED)
            for future in done:
                del pending[future]
                progress(progress.done + 1, future.result())
            if not done:
                progress.waiting("decomposing " + ", ".join(label for f, label in pending.items() if f.running()))


def _take_core(free) -> None:
    """A decomposition process's initializer: it runs on the next free core."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {free.get()})


def _decompose_one(item: tuple[str, trimesh.Trimesh, str], cfg: ml_collections.ConfigDict) -> str:
    """Decomposes one (name, mesh, source) into the cache; returns its line."""
    name, mesh, source = item
    lines = []
    _process_repaired(mesh, name, cfg, source, say=lines.append)
    return lines[0] if lines else f"{source or name}: in the cache"


def load_object_dir(path: str | os.PathLike, cfg: ml_collections.ConfigDict | None = None,
                    names: Sequence[str] | None = None) -> list[ObjectAsset]:
    """Processes every mesh file of a folder (sorted by name); ``names`` filters stems."""
    cfg = cfg or default_config()
    return process_objects(_checked(_folder_meshes(path, names), cfg), cfg)


def default_objects(cfg: ml_collections.ConfigDict | None = None,
                    names: Sequence[str] | None = None) -> list[ObjectAsset]:
    """The embedded procedural object set, processed (``names`` selects a subset)."""
    cfg = cfg or default_config()
    return process_objects(_checked(_embedded_meshes(names), cfg), cfg)


EMBEDDED = "embedded"


class MeshShape(NamedTuple):
    """What ``closest_shapes`` compares: a name and a bounding box (3,) in any unit."""

    name: str
    extent: np.ndarray


def select_objects(spec: str | os.PathLike | None, names: Sequence[str] | None = None,
                   cfg: ml_collections.ConfigDict | None = None,
                   closest_to: dict[str, Sequence[float]] | None = None) -> Meshes:
    """The meshes ``load_objects`` processes, read and checked (ObjectError naming the file) but not
    yet decomposed: (name, repaired mesh, source) of each."""
    cfg = cfg or default_config()
    items = _embedded_meshes(names) if spec is None or str(spec) == EMBEDDED else _folder_meshes(spec, names)
    selected = _checked(items, cfg)
    if closest_to:
        by_name = {item[0]: item for item in selected}
        shapes = [MeshShape(name, mesh.extents) for name, mesh, _ in selected]
        selected = [by_name[s.name] for s in closest_shapes(shapes, closest_to)]
    return selected


def load_objects(spec: str | os.PathLike | None, names: Sequence[str] | None = None,
                 cfg: ml_collections.ConfigDict | None = None,
                 closest_to: dict[str, Sequence[float]] | None = None) -> list[ObjectAsset]:
    """Objects named by a CLI/config value: None or "embedded" -> the procedural set, else a
    folder of meshes; ``names`` keeps only those stems (in the folder's sorted order).

    closest_to: {wanted name: proportions (3,)}: only the ``closest_shapes`` pick among them, in
    the wanted order, chosen on the raw meshes so that only the picked ones are processed.
    """
    return process_objects(select_objects(spec, names, cfg, closest_to), cfg)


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
