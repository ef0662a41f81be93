"""Loading PyTorch checkpoints (timm / MVP ViT, torchvision ResNet-50) into the Flax encoders.

A checkpoint is a ``.pth`` file holding a state_dict, or a dict with the
state_dict under "model" (MVP's ``mae_pretrain_hoi_vit_small.pth``) or
"state_dict". Every tensor is mapped by name, shapes are checked, and missing
or unexpected keys are reported; a missing or mis-shaped tensor is an error.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Callable

import numpy as np


class CheckpointError(ValueError):
    """A checkpoint that does not fit the model; the message says which tensors."""


@dataclasses.dataclass
class LoadReport:
    loaded: list[str]
    unexpected: list[str]  # in the checkpoint, not used (e.g. an MAE decoder)

    def __str__(self) -> str:
        extra = f"; ignored {len(self.unexpected)} unexpected: {self.unexpected[:6]}" if self.unexpected else ""
        return f"loaded {len(self.loaded)} tensors{extra}"


def read_torch_state_dict(path: str | Path) -> dict[str, np.ndarray]:
    """Reads a PyTorch checkpoint into numpy arrays (needs torch)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        import torch
    except ImportError as e:
        raise CheckpointError("reading .pth checkpoints needs PyTorch: pip install torch") from e
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        raise CheckpointError(f"{path}: not a readable PyTorch checkpoint ({type(e).__name__}: {e})") from e
    for key in ("model", "state_dict"):
        if isinstance(obj, dict) and key in obj and isinstance(obj[key], dict):
            obj = obj[key]
    if not isinstance(obj, dict):
        raise CheckpointError(f"{path}: expected a state_dict, got {type(obj).__name__}")
    return {k.removeprefix("module."): v.detach().cpu().numpy() for k, v in obj.items() if hasattr(v, "detach")}


def first_errors(errors: list[str], limit: int) -> str:
    """The first ``limit`` of ``errors``, '; '-joined, and how many more there are."""
    return "; ".join(errors[:limit]) + (f" (+{len(errors) - limit} more)" if len(errors) > limit else "")


def _assign(target: dict, sd: dict[str, np.ndarray], rules: list[tuple[str, tuple, Callable]]) -> LoadReport:
    """rules: (torch key, flax path, transform). Fills target (nested dict of arrays) in place."""
    used, errors = [], []
    for key, path, fn in rules:
        node = target
        for p in path[:-1]:
            node = node[p]
        if key not in sd:
            errors.append(f"missing {key}")
            continue
        value = fn(sd[key])
        want = np.shape(node[path[-1]])
        if value.shape != want:
            errors.append(f"{key}: shape {value.shape} != expected {want}")
            continue
        node[path[-1]] = value.astype(np.float32)
        used.append(key)
    if errors:
        raise CheckpointError("checkpoint does not fit the model: " + first_errors(errors, 10))
    return LoadReport(loaded=used, unexpected=sorted(set(sd) - set(used)))


_T = lambda w: w.T                              # Linear (out, in) -> Dense (in, out)
_CONV = lambda w: w.transpose(2, 3, 1, 0)       # (out, in, kh, kw) -> (kh, kw, in, out)
_ID = lambda w: w


def vit_from_torch(params: dict, sd: dict[str, np.ndarray], depth: int = 12) -> tuple[dict, LoadReport]:
    """timm/MVP ViT state_dict -> Flax ViT params (a copy of ``params`` with every tensor replaced)."""
    import jax
    target = jax.tree.map(np.asarray, params)
    rules = [("patch_embed.proj.weight", ("patch_embed", "kernel"), _CONV),
             ("patch_embed.proj.bias", ("patch_embed", "bias"), _ID),
             ("cls_token", ("cls_token",), _ID), ("pos_embed", ("pos_embed",), _ID),
             ("norm.weight", ("norm", "scale"), _ID), ("norm.bias", ("norm", "bias"), _ID)]
    for i in range(depth):
        b = f"blocks_{i}"
        for tname, fname in (("norm1", "norm1"), ("norm2", "norm2")):
            rules += [(f"blocks.{i}.{tname}.weight", (b, fname, "scale"), _ID),
                      (f"blocks.{i}.{tname}.bias", (b, fname, "bias"), _ID)]
        for tname, path in (("attn.qkv", (b, "attn", "qkv")), ("attn.proj", (b, "attn", "proj")),
                            ("mlp.fc1", (b, "fc1")), ("mlp.fc2", (b, "fc2"))):
            rules += [(f"blocks.{i}.{tname}.weight", path + ("kernel",), _T),
                      (f"blocks.{i}.{tname}.bias", path + ("bias",), _ID)]
    report = _assign(target, sd, rules)
    return target, report


def resnet50_from_torch(variables: dict, sd: dict[str, np.ndarray]) -> tuple[dict, LoadReport]:
    """torchvision ResNet-50 state_dict -> Flax ResNet50 variables {'params', 'batch_stats'}."""
    import jax
    target = jax.tree.map(np.asarray, variables)
    rules = []

    def bn(tkey: str, fpath: tuple):
        return [(f"{tkey}.weight", ("params",) + fpath + ("scale",), _ID),
                (f"{tkey}.bias", ("params",) + fpath + ("bias",), _ID),
                (f"{tkey}.running_mean", ("batch_stats",) + fpath + ("mean",), _ID),
                (f"{tkey}.running_var", ("batch_stats",) + fpath + ("var",), _ID)]

    rules += [("conv1.weight", ("params", "conv1", "kernel"), _CONV)] + bn("bn1", ("bn1",))
    for i, blocks in enumerate((3, 4, 6, 3)):
        for j in range(blocks):
            t, f = f"layer{i + 1}.{j}", (f"layer{i + 1}_{j}",)
            for k in (1, 2, 3):
                rules += [(f"{t}.conv{k}.weight", ("params",) + f + (f"conv{k}", "kernel"), _CONV)]
                rules += bn(f"{t}.bn{k}", f + (f"bn{k}",))
            if j == 0:
                rules += [(f"{t}.downsample.0.weight", ("params",) + f + ("downsample_0", "kernel"), _CONV)]
                rules += bn(f"{t}.downsample.1", f + ("downsample_1",))
    report = _assign(target, sd, rules)
    report.unexpected = [k for k in report.unexpected
                         if not (k.startswith("fc.") or re.search(r"num_batches_tracked$", k))]
    return target, report
