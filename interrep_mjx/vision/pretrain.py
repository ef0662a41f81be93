"""MAE pretraining of the ViT-S/16 encoder on images rendered by our own renderer.

MVP's weights are gone, so the project trains its own: masked autoencoding (He et
al. 2022) with 75 % of the patches masked, on images of the grasp scene with random
hand joint angles, arm poses, objects and object poses (rendered on device in the
same program), plus any image folder passed with --images.

  python -m interrep_mjx.vision.pretrain --steps 2000 --batch 256 --out weights/vit_s16_mae
  (train.py --encoder weights/vit_s16_mae, or the default path, then uses the weights)

Writes the encoder variables (orbax), loss_curve.json and loss_curve.png beside them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

from interrep_mjx.vision.vit import Block, ViT


class MAEDecoder(nn.Module):
    """Light decoder: visible tokens + mask tokens -> per-patch pixels (B, G*G, p*p*3)."""

    num_patches: int
    patch_dim: int
    dim: int = 192
    depth: int = 2
    heads: int = 6

    @nn.compact
    def __call__(self, latent, keep):
        b = latent.shape[0]
        x = nn.Dense(self.dim, name="embed")(latent)
        mask_token = self.param("mask_token", nn.initializers.normal(0.02), (1, 1, self.dim))
        full = jnp.broadcast_to(mask_token, (b, self.num_patches, self.dim))
        full = jax.vmap(lambda f, i, v: f.at[i].set(v))(full, keep, x[:, 1:])
        pos = self.param("pos", nn.initializers.normal(0.02), (1, self.num_patches, self.dim))
        y = jnp.concatenate([x[:, :1], full + pos], 1)
        for i in range(self.depth):
            y = Block(self.dim, self.heads, name=f"block_{i}")(y)
        y = nn.LayerNorm(epsilon=1e-6, name="norm")(y)
        return nn.Dense(self.patch_dim, name="pred")(y[:, 1:])


def patchify(images: jax.Array, p: int) -> jax.Array:
    """(B, H, W, 3) -> (B, (H/p)*(W/p), p*p*3), row-major patches."""
    b, h, w, c = images.shape
    x = images.reshape(b, h // p, p, w // p, p, c).transpose(0, 1, 3, 2, 4, 5)
    return x.reshape(b, (h // p) * (w // p), p * p * c)


def mae_loss(enc: ViT, dec: MAEDecoder, params, images, key, mask_ratio: float = 0.75):
    """Mean squared error on the masked patches (per-patch normalised targets, as MAE)."""
    b = images.shape[0]
    n = (enc.img_size // enc.patch) ** 2
    n_keep = int(round(n * (1 - mask_ratio)))
    order = jnp.argsort(jax.random.uniform(key, (b, n)), axis=1)
    keep, masked = order[:, :n_keep], order[:, n_keep:]
    latent = enc.apply(params["enc"], images, keep)
    pred = dec.apply(params["dec"], latent, keep)
    target = patchify(images, enc.patch)
    target = (target - target.mean(-1, keepdims=True)) / (target.std(-1, keepdims=True) + 1e-6)
    err = ((pred - target) ** 2).mean(-1)
    m = jnp.zeros((b, n)).at[jnp.arange(b)[:, None], masked].set(1.0)
    return (err * m).sum() / m.sum()


def scene_image_sampler(image_size: int, objects=None):
    """Returns (sample(key, batch) -> images (B, S, S, 3)) rendering random grasp scenes."""
    from mujoco import mjx

    from interrep_mjx.assets import default_objects
    from interrep_mjx.envs import make_env
    from interrep_mjx.render import Renderer

    env = make_env("adroit_grasp", objects or default_objects())
    ren = Renderer.for_env(env, image_size, image_size)
    mj = env.mj_model
    lo, hi = (jnp.asarray(x) for x in mj.jnt_range[: env.num_pro].T)

    def one(key):
        k1, k2, k3 = jax.random.split(key, 3)
        state = env.reset(k1)
        q = state.data.qpos
        hand = jax.random.uniform(k2, (env.num_pro,), minval=lo, maxval=hi)
        blend = jax.random.uniform(k3, (env.num_pro,))  # mix random and reset poses: varied views
        q = q.at[: env.num_pro].set(blend * hand + (1 - blend) * q[: env.num_pro])
        data = mjx.kinematics(env.bank.model(state.info["object_id"]), state.data.replace(qpos=q))
        return ren.render_data(data, state.info["object_id"])[0]

    return jax.jit(lambda key, b: jax.vmap(one)(jax.random.split(key, b)), static_argnums=1)


def folder_images(path: str, image_size: int) -> np.ndarray:
    from PIL import Image
    files = sorted(p for p in Path(path).rglob("*") if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    if not files:
        raise SystemExit(f"--images: no PNG/JPEG files under {path}")
    return np.stack([np.asarray(Image.open(f).convert("RGB").resize((image_size, image_size))) / 255.0
                     for f in files]).astype(np.float32)


def pretrain(steps: int, batch: int, lr: float, key: jax.Array, enc: ViT, dec: MAEDecoder, sample,
             extra: np.ndarray | None = None, log_every: int = 50, log=print, max_seconds: float | None = None):
    """Runs MAE pretraining (at most ``max_seconds`` of wall time when given); returns
    (encoder variables, losses (steps run,))."""
    k_enc, k_dec, key = jax.random.split(key, 3)
    x0 = jnp.zeros((1, enc.img_size, enc.img_size, 3))
    n = (enc.img_size // enc.patch) ** 2
    keep0 = jnp.zeros((1, n // 4), jnp.int32)
    params = {"enc": enc.init(k_enc, x0), "dec": None}
    params["dec"] = dec.init(k_dec, enc.apply(params["enc"], x0, keep0), keep0)
    sched = optax.warmup_cosine_decay_schedule(0.0, lr, max(steps // 20, 1), max(steps, 2))
    opt = optax.adamw(sched, b2=0.95, weight_decay=0.05)
    state = opt.init(params)

    @jax.jit
    def update(params, state, images, k):
        loss, g = jax.value_and_grad(lambda p: mae_loss(enc, dec, p, images, k))(params)
        upd, state = opt.update(g, state, params)
        return optax.apply_updates(params, upd), state, loss

    losses, t0 = [], time.time()
    for i in range(steps):
        key, k_img, k_mask, k_pick = jax.random.split(key, 4)
        images = sample(k_img, batch)
        if extra is not None and len(extra):
            pick = jax.random.randint(k_pick, (batch // 2,), 0, len(extra))
            images = images.at[: batch // 2].set(jnp.asarray(extra)[pick])
        params, state, loss = update(params, state, images, k_mask)
        losses.append(float(loss))
        if (i + 1) % log_every == 0 or i == steps - 1:
            log(f"[pretrain] step {i + 1}/{steps} loss {np.mean(losses[-log_every:]):.4f} "
                f"({(i + 1) * batch / (time.time() - t0):.0f} images/s)")
        if max_seconds is not None and time.time() - t0 > max_seconds:
            log(f"[pretrain] time limit: stopping after step {i + 1}")
            break
    return params["enc"], np.asarray(losses)


def main(argv=None) -> None:
    """python -m interrep_mjx.vision.pretrain; a bad input ends in one line on stderr (``run_cli``)."""
    from interrep_mjx.cli.common import run_cli
    run_cli("pretrain", _pretrain_main, argv)


def _pretrain_main(argv: list[str]) -> None:
    from interrep_mjx.cli.common import add_debug_flag, check_ranges
    from interrep_mjx.vision.encoder import default_weights_path, save_compact, save_encoder

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--lr", type=float, default=1.5e-4)
    p.add_argument("--image_size", type=int, default=224)
    p.add_argument("--images", default=None, help="optional folder of extra training images")
    p.add_argument("--out", default=str(default_weights_path()))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--compact", default=None, help="also write the weights as a compact int8 .npz (save_compact)")
    p.add_argument("--tiny", action="store_true", help="depth-2, width-64 ViT (tests, smoke runs)")
    p.add_argument("--bf16", action="store_true", help="bf16 encoder compute (fp32 parameters; GPU)")
    p.add_argument("--max_minutes", type=float, default=None, help="stop early (weights are still saved)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    check_ranges(p, args, dict(steps=1, batch=2 if args.images else 1), ("lr", "max_minutes"), dict(image_size=16))
    if args.images and not Path(args.images).is_dir():
        p.error(f"--images: no such folder: {args.images}")
    if Path(args.out).is_file():
        p.error(f"--out {args.out}: a file; the weights are an orbax checkpoint folder")
    extra = folder_images(args.images, args.image_size) if args.images else None
    enc = ViT(img_size=args.image_size, dtype=jnp.bfloat16 if args.bf16 else jnp.float32,
              **(dict(dim=64, depth=2, heads=4) if args.tiny else {}))
    dec = MAEDecoder((args.image_size // 16) ** 2, 16 * 16 * 3, **(dict(dim=32, depth=1, heads=2) if args.tiny else {}))
    sample = scene_image_sampler(args.image_size)
    variables, losses = pretrain(args.steps, args.batch, args.lr, jax.random.PRNGKey(args.seed), enc, dec, sample,
                                 extra, log_every=max(1, min(50, args.steps // 10)),
                                 max_seconds=None if args.max_minutes is None else 60 * args.max_minutes)
    out = Path(args.out)
    save_encoder(out, variables)
    if args.compact:
        save_compact(args.compact, variables)
        print(f"wrote compact int8 encoder weights to {args.compact}", file=sys.stderr)
    curve = dict(steps=len(losses), batch=args.batch, bf16=args.bf16, lr=args.lr, device=jax.devices()[0].device_kind,
                 tiny=args.tiny, loss=losses.tolist())
    out.with_name(out.name + "_loss_curve.json").write_text(json.dumps(curve))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        plt.figure(figsize=(5, 3.2))
        plt.plot(losses)
        plt.xlabel("step")
        plt.ylabel("MAE loss (masked patches)")
        plt.title(f"MAE pretraining{' (tiny ViT)' if args.tiny else ''}, {args.image_size} px, "
                  f"batch {args.batch}, {curve['device']}")
        plt.tight_layout()
        plt.savefig(out.with_name(out.name + "_loss_curve.png"), dpi=120)
    except ImportError:
        pass
    print(f"wrote encoder weights to {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
