"""The embedded default object set: procedural meshes made by this project.

Every mesh is built here from trimesh primitives (no files, no downloads) in
metres, at a size a hand can hold. Names are ``<shape>_<size>`` for the
primitive families (three sizes each) plus a few irregular shapes.
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh import creation, transformations

SIZES = {"small": 0.8, "medium": 1.0, "large": 1.25}


def _pyramid(base: float, height: float) -> trimesh.Trimesh:
    h = base / 2
    pts = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0], [0, 0, height]])
    return trimesh.convex.convex_hull(pts)


def _concat(*parts: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.util.concatenate(parts)


def _moved(mesh: trimesh.Trimesh, xyz=(0.0, 0.0, 0.0), rot=None) -> trimesh.Trimesh:
    mesh = mesh.copy()
    if rot is not None:
        axis, angle = rot
        mesh.apply_transform(transformations.rotation_matrix(angle, axis))
    mesh.apply_translation(xyz)
    return mesh


def _mug() -> trimesh.Trimesh:
    body = creation.annulus(r_min=0.026, r_max=0.032, height=0.08, sections=24)
    bottom = _moved(creation.cylinder(radius=0.032, height=0.008, sections=24), (0, 0, -0.036))
    handle = _moved(
        creation.torus(major_radius=0.022, minor_radius=0.006, major_sections=24, minor_sections=8),
        (0.040, 0, 0), rot=((1, 0, 0), np.pi / 2))
    return _concat(body, bottom, handle)


def _bottle() -> trimesh.Trimesh:
    body = creation.cylinder(radius=0.03, height=0.12, sections=24)
    shoulder = _moved(creation.cone(radius=0.03, height=0.04, sections=24), (0, 0, 0.06))
    neck = _moved(creation.cylinder(radius=0.012, height=0.05, sections=16), (0, 0, 0.09))
    return _concat(body, shoulder, neck)


def _banana() -> trimesh.Trimesh:
    """A curved chain of capsules, lying on the table."""
    parts = []
    for i, t in enumerate(np.linspace(-0.8, 0.8, 5)):
        r = 0.016 - 0.002 * abs(i - 2)
        cap = creation.capsule(height=0.035, radius=r, count=[12, 12])
        parts.append(_moved(cap, (0.07 * np.sin(t), 0.07 * (1 - np.cos(t)), 0), rot=((1, 0, 0), np.pi / 2)))
        parts[-1] = _moved(parts[-1], rot=((0, 0, 1), -t))
    return _concat(*parts)


def _hammer() -> trimesh.Trimesh:
    handle = _moved(creation.cylinder(radius=0.012, height=0.16, sections=16), rot=((0, 1, 0), np.pi / 2))
    head = _moved(creation.box((0.03, 0.09, 0.03)), (0.08, 0, 0))
    return _concat(handle, head)


def drawer_handle() -> trimesh.Trimesh:
    """A U-shaped drawer handle [m]: a 10 cm bar (x) 4 cm in front of the drawer face (-y) on two
    posts; three separate boxes, so one convex piece each without decomposition."""
    bar = _moved(creation.box((0.10, 0.015, 0.015)), (0.0, -0.04, 0.0))
    posts = [_moved(creation.box((0.012, 0.04, 0.012)), (x, -0.02, 0.0)) for x in (-0.044, 0.044)]
    return _concat(bar, *posts)


def default_object_meshes() -> dict[str, trimesh.Trimesh]:
    """Returns the embedded default objects, name -> mesh in metres."""
    meshes: dict[str, trimesh.Trimesh] = {}
    for size, s in SIZES.items():
        meshes[f"box_{size}"] = creation.box((0.05 * s, 0.05 * s, 0.05 * s))
        meshes[f"sphere_{size}"] = creation.icosphere(subdivisions=2, radius=0.03 * s)
        meshes[f"cylinder_{size}"] = creation.cylinder(radius=0.025 * s, height=0.08 * s, sections=20)
        meshes[f"torus_{size}"] = creation.torus(
            major_radius=0.03 * s, minor_radius=0.012 * s, major_sections=24, minor_sections=10)
        meshes[f"pyramid_{size}"] = _pyramid(0.06 * s, 0.06 * s)
    meshes["mug"] = _mug()
    meshes["bottle"] = _bottle()
    meshes["banana"] = _banana()
    meshes["hammer"] = _hammer()
    return meshes
