"""Encoder forwards/s (ViT-S/16 fp32, bf16, bf16 + cuDNN attention; ResNet-50) and the cost of
the feature step alone (InterRep pooling on rendered label maps), vs batch size.

  python benchmarks/encoder.py                                 # GPU sweep
  python benchmarks/encoder.py --batches 2 --variants vit_fp32 --repeats 1   # CPU smoke
"""

from __future__ import annotations

import argparse

import _common
import jax
import jax.numpy as jnp

from interrep_mjx.features import visual_feature
from interrep_mjx.vision import make_encoder

VARIANTS = {
    "vit_fp32": dict(kind="vit_s16", dtype=jnp.float32, attention=None),
    "vit_bf16": dict(kind="vit_s16", dtype=jnp.bfloat16, attention=None),
    "vit_bf16_cudnn": dict(kind="vit_s16", dtype=jnp.bfloat16, attention="cudnn"),
    "resnet50_bf16": dict(kind="resnet50", dtype=jnp.bfloat16, attention=None),
}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default="64,256,1024,4096")
    p.add_argument("--variants", default=",".join(VARIANTS))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    print(info)
    rows = []
    for name in args.variants.split(","):
        v = VARIANTS[name]
        if v["attention"] == "cudnn" and info["platform"] != "gpu":
            continue
        enc = make_encoder(v["kind"], weights=None, dtype=v["dtype"], attention=v["attention"])
        fn = jax.jit(lambda variables, x: enc.module.apply(variables, x))
        for b in [int(x) for x in args.batches.split(",")]:
            x = jax.random.uniform(jax.random.PRNGKey(b), (b, 224, 224, 3))
            try:
                first, best = _common.time_fn(fn, enc.variables, x, repeats=args.repeats)
            except Exception as e:  # out of memory at the largest batches
                rows.append(dict(variant=name, batch=b, error=f"{type(e).__name__}: {str(e)[:200]}"))
                print(rows[-1])
                break
            rows.append(dict(variant=name, batch=b, compile_s=first - best, seconds=best,
                             images_per_s=b / best))
            print(rows[-1])
    # the feature step alone: InterRep on 224x224 label maps and 197x384 tokens
    feat = []
    for b in [int(x) for x in args.batches.split(",")]:
        k = jax.random.split(jax.random.PRNGKey(0), 3)
        tokens = jax.random.normal(k[0], (b, 197, 384))
        label = jax.random.randint(k[1], (b, 224, 224), 0, 3)
        depth = jnp.ones((b, 224, 224))
        keys = jax.random.split(k[2], b)
        fn = jax.jit(jax.vmap(lambda t, lb, d, kk: visual_feature("interrep", t, lb, d, kk, 64, 256)))
        first, best = _common.time_fn(fn, tokens, label, depth, keys, repeats=args.repeats)
        feat.append(dict(feature="interrep", m=64, n=256, batch=b, seconds=best, images_per_s=b / best))
        print(feat[-1])
    _common.write_json(f"encoder_{_common.tag(info)}.json", dict(device=info, encoders=rows, features=feat),
                       args.out)


if __name__ == "__main__":
    main()
