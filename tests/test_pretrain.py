"""MAE pretraining on rendered scenes: the reconstruction loss falls; weights round-trip via orbax."""

import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.vision.encoder import _restore, save_encoder
from interrep_mjx.vision.pretrain import MAEDecoder, patchify, pretrain, scene_image_sampler
from interrep_mjx.vision.vit import ViT


def test_patchify_layout():
    img = jnp.arange(2 * 32 * 32 * 3, dtype=jnp.float32).reshape(2, 32, 32, 3)
    p = patchify(img, 16)
    assert p.shape == (2, 4, 768)
    np.testing.assert_array_equal(np.asarray(p[0, 1, :3]), np.asarray(img[0, 0, 16]))  # patch (0, 1) starts at column 16


def test_mae_loss_falls_on_rendered_scenes(tmp_path, objects):
    enc = ViT(img_size=32, dim=32, depth=1, heads=2)
    dec = MAEDecoder(4, 768, dim=16, depth=1, heads=2)
    sample = scene_image_sampler(32, objects)
    images = sample(jax.random.PRNGKey(0), 4)
    assert images.shape == (4, 32, 32, 3) and float(images.std()) > 0.02  # real, varied renders
    variables, losses = pretrain(60, 8, 3e-3, jax.random.PRNGKey(1), enc, dec, sample, log=lambda m: None)
    assert losses[-10:].mean() < 0.8 * losses[:10].mean(), losses
    save_encoder(tmp_path / "w", variables)
    back = _restore(tmp_path / "w", variables)
    for a, b in zip(jax.tree.leaves(variables), jax.tree.leaves(back)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
