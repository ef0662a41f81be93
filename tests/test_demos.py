"""Demonstrations: retargeting (Eq. 5), scripted demo generation, dataset I/O, behaviour cloning."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.demos.bc import behaviour_clone
from interrep_mjx.demos.dataset import DemoFormatError, load_demos, save_demos
from interrep_mjx.demos.generate import generate_demos
from interrep_mjx.demos.retarget import MANO_MIDDLE, MANO_PALM, MANO_TIPS, RetargetConfig, Retargeter
from interrep_mjx.pipeline import demo_inputs
from interrep_mjx.rl import Normalizer, Observer, collect, default_config, make_train
from interrep_mjx.rl.networks import init_params


def test_retargeting_recovers_known_poses(env):
    cfg = RetargetConfig()
    rt = Retargeter(env, cfg)
    t = 3
    q_true = jnp.asarray(np.array([[0.02 * i, 0.05, 0.12, 0.2, 0.05 * i, 0.0] + [0.0, 0.0]
                                   + [0.0, 0.4 + 0.1 * i, 0.5, 0.3] * 3 + [0.1, 0.0, 0.5, 0.6, 0.3]
                                   + [0.4, 0.6, 0.1, 0.2, -0.3] for i in range(t)], np.float32))
    palm, tips, mid = jax.vmap(rt.keypoints)(q_true)
    obj = palm + jnp.array([0.0, 0.05, -0.06])            # the object, in the shared world frame
    # a "human" hand 1/k the robot's size holding the same object: k * v_H = v_R for every vector
    palm_h = obj - (obj - palm) / cfg.scale
    kp = jnp.zeros((t, 21, 3))
    kp = kp.at[:, jnp.array(MANO_PALM)].set(palm_h[:, None])
    kp = kp.at[:, jnp.array(MANO_TIPS)].set(palm_h[:, None] + (tips - palm[:, None]) / cfg.scale)
    kp = kp.at[:, jnp.array(MANO_MIDDLE)].set(palm_h[:, None] + (mid - palm[:, None]) / cfg.scale)
    kp = kp.at[:, jnp.array([3, 7, 11, 15, 19])].set(kp[:, jnp.array(MANO_TIPS)])  # DIPs: unused
    q0 = q_true[0].at[6:].set(0.2).at[:6].add(jnp.array([0.02, 0.02, -0.02, 0.05, 0.0, 0.0]))
    qs = jax.jit(rt.solve_sequence)(kp, obj, q0)
    palm_s, tips_s, mid_s = jax.vmap(rt.keypoints)(qs)
    err_tips = np.linalg.norm(np.asarray((tips_s - palm_s[:, None]) - (tips - palm[:, None])), axis=-1)
    err_obj = np.linalg.norm(np.asarray((obj - palm_s) - (obj - palm)), axis=-1)
    assert err_tips.max() < 0.005, err_tips        # fingertip vectors within 5 mm
    assert err_obj.max() < 0.005, err_obj          # and the hand sits where it did
    lo, hi = np.asarray(rt.lo), np.asarray(rt.hi)
    assert (np.asarray(qs) >= lo - 1e-6).all() and (np.asarray(qs) <= hi + 1e-6).all()


@pytest.fixture(scope="module")
def demos(env):
    # 3 candidates x 2 objects = 6 worlds of 320 steps: the program test_env compiled
    return generate_demos(env, jax.random.PRNGKey(0), candidates=3, keep=3, steps=320, verbose=False)


def test_generator_finds_successful_demos(demos):
    rates = demos.meta["success_rate"]
    assert set(rates) == {"sphere_medium", "box_small"}
    assert len(demos) >= 2 and demos.success.all()
    assert demos.qpos.shape[1:] == (320, 37) and demos.action.shape[1:] == (320, 30)
    assert np.abs(demos.action).max() <= 1.0


def test_dataset_roundtrip_and_errors(demos, tmp_path):
    path = save_demos(tmp_path / "d.npz", demos)
    back = load_demos(path)
    np.testing.assert_array_equal(back.action, demos.action)
    assert back.object_names == demos.object_names and back.meta == demos.meta
    (tmp_path / "bad.npz").write_bytes(b"nope")
    with pytest.raises(DemoFormatError, match="not a demo dataset"):
        load_demos(tmp_path / "bad.npz")


def test_bc_loss_falls_and_clone_beats_random(env, demos):
    obs = Observer(env.num_pro, 0)
    d = demos.subset(np.arange(len(demos)))
    d.f_pro, d.action, d.qpos = d.f_pro[:, :200], d.action[:, :200], d.qpos[:, :200]
    samples = demo_inputs(env, obs, d, None, jax.random.PRNGKey(0))
    cfg = default_config()
    cfg.update(num_envs=6)
    fns = make_train(cfg, env, obs, samples)
    params = init_params(fns.nets, jax.random.PRNGKey(1), env.num_pro, 0, env.action_size)
    norm = Normalizer.fit(samples.pro, samples.vis)
    cloned, losses = jax.jit(lambda p: behaviour_clone(fns.nets, p, norm, samples, jax.random.PRNGKey(2),
                                                       epochs=60, batch=64, lr=1e-3))(params)
    losses = np.asarray(losses)
    assert losses[-1] < 0.5 * losses[0], losses
    ids = jnp.array([0, 1, 0, 1, 0, 1])
    ev = jax.jit(lambda p: fns.evaluate(p, norm, jax.random.PRNGKey(3), ids))
    _, ret_clone = ev(cloned)
    _, ret_random = ev(params)
    assert float(ret_clone.mean()) > float(ret_random.mean()) + 5.0, (ret_clone, ret_random)
