"""Frozen image encoders behind one interface: images (B, H, W, 3) in [0, 1] -> tokens (B, T, C).

Weights: a path to an orbax checkpoint written by ``vision.pretrain`` (or by
``save_encoder``), a compact ``.npz`` (``save_compact``: int8 per output channel, a quarter of
the size, the same on every machine), a PyTorch ``.pth`` (timm/MVP ViT or torchvision ResNet-50),
"default" (the user's own MAE pretraining if present, else at 224 px the project's shipped int8 MAE
weights, else random init with a loud warning), or None (random init).
"""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path
from typing import Any, Callable

import jax
import jax.numpy as jnp

from interrep_mjx.vision.checkpoints import (CheckpointError, first_errors, read_torch_state_dict,
                                             resnet50_from_torch, vit_from_torch)
from interrep_mjx.vision.vit import ResNet50, ViT

ENCODERS = ("vit_s16", "resnet50")


WEIGHTS_DIR = Path(__file__).resolve().parents[2] / "weights"  # in the repository
SHIPPED_WEIGHTS = WEIGHTS_DIR / "vit_s16_mae_int8.npz"  # the project's MAE weights (`gpu_session.sh weights`)
SHIPPED_IMAGE_SIZE = 224  # the size they were pretrained at (their position embeddings fit no other)


def default_weights_path() -> Path:
    """Where ``vision.pretrain`` writes: $INTERREP_MJX_WEIGHTS, else weights/vit_s16_mae in the repository."""
    env = os.environ.get("INTERREP_MJX_WEIGHTS")
    return Path(env) if env else WEIGHTS_DIR / "vit_s16_mae"


def _default_weights(image_size: int) -> tuple[Path | None, str]:
    """The ViT-S/16 weights ``"default"`` names at image_size, or None and why there are none."""
    own = default_weights_path()
    if own.exists():
        return own, ""
    if SHIPPED_WEIGHTS.is_file() and image_size == SHIPPED_IMAGE_SIZE:
        return SHIPPED_WEIGHTS, ""
    shipped = (f"; the shipped ones ({SHIPPED_WEIGHTS.name}) are for {SHIPPED_IMAGE_SIZE} px, not {image_size}"
               if SHIPPED_WEIGHTS.is_file() else "")
    return None, f"no pretrained vit_s16 weights at {own}{shipped}"


@dataclasses.dataclass(frozen=True)
class Encoder:
    """A frozen encoder. ``apply(variables, images) -> tokens``; ``__call__`` binds the variables."""

    kind: str
    module: Any
    variables: Any
    dim: int
    grid: int
    image_size: int
    source: str

    def __call__(self, images: jax.Array) -> jax.Array:
        return self.module.apply(jax.lax.stop_gradient(self.variables), images)


def _module(kind: str, dtype, attention: str | None, image_size: int):
    if kind == "vit_s16":
        return ViT(img_size=image_size, dtype=dtype, attention_impl=attention), 384, image_size // 16
    if kind == "resnet50":
        return ResNet50(dtype=dtype), 2048, image_size // 32
    raise ValueError(f"unknown encoder {kind!r}; have {list(ENCODERS)}")


def save_encoder(path: str | Path, variables: Any) -> None:
    """Writes encoder variables as an orbax checkpoint (directory)."""
    import orbax.checkpoint as ocp
    path = Path(path).resolve()
    ckpt = ocp.StandardCheckpointer()
    ckpt.save(path, variables, force=True)
    ckpt.wait_until_finished()


QUANTIZE_MIN_SIZE = 65536  # leaves at least this large (kernels) are stored as int8; the rest as float32


def _leaf_name(path) -> str:
    return "/".join(str(getattr(k, "key", getattr(k, "idx", k))) for k in path)


def save_compact(path: str | Path, variables: Any) -> None:
    """Writes encoder variables as one ``.npz``: every leaf of at least QUANTIZE_MIN_SIZE entries as
    int8 with one float32 scale per output channel (its last axis; max |w| / 127), the rest as float32.
    A ViT-S/16 takes 22 MB (88 MB in float32); the error per weight is at most half its channel's scale."""
    import numpy as np
    arrays = {}
    for key, leaf in jax.tree_util.tree_flatten_with_path(variables)[0]:
        w = np.asarray(leaf, np.float32)
        name = _leaf_name(key)
        if w.size >= QUANTIZE_MIN_SIZE and w.ndim >= 2:
            scale = np.abs(w.reshape(-1, w.shape[-1])).max(axis=0) / 127.0
            scale = np.where(scale > 0, scale, 1.0).astype(np.float32)
            arrays[f"q:{name}"] = np.clip(np.round(w / scale), -127, 127).astype(np.int8)
            arrays[f"s:{name}"] = scale
        else:
            arrays[f"f:{name}"] = w
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)


def _restore_compact(path: Path, like: Any) -> Any:
    """The variables of ``save_compact``'s file, dequantized to float32 in the structure of ``like``."""
    import numpy as np
    try:
        z = dict(np.load(path))
    except Exception as e:
        raise CheckpointError(f"{path}: not a readable compact encoder file ({type(e).__name__}: {e})") from e
    leaves, errors = [], []
    flat, treedef = jax.tree_util.tree_flatten_with_path(like)
    for key, ref in flat:
        name = _leaf_name(key)
        if f"q:{name}" in z:
            w = z[f"q:{name}"].astype(np.float32) * z[f"s:{name}"]
        elif f"f:{name}" in z:
            w = z[f"f:{name}"]
        else:
            errors.append(f"missing {name}")
            continue
        if w.shape != np.shape(ref):
            errors.append(f"{name}: shape {w.shape} != expected {np.shape(ref)}")
        leaves.append(w)
    if errors:
        raise CheckpointError(f"{path}: cannot restore encoder weights ({first_errors(errors, 6)})")
    return jax.tree_util.tree_unflatten(treedef, leaves)


def _restore(path: Path, like: Any) -> Any:
    import gc

    import orbax.checkpoint as ocp

    from interrep_mjx.quiet_orbax import quiet_orbax
    with quiet_orbax():
        try:
            return ocp.StandardCheckpointer().restore(path.resolve(), jax.tree.map(jnp.zeros_like, like))
        except Exception as e:
            cause = f"{type(e).__name__}: {' '.join(str(e).split())[:300]}"
        gc.collect()  # the failed restore's reads in flight end while their errors are dropped
    raise CheckpointError(f"{path}: cannot restore encoder weights ({cause})")


def make_encoder(kind: str = "vit_s16", weights: str | Path | None = "default", dtype: Any = jnp.float32,
                 attention: str | None = None, image_size: int = 224, seed: int = 0) -> Encoder:
    """Builds an encoder. dtype: jnp.float32 or jnp.bfloat16 (GPU inference path);
    attention: None (XLA) or "cudnn" (fused attention, GPU + bf16)."""
    module, dim, grid = _module(kind, dtype, attention, image_size)
    variables = module.init(jax.random.PRNGKey(seed), jnp.zeros((1, image_size, image_size, 3)))
    source = "random init"
    path = weights
    if weights == "default":
        path, missing = _default_weights(image_size) if kind == "vit_s16" else (None, f"no pretrained {kind} weights")
        if path is None:
            print(f"interrep_mjx: WARNING: {missing}; using RANDOM encoder "
                  "weights. Train some with `python -m interrep_mjx.vision.pretrain` or pass --encoder PATH.",
                  file=sys.stderr)
    if path is not None:
        path = Path(path)
        if path.suffix in (".pth", ".pt"):
            sd = read_torch_state_dict(path)
            if kind == "vit_s16":
                params, report = vit_from_torch(variables["params"], sd)
                variables = {"params": params}
            else:
                variables, report = resnet50_from_torch(variables, sd)
            if report.unexpected:
                print(f"interrep_mjx: {path}: {report}", file=sys.stderr)
        elif path.suffix == ".npz" and path.is_file():
            variables = _restore_compact(path, variables)
        elif path.exists():
            variables = _restore(path, variables)
        else:
            raise CheckpointError(f"{path}: no such encoder checkpoint")
        source = str(path)
    variables = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), variables)
    return Encoder(kind, module, variables, dim, grid, image_size, source)


def encoder_from_fn(fn: Callable[[jax.Array], jax.Array], dim: int, grid: int, image_size: int,
                    name: str = "custom") -> Encoder:
    """Wraps any ``f(images) -> tokens (B, 1 + grid**2, dim)`` as an Encoder."""
    class _Fn:
        def apply(self, _, images):
            return fn(images)
    return Encoder(name, _Fn(), {}, dim, grid, image_size, "user function")
