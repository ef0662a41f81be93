"""Side-by-side picture of our ray-cast renderer and MuJoCo's OpenGL renderer (same scene, same
camera): RGB, depth and labels. Writes docs/render_vs_mujoco.png and prints the agreement.

  MUJOCO_GL=osmesa python benchmarks/render_compare.py [--size 224] [--object mug]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import _common  # noqa: F401
import jax.numpy as jnp
import mujoco
import numpy as np
from PIL import Image

from interrep_mjx.assets import default_objects
from interrep_mjx.envs import make_env
from interrep_mjx.render import Renderer
from interrep_mjx.render.reference import mujoco_reference

DOCS = Path(__file__).resolve().parents[1] / "docs"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--object", default="mug")
    args = p.parse_args()
    env = make_env("adroit_grasp", default_objects(names=[args.object]))
    mj = env.mj_model
    d = mujoco.MjData(mj)
    d.qpos[:30] = np.r_[0.0, 0.06, 0.16, 0.24, 0.1, 0.0, 0.0, 0.0, [0, 0.5, 0.6, 0.3] * 3, [0, 0, 0.5, 0.6, 0.3],
                        0.6, 0.8, 0.1, 0.3, -0.3]
    d.qpos[30:33] = [0.02, -0.02, 0.0]
    d.qpos[33:37] = [np.cos(0.4), 0, 0, np.sin(0.4)]
    mujoco.mj_forward(mj, d)
    ren = Renderer.for_env(env, args.size, args.size)
    b = ren.object_body
    rgb, depth, _, label = map(np.asarray, ren.render(jnp.asarray(d.geom_xpos), jnp.asarray(d.geom_xmat.reshape(-1, 3, 3)),
                                                      jnp.asarray(d.xpos[b]), jnp.asarray(d.xmat[b].reshape(3, 3)), 0))
    ref_rgb, ref_depth, ref_label = mujoco_reference(mj, d, env.bank.slot_geoms, args.size)
    both = (label > 0) & (ref_label > 0)
    print(f"labels equal on {100 * (label == ref_label).mean():.2f} % of pixels; "
          f"depth |diff| < 2 mm on {100 * (np.abs(depth - ref_depth)[both] < 2e-3).mean():.2f} % of hit pixels")
    palette = np.array([[30, 30, 30], [240, 190, 140], [230, 50, 50], [120, 120, 130]], np.uint8)
    to_img = lambda x: (np.clip(x, 0, 1) * 255).astype(np.uint8)
    dn = lambda x: to_img(1 - (x - 0.6) / 0.6)[..., None].repeat(3, -1)
    top = np.concatenate([to_img(rgb), ref_rgb], 1)
    mid = np.concatenate([dn(depth), dn(np.where(ref_label > 0, ref_depth, 10.0))], 1)
    bot = np.concatenate([palette[label], palette[ref_label]], 1)
    DOCS.mkdir(exist_ok=True)
    Image.fromarray(np.concatenate([top, mid, bot], 0)).save(DOCS / "render_vs_mujoco.png")
    print(f"wrote {DOCS / 'render_vs_mujoco.png'} (left: ours, right: mujoco.Renderer; rows: RGB, depth, labels)")


if __name__ == "__main__":
    main()
