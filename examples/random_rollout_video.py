"""Roll out a random policy in many worlds at once and save a GIF of the first few.

  python examples/random_rollout_video.py --worlds 64 --steps 100 --out rollout.gif
"""

import jax
import numpy as np
from PIL import Image

from _common import env_from, parser
from interrep_mjx import Renderer


def main(argv=None):
    p = parser(__doc__)
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--out", default="rollout.gif")
    args = p.parse_args(argv)
    env = env_from(args)
    ren = Renderer.for_env(env, args.size, args.size)
    reset, step = jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
    render = jax.jit(jax.vmap(ren.render_data))
    state = reset(jax.random.split(jax.random.PRNGKey(0), args.worlds))
    shown = min(4, args.worlds)
    frames = []
    for t in range(args.steps):
        action = jax.random.uniform(jax.random.PRNGKey(t), (args.worlds, env.action_size), minval=-1, maxval=1)
        state = step(state, action)
        if t % 2 == 0:
            sub = jax.tree.map(lambda x: x[:shown], state)
            rgb = np.asarray(render(sub.data, sub.info["object_id"])[0])
            frames.append(Image.fromarray((np.concatenate(list(rgb), 1) * 255).astype(np.uint8)))
    frames[0].save(args.out, save_all=True, append_images=frames[1:], duration=60, loop=0)
    print(f"{args.worlds} worlds x {args.steps} steps; mean return {float(state.reward.mean()):.3f}; wrote {args.out}")
    return state


if __name__ == "__main__":
    main()
