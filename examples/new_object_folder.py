"""Add your own objects: any folder of OBJ/STL meshes becomes an object set.

The pipeline repairs each mesh, scales it to the hand, decomposes it into convex pieces
(CoACD) and caches the result; every world of a batch may hold a different object.

  python examples/new_object_folder.py --folder my_meshes/      # or make two demo meshes
"""

import tempfile
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import trimesh

import _common  # noqa: F401  (CPU pin)
from interrep_mjx import load_object_dir, make_env


def demo_meshes(folder: Path) -> None:
    trimesh.creation.capsule(height=0.06, radius=0.02).export(folder / "pill.obj")
    trimesh.creation.box((0.09, 0.03, 0.03)).export(folder / "bar.stl")


def main(argv=None):
    import argparse
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--folder", default=None, help="folder of meshes (default: two generated ones)")
    p.add_argument("--num-slots", type=int, default=4)
    args = p.parse_args(argv)
    folder = Path(args.folder) if args.folder else Path(tempfile.mkdtemp())
    if not args.folder:
        demo_meshes(folder)
    objects = load_object_dir(folder)
    for o in objects:
        print(f"{o.name:12s} {o.num_hulls} convex pieces, extent {np.round(o.extent, 3)} m, mass {o.mass} kg")
    env = make_env("adroit_grasp", objects, dict(num_slots=args.num_slots))
    ids = jnp.arange(2) % len(objects)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), 2), ids)
    state = jax.jit(jax.vmap(env.step))(state, jnp.zeros((2, env.action_size)))
    print(f"stepped {len(ids)} worlds holding {[objects[i].name for i in np.asarray(ids)]}")
    return objects, state


if __name__ == "__main__":
    main()
