"""Progress lines with elapsed time and ETA, one helper for every long stage (objects, demo search,
BC, rollouts).

``Progress`` serves host loops; ``device_report`` serves the steps of a compiled scan through
``jax.debug.callback``, on the CPU only (decided at trace time): GPU programs hold no host callback.
A program with a host callback is not written to jax's persistent compile cache, so the callers
that want these lines (train.py, the demo CLI) ask for them; by default programs have none.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from typing import Callable, Iterator

EVERY_S = 15.0  # the least seconds between two lines of one stage (its first and last steps always print)
SILENCE_S = 25.0  # ``busy`` speaks after this long without a line (longer than EVERY_S: not between two lines)


_SAID = [time.time()]  # when the last progress line went out (``busy`` speaks after SILENCE_S without one)


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


@contextlib.contextmanager
def busy(label: str, log: Callable[[str], None] = _stderr, every_s: float = SILENCE_S) -> Iterator[None]:
    """While the block runs, says '<label>, 1.5 min so far' whenever no progress line went out for
    ``every_s`` seconds of it: a compile (XLA takes minutes on a CPU) or a call that reports nothing."""
    t0, done = time.time(), threading.Event()

    def speak():
        while not done.wait(1.0):
            if time.time() - max(_SAID[0], t0) >= every_s:
                _SAID[0] = time.time()
                log(f"{label}, {(_SAID[0] - t0) / 60:.1f} min so far")

    thread = threading.Thread(target=speak, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


class Progress:
    """Says '<label> 40/200, 1.2 min, ETA 4.8 min[, note]' as a stage of ``total`` steps advances: at
    its first step, then whenever ``every_s`` seconds passed since the last line, and at its end."""

    def __init__(self, label: str, total: int, log: Callable[[str], None] = _stderr, every_s: float = EVERY_S):
        self.label, self.total, self.log, self.every_s = label, total, log, every_s
        self.t0, self.done, self.said = time.time(), 0, float("-inf")

    def __call__(self, done: int, note: str = "") -> None:
        """Step ``done`` of ``total`` is complete. A step already reported is ignored (a program
        vmapped over seeds reports each step once per seed)."""
        if done <= self.done:
            return
        now, first = time.time(), self.done == 0
        self.done = done
        if not (first or done >= self.total or now - self.said >= self.every_s):
            return
        self.said = _SAID[0] = now
        elapsed = now - self.t0
        eta = elapsed / done * (self.total - done)
        self.log(f"{self.label} {done}/{self.total}, {elapsed / 60:.1f} min, ETA {eta / 60:.1f} min"
                 + (f", {note}" if note else ""))

    def waiting(self, note: str) -> None:
        """A line while a step takes long: '<label> 3/19, 1.2 min so far, <note>'."""
        self.said = _SAID[0] = time.time()
        self.log(f"{self.label} {self.done}/{self.total}, {(self.said - self.t0) / 60:.1f} min so far, {note}")


_RUNNING: dict[str, Progress] = {}  # the stages that compiled programs report, by label


def reports_on_device(label: str | None) -> bool:
    """Whether a compiled loop given this progress label reports (a label, on the CPU; decided at
    trace time): elsewhere the loop is traced exactly as without one."""
    import jax
    return bool(label) and jax.default_backend() == "cpu"


def device_report(label: str, done, total: int, value, value_name: str | None = None, index=None) -> None:
    """Inside a jitted program: step ``done`` (a traced int) of ``total`` is complete. done == 0 starts
    the stage's clock. ``value`` (a traced scalar computed by the step) orders the line after that
    step; value_name shows it. index: a traced int filling '{}' in label (the iteration). On the CPU
    only (elsewhere this adds nothing to the program); process 0 prints."""
    import jax

    if not reports_on_device(label):
        return

    def host(done, value, index):
        if jax.process_index() != 0:
            return
        name = label.format(int(index)) if index is not None else label
        if int(done) == 0 or name not in _RUNNING:  # a new stage: the finished ones are forgotten
            for old in [k for k, p in _RUNNING.items() if p.done >= p.total]:
                del _RUNNING[old]
            _RUNNING[name] = Progress(name, total, lambda m: print(m, flush=True))
        _RUNNING[name](int(done), f"{value_name} {float(value):.4g}" if value_name else "")

    jax.debug.callback(host, done, value, index)


def scan(f, init, xs, label: str | None, value: Callable, per_step: int = 1, value_name: str | None = None,
         index=None):
    """``jax.lax.scan(f, init, xs)`` that, where ``reports_on_device(label)``, reports step k of the
    scan as ``k * per_step`` done of ``len(xs) * per_step``, its line ordered after the step by
    ``value(carry, y)`` (a traced scalar; value_name shows it). Elsewhere it is the plain scan."""
    import jax
    import jax.numpy as jnp

    if not reports_on_device(label):
        return jax.lax.scan(f, init, xs)
    length = jax.tree.leaves(xs)[0].shape[0]
    total = length * per_step

    def reported(carry, x):
        carry, y = f(carry, x[0])
        device_report(label, (x[1] + 1) * per_step, total, value(carry, y), value_name, index)
        return carry, y

    device_report(label, 0, total, jax.tree.leaves(init)[0].ravel()[0], index=index)
    return jax.lax.scan(reported, init, (xs, jnp.arange(length)))
