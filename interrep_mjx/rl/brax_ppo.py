"""Brax PPO on our envs: a thin adapter to ``brax.envs.base.Env`` (the optional ``[brax]`` extra).

  env = make_env("adroit_grasp")
  make_policy, params, metrics = train_brax_ppo(env, "state", num_timesteps=5_000_000, num_envs=512)
  out = evaluate_brax_policy(env, make_policy, params, jax.random.PRNGKey(1), num_worlds=512)
  out["success"]  # (512,) deterministic, defined as our own ``TrainFns.evaluate``

``BraxEnv`` wraps ONE world of our env: brax's ``State.pipeline_state`` holds our whole ``State``
(physics data, observations, metrics AND info: step counter, target, success count, object id), so
that an auto-reset restores all of it, not only the physics; ``State.obs`` is ``obs[obs_key]``
(``"state"``: the privileged state vector of the grasp envs; ``"f_pro"`` for ``point_reach``).
``wrap_for_training`` is the ``wrap_env_fn`` it trains under (brax's VmapWrapper and
EpisodeWrapper, then our two small wrappers below).

Episode ends, and how they reach brax's GAE (brax: ``termination`` -> no bootstrap;
``truncation`` -> the transition is masked out of the loss and the step before bootstraps from
the value):
  * Horizon. Our env sets done=1 at ``env.horizon``; the adapter hides that flag and lets brax's
    EpisodeWrapper (episode_length = env.horizon) end the episode at the same step, as a
    truncation: brax's time-limit convention (Playground's too; its value sees no time input).
    ``horizon_as="termination"`` passes our done instead, so EpisodeWrapper records no
    truncation: no bootstrap past the horizon, as our own GAE does (``rollout.gae``).
  * Physics restart (``metrics["physics_reset"]``: non-finite or diverged physics). Our env sets
    done=1 and restarts the world at its start pose. Here it ends the episode as a truncation
    (``_RestartAsTruncation``): the diverged transition leaves the loss, as our default
    ``restart_as_truncation`` makes it neither a free episode end nor a penalty.
  * Auto-reset. brax's AutoResetWrapper returns a done world to ITS first state, so every world
    would replay one placement for the whole run; ``_FreshAutoReset`` instead resets done worlds
    with a new key each time (new object and placement; Playground's ``full_reset``). As in brax,
    the state returned at a done step already holds the next episode's first state.

Evaluation (``evaluate_brax_policy``) runs the deterministic policy (tanh of the mean) in our env
itself, not through these wrappers: ``env.horizon`` steps, no auto-reset, success = our
``metrics["success"]`` at the last step, with the same placements as our
``TrainFns.evaluate`` for the same key and object_ids.
"""

from __future__ import annotations

import contextlib
import functools
from typing import Any, Callable, Iterator

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs import base as brax_base
from brax.envs.wrappers import training as brax_wrappers

from interrep_mjx.rl.rollout import Transition, episode_metrics


def _preferred_obs_key(obs_names) -> str:
    return "state" if "state" in obs_names else "f_pro"


def default_obs_key(env) -> str:
    """"state" where the env has a privileged state vector (grasp envs), else "f_pro"."""
    return _preferred_obs_key(jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs)


class BraxEnv(brax_base.Env):
    """One world of our env as a brax Env. obs: (observation_size,) float32 = our obs[obs_key];
    action: (action_size,) in [-1, 1]; pipeline_state: our State."""

    def __init__(self, env, obs_key: str | None = None, horizon_as: str = "truncation"):
        if horizon_as not in ("truncation", "termination"):
            raise ValueError(f"horizon_as must be 'truncation' or 'termination', got {horizon_as!r}")
        self.env = env
        self._obs_key = obs_key
        self.horizon_as = horizon_as

    @functools.cached_property
    def _obs_shapes(self) -> dict:
        """Our obs entries' shapes (one traced reset, on first use)."""
        return {k: v.shape for k, v in jax.eval_shape(self.env.reset, jax.random.PRNGKey(0)).obs.items()}

    @property
    def obs_key(self) -> str:
        """The policy's observation: obs_key, default "state" where the env has it, else "f_pro"."""
        return self._obs_key or _preferred_obs_key(self._obs_shapes)

    @property
    def observation_size(self) -> int:
        return int(self._obs_shapes[self.obs_key][-1])

    @property
    def action_size(self) -> int:
        return int(self.env.action_size)

    @property
    def backend(self) -> str:
        return "mjx"

    def _wrap(self, s, done: jax.Array, info: dict) -> brax_base.State:
        """info: the wrappers' entries (kept); physics_reset () is this step's restart flag."""
        reset = s.metrics.get("physics_reset", jnp.zeros_like(s.reward))
        return brax_base.State(pipeline_state=s, obs=s.obs[self.obs_key], reward=s.reward, done=done,
                               metrics=dict(s.metrics), info={**info, "physics_reset": reset})

    def reset(self, rng: jax.Array) -> brax_base.State:
        """rng (2,) -> a new episode (our env's random object and placement)."""
        s = self.env.reset(rng)
        return self._wrap(s, jnp.zeros(()), {})

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        """One env step of one world; done: see the module docstring."""
        s = self.env.step(state.pipeline_state, action)
        reset = s.metrics.get("physics_reset", jnp.zeros_like(s.reward))
        done = s.done * (1 - reset) if self.horizon_as == "termination" else jnp.zeros_like(s.done)
        return self._wrap(s, done, state.info)


class _RestartAsTruncation(brax_wrappers.Wrapper):
    """After EpisodeWrapper: a physics restart ends the episode as a truncation."""

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        state = self.env.step(state, action)
        reset = state.info["physics_reset"]
        state.info["truncation"] = jnp.maximum(state.info["truncation"], reset * (1 - state.done))
        state.info["episode_done"] = jnp.maximum(state.info["episode_done"], reset)
        return state.replace(done=jnp.maximum(state.done, reset))


class _FreshAutoReset(brax_wrappers.Wrapper):
    """Resets done worlds (B,) to a fresh random episode (a new key per reset), unlike brax's
    AutoResetWrapper (back to each world's first state)."""

    def reset(self, rng: jax.Array) -> brax_base.State:
        state = self.env.reset(rng)
        state.info["reset_rng"] = jax.vmap(lambda k: jax.random.fold_in(k, 1))(rng)
        return state

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        steps = jnp.where(state.done, jnp.zeros_like(state.info["steps"]), state.info["steps"])
        state.info.update(steps=steps)
        state = self.env.step(state.replace(done=jnp.zeros_like(state.done)), action)
        keys = jax.vmap(jax.random.split)(state.info["reset_rng"])  # (B, 2, 2)
        done = state.done

        def fresh(st):
            new = jax.vmap(self.unwrapped.reset)(keys[:, 1])
            pick = lambda x, y: jnp.where(done.reshape(done.shape + (1,) * (x.ndim - 1)), x, y)
            return st.replace(pipeline_state=jax.tree.map(pick, new.pipeline_state, st.pipeline_state),
                              obs=pick(new.obs, st.obs))

        state = jax.lax.cond(done.any(), fresh, lambda st: st, state)
        state.info["reset_rng"] = keys[:, 0]
        return state


def wrap_for_training(env: brax_base.Env, episode_length: int, action_repeat: int = 1,
                      randomization_fn: Callable | None = None) -> brax_base.Env:
    """brax's ``wrap_env_fn``: Vmap -> Episode (time limit) -> restart as truncation -> fresh auto-reset."""
    if randomization_fn is not None:
        raise ValueError("domain randomization is not supported by the adapter")
    if action_repeat != 1:
        raise ValueError("action_repeat must be 1 (our env counts its horizon in env steps)")
    env = brax_wrappers.VmapWrapper(env)
    env = brax_wrappers.EpisodeWrapper(env, episode_length, action_repeat)
    return _FreshAutoReset(_RestartAsTruncation(env))


def _device_put_replicated(x, devices):
    """jax.device_put_replicated (removed in jax 0.10): x stacked once per device, one slice each."""
    sharding = jax.sharding.NamedSharding(jax.sharding.Mesh(np.array(devices), ("d",)),
                                          jax.sharding.PartitionSpec("d"))
    return jax.tree.map(lambda a: jax.device_put(jnp.broadcast_to(a, (len(devices),) + jnp.shape(a)), sharding), x)


@contextlib.contextmanager
def _jax_compat() -> Iterator[None]:
    """brax <= 0.14 calls jax.device_put_replicated, which jax 0.10 removed: supplied while training."""
    try:
        jax.device_put_replicated  # noqa: B018
        yield
        return
    except AttributeError:
        pass
    jax.device_put_replicated = _device_put_replicated
    try:
        yield
    finally:
        del jax.device_put_replicated


def ppo_defaults(env, num_envs: int) -> dict:
    """brax ppo.train settings matched to our PPO (``rl.train.default_config``): discount, GAE
    lambda, learning rate, clip, 4 epochs x 4 minibatches, grad norm 0.5, no entropy bonus,
    observation normalisation, (256, 256) hidden layers. brax's own: unrolls of horizon / 10
    steps (>= 5), minibatches of num_envs unrolls (an update every 4 x num_envs x unroll env
    steps; ours: every num_envs x horizon), tanh-squashed Gaussian policy."""
    from brax.training.agents.ppo import networks as ppo_networks
    return dict(
        episode_length=int(env.horizon), num_envs=num_envs, unroll_length=max(int(env.horizon) // 10, 5),
        batch_size=num_envs, num_minibatches=4, num_updates_per_batch=4, learning_rate=3e-4,
        entropy_cost=0.0, discounting=0.995, gae_lambda=0.97, clipping_epsilon=0.2, max_grad_norm=0.5,
        vf_loss_coefficient=0.5, normalize_observations=True, reward_scaling=1.0,
        num_evals=1, run_evals=False,
        network_factory=functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=(256, 256),
                                          value_hidden_layer_sizes=(256, 256)))


def train_brax_ppo(env, obs_key: str | None = None, num_timesteps: int = 1_000_000, num_envs: int = 256,
                   seed: int = 0, horizon_as: str = "truncation", **ppo_kwargs: Any) -> tuple[Callable, Any, dict]:
    """``brax.training.agents.ppo.train`` on our env (state observations, ``ppo_defaults`` unless
    overridden by ppo_kwargs). Returns brax's (make_policy, params, metrics): make_policy(params,
    deterministic) -> policy(obs (B, O), key) -> (action (B, A), extras); metrics: brax's last
    progress metrics (``training/sps``, ``training/walltime``, ...). num_timesteps=0: the
    initial policy, nothing compiled but the reset."""
    from brax.training.agents.ppo import train as ppo

    kwargs = {**ppo_defaults(env, num_envs), **ppo_kwargs}
    with _jax_compat():
        return ppo.train(BraxEnv(env, obs_key, horizon_as), num_timesteps=num_timesteps, seed=seed,
                         wrap_env_fn=wrap_for_training, **kwargs)


def evaluate_brax_policy(env, make_policy: Callable, params: Any, key: jax.Array, num_worlds: int,
                         obs_key: str | None = None, object_ids: jax.Array | None = None) -> dict:
    """Deterministic episodes of a brax policy in our env (vmap over worlds, lax.scan over
    env.horizon steps). Returns per world ``success`` (B,) and ``return`` (B,), and ``metrics``:
    our ``rollout.episode_metrics`` (success_rate, episode_return, physics_resets, env/...).
    object_ids (B,): the worlds' objects (random when None); the placements are those of
    ``TrainFns.evaluate`` for the same key and object_ids."""
    obs_key = obs_key or default_obs_key(env)
    policy = make_policy(params, deterministic=True)
    k_reset = jax.random.split(key, 3)[0]  # as rollout.collect
    keys = jax.random.split(k_reset, num_worlds)
    state = jax.vmap(env.reset)(keys) if object_ids is None else jax.vmap(env.reset)(keys, object_ids)

    def step(state, _):
        obs = state.obs[obs_key]
        action, _ = policy(obs, key)
        nxt = jax.vmap(env.step)(state, action)
        zeros = jnp.zeros_like(nxt.reward)
        tr = Transition(obs, jnp.zeros(obs.shape[:-1] + (0,)), action, zeros, nxt.reward, nxt.done,
                        nxt.metrics["success"], nxt.metrics.get("physics_reset", zeros), nxt.metrics,
                        state.data.qpos)
        return nxt, tr

    _, trs = jax.lax.scan(step, state, None, length=env.horizon)
    return {"success": trs.success[-1], "return": trs.reward.sum(0), "metrics": episode_metrics(trs)}
