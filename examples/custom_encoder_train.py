"""Swap in your own image encoder (any f(images) -> tokens) and train a policy with it.

Here the "encoder" is a fixed random patch projection (no ViT), to show the interface:
images (B, H, W, 3) -> tokens (B, 1 + G*G, C), token 0 global. PPO, InterRep feature.

  python examples/custom_encoder_train.py --worlds 64 --iters 5
"""

import jax
import jax.numpy as jnp
import numpy as np

from _common import env_from, parser
from interrep_mjx import build_observer, default_train_config, encoder_from_fn, make_train


def patch_encoder(size: int, dim: int = 32, patch: int = 16):
    w = jax.random.normal(jax.random.PRNGKey(0), (patch * patch * 3, dim)) / (patch * np.sqrt(3))
    g = size // patch

    def encode(images):
        b = images.shape[0]
        x = images.reshape(b, g, patch, g, patch, 3).transpose(0, 1, 3, 2, 4, 5).reshape(b, g * g, -1)
        tokens = jnp.tanh(x @ w)
        return jnp.concatenate([tokens.mean(1, keepdims=True), tokens], 1)
    return encoder_from_fn(encode, dim=dim, grid=g, image_size=size, name="random_patches")


def main(argv=None):
    p = parser(__doc__)
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--iters", type=int, default=5)
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--horizon", type=int, default=50)
    args = p.parse_args(argv)
    env = env_from(args, horizon=args.horizon)
    encoder = patch_encoder(args.size)
    observer, _ = build_observer(env, "interrep", encoder)
    cfg = default_train_config()
    cfg.update(algo="ppo", num_envs=args.worlds, num_iters=args.iters, hidden=(64, 64))
    fns = make_train(cfg, env, observer)
    _, metrics = jax.jit(fns.train)(jax.random.PRNGKey(0))
    ret = np.asarray(metrics["episode_return"])
    print(f"PPO with a custom encoder: return per iteration {np.round(ret, 2)}")
    return metrics


if __name__ == "__main__":
    main()
