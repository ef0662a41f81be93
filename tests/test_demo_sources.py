"""Batched grasp synthesis (demos/synthesis.py): the cross-entropy search on CPU at a small batch."""

import numpy as np

from interrep_mjx.demos.synthesis import SEARCH_SPACE, initial_search, refit, sample, synthesize_demos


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


def test_search_improves_its_score_over_rounds(env):
    """sphere_medium (the scripted grasp's easier object) and box_small (its hardest of the two): the
    rounds' mean score rises on both, and the successes (if any in 150 steps) are demos of the env's shapes."""
    demos, report = synthesize_demos(env, seed=0, candidates=6, rounds=3, keep=2, eval_rollouts=2,
                                     steps=150, log=None)
    for name, r in report["objects"].items():
        assert r["score_by_round"][-1] > r["score_by_round"][0], (name, r["score_by_round"])
        assert r["candidates_tried"] == 6 * 3 + 2
    assert len(demos) == sum(r["demos"] for r in report["objects"].values())
    assert demos.action.shape[1:] == (150, env.action_size) and np.abs(demos.action).max(initial=0) <= 1
    assert demos.meta["generator"] == "cem_grasp_synthesis" and demos.meta["hand"] == "adroit"
