"""Grasp env: physics, reset distribution, rewards, success, multi-object batches, physics resets."""

import os
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco.mjx._src import solver as mjx_solver

from conftest import batch
from interrep_mjx.demos.scripted import (LIFTED_BY, default_params, held_after_lift, jit_rollout,
                                         object_heights)
from interrep_mjx.envs import make_env, newton
from interrep_mjx.envs.base import physics_ok
from interrep_mjx.platform import cpu_pin_needed


def test_cpu_pin_in_force():
    if not cpu_pin_needed():
        pytest.skip("a GPU is expected: the CPU pin is off by design")
    assert len(os.sched_getaffinity(0)) == 1


def test_physics_options_reach_the_model(objects):
    cfg = dict(num_slots=2, timestep=0.004, integrator="implicitfast", iterations=6, ls_iterations=3)  # none default
    opt = make_env("adroit_grasp", objects, cfg).mj_model.opt
    assert (opt.timestep, opt.integrator, opt.iterations, opt.ls_iterations) == (
        0.004, mujoco.mjtIntegrator.mjINT_IMPLICITFAST, 6, 3)
    with pytest.raises(ValueError, match="unknown integrator 'rk5'"):
        make_env("adroit_grasp", objects, dict(num_slots=2, integrator="rk5"))
    with pytest.raises(ValueError, match="unknown newton_impl 'lu'"):
        make_env("adroit_grasp", objects, dict(num_slots=2, newton_impl="lu"))


def test_reset_distribution(env, vreset):
    n = 256
    s = vreset(jax.random.split(jax.random.PRNGKey(1), n), jnp.arange(n) % 2)
    pos = np.asarray(s.obs["object_pos"])
    assert (pos[:, 0] >= -0.05).all() and (pos[:, 0] <= 0.05).all()
    assert (pos[:, 1] >= -0.05).all() and (pos[:, 1] <= 0.0).all()
    assert np.ptp(pos[:, 0]) > 0.08 and np.ptp(pos[:, 1]) > 0.04  # the ranges are covered
    q = np.asarray(s.obs["object_quat"])
    yaw = 2 * np.arctan2(q[:, 3], q[:, 0])
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    assert np.ptp(yaw) > 5.5 and np.allclose(q[:, 1:3], 0)
    np.testing.assert_allclose(np.asarray(s.info["target_pos"]) - pos, np.tile([0, 0, 0.15], (n, 1)),
                               atol=1e-6)
    assert float(s.reward.sum()) == 0 and float(s.done.sum()) == 0


def test_random_object_ids_cover_the_set(env):
    ids = jax.jit(jax.vmap(lambda r: env.reset(r).info["object_id"]))(
        jax.random.split(jax.random.PRNGKey(3), 64))
    assert set(np.asarray(ids).tolist()) == {0, 1}


def test_physics_moves_under_actions(env, vreset, vstep):
    s = vreset(jax.random.split(jax.random.PRNGKey(0), 3), jnp.zeros(3, jnp.int32))
    a = jnp.zeros((3, env.action_size)).at[0, 2].set(1.0).at[1, 2].set(-1.0)  # ARTz forward / back / still
    for _ in range(10):
        s = vstep(s, a)
    palm_y = np.asarray(s.obs["fingertips"][:, -1, 1])
    assert palm_y[0] - palm_y[1] > 0.1, palm_y  # hands 10+ cm apart after 0.1 s
    assert np.asarray(s.info["step"]).tolist() == [10, 10, 10]


def test_vmap_equals_single_world(env, vreset, vstep):
    s = vreset(jax.random.split(jax.random.PRNGKey(4), 3), jnp.array([0, 1, 0]))
    a = jax.random.uniform(jax.random.PRNGKey(5), (3, env.action_size), minval=-1, maxval=1)
    batched = vstep(s, a)
    single = jax.jit(env.step)(jax.tree.map(lambda x: x[1], s), a[1])
    for key in ("f_pro", "object_pos", "fingertips", "state"):
        np.testing.assert_allclose(np.asarray(batched.obs[key][1]), np.asarray(single.obs[key]),
                                   rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(float(batched.reward[1]), float(single.reward), rtol=1e-5, atol=1e-6)


def test_each_world_gets_its_own_object(env, vreset, vstep):
    """Sphere and box differ in the physics: a box rests on 4 table contacts, a sphere on fewer."""
    s = vreset(jax.random.split(jax.random.PRNGKey(6), 3), jnp.array([0, 1, 0]))
    a = jnp.zeros((3, env.action_size)).at[:, 1].set(1.0)  # lift the arm out of the way
    for _ in range(5):
        s = vstep(s, a)
    n = np.asarray(s.metrics["contacts_active"])
    assert n[1] == 4 and n[0] < 4 and n[2] < 4, n
    # and the surface distance of one probe point differs by the object's shape
    probe = jnp.array([[0.0, 0.0, 0.07]])  # 1 cm above the sphere (6 cm), 3 cm above the box (4 cm)
    d = [float(env.surface_distance(probe + s.obs["object_pos"][i] * jnp.array([1, 1, 0]),
                                    jax.tree.map(lambda x: x[i], s.data), i % 2)[0]) for i in (0, 1)]
    top = float(env.bank.render_tris[0, :, :, 2].max())  # the 32-vertex sphere hull's top
    assert 0.07 - top - 1e-4 <= d[0] <= 0.07 - top + 0.005, (d, top)
    np.testing.assert_allclose(d[1], 0.03, atol=5e-4)  # the box sinks ~0.2 mm into the table


def test_physics_ok_needs_finite_state_and_bounded_speed():
    data = lambda qvel, qacc=0.0: SimpleNamespace(qpos=jnp.zeros(3), qvel=jnp.array([0.0, qvel]),
                                                   qacc=jnp.array([qacc]))
    assert bool(physics_ok(data(-499.0), 500.0))
    assert not bool(physics_ok(data(-501.0), 500.0))  # finite but diverging
    assert not bool(physics_ok(data(0.0, np.inf), 500.0)) and not bool(physics_ok(data(np.nan), 500.0))


@pytest.mark.parametrize("bad_qvel", [np.nan, 1.0e4])  # non-finite, and finite but diverging
def test_broken_world_is_reset_others_untouched(env, vreset, vstep, bad_qvel):
    s = vreset(jax.random.split(jax.random.PRNGKey(7), 3), jnp.array([0, 1, 0]))
    a = jnp.zeros((3, env.action_size))
    clean = vstep(s, a)
    bad = s.replace(data=s.data.replace(qvel=s.data.qvel.at[1, 3].set(bad_qvel)))
    out = vstep(bad, a)
    assert np.asarray(out.metrics["physics_reset"]).tolist() == [0.0, 1.0, 0.0]
    assert np.asarray(out.done).tolist() == [0.0, 1.0, 0.0]
    assert np.isfinite(np.asarray(out.data.qpos)).all() and np.isfinite(np.asarray(out.obs["state"])).all()
    np.testing.assert_array_equal(np.asarray(out.data.qpos[1]), np.asarray(s.info["qpos_start"][1]))
    np.testing.assert_array_equal(np.asarray(out.data.qpos[::2]), np.asarray(clean.data.qpos[::2]))
    # the restarted world steps on normally
    again = vstep(out, a)
    assert np.isfinite(np.asarray(again.data.qpos)).all()
    assert np.asarray(again.metrics["physics_reset"]).tolist() == [0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def scripted(env):
    """Scripted grasps of the sphere, 320 steps (lift done by ~140, then held)."""
    n = 6
    params = batch(default_params(), n)
    # the same jitted function and shapes as the demos fixture's generate_demos(steps=320) on 6 worlds:
    # on one worker, whichever runs second reuses the first one's compiled program
    return jit_rollout(env, 320)(jax.random.PRNGKey(0), jnp.zeros(n, jnp.int32), params)


def test_closed_grasp_holds_object_200_steps(env, scripted):
    _, traj = scripted
    z = object_heights(env, traj)
    lifted = z[LIFTED_BY] > 0.1
    held = held_after_lift(env, traj)
    # the scripted grasp is not perfect (some worlds drop the ball), but under the env's
    # solver settings a closed grasp must hold a 0.5 kg object in several worlds
    assert held.sum() >= 2, (lifted, z[LIFTED_BY:LIFTED_BY + 200].min(axis=0))


def test_gemm_newton_solve_matches_mjx_on_held_grasps(objects, env, scripted):
    """envs/newton.py (the default solve) and MJX's Newton solver on the same problems: the
    held-grasp states, with contacts, friction loss and joint limits, give the same
    accelerations and constraint forces to fp32 rounding."""
    final, _ = scripted
    ids, data = final.info["object_id"], final.data
    on_worlds = lambda solve: jax.jit(jax.vmap(lambda i, d: solve(env.bank.model(i), d)))(ids, data)
    ours, mjx_own = on_worlds(newton.solve), on_worlds(mjx_solver.solve)
    touching = np.asarray((data._impl.contact.dist < 0).sum(-1))
    assert (touching >= 3).all(), touching  # the fingers hold the object
    constrained = np.abs(np.asarray(mjx_own.qacc - data.qacc_smooth)).max(-1)
    assert (constrained > 1.0).all(), constrained  # the constraints change the solution
    for key in ("qacc", "qfrc_constraint"):
        a, b = np.asarray(getattr(ours, key)), np.asarray(getattr(mjx_own, key))
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-4 * np.abs(b).max(), err_msg=key)
    a, b = np.asarray(ours._impl.efc_force), np.asarray(mjx_own._impl.efc_force)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-4 * np.abs(b).max())
    assert newton.covers(env.bank.model(ids[0]))
    cg = make_env("adroit_grasp", objects, dict(num_slots=2, solver="cg"))
    assert not newton.covers(cg.bank.model(jnp.int32(0)))  # other solvers step with mjx.step


def test_reward_terms_and_success_counter(env, scripted):
    final, traj = scripted
    reward = np.asarray(traj["reward"])
    st = np.asarray(traj["state"])
    lifted = st[150, :, 32] > 0.1
    w = int(np.argmax(lifted))
    # closing the hand on a lifted object beats an open hand far away (step 0)
    assert reward[150, w] > reward[0, w] + 0.5
    # success counter: steps within 3 cm of the target (recomputed from the trajectory)
    obj = st[1:, :, 30:33]
    target = np.asarray(final.info["target_pos"])[None]
    near = (np.linalg.norm(obj - target, axis=-1) < 0.03)
    counted = np.asarray(final.info["success_count"])
    np.testing.assert_array_equal(near.sum(0) + (np.linalg.norm(np.asarray(final.obs["object_pos"]) - target[0], axis=-1) < 0.03), counted)
    np.testing.assert_array_equal(np.asarray(final.metrics["success"]), (counted >= 50).astype(np.float32))
    assert np.asarray(final.metrics["success"]).sum() >= 1


def test_lift_overshoot_makes_lifting_past_the_target_cost(objects, env):
    """R_lift rises to the target height; above it, it stays flat (default) or falls with lift_overshoot."""
    tent = make_env("adroit_grasp", objects, dict(num_slots=2, lift_overshoot=1.0))
    state = jax.jit(env.reset)(jax.random.PRNGKey(0), jnp.int32(0))
    touching = jnp.ones(len(env.part_names))

    def lift(e, rise):
        obs = {**state.obs, "object_pos": state.info["start_pos"] + jnp.array([0.0, 0.0, rise])}
        return float(e._reward_terms(state.data, state.info, obs, touching)["lift"])

    rises = [0.05, 0.15, 0.18, 0.25]
    flat, peaked = [lift(env, r) for r in rises], [lift(tent, r) for r in rises]
    np.testing.assert_allclose(flat, [1.0, 2.0, 2.0, 2.0], rtol=1e-5)
    np.testing.assert_allclose(peaked, [1.0, 2.0, 1.7, 1.0], rtol=1e-5)


def test_geom_pair_cap_saturation_is_reported(env, scripted, vreset, vstep):
    """max_geom_pairs (default 4) lets MJX collide only the closest hand capsules with each hull:
    a closed hand around the object saturates it and says so; an open hand far away does not."""
    final, traj = scripted
    held = held_after_lift(env, traj)
    over = np.asarray(final.metrics["geom_pairs_overflow"])
    assert held.any() and (over[held] == 1.0).all(), (held, over)
    state = vreset(jax.random.split(jax.random.PRNGKey(0), 3), jnp.array([0, 1, 0]))
    state = vstep(state, jnp.zeros((3, env.action_size)))
    assert (np.asarray(state.metrics["geom_pairs_overflow"]) == 0.0).all()


def test_contact_point_cap_saturation_is_reported(objects, env, scripted):
    """With MJX's max_contact_points set, a held object saturates the contact buffer: the env
    reports contact_overflow (deeper contacts may be dropped); an open hand does not."""
    capped = make_env("adroit_grasp", objects, dict(num_slots=2, max_contact_points=2))
    final, traj = scripted
    w = int(np.argmax(held_after_lift(env, traj)))
    start = capped.reset(jax.random.PRNGKey(0), jnp.array(0))
    held = start.replace(data=start.data.replace(qpos=final.data.qpos[w], ctrl=final.data.ctrl[w]))
    hold = jnp.clip((final.data.ctrl[w] - capped._ctrl_mid) / capped._ctrl_half, -1.0, 1.0)
    step = jax.jit(capped.step)
    out = step(held, hold)
    assert float(out.metrics["contacts_active"]) >= 2 and float(out.metrics["contact_overflow"]) == 1.0
    free = step(start, jnp.zeros(capped.action_size))
    assert float(free.metrics["contact_overflow"]) == 0.0
