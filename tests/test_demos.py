"""Demonstrations: retargeting (Eq. 5), scripted demo generation, dataset I/O, behaviour cloning."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.demos.bc import behaviour_clone
from interrep_mjx.demos.dataset import DemoFormatError, load_demos, save_demos
from interrep_mjx.demos.retarget import MANO_MIDDLE, MANO_PALM, MANO_TIPS, RetargetConfig, Retargeter
from interrep_mjx.pipeline import demo_inputs
from interrep_mjx.rl import Normalizer, Observer, default_config, make_train
from interrep_mjx.rl.networks import action_dist, init_params
from interrep_mjx.runs import LEGACY_PHYSICS, check_demo_physics, physics_of


# per hand: its env fixture and a known joint trajectory (frame i = 0, 1, 2)
KNOWN_POSES = {
    "adroit": ("env", lambda i: ([0.02 * i, 0.05, 0.12, 0.2, 0.05 * i, 0.0] + [0.0, 0.0]
                      + [0.0, 0.4 + 0.1 * i, 0.5, 0.3] * 3 + [0.1, 0.0, 0.5, 0.6, 0.3]
                      + [0.4, 0.6, 0.1, 0.2, -0.3])),
    "allegro": ("allegro_env", lambda i: ([0.02 * i, 0.03, -0.05, 0.1, 0.03 * i, 0.0]
                                          + [0.0, 0.4 + 0.05 * i, 0.5, 0.3] * 3 + [0.9, 0.3, 0.5, 0.4])),
}


@pytest.mark.parametrize("hand", sorted(KNOWN_POSES))
def test_retargeting_recovers_known_poses(hand, request):
    fixture, pose = KNOWN_POSES[hand]
    env = request.getfixturevalue(fixture)
    cfg = RetargetConfig()
    rt = Retargeter(env, cfg)
    t = 3
    q_true = jnp.asarray(np.array([pose(i) for i in range(t)], np.float32))
    palm, tips, mid = jax.vmap(rt.keypoints)(q_true)
    obj = palm + jnp.array([0.0, 0.05, -0.06])            # the object, in the shared world frame
    # a "human" hand 1/k the robot's size holding the same object: k * v_H = v_R for every vector
    k = rt.scale
    palm_h = obj - (obj - palm) / k
    kp = jnp.zeros((t, 21, 3))
    kp = kp.at[:, jnp.array(MANO_PALM)].set(palm_h[:, None])
    fingers = jnp.array(rt._fingers)                      # the human fingers this hand has
    kp = kp.at[:, jnp.array(MANO_TIPS)[fingers]].set(palm_h[:, None] + (tips - palm[:, None]) / k)
    kp = kp.at[:, jnp.array(MANO_MIDDLE)[fingers]].set(palm_h[:, None] + (mid - palm[:, None]) / k)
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
    np.testing.assert_array_equal(back.f_pro, demos.f_pro)
    assert back.object_names == demos.object_names and back.meta == demos.meta
    # f_pro's joint positions are qpos's: stored once; the delta mapping's arm targets stay stored
    with np.load(path) as z:
        assert int(z["f_pro_head"]) == demos.f_pro.shape[-1] and z["f_pro_tail"].shape[-1] == 0
    targets = np.random.default_rng(0).uniform(-1, 1, demos.f_pro.shape[:2] + (6,)).astype(np.float32)
    delta = dataclasses.replace(demos, f_pro=np.concatenate([demos.f_pro, targets], -1))
    np.testing.assert_array_equal(load_demos(save_demos(tmp_path / "delta.npz", delta)).f_pro, delta.f_pro)
    # files of version 1 (f_pro whole) still load
    np.savez(tmp_path / "v1.npz", version=1, object_names=np.array(demos.object_names), object_id=demos.object_id,
             qpos=demos.qpos, f_pro=demos.f_pro, action=demos.action, success=demos.success,
             meta=json.dumps(demos.meta))
    np.testing.assert_array_equal(load_demos(tmp_path / "v1.npz").f_pro, demos.f_pro)
    (tmp_path / "bad.npz").write_bytes(b"nope")
    with pytest.raises(DemoFormatError, match="not a demo dataset"):
        load_demos(tmp_path / "bad.npz")


def test_demos_record_their_physics_and_scene_and_others_are_refused(env, demos):
    assert demos.meta["physics"] == physics_of(env.config)
    check_demo_physics(demos.meta, env.config, "d.npz")  # the physics they were made under
    other = env.config.copy_and_resolve_references()
    other.ls_iterations += 1
    with pytest.raises(SystemExit, match="made under physics"):
        check_demo_physics(demos.meta, other, "d.npz")
    old = {k: v for k, v in demos.meta.items() if k != "physics"}  # files of before: 2 ms x 5, Newton 4 / 8
    legacy = env.config.copy_and_resolve_references()
    legacy.update(LEGACY_PHYSICS)
    check_demo_physics(old, legacy, "old.npz")
    longer = legacy.copy_and_resolve_references()
    longer.update(timestep=0.005, frame_skip=2)
    with pytest.raises(SystemExit, match="regenerate"):  # ... and refused under any other
        check_demo_physics(old, longer, "old.npz")
    # demos made in another version of the hand's scene (or before it was recorded) are refused too
    for meta in ({k: v for k, v in demos.meta.items() if k != "scene"}, dict(demos.meta, scene="0123abcd")):
        with pytest.raises(SystemExit, match="made in scene"):
            check_demo_physics(meta, env.config, "d.npz")


def test_bc_loss_falls_and_clone_beats_random(env, demos, vstep):
    # policy inputs: joint positions + the object's position (a state stand-in for the visual
    # feature, so that the clone can see where the object is without rendering)
    obj = slice(env.num_pro, env.num_pro + 3)
    obs = Observer(env.pro_size, 3, visual=lambda data, oid, key, aux: data.qpos[:, obj])
    d = demos.subset(np.arange(len(demos)))
    d.f_pro, d.action, d.qpos = d.f_pro[:, :200], d.action[:, :200], d.qpos[:, :200]
    samples = demo_inputs(env, obs, d, None, jax.random.PRNGKey(0))
    cfg = default_config()
    fns = make_train(cfg, env, obs, samples)
    params = init_params(fns.nets, jax.random.PRNGKey(1), env.pro_size, 3, env.action_size)
    norm = Normalizer.fit(samples.pro, samples.vis)
    cloned, losses = jax.jit(lambda p: behaviour_clone(fns.nets, p, norm, samples, jax.random.PRNGKey(2),
                                                       epochs=60, batch=64, lr=1e-3))(params)
    losses = np.asarray(losses)
    assert losses[-1] < 0.5 * losses[0], losses

    # both policies start where each demo started (same object, placement and yaw)
    pick = np.arange(len(d))
    q0 = jnp.asarray(d.qpos[pick, 0])
    yaw = 2 * jnp.arctan2(q0[:, obj.stop + 3], q0[:, obj.stop])   # object quat (w, 0, 0, z)
    starts = jax.jit(jax.vmap(env.reset_to))(jax.random.split(jax.random.PRNGKey(3), len(pick)),
                                             jnp.asarray(d.object_id[pick]), q0[:, obj][:, :2], yaw)
    np.testing.assert_allclose(np.asarray(starts.data.qpos), np.asarray(q0), atol=1e-5)

    def episode_return(p):  # deterministic policy, one world per demo, the fixture's compiled step
        act = jax.jit(lambda pro, vis: action_dist(fns.nets, p, norm, pro, vis)[0])
        state = starts
        total = np.zeros(len(pick))
        for _ in range(env.horizon):
            state = vstep(state, act(state.obs["f_pro"], state.data.qpos[:, obj]))
            total += np.asarray(state.reward)
        return total

    ret_clone, ret_random = episode_return(cloned), episode_return(params)
    # on average over the demo starts, and at its best, the clone beats the untrained policy
    # (which can score near 0 where its hand happens to bump the object)
    assert ret_clone.mean() > ret_random.mean() + 2.0 and ret_clone.max() > ret_random.max(), (ret_clone, ret_random)
