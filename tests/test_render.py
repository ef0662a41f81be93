"""Ray-cast renderer: analytic scenes, MuJoCo's own renderer as reference, batching."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from interrep_mjx.render import BACKGROUND, HAND, OBJECT, OTHER, Renderer
from interrep_mjx.render.reference import mujoco_reference

ANALYTIC = """
<mujoco>
  <worldbody>
    <camera name="cam" pos="0 0 0" fovy="60"/>
    <geom name="ball" type="sphere" size="0.1" pos="0 0 -1" rgba="1 0 0 1"/>
    <geom name="brick" type="box" size="0.05 0.05 0.05" pos="0.3 0 -1" rgba="0 1 0 1"/>
    <geom name="rod" type="capsule" size="0.02 0.1" pos="-0.3 0 -1" euler="0 90 0" rgba="0 0 1 1"/>
  </worldbody>
</mujoco>"""

SQUARE = np.array([[[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0]],
                   [[-0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]])[None]  # (1, 2, 3, 3)


def _analytic(size=65):
    m = mujoco.MjModel.from_xml_string(ANALYTIC)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ren = Renderer(m, SQUARE, np.ones((1, 2), bool), np.array([[1, 1, 0, 1.0]]), np.array([-1]), 0,
                   width=size, height=size, camera="cam", hand_root=None, window=size)
    return m, d, ren


def test_analytic_depths_and_ids():
    m, d, ren = _analytic()
    # the square object sits 2 m away, up and right of the ball, facing the camera
    obj_pos = jnp.array([0.0, 0.35, -2.0])
    rgb, depth, seg, label = jax.jit(ren.render)(jnp.asarray(d.geom_xpos),
                                                 jnp.asarray(d.geom_xmat.reshape(-1, 3, 3)),
                                                 obj_pos, jnp.eye(3), 0)
    depth, seg, label = map(np.asarray, (depth, seg, label))
    uv = lambda p: (int(32 + ren.camera.focal * p[0] / -p[2]), int(32 - ren.camera.focal * p[1] / -p[2]))
    u, v = uv((0, 0, -1))
    assert seg[v, u] == 0 and label[v, u] == OTHER
    np.testing.assert_allclose(depth[v, u], 0.9, atol=1e-4)            # sphere front at z = -0.9
    u, v = uv((0.3, 0, -1))
    assert seg[v, u] == 1
    np.testing.assert_allclose(depth[v, u], 0.95, atol=1e-4)           # box face at z = -0.95
    u, v = uv((-0.3, 0, -1))
    assert seg[v, u] == 2
    np.testing.assert_allclose(depth[v, u], 0.98, atol=2e-3)           # capsule (r 2 cm) front
    u, v = uv((0.0, 0.35, -2.0))
    assert label[v, u] == OBJECT and seg[v, u] == -1
    np.testing.assert_allclose(depth[v, u], 2.0, atol=1e-4)
    assert label[0, 0] == BACKGROUND and depth[0, 0] == ren.look.far
    # the sphere's image is a disc of the projected radius (f * r / sqrt(d^2 - r^2))
    r_px = ren.camera.focal * 0.1 / np.sqrt(1 - 0.01)
    area = (seg == 0).sum()
    assert abs(area - np.pi * r_px ** 2) < 2 * np.pi * r_px, (area, np.pi * r_px ** 2)
    # Lambert shading: the sphere is brightest where its normal faces the light
    red = np.asarray(rgb)[..., 0][seg == 0]
    assert red.max() > red.min() + 0.3


def test_unsupported_geoms_are_refused():
    xml = ANALYTIC.replace('type="sphere" size="0.1"', 'type="cylinder" size="0.1 0.1"')
    m = mujoco.MjModel.from_xml_string(xml)
    with pytest.raises(ValueError, match="cylinder|CYLINDER"):
        Renderer(m, SQUARE, np.ones((1, 2), bool), np.ones((1, 4)), np.array([-1]), 0, 32, 32, "cam",
                 hand_root=None)


def _adroit_pose(env):
    mj = env.bank.mj_models[1]
    d = mujoco.MjData(mj)
    d.qpos[:30] = np.r_[0.0, 0.05, 0.17, 0.25, 0.1, 0.0, 0.3 * np.ones(24)]
    d.qpos[30:33] = [0.02, -0.02, 0.0]
    d.qpos[33:37] = [np.cos(0.3), 0, 0, np.sin(0.3)]
    mujoco.mj_forward(mj, d)
    return mj, d


def test_matches_mujoco_renderer(env):
    mj, d = _adroit_pose(env)
    size = 64
    try:
        _, ref_depth, ref_label = mujoco_reference(mj, d, env.bank.slot_geoms, size)
    except RuntimeError as e:  # no OpenGL (OSMesa/EGL) on this machine
        pytest.skip(str(e))
    ren = Renderer.for_env(env, size, size)
    _, depth, _, label = jax.jit(ren.render)(
        jnp.asarray(d.geom_xpos), jnp.asarray(d.geom_xmat.reshape(-1, 3, 3)),
        jnp.asarray(d.xpos[ren.object_body]), jnp.asarray(d.xmat[ren.object_body].reshape(3, 3)), 1)
    depth, label = np.asarray(depth), np.asarray(label)
    assert (ref_label == HAND).sum() > 20 and (ref_label == OBJECT).sum() > 10
    pad = np.pad(ref_label, 1, mode="edge")
    interior = np.all([pad[1 + dv:size + 1 + dv, 1 + du:size + 1 + du] == ref_label
                       for dv in (-1, 0, 1) for du in (-1, 0, 1)], axis=0)
    assert (label == ref_label)[interior].mean() >= 0.99
    both = (label != BACKGROUND) & (ref_label != BACKGROUND)
    assert (np.abs(depth - ref_depth)[both] < 2e-3).mean() >= 0.99


def test_vmap_over_worlds_equals_single(env, vreset, vstep):
    ren = Renderer.for_env(env, 48, 48)
    s = vreset(jax.random.split(jax.random.PRNGKey(0), 3), jnp.array([0, 1, 1]))
    a = jnp.zeros((3, env.action_size)).at[:, 1].set(1.0).at[:, 2].set(-1.0)  # hand up and back
    for _ in range(10):  # (at reset the hand hides the object from the fixed camera)
        s = vstep(s, a)
    batched = jax.jit(jax.vmap(ren.render_data))(s.data, s.info["object_id"])
    one = jax.jit(ren.render_data)(jax.tree.map(lambda x: x[2], s.data), s.info["object_id"][2])
    # the batched and single programs fuse differently: allow float noise on a few grazing rays
    for b, o in zip(batched, one):
        diff = np.abs(np.asarray(b[2], np.float64) - np.asarray(o, np.float64))
        assert (diff > 1e-3).mean() < 0.002 and np.median(diff) < 1e-5
    assert (np.asarray(batched[3]) == OBJECT).any() and (np.asarray(batched[3]) == HAND).any()
