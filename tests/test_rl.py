"""DAPG/NPG and PPO: linear algebra pieces and short training runs on a fast task."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.envs import MjxEnv, make_env
from interrep_mjx.envs.point import PointReach
from interrep_mjx.rl import Demos, Observer, default_config, make_train
from interrep_mjx.rl.networks import gaussian_kl, init_params, log_prob, make_networks, policy_dist
from interrep_mjx.rl.npg import conjugate_gradient, fisher_vector_product
from interrep_mjx.rl.rollout import collect
from jax.flatten_util import ravel_pytree


def test_conjugate_gradient_solves_spd_system():
    a = jax.random.normal(jax.random.PRNGKey(0), (8, 8))
    spd = a @ a.T + 0.5 * jnp.eye(8)
    b = jax.random.normal(jax.random.PRNGKey(1), (8,))
    x = conjugate_gradient(lambda v: spd @ v, b, iters=20)
    np.testing.assert_allclose(np.asarray(spd @ x), np.asarray(b), atol=1e-4)


def _tiny_policy():
    nets = make_networks(action_size=2, hidden=(4,), width=3)
    params = init_params(nets, jax.random.PRNGKey(2), 3, 0, 2)
    params["log_std"] = jnp.array([-0.3, 0.2])
    feat = jax.random.normal(jax.random.PRNGKey(3), (64, 3))
    theta0, unravel = ravel_pytree({"pi": params["pi"], "log_std": params["log_std"]})

    def dist(theta):
        return policy_dist(nets, {**params, **unravel(theta)}, feat)
    return theta0, dist


def test_fisher_vector_product_equals_explicit_fisher():
    theta0, dist = _tiny_policy()
    m0, s0 = jax.tree.map(jax.lax.stop_gradient, dist(theta0))
    mean_kl = lambda th: jnp.mean(gaussian_kl(m0, s0, *dist(th)))
    fvp = fisher_vector_product(mean_kl, theta0, damping=0.0)
    n = theta0.shape[0]
    via_fvp = jnp.stack([fvp(e) for e in jnp.eye(n)])
    # explicit Fisher of a Gaussian policy: E_s[J_mu^T Sigma^-1 J_mu] + 2 I on the log-stds
    jac_mu = jax.jacfwd(lambda th: dist(th)[0])(theta0)                   # (S, A, n)
    inv_var = jnp.exp(-2 * s0)
    fisher = jnp.einsum("san,a,sam->nm", jac_mu, inv_var, jac_mu) / jac_mu.shape[0]
    jac_s = jax.jacfwd(lambda th: dist(th)[1])(theta0)                    # (A, n)
    fisher = fisher + 2 * jac_s.T @ jac_s
    np.testing.assert_allclose(np.asarray(via_fvp), np.asarray(fisher), atol=1e-5)
    # and the score-function outer product (Monte Carlo) agrees within sampling noise
    mean, log_std = dist(theta0)
    acts = mean[None] + jnp.exp(log_std) * jax.random.normal(jax.random.PRNGKey(4), (400,) + mean.shape)
    score = jax.vmap(lambda a: jax.grad(lambda th: jnp.mean(log_prob(*dist(th), a)) * a.shape[0])(theta0))(acts)
    mc = jnp.einsum("kn,km->nm", score, score) / (400 * mean.shape[0])
    rel = np.linalg.norm(np.asarray(mc - fisher)) / np.linalg.norm(np.asarray(fisher))
    assert rel < 0.5


def _point_demos(env, n=32):
    st = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(5), n))
    pros, acts = [], []
    for _ in range(env.horizon):
        pro = st.obs["f_pro"]
        a = jnp.clip(2.0 * pro[:, 4:6] - 0.5 * pro[:, 2:4], -1, 1)  # PD controller to the target
        pros.append(pro)
        acts.append(a)
        st = jax.vmap(env.step)(st, a)
    assert float(st.metrics["success"].mean()) > 0.9
    pro = jnp.concatenate(pros)
    return Demos(pro, jnp.zeros((pro.shape[0], 0)), jnp.concatenate(acts))


@pytest.fixture(scope="module")
def point():
    return make_env("point_reach"), Observer(pro_dim=6, vis_dim=0)


@pytest.mark.parametrize("algo", ["dapg", "ppo"])
def test_training_improves_return(point, algo):
    env, obs = point
    cfg = default_config()
    cfg.update(algo=algo, num_envs=64, num_iters=40, hidden=(64, 64))
    fns = make_train(cfg, env, obs, _point_demos(env) if algo == "dapg" else None)
    _, m = jax.jit(fns.train)(jax.random.PRNGKey(0))
    ret = np.asarray(m["episode_return"])
    assert ret[-5:].mean() > ret[:5].mean() + 15, ret
    assert np.asarray(m["nan_skipped"]).sum() == 0
    if algo == "dapg":
        # a natural-gradient step moves the policy by about the normalised KL delta (the
        # quadratic model is exact only for small steps: the first, largest steps overshoot)
        kl = np.asarray(m["kl"])
        assert fns.npg_delta == 0.05  # the point env has no default of its own: the paper's step
        np.testing.assert_allclose(np.median(kl), fns.npg_delta, rtol=0.2)
        assert (np.abs(kl[5:] / fns.npg_delta - 1) < 0.5).mean() > 0.9, kl


def test_dapg_can_move_the_projections_too(point):
    """dapg_train_projection: NPG's step moves the FC128 projection as well as the head, within the same
    KL budget, and the return still improves; by default the projection stays as it started (the paper)."""
    env, obs = point
    demos = _point_demos(env)
    for train_proj in (False, True):
        cfg = default_config()
        cfg.update(num_envs=64, num_iters=30, hidden=(64, 64), dapg_train_projection=train_proj)
        fns = make_train(cfg, env, obs, demos)
        runner = fns.init(jax.random.PRNGKey(0))
        new, m = jax.jit(fns.train)(jax.random.PRNGKey(0))
        proj0, proj1 = jax.tree.leaves(runner.params["proj"]), jax.tree.leaves(new.params["proj"])
        assert any(not np.array_equal(a, b) for a, b in zip(proj0, proj1)) == train_proj
        kl, ret = np.asarray(m["kl"]), np.asarray(m["episode_return"])
        assert (np.abs(kl[5:] / fns.npg_delta - 1) < 0.5).mean() > 0.9, kl
        assert ret[-5:].mean() > ret[:5].mean() + 15, (train_proj, ret)


def test_gradients_give_the_step_the_update_takes(point):
    """fns.gradients on the batch that fns.update collects gives the very step the update applies to the
    policy head and log-std, at the demo weight lambda0 of iteration 0; the demo term adds to the surrogate's
    gradient, so with it the step differs from the RL term's alone."""
    env, obs = point
    demos = _point_demos(env)
    cfg = default_config()
    cfg.update(num_envs=16, hidden=(32,))
    fns = make_train(cfg, env, obs, demos)
    runner = fns.init(jax.random.PRNGKey(0))
    _, k_roll, _ = jax.random.split(runner.key, 3)  # update's split of the runner's key
    trs, _ = collect(env, obs, fns.nets, runner.params, runner.norm, k_roll, cfg.num_envs)
    d = jax.jit(fns.gradients)(runner, trs)
    new, m = jax.jit(fns.update)(runner)
    theta0, _ = ravel_pytree({k: runner.params[k] for k in ("pi", "log_std")})
    theta1, _ = ravel_pytree({k: new.params[k] for k in ("pi", "log_std")})
    np.testing.assert_allclose(np.asarray(theta1 - theta0), np.asarray(d["step"]), rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(float(d["step_size"]), float(m["step_size"]), rtol=1e-5)
    assert float(d["w_demo"]) == pytest.approx(cfg.lambda0)
    demo_grad = np.asarray(d["g"] - d["g_rl"])
    assert np.linalg.norm(demo_grad) > 1e-3 * np.linalg.norm(np.asarray(d["g"]))
    cos = float(d["step"] @ d["step_rl"]) / float(jnp.linalg.norm(d["step"]) * jnp.linalg.norm(d["step_rl"]))
    assert cos < 0.9999, cos


class _HiddenTarget(PointReach):
    """point_reach whose f_pro (4,) lacks the target offset; obs["state"] (6,) = [f_pro, target - position]."""

    def _obs(self, d, target):
        full = super()._obs(d, target)["f_pro"]
        return dict(f_pro=full[:4], state=full)


def test_value_state_reads_what_the_policy_cannot_see():
    """value_state: the value also reads obs["state"] after f_pro. Where the return depends on something
    the policy's inputs lack (the target's offset), that value fits the returns far better than the
    policy-input value (unexplained variance under half); the policy's parameters keep their shapes,
    and PPO's value reads the state too."""
    env, obs = _HiddenTarget(), Observer(pro_dim=4, vis_dim=0)
    unexplained = {}
    for algo, value_state in (("dapg", False), ("dapg", True), ("ppo", True)):
        cfg = default_config()
        cfg.update(algo=algo, use_demos=False, num_envs=32, num_iters=10 if algo == "dapg" else 2, hidden=(64, 64),
                   value_state=value_state, vf_epochs=10, vf_minibatch_size=64)
        fns = make_train(cfg, env, obs)
        assert fns.value_extra == (2 if value_state else 0)
        runner, m = jax.jit(fns.train)(jax.random.PRNGKey(3))
        assert runner.params["v"]["params"]["hidden_0"]["kernel"].shape[0] == 128 + fns.value_extra + 1
        assert runner.params["pi"]["params"]["hidden_0"]["kernel"].shape[0] == 128
        assert np.isfinite(np.asarray(m["explained_variance"])).all()
        if algo == "dapg":
            unexplained[value_state] = float(np.mean(1 - np.asarray(m["explained_variance_after_fit"])[5:]))
    assert unexplained[True] < 0.5 * unexplained[False], unexplained
    cfg = default_config()
    cfg.update(value_state=True, use_demos=False)
    with pytest.raises(ValueError, match="no obs"):
        make_train(cfg, PointReach(), Observer(pro_dim=6, vis_dim=0))


@pytest.mark.parametrize("algo", ["dapg", "ppo"])
def test_from_scratch_runs_with_uneven_minibatches(point, algo):
    """No demos, and 3 worlds x horizon samples that value minibatches of 7 and 4 PPO minibatches do not divide."""
    env, obs = point
    cfg = default_config()
    cfg.update(algo=algo, use_demos=False, num_envs=3, num_iters=3, hidden=(16,))
    cfg.update(vf_minibatch_size=7)
    assert (3 * env.horizon) % 7 and (3 * env.horizon) % cfg.ppo_minibatches
    _, m = jax.jit(make_train(cfg, env, obs).train)(jax.random.PRNGKey(1))
    assert np.isfinite(np.asarray(m["episode_return"])).all()
    assert np.asarray(m["nan_skipped"]).sum() == 0


def test_dapg_with_demos_needs_them(point):
    env, obs = point
    with pytest.raises(ValueError, match="demonstrations"):
        make_train(default_config(), env, obs, None)


def test_nan_loss_skips_the_update_and_is_counted(point):
    """A non-finite reward in one iteration leaves the parameters unchanged and is logged."""
    env, obs = point

    class NaNReward(type(env)):
        def step(self, state, action):
            nxt = super().step(state, action)
            return nxt.replace(reward=jnp.where(nxt.info["step"] == 7, jnp.nan, nxt.reward))

    bad = NaNReward(env.config)
    for algo in ("dapg", "ppo"):
        cfg = default_config()
        cfg.update(algo=algo, use_demos=False, num_envs=8, num_iters=1, hidden=(16,))
        fns = make_train(cfg, bad, obs)
        runner = fns.init(jax.random.PRNGKey(0))
        new, m = jax.jit(fns.update)(runner)
        assert float(m["nan_skipped"]) >= 1
        for a, b in zip(jax.tree.leaves(runner.params), jax.tree.leaves(new.params)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_truncated_step_bootstraps_from_its_own_value():
    """A physics restart at step 1 of 3: that step's target is r + gamma * V(s_1), not r alone, and
    the advantage chain is cut there (no credit flows across the restart)."""
    from interrep_mjx.rl.rollout import gae
    r = jnp.array([[1.0], [0.0], [2.0]])
    v = jnp.array([[0.5], [4.0], [1.0]])
    done = jnp.array([[0.0], [1.0], [1.0]])          # the restart, then the horizon
    trunc = jnp.array([[0.0], [1.0], [0.0]])
    g, lam = 0.9, 0.8
    adv, ret = gae(r, v, done, g, lam, trunc)
    a2 = 2.0 - 1.0                                    # last step: no bootstrap past the horizon
    a1 = 0.0 + g * 4.0 - 4.0                          # truncated: bootstraps from its own value
    a0 = (1.0 + g * 4.0 - 0.5) + g * lam * a1
    np.testing.assert_allclose(np.asarray(adv[:, 0]), [a0, a1, a2], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(ret), np.asarray(adv + v), rtol=1e-6)
    # as a terminal step (restart_as_truncation=False) it would have ended with r = 0
    adv_end, _ = gae(r, v, done, g, lam)
    np.testing.assert_allclose(float(adv_end[1, 0]), -4.0)


def test_initial_log_std_splits_arm_and_hand(point):
    from interrep_mjx.rl.train import initial_log_std
    env, _ = point
    cfg = default_config()
    np.testing.assert_allclose(np.exp(np.asarray(initial_log_std(env, cfg))), 1.0)  # no arm, no env default

    class Arm(MjxEnv):
        action_size, num_arm = 5, 2
        config = {"init_action_std": (0.03, 0.1)}

    np.testing.assert_allclose(np.exp(np.asarray(initial_log_std(Arm(), cfg))), [0.03, 0.03, 0.1, 0.1, 0.1],
                               rtol=1e-6)
    cfg.update(init_std_arm=0.5)                    # a config value wins over the env's default
    np.testing.assert_allclose(np.exp(np.asarray(initial_log_std(Arm(), cfg)))[:3], [0.5, 0.5, 0.1], rtol=1e-6)
    cfg.update(use_demos=False)                     # from scratch (no clone): std 1 where not set
    np.testing.assert_allclose(np.exp(np.asarray(initial_log_std(Arm(), cfg)))[:3], [0.5, 0.5, 1.0], rtol=1e-6)


def test_npg_step_size_follows_the_starting_std():
    from interrep_mjx.rl.train import NPG_DELTA_PAPER, npg_step_size

    class Arm(MjxEnv):
        action_size, num_arm = 5, 2
        config = {"init_action_std": (0.03, 0.1), "npg_delta": 0.8}

    cfg = default_config()
    assert npg_step_size(Arm(), cfg) == 0.8                      # cloned, at the env's std: the env's step
    assert npg_step_size(point_env := make_env("point_reach"), cfg) == NPG_DELTA_PAPER  # no env default
    cfg.update(init_std_arm=1.0, init_std_hand=1.0)             # another starting std: the paper's step
    assert npg_step_size(Arm(), cfg) == NPG_DELTA_PAPER
    cfg.update(npg_delta=0.3)                                   # a config value wins
    assert npg_step_size(Arm(), cfg) == npg_step_size(point_env, cfg) == 0.3
    cfg = default_config()
    cfg.update(use_demos=False)                                 # from scratch: std 1, the paper's step
    assert npg_step_size(Arm(), cfg) == NPG_DELTA_PAPER


def test_explained_variance():
    from interrep_mjx.rl.train import explained_variance
    y = jax.random.normal(jax.random.PRNGKey(0), (1000,))
    assert abs(float(explained_variance(y, y)) - 1.0) < 1e-6
    assert abs(float(explained_variance(jnp.full_like(y, y.mean()), y))) < 1e-6


def test_bc_regularisers_shrink_weights_and_the_clones_use_of_feature_noise():
    """The actions depend on f_pro only; f_vis is a per-sample random code that a clone can memorise.
    Weight decay shrinks the weights; noise on f_vis during BC makes the clone less sensitive to f_vis."""
    from interrep_mjx.demos.bc import behaviour_clone
    from interrep_mjx.rl.networks import Normalizer, action_dist

    kp, kv, kw = jax.random.split(jax.random.PRNGKey(0), 3)
    pro = jax.random.normal(kp, (256, 4))
    vis = jax.random.normal(kv, (256, 16))
    action = jnp.tanh(pro @ jax.random.normal(kw, (4, 3)))
    demos = Demos(pro, vis, action)
    nets = make_networks(3, hidden=(64, 64), width=32)
    p0 = init_params(nets, jax.random.PRNGKey(1), 4, 16, 3)
    norm = Normalizer.fit(pro, vis)

    def clone(**kw):
        return jax.jit(lambda p: behaviour_clone(nets, p, norm, demos, jax.random.PRNGKey(2), 40, 32, 3e-3, **kw))(p0)

    plain, loss_plain = clone()
    decayed, _ = clone(weight_decay=0.5)
    noisy, loss_noisy = clone(vis_noise=1.0)
    assert loss_plain[-1] < 0.3 * loss_plain[0] and loss_noisy[-1] < 0.5 * loss_noisy[0]
    size = lambda p: float(jnp.sum(ravel_pytree({"proj": p["proj"], "pi": p["pi"]})[0] ** 2))
    assert size(decayed) < 0.8 * size(plain), (size(decayed), size(plain))

    shifted = vis + 0.5 * jax.random.normal(jax.random.PRNGKey(3), vis.shape)
    sensitivity = lambda p: float(jnp.abs(action_dist(nets, p, norm, pro, shifted)[0]
                                          - action_dist(nets, p, norm, pro, vis)[0]).mean())
    assert sensitivity(noisy) < 0.6 * sensitivity(plain), (sensitivity(noisy), sensitivity(plain))


def test_a_restored_checkpoint_lowers_to_the_same_program_as_the_fresh_state(tmp_path):
    """A resume must find its chunk program in jax's persistent compilation cache: the restored state
    (orbax returns device-committed arrays) is placed as the fresh one, so both lower to the same text,
    with the same values and the empty leaves kept."""
    from interrep_mjx.rl.checkpoint import restore_state, save_state

    fresh = {"w": jnp.arange(6.0).reshape(2, 3), "n": jnp.zeros((2,), jnp.int32), "empty": jnp.zeros((0,))}
    save_state(tmp_path, 5, fresh)
    step, restored = restore_state(tmp_path, fresh)
    assert step == 5 and not any(x.committed for x in jax.tree.leaves(restored))
    assert all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(fresh), jax.tree.leaves(restored)))
    f = jax.jit(lambda s: s["w"].sum() + s["n"].sum() + s["empty"].sum())
    assert f.lower(restored).as_text() == f.lower(fresh).as_text()
