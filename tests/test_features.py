"""InterRep and baseline features against plain NumPy loops."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.features import (interrep, object_patch_mean, patch_index, sample_pixels, visual_dim,
                                   visual_feature)

H, G, C = 224, 14, 8  # image size, token grid, token width (small C keeps tests fast)


def _random_scene(seed, hand_px=300, obj_px=500):
    rng = np.random.default_rng(seed)
    label = np.zeros((H, H), np.int32)
    label.ravel()[rng.choice(H * H, hand_px, replace=False)] = 1
    free = np.flatnonzero(label.ravel() == 0)
    label.ravel()[rng.choice(free, obj_px, replace=False)] = 2
    tokens = rng.normal(size=(1 + G * G, C)).astype(np.float32)
    depth = rng.uniform(0.5, 1.5, (H, H)).astype(np.float32)
    return tokens, label, depth


def _numpy_interrep(tokens, label, depth, key, m, n, space, focal):
    """Eq. 3-4 with explicit loops, on the same sampled pixels."""
    k1, k2 = jax.random.split(key)
    huv, hok = map(np.asarray, sample_pixels(k1, jnp.asarray(label == 1), m))
    ouv, ook = map(np.asarray, sample_pixels(k2, jnp.asarray(label == 2), n))
    if not hok.any() or not ook.any():
        return tokens[0]

    def point(uv):
        u, v = uv
        if space == "image":
            return np.array([u, v], float)
        z = depth[v, u]
        return np.array([(u + 0.5 - H / 2) / focal * z, (H / 2 - v - 0.5) / focal * z, -z])

    picked = []
    for i in range(m):
        if not hok[i]:
            continue
        best, best_d = None, np.inf
        for j in range(n):
            if ook[j]:
                d = np.sum((point(huv[i]) - point(ouv[j])) ** 2)
                if d < best_d:
                    best, best_d = ouv[j], d
        u, v = best
        picked.append(tokens[1 + (v // 16) * G + (u // 16)])
    return np.mean(picked, axis=0)


def test_sample_pixels_from_mask_only():
    mask = np.zeros((H, H), bool)
    mask[10:14, 20:25] = True  # 20 pixels
    uv, ok = sample_pixels(jax.random.PRNGKey(0), jnp.asarray(mask), 32)
    uv, ok = np.asarray(uv), np.asarray(ok)
    assert ok.sum() == 20 and not ok[20:].any()
    assert mask[uv[ok, 1], uv[ok, 0]].all()
    assert len({tuple(p) for p in uv[ok]}) == 20  # distinct


@pytest.mark.parametrize("space", ["image", "3d"])
def test_interrep_matches_numpy_loops(space):
    focal = 270.4
    for seed in range(3):
        tokens, label, depth = _random_scene(seed)
        key = jax.random.PRNGKey(seed)
        got = interrep(jnp.asarray(tokens), jnp.asarray(label), jnp.asarray(depth), key, 16, 64, space, focal)
        want = _numpy_interrep(tokens, label, depth, key, 16, 64, space, focal)
        np.testing.assert_allclose(np.asarray(got), want, rtol=1e-5, atol=1e-6)


def test_fallback_to_global_feature():
    tokens, label, depth = _random_scene(0)
    key = jax.random.PRNGKey(0)
    for lab in (np.where(label == 1, 0, label), np.where(label == 2, 0, label)):  # no hand / no object
        out = interrep(jnp.asarray(tokens), jnp.asarray(lab), jnp.asarray(depth), key, 16, 64)
        np.testing.assert_array_equal(np.asarray(out), tokens[0])
        np.testing.assert_array_equal(np.asarray(object_patch_mean(jnp.asarray(tokens), jnp.zeros((H, H), int))),
                                      tokens[0])


@pytest.mark.parametrize("space", ["image", "3d"])
def test_hand_on_one_side_selects_that_side(space):
    """Object spans patch columns 4-9; a hand touching its left side selects column-4 patches."""
    label = np.zeros((H, H), np.int32)
    label[64:128, 64:160] = 2        # object: rows 4-7, columns 4-9 in patch units
    label[80:112, 40:62] = 1         # hand just left of it
    depth = np.full((H, H), 1.0, np.float32)
    tokens = np.zeros((1 + G * G, C), np.float32)
    for r in range(G):
        for c in range(G):
            tokens[1 + r * G + c, 0] = c  # token value = its patch column
    out = interrep(jnp.asarray(tokens), jnp.asarray(label), jnp.asarray(depth), jax.random.PRNGKey(1),
                   32, 256, space, 270.0)
    assert float(out[0]) == pytest.approx(4.0)
    label_right = np.zeros_like(label)
    label_right[64:128, 64:160] = 2
    label_right[80:112, 162:190] = 1  # hand on the right side -> column 9
    out = interrep(jnp.asarray(tokens), jnp.asarray(label_right), jnp.asarray(depth), jax.random.PRNGKey(1),
                   32, 256, space, 270.0)
    assert float(out[0]) == pytest.approx(9.0)


def test_object_patch_mean_matches_numpy():
    tokens, label, _ = _random_scene(5, obj_px=40)
    got = np.asarray(object_patch_mean(jnp.asarray(tokens), jnp.asarray(label)))
    patches = {1 + (v // 16) * G + (u // 16) for v, u in zip(*np.nonzero(label == 2))}
    np.testing.assert_allclose(got, tokens[sorted(patches)].mean(0), rtol=1e-5, atol=1e-6)


def test_patch_index_formula():
    uv = jnp.array([[0, 0], [15, 15], [16, 0], [0, 16], [223, 223]])
    assert np.asarray(patch_index(uv, 224, 14)).tolist() == [1, 1, 2, 15, 196]


@pytest.mark.parametrize("name", ["mvp_glo", "mvp_obj", "mvp_glo_loc", "interrep"])
def test_jit_vmap_equals_per_item(name):
    scenes = [_random_scene(s) for s in range(4)]
    tokens, labels, depths = (jnp.asarray(np.stack(x)) for x in zip(*scenes))
    keys = jax.random.split(jax.random.PRNGKey(9), 4)
    f = lambda t, lb, d, k: visual_feature(name, t, lb, d, k, 16, 64)
    batched = np.asarray(jax.jit(jax.vmap(f))(tokens, labels, depths, keys))
    assert batched.shape == (4, visual_dim(name, C))
    for i in range(4):
        np.testing.assert_allclose(batched[i], np.asarray(f(tokens[i], labels[i], depths[i], keys[i])),
                                   rtol=1e-5, atol=1e-6)
