"""The arm's action mapping (envs.hands, config arm_action): absolute targets (the paper's) or delta
steps of the target, and runs refusing demos of the other mapping. (Demos and learning in the
delta mapping: benchmarks/clone.py --arm_action delta, docs/results.md.)"""

import jax.numpy as jnp
import numpy as np
import pytest

from interrep_mjx.envs import make_env
from interrep_mjx.runs import action_mapping_of, check_demo_physics, hand_scene_digest, physics_of


@pytest.fixture(scope="module")
def delta_env(objects):
    return make_env("adroit_grasp", objects, dict(num_slots=2, arm_action="delta", arm_delta_scale=0.05))


def test_delta_actions_step_the_arm_target_and_action_toward_inverts_them(env, delta_env):
    n, scale = delta_env.num_arm, delta_env.config.arm_delta_scale
    mid, half = np.asarray(delta_env._ctrl_mid), np.asarray(delta_env._ctrl_half)
    lo, hi = mid - half, mid + half
    a = jnp.linspace(-1.0, 1.0, delta_env.action_size)
    ctrl = jnp.asarray(mid + 0.3 * half)
    out = np.asarray(delta_env.ctrl_from_action(ctrl, a))
    np.testing.assert_allclose(out[:n], np.asarray(ctrl)[:n] + scale * half[:n] * np.asarray(a)[:n], rtol=1e-6)
    np.testing.assert_allclose(out[n:], mid[n:] + np.asarray(a)[n:] * half[n:], rtol=1e-6)  # hand: absolute
    np.testing.assert_allclose(np.asarray(delta_env.ctrl_from_action(jnp.asarray(hi), jnp.ones_like(a)))[:n],
                               hi[:n], rtol=1e-6)                                             # clipped to the range
    # the absolute mapping ignores the current targets
    np.testing.assert_allclose(np.asarray(env.ctrl_from_action(ctrl, a)), mid + np.asarray(a) * half, rtol=1e-6)
    # action_toward: one step reaches a near target; a far one takes ceil(jump / scale) clipped steps
    near = jnp.asarray((np.asarray(ctrl) - mid) / half + 0.5 * scale)
    reached = np.asarray(delta_env.ctrl_from_action(ctrl, delta_env.action_toward(ctrl, near)))
    np.testing.assert_allclose(reached, mid + np.asarray(near) * half, rtol=1e-5, atol=1e-6)
    far = jnp.full(delta_env.action_size, -0.9)
    c = ctrl
    for _ in range(int(np.ceil(1.2 / scale))):
        step = delta_env.action_toward(c, far)
        assert np.abs(np.asarray(step)).max() <= 1.0
        c = delta_env.ctrl_from_action(c, step)
    np.testing.assert_allclose(np.asarray(c), mid - 0.9 * half, rtol=1e-5, atol=1e-6)
    assert np.all(lo <= np.asarray(c)) and np.all(np.asarray(c) <= hi)


def test_delta_mapping_observes_the_arm_targets(env, delta_env):
    """Under delta the action moves the arm's targets, so f_pro carries them (in action units)."""
    n, p = delta_env.num_arm, delta_env.num_pro
    assert env.pro_size == env.observation_size("f_pro") == p
    assert delta_env.pro_size == delta_env.observation_size("f_pro") == p + n
    assert delta_env.observation_size("state") == env.observation_size("state") + n
    mid, half = np.asarray(delta_env._ctrl_mid), np.asarray(delta_env._ctrl_half)
    a = np.linspace(-0.9, 0.9, delta_env.action_size)
    data = delta_env._data0.replace(qpos=delta_env._qpos0, ctrl=jnp.asarray(mid + a * half))
    f_pro = np.asarray(delta_env._proprio(data))
    np.testing.assert_allclose(f_pro[:p], np.asarray(delta_env._qpos0)[:p])
    np.testing.assert_allclose(f_pro[p:], a[:n], rtol=1e-5, atol=1e-6)


def test_runs_refuse_demos_of_another_arm_mapping(env, delta_env):
    meta = dict(hand="adroit", physics=physics_of(env.config), scene=hand_scene_digest("adroit"))
    check_demo_physics(meta, env.config, "old.npz")                 # unrecorded: the absolute mapping
    with pytest.raises(SystemExit, match="mapping"):
        check_demo_physics(meta, delta_env.config, "old.npz")
    delta_meta = dict(meta, action_mapping=action_mapping_of(delta_env.config))
    check_demo_physics(delta_meta, delta_env.config, "delta.npz")
    with pytest.raises(SystemExit, match="mapping"):
        check_demo_physics(delta_meta, env.config, "delta.npz")


def test_merge_treats_unrecorded_mappings_as_absolute_and_refuses_mixed_ones():
    from interrep_mjx.demos.dataset import DemoFormatError, DemoSet, merge_demos

    def demo_set(mapping):
        meta = dict(hand="adroit", horizon=2, **({} if mapping is None else dict(action_mapping=mapping)))
        return DemoSet(["a"], np.zeros(1, np.int32), np.zeros((1, 2, 3)), np.zeros((1, 2, 2)), np.zeros((1, 2, 2)),
                       np.ones(1, bool), meta)
    absolute, delta = dict(arm_action="absolute"), dict(arm_action="delta", arm_delta_scale=0.05)
    assert len(merge_demos([demo_set(None), demo_set(absolute)])) == 2
    with pytest.raises(DemoFormatError, match="action_mapping"):
        merge_demos([demo_set(None), demo_set(delta)])
