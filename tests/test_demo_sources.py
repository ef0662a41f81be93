"""Demo sources: batched grasp synthesis (demos/synthesis.py) on CPU at a small batch, and demos
from a trained policy (demos/expert.py)."""

from pathlib import Path

import numpy as np

import pytest

from interrep_mjx.demos.dataset import DemoFormatError, DemoSet, load_demos, merge_demos, save_demos
from interrep_mjx.demos.synthesis import SEARCH_SPACE, initial_search, refit, sample, synthesize_demos


def _set(names, ids, generator, fill, physics="p"):
    n = len(ids)
    return DemoSet(list(names), np.array(ids, np.int32), np.full((n, 3, 4), fill, np.float32),
                   np.full((n, 3, 2), fill, np.float32), np.full((n, 3, 2), fill, np.float32), np.ones(n, bool),
                   dict(hand="adroit", horizon=3, physics=physics, scene="s", generator=generator))


def test_merged_sets_keep_each_demos_object_and_source(tmp_path):
    synth = _set(["a", "b"], [0, 1, 1], "cem_grasp_synthesis", 1.0)
    policy = _set(["b", "c"], [0, 1], "policy", 2.0)
    merged = merge_demos([synth, policy])
    assert merged.object_names == ["a", "b", "c"]
    assert [merged.object_names[i] for i in merged.object_id] == ["a", "b", "b", "b", "c"]
    assert list(merged.sources()) == ["cem_grasp_synthesis"] * 3 + ["policy"] * 2
    assert (merged.qpos[3:] == 2.0).all() and merged.meta["sources"] == {"cem_grasp_synthesis": 3, "policy": 2}
    back = load_demos(save_demos(tmp_path / "m.npz", merged))
    assert list(back.subset([0, 4]).sources()) == ["cem_grasp_synthesis", "policy"]
    assert list(load_demos(save_demos(tmp_path / "s.npz", synth)).sources()) == ["cem_grasp_synthesis"] * 3
    with pytest.raises(DemoFormatError, match="physics"):
        merge_demos([synth, _set(["a"], [0], "policy", 0.0, physics="other")])


def test_refit_moves_the_search_to_the_elite():
    search = initial_search(2)
    rng = np.random.default_rng(0)
    x, align = sample(search, rng, 50)
    x, align = x.reshape(2, 50, -1), align.reshape(2, 50)
    score = -np.abs(x[..., 0] - 0.02)  # object 0 and 1 both prefer offset_x = 2 cm
    new = refit(search, x, align, score, elite=10)
    lo, hi = SEARCH_SPACE[0][3], SEARCH_SPACE[0][4]
    assert (np.abs(new.mean[:, 0] - 0.02) < np.abs(search.mean[:, 0] - 0.02)).all()
    assert (new.std[:, 0] < search.std[:, 0]).all() and lo <= new.mean[:, 0].min() <= new.mean[:, 0].max() <= hi
    assert (new.std > 0).all() and ((new.p_align > 0) & (new.p_align < 1)).all()


@pytest.mark.timeout(900)  # two MJX rollout compiles: ~3 min on a loaded CPU core
def test_search_improves_its_score_over_rounds(env):
    """sphere_medium (the scripted grasp's easier object) and box_small (its hardest of the two): the
    rounds' mean score rises on both, and the successes (if any in 150 steps) are demos of the env's shapes."""
    demos, report = synthesize_demos(env, seed=0, candidates=6, rounds=3, keep=2, eval_rollouts=2,
                                     batch=5, steps=150, log=None)  # batches of 5: padded calls
    for name, r in report["objects"].items():
        assert r["score_by_round"][-1] > r["score_by_round"][0], (name, r["score_by_round"])
        assert r["candidates_tried"] == 6 * 3 + 2
    assert len(demos) == sum(r["demos"] for r in report["objects"].values())
    # the report's count of kept demos that replay open loop matches a fresh replay of the demo set
    replaying = sum(r["demos_replaying"] for r in report["objects"].values())
    assert all(r["demos_replaying"] <= r["demos"] <= 2 for r in report["objects"].values())
    if len(demos):
        success, _ = _replay(env, demos, demos.action)
        assert success.sum() == replaying
    assert demos.action.shape[1:] == (150, env.action_size) and np.abs(demos.action).max(initial=0) <= 1
    assert demos.meta["generator"] == "cem_grasp_synthesis" and demos.meta["hand"] == "adroit"


@pytest.fixture(scope="module")
def expert_run():
    """The committed CPU state-feature run (61.5 % deterministic success), on two of its objects."""
    from interrep_mjx.runs import load_run

    run = Path(__file__).resolve().parents[1] / "benchmarks/results/learning/cpu_chunk2/default"
    return run, load_run(run, dict(objects="embedded", object_names=["sphere_medium", "torus_small"],
                                   protocol_objects=False))


def _replay(env, demos, labels):
    """Each demo's labels, open loop from its start in a fresh world: (success (D,), qpos (D, T, nq))."""
    import jax

    from interrep_mjx.pipeline import demo_starts, make_replay

    out = make_replay(env)(jax.random.PRNGKey(0), demo_starts(env, demos), labels, np.zeros(env.action_size))
    return jax.tree.map(np.asarray, out)


@pytest.mark.timeout(900)  # the policy's rollout and the replay compile: ~6 min on a loaded CPU core
def test_policy_demos_replay_to_success(expert_run):
    """The learned expert's successful episodes become demos, and each demo's actions, replayed open
    loop from its start in a fresh world, succeed again (the demo is the episode, not an approximation)."""
    from interrep_mjx.demos.expert import policy_demos

    run, loaded = expert_run
    demos = policy_demos(loaded, episodes=3, keep=2, source=str(run), log=lambda m: None)
    env = loaded["env"]
    assert 1 <= len(demos) <= 4 and demos.meta["generator"] == "policy" and demos.meta["noise"] is None
    assert demos.meta["policy"]["feature"] == "state" and demos.meta["policy"]["iteration"] == 84
    assert set(demos.meta["success_rate"]) == {"sphere_medium", "torus_small"}
    assert demos.qpos.shape == (len(demos), env.horizon, env.mj_model.nq)
    success, _ = _replay(env, demos, demos.action)
    assert success.all()


@pytest.mark.timeout(900)
def test_noisy_policy_demos_label_the_mean_action(expert_run):
    """--noisy (DART): the expert acts under its own noise and each label is its mean action: the
    first label is the policy's mean at the start state, the recorded episode is not the open-loop
    replay of the labels (the noise moved it), and the meta records the policy's noise."""
    import jax

    from interrep_mjx.demos.expert import policy_demos
    from interrep_mjx.pipeline import demo_starts
    from interrep_mjx.rl.networks import LOG_STD_MIN, action_dist

    run, loaded = expert_run
    demos = policy_demos(loaded, episodes=4, keep=2, noisy=True, source=str(run), log=lambda m: None)
    env, observer, nets = loaded["env"], loaded["observer"], loaded["fns"].nets
    runner = jax.tree.map(lambda x: x[0], loaded["runners"])
    assert len(demos) >= 1
    std = np.exp(np.maximum(np.asarray(runner.params["log_std"]), LOG_STD_MIN))
    assert demos.meta["noise"] == pytest.approx(dict(arm=std[:6].mean(), hand=std[6:].mean()))
    keys = jax.random.split(jax.random.PRNGKey(0), len(demos))
    state = jax.vmap(env.reset_to)(keys, *demo_starts(env, demos))
    mean, _ = action_dist(nets, runner.params, runner.norm, observer.pro(state), observer.vis(state, keys[0]))
    np.testing.assert_allclose(np.clip(mean, -1, 1), demos.action[:, 0], atol=1e-5)
    _, qpos = _replay(env, demos, demos.action)
    assert np.abs(qpos - demos.qpos).max() > 1e-3
