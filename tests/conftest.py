"""Shared fixtures. Importing interrep_mjx first pins this CPU process to one core
(jaxlib's batched LAPACK deadlock, see interrep_mjx/platform.py) before jax starts."""

import ctypes.util
import os
from pathlib import Path

os.environ.setdefault("JAX_DEFAULT_MATMUL_PRECISION", "highest")
# MuJoCo's reference renderer (test_render) runs on OSMesa where the library exists. Where it does
# not, MUJOCO_GL stays unset: "osmesa" without the library breaks `import mujoco` itself, and the
# reference test skips when its GL context fails to start
if ctypes.util.find_library("OSMesa"):
    os.environ.setdefault("MUJOCO_GL", "osmesa")
# pytest-xdist worker gwN pins itself to the N-th core (each process runs on one core)
if "PYTEST_XDIST_WORKER" in os.environ:
    os.environ["INTERREP_MJX_PIN_CORE"] = os.environ["PYTEST_XDIST_WORKER"][2:]

import interrep_mjx  # noqa: E402,F401  (the pin happens here)
import jax  # noqa: E402

from interrep_mjx.platform import enable_compilation_cache  # noqa: E402

enable_compilation_cache()
import jax.numpy as jnp  # noqa: E402
import pytest  # noqa: E402
from filelock import FileLock  # noqa: E402

from interrep_mjx.assets import default_objects  # noqa: E402
from interrep_mjx.demos.dataset import load_demos, save_demos  # noqa: E402
from interrep_mjx.demos.generate import generate_demos  # noqa: E402
from interrep_mjx.envs import make_env  # noqa: E402

TEST_OBJECTS = ("sphere_medium", "box_small")
# The files with the most CPU time on an empty compile cache, longest first
# (benchmarks/results/ci_suite_cold_cpu.log). The README's command passes --no-loadscope-reorder,
# so pytest-xdist hands files out in this order instead of by test count: the long files start
# first and the two workers finish close together.
LONGEST_FIRST = ("test_tasks.py", "test_demo_sources.py", "test_env.py", "test_examples.py", "test_demos.py", "test_experiments.py")


def pytest_collection_modifyitems(items: list) -> None:
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order


@pytest.fixture(scope="session")
def objects():
    return default_objects(names=TEST_OBJECTS)


@pytest.fixture(scope="session")
def env(objects):
    """Adroit grasp env with two objects; 2 hull slots keep CPU compiles short."""
    return make_env("adroit_grasp", objects, dict(num_slots=2))


@pytest.fixture(scope="session")
def allegro_env():
    """Allegro grasp env (paper's Allegro protocol) with two objects, 2 hull slots."""
    return make_env("allegro_grasp", default_objects(names=TEST_OBJECTS), dict(num_slots=2))


# the tests batch 3 worlds (objects 0, 1, 0 where it matters): one compiled vstep / vreset for all
@pytest.fixture(scope="session")
def vstep(env):
    return jax.jit(jax.vmap(env.step))


@pytest.fixture(scope="session")
def vreset(env):
    return jax.jit(jax.vmap(env.reset))


def batch(tree, n):
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), tree)


@pytest.fixture(scope="session")
def shared_tmp(tmp_path_factory, worker_id: str) -> Path:
    """A folder every pytest-xdist worker of this run shares (the run's own base temp without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base if worker_id == "master" else base.parent


@pytest.fixture(scope="session")
def demos(env, shared_tmp):
    """3 candidates x 2 objects = 6 worlds of 320 steps, generated once per run: the first worker
    to need them writes the file, the others wait and read it."""
    path = shared_tmp / "demos.npz"
    with FileLock(f"{path}.lock"):
        if not path.is_file():
            save_demos(path, generate_demos(env, jax.random.PRNGKey(0), candidates=3, keep=3, steps=320,
                                            verbose=False))
    return load_demos(path)
