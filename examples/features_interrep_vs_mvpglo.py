"""Compute InterRep and MvpGlo features for a batch of states and compare them.

  python examples/features_interrep_vs_mvpglo.py --worlds 16
"""

import jax
import jax.numpy as jnp
import numpy as np

from _common import env_from, parser
from interrep_mjx import Renderer, make_encoder, visual_feature


def main(argv=None):
    p = parser(__doc__)
    p.add_argument("--worlds", type=int, default=16)
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--encoder", default="default", help="weights: path, 'default' or 'random'")
    args = p.parse_args(argv)
    env = env_from(args)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), args.worlds))
    push = jnp.zeros((args.worlds, env.action_size)).at[:, 1].set(1.0).at[:, 2].set(-1.0)
    step = jax.jit(jax.vmap(env.step))
    for _ in range(10):
        state = step(state, push)
    encoder = make_encoder("vit_s16", None if args.encoder == "random" else args.encoder, image_size=args.size)
    ren = Renderer.for_env(env, args.size, args.size)
    rgb, depth, _, label = jax.jit(jax.vmap(ren.render_data))(state.data, state.info["object_id"])
    tokens = jax.jit(encoder.module.apply)(encoder.variables, rgb)
    keys = jax.random.split(jax.random.PRNGKey(1), args.worlds)
    feats = {name: np.asarray(jax.vmap(lambda t, lb, d, k: visual_feature(name, t, lb, d, k))(tokens, label, depth, keys))
             for name in ("interrep", "mvp_glo")}
    cos = (feats["interrep"] * feats["mvp_glo"]).sum(1) / (
        np.linalg.norm(feats["interrep"], axis=1) * np.linalg.norm(feats["mvp_glo"], axis=1))
    visible = np.asarray(((label == 1).any((1, 2)) & (label == 2).any((1, 2))))
    print(f"hand and object both visible in {visible.sum()}/{args.worlds} images")
    print(f"cosine(InterRep, MvpGlo): {np.round(cos, 3)}  (1.0 = fallback to the global feature)")
    return feats, visible


if __name__ == "__main__":
    main()
