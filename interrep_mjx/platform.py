"""Process-level set-up that must happen before jax starts its CPU backend.

jaxlib 0.10.x on CPU can deadlock in ``jit(vmap(mjx.step))`` at batch >= 14:
its batched LAPACK (Cholesky) kernels split the batch onto the same small
thread pool they run on, and MJX runs two factorizations at once (see
docs/design-choices.md). Pinning the process to one core before the jax CPU
client is created avoids it, and stepping is no slower.

This module is imported first by ``interrep_mjx/__init__.py``, so every entry
point (train.py, eval.py, tests, benchmarks, ``import interrep_mjx``) gets the
pin exactly once, from this one place, together with the CPU compile flags
(``CPU_XLA_FLAGS``). It pins only when no GPU will be used:
``JAX_PLATFORMS`` says cpu, or no NVIDIA device node exists. Set
``INTERREP_MJX_NO_PIN=1`` to opt out, and ``INTERREP_MJX_PIN_CORE=i`` to take the i-th allowed
core (modulo their number; default the first), so that parallel processes (pytest-xdist
workers) each get a core of their own.
"""

from __future__ import annotations

import contextlib
import functools
import glob
import hashlib
import importlib.abc
import io
import os
import re
import sys


def gpu_expected() -> bool:
    """True when jax will run on a GPU: JAX_PLATFORMS names cuda/gpu, or an NVIDIA device exists."""
    platforms = os.environ.get("JAX_PLATFORMS", "").lower()
    if platforms:
        return any(p in platforms for p in ("cuda", "gpu", "rocm"))
    return bool(glob.glob("/dev/nvidia[0-9]*"))


def cpu_pin_needed() -> bool:
    return not gpu_expected() and os.environ.get("INTERREP_MJX_NO_PIN", "") != "1"


def usable_cores() -> list[int]:
    """The cores this process tree may use: those allowed before the one-core pin (which only the jax
    process needs; a helper process that runs no jax may take another of them)."""
    allowed = os.environ.get("INTERREP_MJX_ALLOWED_CORES")
    if allowed:
        return [int(c) for c in allowed.split(",")]
    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(os.cpu_count() or 1))


def pin_cpu_if_needed() -> bool:
    """Pins this process to one core when it will run jax on the CPU. Returns True if pinned.

    Must run before the jax CPU backend is created; if jax already ran a
    computation in this process, the pin comes too late and we say so.
    """
    if not cpu_pin_needed() or not hasattr(os, "sched_setaffinity"):
        return False
    # the cores this process tree may use, kept from before the first pin: a child of a pinned
    # process (a pytest-xdist worker) inherits the one-core mask but may take another core
    cores = usable_cores()
    os.environ["INTERREP_MJX_ALLOWED_CORES"] = ",".join(map(str, cores))
    os.sched_setaffinity(0, {cores[int(os.environ.get("INTERREP_MJX_PIN_CORE", "0")) % len(cores)]})
    if "jax" in sys.modules:
        xb = getattr(sys.modules.get("jax._src.xla_bridge"), "_backends", None)
        if xb:
            print("interrep_mjx: warning: jax backend started before the CPU pin; vmapped MJX "
                  "may deadlock. Import interrep_mjx before running jax code.", file=sys.stderr)
    return True


def peak_memory_note() -> str:
    """", peak device memory X GiB" of this process's first jax device, or "" where its backend keeps no such
    count (the CPU): what a process needs of a GPU, to share one among several (child_env)."""
    import jax
    stats = jax.local_devices()[0].memory_stats() or {}
    return f", peak device memory {stats['peak_bytes_in_use'] / 2**30:.1f} GiB" if "peak_bytes_in_use" in stats else ""


def child_env(slot: int, n: int, mem_fraction: float) -> dict[str, str]:
    """The environment of one of ``n`` jax processes run side by side (``slot`` in 0..n-1): on a GPU each
    takes at most ``mem_fraction / n`` of its memory (all of it at start unless XLA_PYTHON_CLIENT_PREALLOCATE is
    false), on a CPU each pins to a core of its own (the slot-th,
    modulo their number); output unbuffered, so that it can be followed line by line."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env["XLA_PYTHON_CLIENT_MEM_FRACTION"] = f"{mem_fraction / n:.3f}"
    env["INTERREP_MJX_PIN_CORE"] = str(slot)
    return env


def run_side_by_side(names: list[str], command, parallel: int, mem_fraction: float,
                     may_start=lambda name: True, codes: dict | None = None) -> dict[str, int]:
    """Runs the process ``command(name)`` (an argv list, built when it starts) for each of names in order, up to
    ``parallel`` at once, each with ``child_env`` of a free slot; prints their output line by line, each line after
    "[name] "; starts no more once ``may_start(name)`` is False. Processes still running when this call ends by an
    exception (a time limit's SIGTERM in the caller, Ctrl-C) are terminated. Returns {name: exit code} of those
    started, also written into ``codes`` (where given) as each exits, for a caller's record of an interrupted call."""
    import subprocess
    import threading
    import time

    def relay(name: str, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            print(f"[{name}] {line}", end="", flush=True)

    pending, running = list(names), {}  # running: name -> (process, slot, relay thread)
    codes = {} if codes is None else codes
    try:
        while pending or running:
            free = sorted(set(range(parallel)) - {slot for _, slot, _ in running.values()})
            while pending and free:
                if not may_start(pending[0]):
                    pending.clear()
                    break
                name, slot = pending.pop(0), free.pop(0)
                proc = subprocess.Popen(command(name), env=child_env(slot, parallel, mem_fraction), text=True,
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
                running[name] = (proc, slot, threading.Thread(target=relay, args=(name, proc), daemon=True))
                running[name][2].start()
                print(f"[{name}] started (process {proc.pid}, slot {slot})", flush=True)
            time.sleep(0.2)
            for name, (proc, _, thread) in list(running.items()):
                if proc.poll() is not None:
                    thread.join()
                    codes[name] = proc.returncode
                    del running[name]
                    print(f"[{name}] exited with code {proc.returncode}", flush=True)
    finally:
        for proc, _, _ in running.values():
            proc.terminate()
            proc.wait()
    return codes


# mujoco-mjx (3.3+) prints these two lines on stdout whenever its optional NVIDIA Warp backend is not
# installed, i.e. in every process that imports MJX here: the Warp backend is not used by this package
_WARP_MISSING = ("Failed to import warp: No module named", "Failed to import mujoco_warp: No module named")


class _QuietWarpImport(importlib.abc.MetaPathFinder):
    """Finds ``mujoco.mjx.warp`` as usual and runs its import with the two 'Warp not installed' lines
    dropped; everything else it prints (a Warp that is installed but broken, say) still goes out."""

    def find_spec(self, name, path=None, target=None):
        if name != "mujoco.mjx.warp":
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        exec_module = loader.exec_module

        def quiet_exec_module(module):
            out = io.StringIO()
            try:
                with contextlib.redirect_stdout(out):
                    exec_module(module)
            finally:
                kept = [line for line in out.getvalue().splitlines(keepends=True)
                        if not line.startswith(_WARP_MISSING)]
                if kept:
                    sys.stdout.write("".join(kept))

        loader.exec_module = quiet_exec_module
        return spec


def quiet_warp_import() -> bool:
    """Silences mujoco-mjx's 'Failed to import warp' lines (its optional Warp backend, not used here).
    Returns False where ``mujoco.mjx.warp`` was already imported (too late) or the filter is in place."""
    if "mujoco.mjx.warp" in sys.modules or any(isinstance(f, _QuietWarpImport) for f in sys.meta_path):
        return False
    sys.meta_path.insert(0, _QuietWarpImport())
    return True


# XLA flags for a CPU-only process: with jaxlib 0.10's new CPU fusion emitters an MJX step takes 1.4-1.5x as long
# to compile and runs no faster (docs/design-choices.md, "CPU compile time"); flags the user set in XLA_FLAGS win
CPU_XLA_FLAGS = ("--xla_cpu_use_fusion_emitters=false",)


def set_cpu_xla_flags() -> list[str]:
    """Appends CPU_XLA_FLAGS to XLA_FLAGS when no GPU will be used. Returns the flags added.

    Must run before the jax CPU backend is created (it reads XLA_FLAGS once); a flag whose name
    XLA_FLAGS already holds is left to the user's value."""
    if gpu_expected():
        return []
    current = os.environ.get("XLA_FLAGS", "")
    added = [f for f in CPU_XLA_FLAGS if f.split("=")[0] not in current]
    if added:
        os.environ["XLA_FLAGS"] = " ".join([current, *added]).strip()
    return added


def enable_compilation_cache(path: str | None = None) -> str:
    """Turns on jax's persistent compilation cache (MJX programs take ~1 min to compile on CPU),
    with keys that name a program by what it computes (``use_canonical_cache_keys``).

    path: default $INTERREP_MJX_JAX_CACHE or ~/.cache/interrep_mjx/jax. Returns the folder.
    """
    import jax

    path = path or os.environ.get("INTERREP_MJX_JAX_CACHE") or os.path.expanduser("~/.cache/interrep_mjx/jax")
    os.makedirs(path, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    use_canonical_cache_keys()
    return path


_NAME = r'("(?:[^"\\]|\\.)*"|[\w$.-]+)'  # an MLIR symbol name, bare or quoted
_FUNC_HEAD = re.compile(r"^  func\.func (public|private) @" + _NAME)
_SYMBOL = re.compile("@" + _NAME)


def canonical_module_text(text: str) -> str:
    """The printed MLIR module ``text`` with its private functions named by content.

    jax lowers one jitted helper (``jnp.where``, ``remainder``...) to one private function per
    distinct jaxpr object; whether two traces of it share one depends on what jax's caches still
    hold, so one program can come out with its helpers numbered, or split, differently. Here each
    private function gets a name hashed from its body with its callees' names already replaced,
    identical functions merge, and the module becomes one sorted list of them: equal texts mean
    equal programs. Expects jax's printing: top-level functions open with ``  func.func`` and
    close with ``  }``.
    """
    lines = text.splitlines()
    head, tail, funcs, current = [], [], {}, None
    for line in lines:
        m = _FUNC_HEAD.match(line)
        if m:
            current = (m.group(1), m.group(2))
            funcs[current] = [line]
        elif current is not None:
            funcs[current].append(line)
            if line == "  }":
                current = None
        else:
            (tail if funcs else head).append(line)
    private = {name for vis, name in funcs if vis == "private"}
    bodies = {name: "\n".join(body) for (vis, name), body in funcs.items()}
    @functools.cache
    def canonical_body(name: str) -> str:  # its own and its callees' names replaced
        body = bodies[name].replace(f"@{name}(", "@SELF(", 1) if name in private else bodies[name]
        return _SYMBOL.sub(lambda s: "@f" + canonical_id(s.group(1)) if s.group(1) in private else s.group(0), body)

    @functools.cache
    def canonical_id(name: str) -> str:
        return hashlib.sha256(canonical_body(name).encode()).hexdigest()[:24]

    return "\n".join(head + sorted({canonical_body(name) for name in bodies}) + tail)


def use_canonical_cache_keys() -> bool:
    """Makes jax's persistent-cache key hash ``canonical_module_text`` of a program, so that the same
    program traced twice (another test, another example, another process) hits the cache instead of
    compiling again. Returns False, changing nothing, where this jax has no such hook.
    """
    try:
        from jax._src import cache_key
        from jax._src.lib.mlir import passmanager
    except ImportError:
        return False
    original = getattr(cache_key, "_canonicalize_ir", None)
    if original is None or getattr(original, "canonical_text", False):
        return original is not None

    def canonicalize_ir(module, *args, **kwargs):
        # jax's own key wherever this jax's internals differ from 0.10's (the GPU image's jax has
        # another signature) or a callback must be scrubbed from the program first
        if (not hasattr(cache_key, "_remove_callbacks") or len(args) != 1 or kwargs
                or args[0] != cache_key.IgnoreCallbacks.NO):
            return original(module, *args, **kwargs)
        with module.context:
            clone = module.operation.clone()
            passmanager.PassManager.parse("builtin.module(strip-debuginfo)").run(clone.operation)
            return canonical_module_text(str(clone)).encode()

    canonicalize_ir.canonical_text = True
    canonicalize_ir.original = original
    cache_key._canonicalize_ir = canonicalize_ir
    return True


def init_distributed(coordinator: str, num_processes: int, process_id: int) -> None:
    """Joins a multi-process jax run (one process per host, or several on one host): afterwards
    ``jax.devices()`` lists every process's devices and one global mesh spans them all.

    coordinator: "host:port" of process 0. Must run before jax's first computation. On CPU the
    cross-process collectives go through gloo.
    """
    import jax

    if not gpu_expected():
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator, num_processes=num_processes, process_id=process_id)
