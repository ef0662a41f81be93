"""Encoders: architecture, PyTorch checkpoint loaders checked against PyTorch references."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.vision import CheckpointError, make_encoder

torch = pytest.importorskip("torch")
nn = torch.nn


class TorchViT(nn.Module):
    """Reference ViT in PyTorch with timm's parameter names (VisionTransformer, MVP ViT-S/16)."""

    def __init__(self, dim=384, depth=12, heads=12, img=224, patch=16):
        super().__init__()
        self.heads = heads
        self.patch_embed = nn.Module()
        self.patch_embed.proj = nn.Conv2d(3, dim, patch, patch)
        n = (img // patch) ** 2
        self.cls_token = nn.Parameter(torch.randn(1, 1, dim) * 0.02)
        self.pos_embed = nn.Parameter(torch.randn(1, n + 1, dim) * 0.02)
        self.blocks = nn.ModuleList()
        for _ in range(depth):
            b = nn.Module()
            b.norm1, b.norm2 = nn.LayerNorm(dim, eps=1e-6), nn.LayerNorm(dim, eps=1e-6)
            b.attn = nn.Module()
            b.attn.qkv, b.attn.proj = nn.Linear(dim, 3 * dim), nn.Linear(dim, dim)
            b.mlp = nn.Module()
            b.mlp.fc1, b.mlp.fc2 = nn.Linear(dim, 4 * dim), nn.Linear(4 * dim, dim)
            self.blocks.append(b)
        self.norm = nn.LayerNorm(dim, eps=1e-6)

    def forward(self, x):  # x (B, 3, H, W), already ImageNet-normalised
        x = self.patch_embed.proj(x).flatten(2).transpose(1, 2)
        x = torch.cat([self.cls_token.expand(x.shape[0], -1, -1), x], 1) + self.pos_embed
        for b in self.blocks:
            h = b.norm1(x)
            bsz, n, c = h.shape
            q, k, v = b.attn.qkv(h).reshape(bsz, n, 3, self.heads, c // self.heads).permute(2, 0, 3, 1, 4)
            a = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(c // self.heads), -1)
            x = x + b.attn.proj((a @ v).transpose(1, 2).reshape(bsz, n, c))
            x = x + b.mlp.fc2(nn.functional.gelu(b.mlp.fc1(b.norm2(x))))
        return self.norm(x)


def _randomize(module, seed):
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in module.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.05)
        for name, b in module.named_buffers():
            if "running_var" in name:
                b.copy_(torch.rand(b.shape, generator=g) + 0.5)
            elif "running_mean" in name:
                b.copy_(torch.randn(b.shape, generator=g) * 0.1)


def _images(n=2, size=224, seed=0):
    return np.random.default_rng(seed).random((n, size, size, 3), dtype=np.float32)


def _torch_input(images):
    mean, std = np.array([0.485, 0.456, 0.406]), np.array([0.229, 0.224, 0.225])
    return torch.from_numpy(((images - mean) / std).astype(np.float32)).permute(0, 3, 1, 2)


def test_vit_shapes_and_architecture():
    enc = make_encoder("vit_s16", weights=None)
    p = enc.variables["params"]
    assert p["patch_embed"]["kernel"].shape == (16, 16, 3, 384)
    assert p["pos_embed"].shape == (1, 197, 384) and p["cls_token"].shape == (1, 1, 384)
    assert len([k for k in p if k.startswith("blocks_")]) == 12
    assert p["blocks_0"]["attn"]["qkv"]["bias"].shape == (1152,)
    assert p["blocks_0"]["fc1"]["kernel"].shape == (384, 1536)
    n_params = sum(x.size for x in jax.tree.leaves(p))
    assert 21.5e6 < n_params < 22.2e6  # ViT-S/16: 21.7 M
    assert enc(jnp.asarray(_images(1))).shape == (1, 197, 384)


def test_vit_loader_matches_pytorch(tmp_path):
    ref = TorchViT().eval()
    _randomize(ref, 0)
    path = tmp_path / "vit.pth"
    sd = dict(ref.state_dict())
    sd["decoder_embed.weight"] = torch.zeros(3)  # MAE checkpoints carry a decoder: reported, not fatal
    torch.save({"model": sd}, path)
    enc = make_encoder("vit_s16", weights=path)
    x = _images(2)
    with torch.no_grad():
        want = ref(_torch_input(x)).numpy()
    got = np.asarray(jax.jit(enc.__call__)(jnp.asarray(x)))
    np.testing.assert_allclose(got, want, atol=1e-4, rtol=1e-4)


def test_vit_loader_rejects_mismatched_checkpoint(tmp_path):
    ref = TorchViT(depth=2)
    path = tmp_path / "short.pth"
    torch.save(ref.state_dict(), path)
    with pytest.raises(CheckpointError, match="missing blocks.2"):
        make_encoder("vit_s16", weights=path)
    bad = tmp_path / "garbage.pth"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable"):
        make_encoder("vit_s16", weights=bad)
    with pytest.raises(CheckpointError, match="no such"):
        make_encoder("vit_s16", weights=tmp_path / "absent.pth")


class TorchBottleneck(nn.Module):
    def __init__(self, cin, planes, stride, down):
        super().__init__()
        self.conv1, self.bn1 = nn.Conv2d(cin, planes, 1, bias=False), nn.BatchNorm2d(planes)
        self.conv2, self.bn2 = nn.Conv2d(planes, planes, 3, stride, 1, bias=False), nn.BatchNorm2d(planes)
        self.conv3, self.bn3 = nn.Conv2d(planes, planes * 4, 1, bias=False), nn.BatchNorm2d(planes * 4)
        self.downsample = (nn.Sequential(nn.Conv2d(cin, planes * 4, 1, stride, bias=False),
                                         nn.BatchNorm2d(planes * 4)) if down else None)

    def forward(self, x):
        y = torch.relu(self.bn1(self.conv1(x)))
        y = torch.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        return torch.relu(y + (self.downsample(x) if self.downsample is not None else x))


class TorchResNet50(nn.Module):
    """Reference ResNet-50 with torchvision's parameter names."""

    def __init__(self):
        super().__init__()
        self.conv1, self.bn1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False), nn.BatchNorm2d(64)
        cin = 64
        for i, (planes, blocks) in enumerate(zip((64, 128, 256, 512), (3, 4, 6, 3))):
            layer = []
            for j in range(blocks):
                layer.append(TorchBottleneck(cin, planes, 2 if (j == 0 and i > 0) else 1, j == 0))
                cin = planes * 4
            setattr(self, f"layer{i + 1}", nn.Sequential(*layer))
        self.fc = nn.Linear(2048, 1000)

    def forward(self, x):
        x = nn.functional.max_pool2d(torch.relu(self.bn1(self.conv1(x))), 3, 2, 1)
        for i in range(4):
            x = getattr(self, f"layer{i + 1}")(x)
        cells = x.flatten(2).transpose(1, 2)
        return torch.cat([cells.mean(1, keepdim=True), cells], 1)


def test_resnet50_loader_matches_pytorch(tmp_path):
    ref = TorchResNet50().eval()
    _randomize(ref, 1)
    path = tmp_path / "r50.pth"
    torch.save(ref.state_dict(), path)
    enc = make_encoder("resnet50", weights=path, image_size=64)
    x = _images(2, 64, seed=3)
    with torch.no_grad():
        want = ref(_torch_input(x)).numpy()
    got = np.asarray(jax.jit(enc.__call__)(jnp.asarray(x)))
    assert got.shape == (2, 1 + 2 * 2, 2048)
    np.testing.assert_allclose(got, want, atol=1e-4 * np.abs(want).max(), rtol=1e-3)


def test_compact_weights_round_trip(tmp_path):
    """The int8 .npz keeps every kernel to half a channel step, the rest exactly, and the tokens close."""
    from interrep_mjx.vision import save_compact
    src = make_encoder("vit_s16", weights=None, image_size=64, seed=3)
    path = tmp_path / "w.npz"
    save_compact(path, src.variables)
    float_bytes = sum(x.size * 4 for x in jax.tree.leaves(src.variables))
    assert path.stat().st_size < 0.3 * float_bytes
    back = make_encoder("vit_s16", weights=path, image_size=64)
    assert back.source == str(path)
    quantized = 0
    for a, b in zip(jax.tree.leaves(src.variables), jax.tree.leaves(back.variables)):
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and b.dtype == np.float32
        if a.size >= 65536:
            step = np.abs(a.reshape(-1, a.shape[-1])).max(axis=0) / 127
            assert np.all(np.abs(a - b) <= step / 2 + 1e-7) and not np.array_equal(a, b)
            quantized += 1
        else:
            np.testing.assert_array_equal(a, b)
    assert quantized == 1 + 4 * 12  # the patch embedding and every block's qkv, proj, fc1, fc2
    x = jnp.asarray(_images(2, size=64))
    want = np.asarray(src(x))
    rms_error = lambda got: np.sqrt(((np.asarray(got, np.float32) - want) ** 2).mean() / (want ** 2).mean())
    bf16 = make_encoder("vit_s16", weights=None, image_size=64, seed=3, dtype=jnp.bfloat16)
    # the weights' rounding moves the tokens about as much as the bf16 compute of the GPU path (~1 %)
    assert 0 < rms_error(back(x)) < 2 * rms_error(bf16(x)) < 0.05
    with pytest.raises(CheckpointError, match="pos_embed: shape"):
        make_encoder("vit_s16", weights=path, image_size=32)  # another image size: other position embeddings
    (tmp_path / "bad.npz").write_bytes(b"not an npz")
    with pytest.raises(CheckpointError, match="not a readable compact"):
        make_encoder("vit_s16", weights=tmp_path / "bad.npz", image_size=64)


def test_default_weights_are_the_users_pretraining_else_the_shipped_ones_at_their_size(tmp_path, monkeypatch,
                                                                                     capsys):
    from interrep_mjx.vision import encoder as encoder_module
    from interrep_mjx.vision import save_compact
    shipped = tmp_path / "shipped.npz"
    save_compact(shipped, make_encoder("vit_s16", weights=None, image_size=32, seed=5).variables)
    monkeypatch.setattr(encoder_module, "SHIPPED_WEIGHTS", shipped)
    monkeypatch.setattr(encoder_module, "SHIPPED_IMAGE_SIZE", 32)
    monkeypatch.setenv("INTERREP_MJX_WEIGHTS", str(tmp_path / "own"))  # no pretraining of the user's yet
    assert make_encoder("vit_s16", image_size=32).source == str(shipped)
    other = make_encoder("vit_s16", image_size=48)  # another size: random init, and the warning says why
    assert other.source == "random init"
    assert "the shipped ones (shipped.npz) are for 32 px, not 48; using RANDOM" in capsys.readouterr().err
    encoder_module.save_encoder(tmp_path / "own", make_encoder("vit_s16", weights=None, image_size=32).variables)
    assert make_encoder("vit_s16", image_size=32).source == str(tmp_path / "own")  # the user's own come first
    assert make_encoder("resnet50", image_size=32).source == "random init"
    assert "no pretrained resnet50 weights; using RANDOM" in capsys.readouterr().err


def test_a_runs_encoder_takes_its_configs_precision_else_the_backends():
    """runs.run_encoder: the CPU's float32 by default; a config's encoder_dtype (an evaluation in the
    precision a GPU run was trained in) wins: the same weights' tokens then differ by bf16's rounding."""
    from interrep_mjx.runs import run_encoder
    config = dict(feature="interrep", encoder="random", encoder_kind="vit_s16", image_size=32)
    lines = []
    fp32 = run_encoder(config, lines.append)
    assert fp32.module.dtype == jnp.float32 and "float32" in lines[-1]
    bf16 = run_encoder({**config, "encoder_dtype": "bfloat16"}, lines.append)
    assert bf16.module.dtype == jnp.bfloat16 and "bfloat16" in lines[-1]
    x = jnp.asarray(_images(2, size=32))
    want, got = np.asarray(fp32(x), np.float32), np.asarray(bf16(x), np.float32)
    assert 0 < np.sqrt(((got - want) ** 2).mean() / (want ** 2).mean()) < 0.05
    assert run_encoder({**config, "feature": "proprio"}) is None
