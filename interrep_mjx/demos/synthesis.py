"""Batched grasp synthesis: a cross-entropy search over the scripted grasp's parameters, every
candidate of every object in one batch of env worlds, scored by the env itself.

Per object the search keeps a Gaussian over the continuous grasp parameters (palm offset x, y, z [m]
in the hand's yaw frame, hand yaw [rad], finger flexion [rad], the lift goal's extra height [m]:
``GraspParams``) and a Bernoulli over ``align`` (yaw relative to the object's yaw). Each round
samples ``candidates`` grasps per object, rolls all of them out at once (candidate j of an object at
the j-th of its random placements, the same in every round, so that rounds compare; under the DART
noise if given), scores them, and refits both distributions to the best ``elite`` fraction. The
score of a rollout is success (0 or 1) plus a quarter of the object's highest and a quarter of its
last lift, as fractions of the target height: a lift that falls off still beats no lift, and a grasp
that holds beats one that drops. A last round rolls out each object's final mean grasp
(``eval_rollouts`` placements): its success rate is the object's synthesis success.

Every successful rollout, of any round, is a demonstration candidate (the latest ``2 * keep`` per object).
Each candidate's recorded (clean) actions are then replayed open loop, without noise, from its start: per
object the ``keep`` latest that replay to success are kept, topped up with the latest that do not where
fewer replay (a rollout found under DART noise may need the noise's push; its labels alone may not grasp).

  python -m interrep_mjx.demos.synthesize --out demos.npz [--objects DIR] [--candidates 64 --rounds 4]
"""

from __future__ import annotations

import time
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.demos.dataset import DemoSet
from interrep_mjx.demos.generate import demo_meta
from interrep_mjx.demos.scripted import GraspParams, jit_rollout, padded_batch, rollouts_in_batches
from interrep_mjx.pipeline import make_replay, placed_starts

# the continuous parameters searched: name, initial mean, initial std, lower and upper bound
SEARCH_SPACE = (
    ("offset_x", 0.0, 0.015, -0.03, 0.03),
    ("offset_y", -0.0175, 0.02, -0.05, 0.02),
    ("offset_z", -0.005, 0.012, -0.03, 0.02),
    ("yaw", 0.0, 0.5, -np.pi / 2, np.pi / 2),
    ("flex", 1.3, 0.3, 0.8, 1.8),
    ("lift", 0.01, 0.015, 0.0, 0.06),
)
_MEAN0, _STD0, _LO, _HI = (np.array([s[i] for s in SEARCH_SPACE], np.float32) for i in range(1, 5))


class Search(NamedTuple):
    """The search distribution of O objects: mean, std (O, P) in SEARCH_SPACE order, p_align (O,)."""

    mean: np.ndarray
    std: np.ndarray
    p_align: np.ndarray


def initial_search(num_objects: int) -> Search:
    return Search(np.tile(_MEAN0, (num_objects, 1)), np.tile(_STD0, (num_objects, 1)),
                  np.full(num_objects, 0.5, np.float32))


def to_params(x: np.ndarray, align: np.ndarray) -> GraspParams:
    """GraspParams of N candidates from x (N, P) (SEARCH_SPACE order) and align (N,) in {0, 1}."""
    x = jnp.asarray(x, jnp.float32)
    return GraspParams(offset=x[:, :3], yaw=x[:, 3], align=jnp.asarray(align, jnp.float32), flex=x[:, 4],
                       lift=x[:, 5])


def sample(search: Search, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n candidates per object: x (O * n, P) within the bounds, align (O * n,), object-major."""
    o = len(search.mean)
    x = search.mean[:, None] + search.std[:, None] * rng.standard_normal((o, n, len(SEARCH_SPACE)))
    align = rng.random((o, n)) < search.p_align[:, None]
    return np.clip(x, _LO, _HI).reshape(o * n, -1).astype(np.float32), align.reshape(-1).astype(np.float32)


def refit(search: Search, x: np.ndarray, align: np.ndarray, score: np.ndarray, elite: int,
          smoothing: float = 0.3, min_std: float = 0.1) -> Search:
    """The search refit to each object's ``elite`` best candidates; x (O, n, P), align, score (O, n).
    The new distribution keeps ``smoothing`` of the old one; std stays >= min_std of its initial value."""
    best = np.argsort(-score, axis=1)[:, :elite]
    ex = np.take_along_axis(x, best[..., None], 1)
    ea = np.take_along_axis(align, best, 1)
    keep = lambda old, new: smoothing * old + (1 - smoothing) * new
    std = np.maximum(keep(search.std, ex.std(1)), min_std * _STD0)
    return Search(keep(search.mean, ex.mean(1)), std, np.clip(keep(search.p_align, ea.mean(1)), 0.05, 0.95))


def rollout_score(success: np.ndarray, lift_max: np.ndarray, lift_end: np.ndarray,
                  target_height: float) -> np.ndarray:
    """(N,) success + 0.25 * (highest lift + last lift) / target height, each clipped to [0, 1]: in [0, 1.5]."""
    frac = lambda h: np.clip(h / target_height, 0.0, 1.0)
    return success.astype(np.float32) + 0.25 * (frac(lift_max) + frac(lift_end))


def _prefer_replaying(env, found: list, keep: int, batch: int) -> tuple[list, list]:
    """Per object, the ``keep`` latest candidates whose actions replay open loop (no noise) to success, topped up
    with the latest that do not: (kept candidates per object, count of those that replay per object). The
    replays run ``batch`` worlds per call."""
    flat = [(i, j) for i, f in enumerate(found) for j in range(len(f))]
    if not flat:
        return found, [0] * len(found)
    get = lambda k: np.stack([found[i][j][k] for i, j in flat])
    replay, still = make_replay(env), np.zeros(env.action_size)
    worlds = (placed_starts(env, [i for i, _ in flat], get("qpos")[:, 0]), get("action"))
    batch = min(batch, len(flat))
    ok = []
    for start in range(0, len(flat), batch):
        starts, actions = padded_batch(worlds, slice(start, start + batch), batch)
        ok.extend(np.asarray(replay(jax.random.PRNGKey(0), starts, actions, still)[0]).tolist())
    ok = dict(zip(flat, ok))
    kept = [sorted(range(len(f)), key=lambda j: (ok[i, j], j))[-keep:] for i, f in enumerate(found)]  # latest last
    return ([[f[j] for j in sorted(js)] for f, js in zip(found, kept)],
            [sum(ok[i, j] for j in js) for i, js in enumerate(kept)])


def synthesize_demos(env, seed: int = 0, candidates: int = 64, rounds: int = 4, elite_frac: float = 0.2,
                     keep: int = 16, eval_rollouts: int = 32, batch: int = 4096, steps: int | None = None,
                     noise: tuple[float, float] | None = None,
                     log: Callable[[str], None] | None = print) -> tuple[DemoSet, dict]:
    """The cross-entropy grasp search over every object of env (see the module docstring).

    Returns (demos: the successful rollouts, at most ``keep`` per object, ``steps`` long (default the
    horizon); report: per object and round the candidates' mean score and success rate, the final
    mean grasp, its success rate over ``eval_rollouts`` placements, the candidates tried; wall time)."""
    t0 = time.time()
    names = list(env.bank.names)
    o = len(names)
    elite = max(1, int(round(elite_frac * candidates)))
    run = jit_rollout(env, steps, None if noise is None else tuple(map(float, noise)))
    height = float(env.config.target_height)
    key, rng = jax.random.PRNGKey(seed), np.random.default_rng(seed)
    batch = min(batch, o * candidates)  # the eval round pads to it: one program for all rounds
    search = initial_search(o)
    found = [[] for _ in range(o)]  # per object: its latest successful rollouts (qpos, f_pro, action)
    history = []

    def roll(x, align, ids, k):
        out = rollouts_in_batches(run, k, ids, to_params(x, align), batch)
        for i in range(o):
            hit = np.flatnonzero(out["success"] & (ids == i))
            found[i].extend({name: out[name][j] for name in ("qpos", "f_pro", "action")} for j in hit)
            del found[i][:-2 * keep]
        return out

    ids = np.repeat(np.arange(o), candidates)
    for r in range(rounds):
        x, align = sample(search, rng, candidates)
        out = roll(x, align, ids, key)  # the same placements and noise every round: rounds compare
        score = rollout_score(out["success"], out["lift_max"], out["lift_end"], height).reshape(o, candidates)
        success = out["success"].reshape(o, candidates)
        history.append(dict(score=score.mean(1).tolist(), success=success.mean(1).tolist(),
                            best_score=score.max(1).tolist()))
        search = refit(search, x.reshape(o, candidates, -1), align.reshape(o, candidates), score, elite)
        if log:
            elapsed = time.time() - t0
            log(f"synthesis: round {r + 1}/{rounds}, {o * candidates} rollouts: mean score "
                f"{score.mean():.3f}, success {100 * success.mean():.1f} %, objects with a demo "
                f"{sum(bool(f) for f in found)}/{o}; {elapsed:.0f} s, ~{elapsed / (r + 1) * (rounds - r):.0f} s left")
    # the final mean grasp of each object (align: the likelier choice), at fresh placements
    ids = np.repeat(np.arange(o), eval_rollouts)
    x = np.repeat(search.mean, eval_rollouts, 0)
    align = np.repeat((search.p_align >= 0.5).astype(np.float32), eval_rollouts)
    out = roll(x, align, ids, jax.random.fold_in(key, 1))
    final = out["success"].reshape(o, eval_rollouts).mean(1)
    found, replays = _prefer_replaying(env, found, keep, batch)
    wall = time.time() - t0
    if log:
        log(f"synthesis: final grasps succeed {100 * final.mean():.1f} % over {o} objects; "
            f"objects with a demo {sum(bool(f) for f in found)}/{o}; {sum(replays)} of {sum(map(len, found))} "
            f"demos replay open loop; {wall:.0f} s")
    per_object = {n: dict(success_rate=float(final[i]), demos=len(found[i]), demos_replaying=int(replays[i]),
                          score_by_round=[h["score"][i] for h in history],
                          success_by_round=[h["success"][i] for h in history],
                          grasp=dict(zip([s[0] for s in SEARCH_SPACE], search.mean[i].tolist()),
                                     align=float(search.p_align[i] >= 0.5)),
                          candidates_tried=candidates * rounds + eval_rollouts)
                  for i, n in enumerate(names)}
    report = dict(objects=per_object, rounds=rounds, candidates=candidates, elite=elite, eval_rollouts=eval_rollouts,
                  mean_score_by_round=[float(np.mean(h["score"])) for h in history], wall_s=wall,
                  replay_success=float(sum(replays) / max(1, sum(map(len, found)))))
    chosen = [(i, d) for i in range(o) for d in found[i]]
    nq, steps_t = env.mj_model.nq, steps or env.horizon
    stack = lambda k, shape: (np.stack([d[k] for _, d in chosen]) if chosen else np.zeros((0, steps_t, *shape), np.float32))
    meta = demo_meta(env, "cem_grasp_synthesis", {n: per_object[n]["success_rate"] for n in names},
                     candidates * rounds + eval_rollouts, noise)
    report["noise"] = meta["noise"]
    demos = DemoSet(names, np.array([i for i, _ in chosen], np.int32), stack("qpos", (nq,)),
                    stack("f_pro", (env.pro_size,)), stack("action", (env.action_size,)),
                    np.ones(len(chosen), bool), meta)
    return demos, report
