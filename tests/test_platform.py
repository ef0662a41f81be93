"""Process set-up: the CPU pin (each process runs jax on one core, and children of a pinned process,
pytest-xdist workers, can still take a core of their own), the CPU compile flags, the compile cache's keys
and the silenced 'Failed to import warp' lines of mujoco-mjx."""

import contextlib
import importlib.machinery
import io
import os
import subprocess
import sys

import pytest

from interrep_mjx import platform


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


def test_mjx_warp_lines_are_silenced_and_other_output_is_kept():
    """mujoco-mjx prints 'Failed to import warp: No module named ...' when its optional Warp backend is
    missing; after `import interrep_mjx` those lines are gone and MJX imports as before. Anything else the
    module prints on import still comes out."""
    code = "import interrep_mjx; import mujoco.mjx.warp as w; print('warp installed:', w.WARP_INSTALLED)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "JAX_PLATFORMS": "cpu"})
    assert "Failed to import" not in run.stdout + run.stderr and "warp installed:" in run.stdout

    class Loader:  # a stand-in for mujoco.mjx.warp's own loader
        def exec_module(self, module):
            print("Failed to import warp: No module named 'warp'")
            print("Failed to import warp: a broken install")

    class Finder:
        find_spec = staticmethod(lambda *args: importlib.machinery.ModuleSpec("mujoco.mjx.warp", Loader()))

    quiet = platform._QuietWarpImport()
    saved = sys.meta_path
    sys.meta_path = [quiet, Finder()]
    try:
        spec = quiet.find_spec("mujoco.mjx.warp")
    finally:
        sys.meta_path = saved
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        spec.loader.exec_module(None)
    assert out.getvalue() == "Failed to import warp: a broken install\n"


CACHE_PROGRAMS = """
import os, sys
import interrep_mjx, jax, jax.numpy as jnp
from interrep_mjx.platform import enable_compilation_cache
folder = enable_compilation_cache(sys.argv[1])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
double = jax.jit(lambda x: 2.0 * x)
twice = jax.jit(lambda x: 2.0 * x)   # the same computation, another function object
def make(second, c):
    def program(x):
        return double(x) + second(x + c)
    return program
x = jnp.ones(3)
entries = []
for second, c in ((double, 1.0), (twice, 1.0), (double, 2.0)):
    jax.jit(make(second, c))(x).block_until_ready()
    entries.append(len([f for f in os.listdir(folder) if f.startswith("jit_program-") and f.endswith("-cache")]))
print(jax.jit(make(twice, 1.0)).lower(x).as_text().count("func.func private"), *entries)
"""


def test_one_program_lowered_two_ways_hits_the_compile_cache(tmp_path):
    """The same program with its helper lowered once or as two copies (jax's usual key differs) hits the
    persistent cache; a program that computes something else gets an entry of its own."""
    out = subprocess.run([sys.executable, "-c", CACHE_PROGRAMS, str(tmp_path)], capture_output=True, text=True,
                         check=True, env={**os.environ, "JAX_PLATFORMS": "cpu"}).stdout.split()
    private_functions, *entries = map(int, out)
    assert private_functions == 2      # the second program really holds two copies of the helper
    assert entries == [1, 1, 2]


def test_canonical_keys_fall_back_to_jax_own_where_its_internals_differ(monkeypatch):
    """A jax whose key helpers differ from 0.10's (the GPU image's has another signature and no
    _remove_callbacks) and programs with callbacks to scrub get jax's own canonical form."""
    import jax
    import jax.numpy as jnp
    from jax._src import cache_key

    from interrep_mjx.platform import use_canonical_cache_keys
    assert use_canonical_cache_keys()
    ours = cache_key._canonicalize_ir
    module = jax.jit(lambda x: jnp.sin(x) * 2).lower(jnp.ones(3)).compiler_ir("stablehlo")
    no, scrub = cache_key.IgnoreCallbacks.NO, cache_key.IgnoreCallbacks.ALL
    assert ours(module, no) != ours.original(module, no)          # our text, not jax's bytecode
    assert ours(module, scrub) == ours.original(module, scrub)
    monkeypatch.delattr(cache_key, "_remove_callbacks")
    assert ours(module, no) == ours.original(module, no)


def test_side_by_side_processes_share_slots_and_relay_their_output(tmp_path, capsys):
    """run_side_by_side: at most `parallel` processes at once, each in a free slot (its core on a CPU, its
    memory share on a GPU: child_env), every output line after "[name] ", exit codes returned, and no new
    start once may_start says no."""
    code = ("import os, sys, time; t = time.time(); time.sleep(0.6); "
            "print(os.environ['INTERREP_MJX_PIN_CORE'], os.environ['XLA_PYTHON_CLIENT_MEM_FRACTION'], t, time.time()); "
            "sys.exit(3 if sys.argv[1] == 'c' else 0)")
    started = []

    def may_start(name):
        started.append(name)
        return name != "d"

    codes = platform.run_side_by_side(["a", "b", "c", "d", "e"], lambda name: [sys.executable, "-c", code, name],
                                      2, 0.8, may_start)
    assert codes == {"a": 0, "b": 0, "c": 3} and started == ["a", "b", "c", "d"]
    lines = capsys.readouterr().out.splitlines()
    runs = {}
    for line in lines:
        name, rest = line.split(" ", 1)
        assert name in ("[a]", "[b]", "[c]")
        if not rest.startswith(("started", "exited")):
            slot, fraction, t0, t1 = rest.split()
            runs[name] = (int(slot), float(t0), float(t1))
            assert fraction == "0.400"
    assert "[c] exited with code 3" in lines and len(runs) == 3
    for x, y in [("[a]", "[b]"), ("[a]", "[c]"), ("[b]", "[c]")]:  # two that overlap in time hold other slots
        (sx, ax, bx), (sy, ay, by) = runs[x], runs[y]
        if ax < by and ay < bx:
            assert sx != sy
    assert runs["[c]"][1] > min(runs["[a]"][2], runs["[b]"][2])  # the third waited for a free slot
