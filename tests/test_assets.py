"""Object pipeline: procedural set, convex pieces within MJX limits, mass properties, cache, errors."""

import time

import numpy as np
import pytest
import trimesh

from interrep_mjx.assets import ObjectError, default_config, load_mesh, load_object_dir, process_mesh
from interrep_mjx.assets.procedural import default_object_meshes
from interrep_mjx.assets.stability import rest_tilt


def test_default_set_fits_mjx_and_the_hand(objects):
    cfg = default_config()
    assert len(default_object_meshes()) >= 19
    for o in objects:
        assert 1 <= o.num_hulls <= cfg.max_hulls
        assert all(len(v) <= cfg.max_hull_vertices for v in o.hull_vertices)
        assert o.mass == pytest.approx(0.5)
        pts = np.concatenate(o.hull_vertices)
        assert pts[:, 2].min() == pytest.approx(0.0, abs=1e-9)             # resting on z = 0
        assert np.abs(pts[:, :2].max(0) + pts[:, :2].min(0)).max() < 1e-6   # centred in x, y
        assert cfg.extent_range[0] - 1e-9 <= o.extent.max() <= cfg.extent_range[1] + 1e-9
        assert np.all(np.linalg.eigvalsh(o.inertia) > 0)
        assert np.all(o.com >= pts.min(0)) and np.all(o.com <= pts.max(0))


def test_concave_object_gets_several_pieces(tmp_path):
    # a thick ring: concave, and CoACD splits it in ~2 s (the embedded mug takes ~80 s on a cold cache)
    cfg = default_config()
    cfg.cache_dir = str(tmp_path)
    ring = process_mesh(trimesh.creation.annulus(r_min=0.02, r_max=0.035, height=0.03, sections=12), "ring", cfg)
    assert ring.num_hulls >= 3
    assert all(trimesh.Trimesh(v, f).is_convex for v, f in zip(ring.hull_vertices, ring.hull_faces))


def test_an_object_that_stands_as_a_mesh_stands_as_hulls(tmp_path):
    # an egg on a flat base (8 x 8 x 12.6 cm, base disc 2.6 cm across): 16 farthest points keep the
    # dome and lose the base, and those hulls fall over by themselves; cut again keeping the footprint,
    # they stand (C MuJoCo, 1 s on the floor alone)
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04).vertices
    angle = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    r = np.sqrt(0.04 ** 2 - 0.03 ** 2)
    base = np.stack([r * np.cos(angle), r * np.sin(angle), np.full_like(angle, -0.03)], 1)
    egg = trimesh.convex.convex_hull(np.concatenate([sphere[sphere[:, 2] > -0.03], base]))
    egg.apply_scale([1, 1, 1.8])
    tilts = {}
    for max_tilt in (180.0, 45.0):  # 180: never cut again
        cfg = default_config()
        cfg.decompose, cfg.max_rest_tilt, cfg.cache_dir = False, max_tilt, str(tmp_path / str(max_tilt))
        o = process_mesh(egg, "egg", cfg)
        assert all(len(v) <= cfg.max_hull_vertices for v in o.hull_vertices)
        tilts[max_tilt] = rest_tilt(o.hull_vertices, o.com, o.inertia, o.mass)
    assert tilts[180.0] > 45.0
    assert tilts[45.0] < 5.0


def test_box_inertia_matches_formula():
    cfg = default_config()
    cfg.extent_range = (0.01, 1.0)
    box = process_mesh(trimesh.creation.box((0.04, 0.06, 0.08)), "b", cfg)
    m, (a, b, c) = 0.5, (0.04, 0.06, 0.08)
    np.testing.assert_allclose(np.diag(box.inertia), m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b]),
                               rtol=1e-6)


def test_cache_is_keyed_by_content_and_parameters(tmp_path):
    cfg = default_config()
    cfg.cache_dir = str(tmp_path)
    mesh = trimesh.creation.torus(major_radius=0.03, minor_radius=0.01)
    t0 = time.perf_counter()
    a = process_mesh(mesh, "t", cfg)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = process_mesh(mesh, "t", cfg)
    assert time.perf_counter() - t0 < first / 5
    assert all(np.array_equal(x, y) for x, y in zip(a.hull_vertices, b.hull_vertices))
    cfg.max_hulls = 2
    c = process_mesh(mesh, "t", cfg)
    assert c.num_hulls <= 2 and len(list((tmp_path / "objects").glob("*.npz"))) == 2


def test_bad_meshes_give_clear_errors(tmp_path):
    bad = tmp_path / "broken.stl"
    bad.write_bytes(b"solid x\nfacet garbage\n")
    with pytest.raises(ObjectError, match="broken.stl"):
        load_mesh(bad)
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(ObjectError, match="empty.obj: (empty|unreadable)"):
        load_mesh(empty)
    flat = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], [[0, 1, 2], [1, 3, 2]])
    with pytest.raises(ObjectError, match="flat: degenerate scale"):
        process_mesh(flat, "flat")
    cfg = default_config()
    cfg.update(decompose=False, max_hulls=2)
    three = trimesh.util.concatenate([trimesh.creation.box((0.02,) * 3).apply_translation((x, 0, 0))
                                      for x in (0.0, 0.05, 0.1)])
    with pytest.raises(ObjectError, match="3 convex pieces, more than max_hulls=2"):
        process_mesh(three, "three", cfg)
    with pytest.raises(ObjectError, match="no such object folder"):
        load_object_dir(tmp_path / "absent")
    with pytest.raises(ObjectError, match="no mesh files"):
        load_object_dir(_empty_dir(tmp_path))


def _empty_dir(tmp_path):
    d = tmp_path / "nothing_here"
    d.mkdir()
    return d


def test_objects_not_in_the_cache_are_decomposed_in_helper_processes(tmp_path, capsys):
    """One line per object with its time and the stage's ETA; the pieces land in the cache, where the
    next call finds them without a helper."""
    from interrep_mjx.assets import default_objects
    cfg = default_config()
    cfg.cache_dir = str(tmp_path)
    names = ["box_small", "sphere_small"]
    first = default_objects(cfg, names)
    err = capsys.readouterr().err
    assert "[objects] 2 of 2 objects are not in the cache" in err and " process(es)" in err
    for name in names:
        assert f"procedural:{name}: 1 convex pieces in " in err
    assert "[objects] 1/2, " in err and "[objects] 2/2, " in err and "ETA" in err
    again = default_objects(cfg, names)
    assert capsys.readouterr().err == ""
    assert [o.name for o in again] == names and all(np.array_equal(a.com, b.com) for a, b in zip(first, again))
