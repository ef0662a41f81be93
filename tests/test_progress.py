"""Progress lines: first step, at most one per interval, last step, ETA; compiled loops on the CPU."""

import time

import jax
import jax.numpy as jnp

from interrep_mjx.progress import Progress, busy, device_report, reports_on_device


def test_progress_says_first_last_and_ignores_repeats():
    lines = []
    p = Progress("[x] step", 4, lines.append, every_s=3600.0)
    for done in (1, 1, 2, 3, 3, 4, 4):  # a vmapped program reports every step once per seed
        p(done, "loss 0.5")
    assert len(lines) == 2 and lines[0].startswith("[x] step 1/4, 0.0 min, ETA ") and lines[0].endswith(", loss 0.5")
    assert lines[1].startswith("[x] step 4/4, ") and "ETA 0.0 min" in lines[1]
    p.waiting("busy with y")
    assert lines[2].startswith("[x] step 4/4, ") and lines[2].endswith("min so far, busy with y")


def test_a_scan_reports_its_steps_on_the_cpu(capsys):
    def body(c, i):
        c = c + 1.0
        device_report("[x] iter {}: step", i + 1, 3, c, "sum", index=jnp.int32(7))
        return c, c

    def run(x):
        device_report("[x] iter {}: step", 0, 3, x, index=jnp.int32(7))
        return jax.lax.scan(body, x, jnp.arange(3))[1]

    assert reports_on_device("[x]") and not reports_on_device(None)  # on this CPU
    out = jax.jit(jax.vmap(run))(jnp.zeros(2))  # two seeds: each step is said once
    assert out.shape == (2, 3)
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[x]")]
    assert lines[0].startswith("[x] iter 7: step 1/3, ") and lines[0].endswith(", sum 1")
    assert lines[-1].startswith("[x] iter 7: step 3/3, ") and len(lines) == 2


def test_busy_speaks_only_after_a_silence():
    lines = []
    with busy("[x] compiling", lines.append, every_s=0.05):
        time.sleep(1.3)
    assert lines and lines[0].startswith("[x] compiling, 0.0 min so far")
    quiet = []
    with busy("[x] quick", quiet.append, every_s=60.0):
        time.sleep(1.1)
    assert quiet == []
