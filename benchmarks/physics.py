"""Physics throughput of the grasp env: env-steps/s vs batch size and solver settings.

Measures jit(vmap(env.step)) inside a lax.scan of --steps env steps (each = frame_skip
MJX steps), compile time separately, against sequential C MuJoCo mj_step on the same
model in the same run. Also: cost vs object-set size (objects not in a world must cost
nothing) and the held-grasp rate of the scripted grasp under each solver setting.

  python benchmarks/physics.py                       # full sweep (GPU)
  python benchmarks/physics.py --batches 1,4 --steps 2 --settings default --no-grasp  # smoke (CPU)
"""

from __future__ import annotations

import argparse
import time

import _common
import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from interrep_mjx.assets import default_objects
from interrep_mjx.demos.scripted import LIFTED_BY, default_params, held_after_lift, jit_rollout, object_heights
from interrep_mjx.envs import make_env
from interrep_mjx.runs import physics_defaults

# each setting is complete over the solver and the step; "default" is the env's own, the 2 ms x 5,
# Newton 4 / ls 8 of "dt2ms_skip5_newton4_ls8"
DT2MS = dict(timestep=0.002, frame_skip=5)
DT5MS = dict(timestep=0.005, frame_skip=2)
SETTINGS = {
    "default": physics_defaults("grasp", "adroit"),  # the env's own (interrep_mjx/envs/hands.py)
    # the default physics with MJX's own Newton solve in place of interrep_mjx/envs/newton.py's
    "default_mjx_newton": dict(physics_defaults("grasp", "adroit"), newton_impl="mjx"),
    "dt2ms_skip5_newton4_ls8": dict(solver="newton", iterations=4, ls_iterations=8, **DT2MS),
    "stock_newton20_ls50": dict(solver="newton", iterations=20, ls_iterations=50, **DT2MS),
    "newton3_ls8": dict(solver="newton", iterations=3, ls_iterations=8, **DT2MS),
    "newton4_ls4": dict(solver="newton", iterations=4, ls_iterations=4, **DT2MS),
    "newton3_ls4": dict(solver="newton", iterations=3, ls_iterations=4, **DT2MS),
    "newton5_ls4": dict(solver="newton", iterations=5, ls_iterations=4, **DT2MS),
    "newton2_ls4": dict(solver="newton", iterations=2, ls_iterations=4, **DT2MS),
    "newton1_ls4": dict(solver="newton", iterations=1, ls_iterations=4, **DT2MS),
    "cg4_ls8": dict(solver="cg", iterations=4, ls_iterations=8, **DT2MS),
    "default_maxcontact32": dict(solver="newton", iterations=4, ls_iterations=8, max_contact_points=32, **DT2MS),
    # the same control interval (10 ms) in fewer, longer physics steps (MuJoCo Playground's LEAP env: 10 ms)
    "dt5ms_skip2": dict(solver="newton", iterations=4, ls_iterations=8, **DT5MS),
    "dt10ms_skip1": dict(solver="newton", iterations=4, ls_iterations=8, timestep=0.01, frame_skip=1),
    "dt5ms_skip2_implicitfast": dict(solver="newton", iterations=4, ls_iterations=8, integrator="implicitfast",
                                     **DT5MS),
    "dt5ms_skip2_newton5_ls4": dict(solver="newton", iterations=5, ls_iterations=4, **DT5MS),
}


def random_rollout(env, batch: int, steps: int):
    """(jitted run(states) -> states, initial states): `steps` env steps of `batch` worlds under
    uniform random actions in [-1, 1], one lax.scan of vmap(env.step)."""
    rng = jax.random.split(jax.random.PRNGKey(0), batch)
    state = jax.jit(jax.vmap(env.reset))(rng)

    @jax.jit
    def run(s):
        def body(s, k):
            a = jax.random.uniform(k, (batch, env.action_size), minval=-1, maxval=1)
            return jax.vmap(env.step)(s, a), None
        s, _ = jax.lax.scan(body, s, jax.random.split(jax.random.PRNGKey(1), steps))
        return s

    return run, state


def env_rate(env, batch: int, steps: int) -> dict:
    run, state = random_rollout(env, batch, steps)
    first, best = _common.time_fn(run, state)
    rate = batch * steps / best
    return dict(batch=batch, steps=steps, compile_s=first - best, seconds=best, env_steps_per_s=rate,
                physics_steps_per_s=rate * env.config.frame_skip)


def cpu_mujoco_rate(mj: mujoco.MjModel, steps: int = 2000) -> dict:
    d = mujoco.MjData(mj)
    rng = np.random.default_rng(0)
    lo, hi = mj.actuator_ctrlrange.T
    t0 = time.perf_counter()
    for i in range(steps):
        if i % 5 == 0:
            d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(mj, d)
    dt = time.perf_counter() - t0
    return dict(physics_steps_per_s=steps / dt, env_steps_per_s=steps / dt / 5, solver_iterations=mj.opt.iterations)


def grasp_rate(env, n: int = 64) -> dict:
    params = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), default_params())
    ids = jnp.arange(n) % env.num_objects
    final, traj = jit_rollout(env, 320)(jax.random.PRNGKey(0), ids, params)
    lifted = object_heights(env, traj)[LIFTED_BY] > 0.1
    held = held_after_lift(env, traj)
    return dict(worlds=n, lifted=float(lifted.mean()), held_200_steps=float(held.mean()),
                success=float(np.asarray(final.metrics["success"]).mean()))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default="1,256,2048,8192")
    p.add_argument("--settings", default="stock_newton20_ls50,newton2_ls4,newton1_ls4,cg4_ls8,default_maxcontact32",
                   help=f"comma list of {list(SETTINGS)} (default solver: taken from the batch sweep)")
    p.add_argument("--settings-batch", type=int, default=8192)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--grasp-settings", default="default,newton2_ls4")
    p.add_argument("--no-grasp", action="store_true")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    info = _common.device_info()
    print(info)
    objects = default_objects()
    grasp_objects = default_objects(names=["sphere_medium", "box_small", "cylinder_medium", "mug"])
    results = dict(device=info, objects=[o.name for o in objects], sweeps={})
    envs = {}

    def get_env(name, objs=objects):
        key = (name, len(objs))
        if key not in envs:
            envs[key] = make_env("adroit_grasp", objs, dict(SETTINGS[name]))
        return envs[key]

    base = get_env("default")
    results["cpu_mujoco_sequential"] = cpu_mujoco_rate(base.mj_model)
    results["cpu_mujoco_sequential_stock_solver"] = cpu_mujoco_rate(get_env("stock_newton20_ls50").mj_model)
    print("cpu mujoco", results["cpu_mujoco_sequential"])
    rows = []
    for b in [int(x) for x in args.batches.split(",")]:
        r = env_rate(base, b, args.steps)
        rows.append(r)
        print("default", r)
    results["sweeps"]["batch_default_solver"] = rows
    save = lambda: _common.write_json(f"physics_{_common.tag(info)}.json", results, args.out)
    save()  # after each sweep: a run cut short keeps what it measured
    same = [r for r in rows if r["batch"] == args.settings_batch]
    ref = same[0] if same else env_rate(base, args.settings_batch, args.steps)
    rows = [dict(setting="default", **SETTINGS["default"], **ref)]
    for name in args.settings.split(","):
        if name == "default":
            continue
        r = dict(setting=name, **SETTINGS[name], **env_rate(get_env(name), args.settings_batch, args.steps))
        rows.append(r)
        print(r)
    results["sweeps"]["solver_settings"] = rows
    save()
    one = make_env("adroit_grasp", objects[:1], dict(SETTINGS["default"]))
    results["sweeps"]["object_set_size"] = [
        dict(num_objects=1, **env_rate(one, args.settings_batch, args.steps)),
        dict(num_objects=len(objects), **ref)]
    print(results["sweeps"]["object_set_size"])
    save()
    if not args.no_grasp:
        rows = []
        for name in args.grasp_settings.split(","):
            r = dict(setting=name, **grasp_rate(get_env(name, grasp_objects)))
            rows.append(r)
            print("grasp", r)
            results["held_grasp"] = rows
            save()


if __name__ == "__main__":
    main()
