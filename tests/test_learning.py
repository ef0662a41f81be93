"""The grasp-learning path on the grasp env itself: the privileged ``state`` feature, the demos' inputs
and starts, one DAPG iteration's diagnostics and the BC check of iteration 0."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.pipeline import build_observer, demo_inputs, demo_starts
from interrep_mjx.rl import default_config, make_train
from interrep_mjx.runs import bc_check, init_runners


@pytest.fixture(scope="module")
def state_setup(env, demos):
    observer, renderer = build_observer(env, "state", None)
    d = demos.subset(np.arange(len(demos)))
    d.f_pro, d.action, d.qpos = d.f_pro[:, :env.horizon], d.action[:, :env.horizon], d.qpos[:, :env.horizon]
    return observer, renderer, d, demo_inputs(env, observer, d, None, jax.random.PRNGKey(0))


def test_state_feature_reads_the_true_state(env, demos, state_setup, vreset):
    observer, renderer, d, samples = state_setup
    assert renderer is None and observer.privileged
    assert observer.vis_dim == env.observation_size("state") - env.pro_size == samples.vis.shape[1]
    # the demos' starts are their first states: the env's observation there equals the demo sample
    starts = demo_starts(env, d)
    state = jax.jit(jax.vmap(env.reset_to))(jax.random.split(jax.random.PRNGKey(1), len(d)), *starts)
    np.testing.assert_allclose(np.asarray(state.data.qpos), d.qpos[:, 0], atol=1e-5)
    first = np.asarray(samples.vis).reshape(len(d), env.horizon, -1)[:, 0]
    np.testing.assert_allclose(np.asarray(observer.vis(state, jax.random.PRNGKey(0))), first, atol=1e-4)
    # later samples follow the demo: the object's height in the state is the demo's
    obj_z = np.asarray(samples.vis).reshape(len(d), env.horizon, -1)[:, :, 2]
    np.testing.assert_allclose(obj_z, d.qpos[:, :, env.num_pro + 2], atol=1e-5)
    assert np.ptp(obj_z) > 0.05  # the demos lift their objects


def test_dapg_iteration_logs_its_diagnostics_and_bc_check_runs(env, state_setup):
    """One DAPG update of 3 worlds with the state feature: every diagnostic the issue asks for is
    there and finite, the exploration noise starts at the env's default, and the BC check of
    iteration 0 gives success rates."""
    observer, _, _, samples = state_setup
    cfg = default_config()
    cfg.update(num_envs=3, num_iters=1, hidden=(32,), vf_minibatch_size=200)
    fns = make_train(cfg, env, observer, samples)
    runners, loss = init_runners(fns, observer, env, samples, None, [0], 3, 1e-3, log=lambda m: None)
    assert loss["bc/loss_last"] < loss["bc/loss_first"]
    std = np.exp(np.asarray(runners.params["log_std"][0]))
    np.testing.assert_allclose(std[:env.num_arm], env.config.init_action_std[0], rtol=1e-5)
    np.testing.assert_allclose(std[env.num_arm:], env.config.init_action_std[1], rtol=1e-5)
    one = jax.tree.map(lambda x: x[0], runners)
    _, m = jax.jit(fns.update)(one)
    for key in ("env/reward/dist", "env/reward/lift", "env/reward/success", "env/lift_height",
                "env/lift_height_max", "env/num_contacts_hand_object", "env/geom_pairs_overflow",
                "env/physics_reset", "physics_resets", "policy_std", "policy_std_arm", "policy_std_hand",
                "explained_variance", "explained_variance_after_fit", "demo_weight", "success_rate"):
        assert key in m and np.isfinite(float(m[key])), key
    np.testing.assert_allclose(float(m["demo_weight"]), cfg.lambda0, rtol=1e-6)  # iteration 0: lambda0
    np.testing.assert_allclose(float(m["policy_std_arm"]), env.config.init_action_std[0], rtol=1e-5)
    check = bc_check(fns, env, runners, samples, None, 3, jax.random.PRNGKey(2))
    assert set(check) == {"bc/success_demo_starts", "bc/success_random"}
    assert all(0.0 <= v <= 1.0 for v in check.values())


def test_default_noise_keeps_a_demo_replay_succeeding(env, demos, vstep):
    """The demos' actions replayed open loop from their starts over the demos' length (320 steps, the
    length their success was judged at), plus Gaussian noise: at the env's default initial std (arm,
    hand) they still grasp; at std 1 (the paper's initial log-std 0) none does."""
    pick = np.arange(3) % len(demos)               # 3 worlds: the compiled step of the other tests
    d = demos.subset(pick)
    starts = demo_starts(env, d)
    reset = jax.jit(jax.vmap(env.reset_to))

    def replay(arm, hand, seed=0):
        std = env.per_part(arm, hand)
        state = reset(jax.random.split(jax.random.PRNGKey(seed), 3), *starts)
        key = jax.random.PRNGKey(seed + 1)
        for t in range(d.action.shape[1]):
            key, k = jax.random.split(key)
            state = vstep(state, jnp.asarray(d.action[:, t]) + std * jax.random.normal(k, (3, env.action_size)))
        return np.asarray(state.metrics["success"])

    assert replay(0.0, 0.0).all()                  # noise-free, every demo replays
    arm, hand = env.config.init_action_std
    assert replay(arm, hand).sum() >= 2
    assert replay(1.0, 1.0).sum() == 0


def test_overrides_reach_the_configs_and_bad_keys_are_refused():
    from interrep_mjx.rl.checkpoint import completed_iterations
    from interrep_mjx.runs import apply_overrides, parse_override
    assert parse_override("env.reward_config.scales.dist=0.2") == ("env", "reward_config.scales.dist", 0.2)
    assert parse_override("train.restart_as_truncation=False") == ("train", "restart_as_truncation", False)
    assert parse_override("train.demo_term=pooled") == ("train", "demo_term", "pooled")
    cfg = default_config()
    apply_overrides(cfg, {"npg_delta": 0.2, "demo_term": "pooled"}, "train")
    assert cfg.npg_delta == 0.2 and cfg.demo_term == "pooled"
    with pytest.raises(SystemExit, match="no such key"):
        apply_overrides(cfg, {"npg_deltaa": 0.2}, "train")
    with pytest.raises(SystemExit, match="npg_delta"):
        apply_overrides(cfg, {"npg_delta": "big"}, "train")
    # a run's metrics start with the BC check's row 0, which is not an iteration
    assert completed_iterations([{"iteration": 0}, {"iteration": 1}, {"iteration": 2}]) == 2
    assert completed_iterations([]) == 0
