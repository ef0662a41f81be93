"""Data parallelism over devices: on 4 virtual CPU devices a run equals the single-device run."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent("""
    import interrep_mjx, jax, numpy as np
    from jax.sharding import Mesh
    from interrep_mjx.envs import make_env
    from interrep_mjx.rl import Observer, default_config, make_train
    assert jax.device_count() == 4, jax.devices()
    env, obs = make_env("point_reach"), Observer(6, 0)
    cfg = default_config()
    cfg.update(algo="{algo}", use_demos=False, num_envs=16, num_iters=3, hidden=(32, 32))
    out = []
    for mesh in (None, Mesh(np.array(jax.devices()), ("worlds",))):
        runner, m = jax.jit(make_train(cfg, env, obs, mesh=mesh).train)(jax.random.PRNGKey(0))
        out.append((np.asarray(m["episode_return"]), np.asarray(runner.params["log_std"])))
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=1e-4, atol=1e-4)
    print("sharded == single", out[0][0])
""")


def _run(algo):
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=4", "JAX_PLATFORMS": "cpu",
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

