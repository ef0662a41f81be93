"""The CPU pin: each process runs jax on one core, and children of a pinned process (pytest-xdist
workers) can still take a core of their own."""

import os
import subprocess
import sys

import pytest


def test_child_of_a_pinned_process_takes_the_core_it_is_given():
    if "INTERREP_MJX_ALLOWED_CORES" not in os.environ:
        pytest.skip("this process is not pinned (a GPU is expected, or INTERREP_MJX_NO_PIN=1)")
    allowed = [int(c) for c in os.environ["INTERREP_MJX_ALLOWED_CORES"].split(",")]
    assert len(os.sched_getaffinity(0)) == 1  # this test process is pinned (conftest imports interrep_mjx)
    env = {**os.environ, "INTERREP_MJX_PIN_CORE": "1", "JAX_PLATFORMS": "cpu"}
    out = subprocess.run([sys.executable, "-c", "import os, interrep_mjx; print(sorted(os.sched_getaffinity(0)))"],
                         env=env, capture_output=True, text=True, check=True).stdout
    assert out.strip() == str([allowed[1 % len(allowed)]])


def test_cpu_xla_flags_are_set_and_the_users_win():
    """A CPU-only process gets CPU_XLA_FLAGS in XLA_FLAGS at import; a flag the user set keeps its value,
    and the CPU backend starts with them (an unknown or malformed flag would abort it)."""
    from interrep_mjx.platform import CPU_XLA_FLAGS
    code = ("import os, interrep_mjx, jax; jax.numpy.zeros(1).block_until_ready(); "
            "print(os.environ['XLA_FLAGS'])")
    run = lambda extra: subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                       env={**os.environ, "JAX_PLATFORMS": "cpu", **extra}).stdout.split()
    assert set(CPU_XLA_FLAGS) <= set(run({"XLA_FLAGS": ""}))
    name = CPU_XLA_FLAGS[0].split("=")[0]
    assert run({"XLA_FLAGS": f"{name}=true"}) == [f"{name}=true"]
