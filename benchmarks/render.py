"""Renderer throughput: images/s (RGB + depth + segmentation) vs batch size and resolution.

Scenes are the Adroit grasp env with the default objects, hands in random poses.
--window full renders the object's triangles with every pixel's ray (no window) to
show what the object window buys.

  python benchmarks/render.py                                  # GPU sweep
  python benchmarks/render.py --sizes 32 --batches 2 --repeats 1   # CPU smoke
"""

from __future__ import annotations

import argparse

import _common
import jax

from interrep_mjx.assets import default_objects
from interrep_mjx.envs import make_env
from interrep_mjx.render import Renderer


def posed_states(env, batch: int):
    """Worlds after 10 random-action steps (hand moved, objects at random poses)."""
    s = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    step = jax.jit(jax.vmap(env.step))
    a = jax.random.uniform(jax.random.PRNGKey(1), (batch, env.action_size), minval=-1, maxval=1)
    for _ in range(10):
        s = step(s, a)
    return s


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", default="224,84")
    p.add_argument("--batches", default="64,256,1024")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--compare-window", action="store_true", help="also time window=full at the first size")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    print(info)
    env = make_env("adroit_grasp", default_objects())
    batches = [int(b) for b in args.batches.split(",")]
    states = posed_states(env, max(batches))
    rows = []
    configs = [(int(s), None) for s in args.sizes.split(",")]
    if args.compare_window:
        configs.append((configs[0][0], "full"))
    for size, window in configs:
        ren = Renderer.for_env(env, size, size, window=size if window == "full" else None)
        fn = jax.jit(jax.vmap(ren.render_data))
        for b in batches:
            sub = jax.tree.map(lambda x: x[:b], states)
            first, best = _common.time_fn(fn, sub.data, sub.info["object_id"], repeats=args.repeats)
            r = dict(size=size, batch=b, window=ren.window, window_mode=window or "object",
                     compile_s=first - best, seconds=best, images_per_s=b / best,
                     rays_per_s=b * size * size / best)
            rows.append(r)
            print(r)
    _common.write_json(f"render_{_common.tag(info)}.json", dict(device=info, rows=rows), args.out)


if __name__ == "__main__":
    main()
