"""ViT-S/16 encoder in Flax (the MVP architecture) and a ResNet-50 with the same interface.

Both map images (B, H, W, 3) float in [0, 1] to tokens (B, 1 + G*G, C): token 0
is the global feature (ViT: final-LayerNorm CLS token; ResNet: average-pooled
last stage), tokens 1.. are the spatial grid G x G in row-major order (ViT:
14 x 14 patches of 16 px; ResNet-50: 7 x 7 cells of 32 px at 224 x 224).
ImageNet mean/std normalisation happens inside the models.
"""

from __future__ import annotations

from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

IMAGENET_MEAN = jnp.array([0.485, 0.456, 0.406])
IMAGENET_STD = jnp.array([0.229, 0.224, 0.225])


def normalize(images: jax.Array) -> jax.Array:
    return (images - IMAGENET_MEAN) / IMAGENET_STD


class Attention(nn.Module):
    dim: int
    heads: int
    dtype: Any = jnp.float32
    attention_impl: str | None = None  # None: XLA; "cudnn": fused flash attention on GPU

    @nn.compact
    def __call__(self, x):
        b, n, _ = x.shape
        qkv = nn.Dense(3 * self.dim, dtype=self.dtype, name="qkv")(x)
        q, k, v = jnp.split(qkv.reshape(b, n, 3, self.heads, self.dim // self.heads), 3, axis=2)
        out = jax.nn.dot_product_attention(q[:, :, 0], k[:, :, 0], v[:, :, 0],
                                           implementation=self.attention_impl)
        return nn.Dense(self.dim, dtype=self.dtype, name="proj")(out.reshape(b, n, self.dim))


class Block(nn.Module):
    dim: int
    heads: int
    mlp_ratio: float = 4.0
    dtype: Any = jnp.float32
    attention_impl: str | None = None

    @nn.compact
    def __call__(self, x):
        ln = lambda name: nn.LayerNorm(epsilon=1e-6, dtype=self.dtype, name=name)
        x = x + Attention(self.dim, self.heads, self.dtype, self.attention_impl, name="attn")(ln("norm1")(x))
        h = nn.Dense(int(self.dim * self.mlp_ratio), dtype=self.dtype, name="fc1")(ln("norm2")(x))
        h = nn.Dense(self.dim, dtype=self.dtype, name="fc2")(nn.gelu(h, approximate=False))
        return x + h


class ViT(nn.Module):
    """ViT-S/16 (MVP): patch 16, width 384, depth 12, 12 heads, MLP 4, qkv bias, LN eps 1e-6,
    learned position embedding, CLS token, final LN. images (B, 224, 224, 3) -> (B, 197, 384)."""

    img_size: int = 224
    patch: int = 16
    dim: int = 384
    depth: int = 12
    heads: int = 12
    mlp_ratio: float = 4.0
    dtype: Any = jnp.float32
    attention_impl: str | None = None

    @property
    def grid(self) -> int:
        return self.img_size // self.patch

    @nn.compact
    def __call__(self, images: jax.Array, keep: jax.Array | None = None) -> jax.Array:
        """images (B, H, W, 3) in [0, 1]. keep: optional (B, K) indices of the patches to encode
        (MAE pretraining); returns (B, 1 + K, dim), else (B, 1 + G*G, dim)."""
        if images.shape[1] != self.img_size or images.shape[2] != self.img_size:
            raise ValueError(f"ViT expects {self.img_size}x{self.img_size} images, got {images.shape[1:3]}")
        x = normalize(images).astype(self.dtype)
        x = nn.Conv(self.dim, (self.patch, self.patch), strides=self.patch, padding="VALID",
                    dtype=self.dtype, name="patch_embed")(x)
        b = x.shape[0]
        x = x.reshape(b, -1, self.dim)
        n = x.shape[1]
        pos = self.param("pos_embed", nn.initializers.normal(0.02), (1, n + 1, self.dim))
        cls = self.param("cls_token", nn.initializers.normal(0.02), (1, 1, self.dim))
        x = x + pos[:, 1:].astype(self.dtype)
        if keep is not None:
            x = jnp.take_along_axis(x, keep[..., None], axis=1)
        cls = (cls + pos[:, :1]).astype(self.dtype)
        x = jnp.concatenate([jnp.broadcast_to(cls, (b, 1, self.dim)), x], axis=1)
        for i in range(self.depth):
            x = Block(self.dim, self.heads, self.mlp_ratio, self.dtype, self.attention_impl,
                      name=f"blocks_{i}")(x)
        return nn.LayerNorm(epsilon=1e-6, dtype=self.dtype, name="norm")(x).astype(jnp.float32)


class Bottleneck(nn.Module):
    planes: int
    stride: int = 1
    downsample: bool = False
    dtype: Any = jnp.float32

    @nn.compact
    def __call__(self, x):
        conv = lambda f, k, s, name: nn.Conv(f, (k, k), strides=s, padding=[(k // 2, k // 2)] * 2,
                                              use_bias=False, dtype=self.dtype, name=name)
        bn = lambda name: nn.BatchNorm(use_running_average=True, epsilon=1e-5, dtype=self.dtype, name=name)
        y = nn.relu(bn("bn1")(conv(self.planes, 1, 1, "conv1")(x)))
        y = nn.relu(bn("bn2")(conv(self.planes, 3, self.stride, "conv2")(y)))
        y = bn("bn3")(conv(self.planes * 4, 1, 1, "conv3")(y))
        if self.downsample:
            x = bn("downsample_1")(conv(self.planes * 4, 1, self.stride, "downsample_0")(x))
        return nn.relu(x + y)


class ResNet50(nn.Module):
    """torchvision ResNet-50 (eval-mode BatchNorm). images (B, H, W, 3) -> (B, 1 + G*G, 2048):
    token 0 = average-pooled layer4, tokens 1.. = layer4 cells (G = H / 32)."""

    dtype: Any = jnp.float32

    @nn.compact
    def __call__(self, images: jax.Array) -> jax.Array:
        x = normalize(images).astype(self.dtype)
        x = nn.Conv(64, (7, 7), strides=2, padding=[(3, 3), (3, 3)], use_bias=False, dtype=self.dtype,
                    name="conv1")(x)
        x = nn.relu(nn.BatchNorm(use_running_average=True, epsilon=1e-5, dtype=self.dtype, name="bn1")(x))
        x = nn.max_pool(x, (3, 3), strides=(2, 2), padding=[(1, 1), (1, 1)])
        for i, (planes, blocks) in enumerate(zip((64, 128, 256, 512), (3, 4, 6, 3))):
            for j in range(blocks):
                stride = 2 if (j == 0 and i > 0) else 1
                x = Bottleneck(planes, stride, j == 0, self.dtype, name=f"layer{i + 1}_{j}")(x)
        b, g, _, c = x.shape
        cells = x.reshape(b, g * g, c)
        return jnp.concatenate([cells.mean(1, keepdims=True), cells], 1).astype(jnp.float32)
