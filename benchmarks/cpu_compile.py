"""CPU compile and run time of the Adroit grasp env's jit(vmap(step)) (or, with --program rollout,
of the scripted grasp's lax.scan rollout; with plan or act, of that script's pieces alone) under
this process's XLA_FLAGS.

The test suite is compile-bound on the CPU, so its length follows how fast XLA compiles MJX
programs. Per batch: trace + lower, compile (persistent cache off), then --steps env steps.
Run two flag sets side by side, one core each, for an A/B on equal footing:

  XLA_FLAGS=--xla_cpu_use_fusion_emitters=true INTERREP_MJX_PIN_CORE=0 python benchmarks/cpu_compile.py --name on &
  XLA_FLAGS=--xla_cpu_use_fusion_emitters=false INTERREP_MJX_PIN_CORE=1 python benchmarks/cpu_compile.py --name off

(``import interrep_mjx`` adds ``platform.CPU_XLA_FLAGS`` only where XLA_FLAGS does not name them.)
"""

from __future__ import annotations

import argparse
import time

import _common
import jax
import jax.numpy as jnp

from interrep_mjx.assets import default_objects
from interrep_mjx.demos.scripted import ScriptedGrasp, default_params, jit_rollout
from interrep_mjx.envs import make_env


def measure(env, batch: int, steps: int) -> dict:
    """Seconds to trace + lower, compile and run ``steps`` env steps of batch worlds; qpos sum as a check."""
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    action = 0.3 * jnp.ones((batch, env.action_size))

    def run_steps(run):
        s = state
        for _ in range(steps):
            s = run(s, action)
        return s

    return _timed(jax.jit(jax.vmap(env.step)), (state, action), steps, run_steps, batch)


def _batched_params(batch: int):
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + jnp.shape(x)), default_params())


def measure_rollout(env, batch: int, steps: int) -> dict:
    """The same for the scripted grasp's ``steps``-step rollout (one lax.scan over env steps), run once."""
    args = (jax.random.PRNGKey(0), jnp.zeros(batch, jnp.int32), _batched_params(batch))
    return _timed(jit_rollout(env, steps), args, steps, lambda run: run(*args)[0], batch)


def measure_script_piece(env, batch: int, piece: str) -> dict:
    """The same for one piece of the scripted grasp alone, jit(vmap(plan)) or jit(vmap(act)) on
    the reset state, run once; qpos_sum is then that of the reset state."""
    script, params = ScriptedGrasp(env), _batched_params(batch)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch),
                                         jnp.zeros(batch, jnp.int32))
    args = (state, params)
    if piece == "act":
        args = (jax.jit(jax.vmap(script.plan))(state, params), state, params)

    def run_once(run):
        jax.block_until_ready(run(*args))
        return state

    return _timed(jax.jit(jax.vmap(getattr(script, piece))), args, 0, run_once, batch)


def _timed(fn, args, steps: int, run_all, batch: int) -> dict:
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    t1 = time.perf_counter()
    run = lowered.compile()
    t2 = time.perf_counter()
    state = jax.block_until_ready(run_all(run))
    t3 = time.perf_counter()
    return dict(batch=batch, steps=steps, lower_s=t1 - t0, compile_s=t2 - t1, run_s=t3 - t2,
                qpos_sum=float(state.data.qpos.sum()))


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default="3,32", help="comma list of world counts")
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--program", default="step", choices=["step", "rollout", "plan", "act"],
                   help="jit(vmap(step)), the scripted grasp's --steps-step rollout (one lax.scan), or "
                        "that script's plan or act alone (--steps unused)")
    p.add_argument("--name", default="default", help="result file cpu_compile_NAME.json")
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    jax.config.update("jax_enable_compilation_cache", False)
    info = _common.device_info()
    env = make_env("adroit_grasp", default_objects(names=("sphere_medium", "box_small")), dict(num_slots=2))
    rows = []
    for b in (int(x) for x in args.batches.split(",")):
        if args.program in ("plan", "act"):
            rows.append(measure_script_piece(env, b, args.program))
        else:
            rows.append((measure if args.program == "step" else measure_rollout)(env, b, args.steps))
        print(rows[-1], flush=True)
    payload = dict(device=info, program=args.program, rows=rows)
    _common.write_json(f"cpu_compile_{args.name}.json", payload, args.out)
    return payload


if __name__ == "__main__":
    main()
