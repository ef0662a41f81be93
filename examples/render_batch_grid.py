"""Render RGB, depth and segmentation for a batch of worlds and save them as a picture grid.

  python examples/render_batch_grid.py --worlds 8 --size 224 --out grid.png
"""

import jax
import numpy as np
from PIL import Image

from _common import env_from, parser
from interrep_mjx import Renderer


def main(argv=None):
    p = parser(__doc__)
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--out", default="grid.png")
    args = p.parse_args(argv)
    env = env_from(args)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), args.worlds))
    lift = jax.numpy.zeros((args.worlds, env.action_size)).at[:, 1].set(1.0).at[:, 2].set(-1.0)
    step = jax.jit(jax.vmap(env.step))
    for _ in range(10):  # raise the hand so the camera sees the objects
        state = step(state, lift)
    ren = Renderer.for_env(env, args.size, args.size)
    rgb, depth, seg, label = map(np.asarray, jax.jit(jax.vmap(ren.render_data))(state.data, state.info["object_id"]))
    near, far = depth[label > 0].min(), depth[label > 0].max()
    depth_img = 1 - np.clip((depth - near) / (far - near + 1e-6), 0, 1)
    palette = np.array([[0.1, 0.1, 0.1], [0.95, 0.75, 0.55], [0.9, 0.2, 0.2], [0.45, 0.45, 0.5]])
    rows = [np.concatenate(list(x), 1) for x in (rgb, np.repeat(depth_img[..., None], 3, -1), palette[label])]
    Image.fromarray((np.concatenate(rows, 0) * 255).astype(np.uint8)).save(args.out)
    print(f"rows: rgb, depth, labels (hand / object / table); wrote {args.out}")
    return label


if __name__ == "__main__":
    main()
