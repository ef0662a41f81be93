"""brax PPO through the adapter (interrep_mjx.rl.brax_ppo): episode ends, learning, grasp shapes.

CPU-cheap: point_reach is pure JAX (compiles in seconds); the grasp env is only traced
(jax.eval_shape, one world), never compiled."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("brax")

from brax.training.agents.ppo import networks as ppo_networks  # noqa: E402

from interrep_mjx.envs import make_env  # noqa: E402
from interrep_mjx.envs.point import PointReach, default_config  # noqa: E402
from interrep_mjx.rl.brax_ppo import BraxEnv, evaluate_brax_policy, train_brax_ppo, wrap_for_training  # noqa: E402


class _RestartingPoint(PointReach):
    """point_reach whose physics 'restarts' at every episode's step 4 (as a grasp env flags it)."""

    def reset(self, rng, object_id=None):
        s = super().reset(rng)
        return s.replace(metrics={**s.metrics, "physics_reset": jnp.zeros(())})

    def step(self, state, action):
        nxt = super().step(state, action)
        reset = (nxt.info["step"] == 4).astype(jnp.float32)
        return nxt.replace(done=jnp.maximum(nxt.done, reset), metrics={**nxt.metrics, "physics_reset": reset})


def _rollout(env, horizon_as: str, steps: int, worlds: int = 2):
    """(first state, per-step done, truncation, our step counter, target) of the wrapped env."""
    wrapped = wrap_for_training(BraxEnv(env, horizon_as=horizon_as), episode_length=env.horizon)

    @jax.jit
    def run(key):
        s0 = wrapped.reset(jax.random.split(key, worlds))

        def body(s, _):
            s = wrapped.step(s, jnp.zeros((worlds, env.action_size)))
            ok = jnp.allclose(s.obs, s.pipeline_state.obs["f_pro"])
            return s, (s.done, s.info["truncation"], s.pipeline_state.info["step"], s.pipeline_state.info["target"], ok)
        return s0, jax.lax.scan(body, s0, None, length=steps)[1]

    s0, out = run(jax.random.PRNGKey(0))
    return s0, jax.tree.map(np.asarray, out)


@pytest.mark.parametrize("horizon_as", ["truncation", "termination"])
def test_horizon_ends_episode_with_fresh_reset(horizon_as):
    env = make_env("point_reach", config=dict(horizon=10))
    s0, (done, trunc, step, target, obs_ok) = _rollout(env, horizon_as, 13)
    assert obs_ok.all()
    np.testing.assert_array_equal(done[:, 0], [0] * 9 + [1] + [0] * 3)  # env step 10 = the horizon
    assert (done == done[:, :1]).all()
    np.testing.assert_array_equal(trunc[9], [1.0 if horizon_as == "truncation" else 0.0] * 2)
    assert trunc[:9].sum() == 0 and trunc[10:].sum() == 0
    # the state returned at the last step is already the next episode's first (brax's auto-reset), and all
    # of our State restarts with it: its step counter too
    np.testing.assert_array_equal(step[:, 0], [*range(1, 10), 0, 1, 2, 3])
    first = np.asarray(s0.pipeline_state.info["target"])
    np.testing.assert_array_equal(target[8], first)
    assert (np.abs(target[9] - first) > 1e-3).all()  # a fresh episode, not the world's first one


def test_physics_restart_is_a_truncation():
    env = _RestartingPoint(default_config())
    _, (done, trunc, step, _, _) = _rollout(env, "termination", 9)
    np.testing.assert_array_equal(done[:, 0], [0, 0, 0, 1, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(trunc[:, 0], done[:, 0])  # even where the horizon is a termination
    np.testing.assert_array_equal(step[:, 0], [1, 2, 3, 0, 1, 2, 3, 0, 1])


def test_brax_ppo_improves_point_reach():
    """A short brax PPO run (26 K env steps, 20 updates) against its own initial policy, deterministic, on the
    same 64 placements: the return clearly rises and in most worlds."""
    env = make_env("point_reach")
    params0 = {}
    nets = functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=(64, 64),
                             value_hidden_layer_sizes=(64, 64))
    make_policy, params, metrics = train_brax_ppo(
        env, "f_pro", num_timesteps=25_600, num_envs=32, seed=0, learning_rate=1e-3, unroll_length=10,
        discounting=0.97, network_factory=nets, policy_params_fn=lambda step, _, p: params0.setdefault(step, p))
    assert metrics["training/sps"] > 0
    evaluate = jax.jit(lambda p: evaluate_brax_policy(env, make_policy, p, jax.random.PRNGKey(1), 64))
    before, after = evaluate(params0[0]), evaluate(params)
    r0, r1 = np.asarray(before["return"]), np.asarray(after["return"])
    print(f"deterministic return {r0.mean():.2f} -> {r1.mean():.2f}, success "
          f"{float(before['metrics']['success_rate']):.2f} -> {float(after['metrics']['success_rate']):.2f}")
    assert r1.mean() > r0.mean() + 7, (r0.mean(), r1.mean())
    assert (r1 > r0).mean() > 0.75
    np.testing.assert_allclose(float(after["metrics"]["episode_return"]), r1.mean(), rtol=1e-5)
    assert after["success"].shape == (64,)


def test_grasp_adapter_shapes(env):
    """adroit_grasp through the adapter, one world: shapes only (traced, not compiled). A reset and a
    step give our State in the same structure, shapes and dtypes, as the auto-reset's select needs
    (the wrappers themselves run on point_reach above; tracing them batched here would triple the cost)."""
    benv = BraxEnv(env)
    s = jax.eval_shape(benv.reset, jax.random.PRNGKey(0))
    assert benv.obs_key == "state"
    assert benv.observation_size == s.pipeline_state.obs["state"].shape[-1] > env.pro_size
    assert benv.action_size == env.action_size
    assert s.obs.shape == (benv.observation_size,) and s.reward.shape == () and s.done.shape == ()
    s1 = jax.eval_shape(benv.step, s, jax.ShapeDtypeStruct((env.action_size,), jnp.float32))
    spec = lambda t: jax.tree.map(lambda x: (x.shape, x.dtype), t)
    assert jax.tree.structure(s1) == jax.tree.structure(s)
    assert spec(s1) == spec(s)
    assert s1.pipeline_state.data.qpos.shape == (env.mj_model.nq,)
    assert s1.info["physics_reset"].shape == ()
