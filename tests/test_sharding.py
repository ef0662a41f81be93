"""Data parallelism over devices: on 4 virtual CPU devices a run equals the single-device run."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FAST = "--xla_backend_optimization_level=0"  # these short subprocess runs are compile-bound: compile faster

SCRIPT = textwrap.dedent("""
    import interrep_mjx, jax, numpy as np
    from jax.sharding import Mesh
    from interrep_mjx.envs import make_env
    from interrep_mjx.rl import Observer, default_config, make_train
    assert jax.device_count() == 4, jax.devices()
    env, obs = make_env("point_reach"), Observer(6, 0)
    cfg = default_config()
    # a well-conditioned Fisher solve (damping 0.1, not mjrl's 1e-4): with 1e-4 the first NPG step's g^T F^-1 g
    # moves by up to 15 % under a different XLA CPU flag set, so the comparison would test CG's float32
    # rounding, not the sharding
    cfg.update(algo="{algo}", use_demos=False, num_envs=16, num_iters=3, hidden=(32, 32), cg_damping=0.1)
    out = []
    for mesh in (None, Mesh(np.array(jax.devices()), ("worlds",))):
        runner, m = jax.jit(make_train(cfg, env, obs, mesh=mesh).train)(jax.random.PRNGKey(0))
        out.append((np.asarray(m["episode_return"]), np.asarray(runner.params["log_std"])))
    # rounding-level differences grow over the 3 updates (sampled actions, CG): measured on CPU, returns
    # agree to ~2e-4 and log_std to ~3e-3 of its value
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=1e-2, atol=1e-4)
    print("sharded == single", out[0][0])
""")


def _run(algo):
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=4 " + FAST, "JAX_PLATFORMS": "cpu",
           "JAX_DEFAULT_MATMUL_PRECISION": "highest"}
    return subprocess.run([sys.executable, "-c", SCRIPT.format(algo=algo)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=500)


def test_sharded_dapg_equals_single_device():
    r = _run("dapg")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "sharded == single" in r.stdout


def test_sharded_ppo_equals_single_device():
    r = _run("ppo")
    assert r.returncode == 0, r.stderr[-3000:]



def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_two_processes_equal_one_process(tmp_path):
    """jax.distributed on localhost: 2 processes x 2 virtual devices train like 1 process x 4."""
    flags = [sys.executable, "train.py", "--task", "point_reach", "--seeds", "0,1", "--num_envs", "16", "--iters",
             "2", "--checkpoint_every", "1"]
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "JAX_DEFAULT_MATMUL_PRECISION": "highest"}
    one = subprocess.run(flags + ["--out", str(tmp_path / "one")], cwd=ROOT, capture_output=True, text=True,
                         timeout=400, env={**env, "XLA_FLAGS": "--xla_force_host_platform_device_count=4 " + FAST})
    assert one.returncode == 0, one.stderr[-3000:]
    port, two = _free_port(), tmp_path / "two"
    procs = [subprocess.Popen(flags + ["--out", str(two), "--coordinator", f"localhost:{port}", "--num_processes",
                                       "2", "--process_id", str(i)], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True,
                              env={**env, "XLA_FLAGS": "--xla_force_host_platform_device_count=2 " + FAST})
             for i in range(2)]
    outs = [p.communicate(timeout=400)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), outs[0][-2000:] + outs[1][-2000:]
    assert "x 4 in 2 process(es)" in outs[0]
    rows = [[json.loads(line) for line in (d / "metrics.jsonl").read_text().splitlines()] for d in (tmp_path / "one", two)]
    assert len(rows[1]) == 2 and len(rows[1][0]["episode_return_per_seed"]) == 2  # 2 iterations x 2 seeds, once
    # iteration 1's rollout and policy gradient (cross-device reductions) agree to float precision;
    # the processes' different summation order then grows through CG (step size 0.1 % apart), the
    # KL of an oversized first step (~1.9 here; 2.5 % apart) and the next rollout (1 % apart in
    # iteration 2), so those are checked loosely
    tight = ("episode_return_per_seed", "grad_norm_per_seed", "surrogate_per_seed", "success_rate_per_seed")
    for k in [k for k in rows[0][0] if k.endswith("_per_seed")]:
        tol = dict(rtol=1e-4, atol=1e-5) if k in tight else dict(rtol=0.05, atol=1e-4)
        np.testing.assert_allclose(rows[0][0][k], rows[1][0][k], err_msg=k, **tol)
    np.testing.assert_allclose(rows[0][1]["episode_return_per_seed"], rows[1][1]["episode_return_per_seed"], rtol=0.05)
    assert (two / "checkpoints" / "2").is_dir()
