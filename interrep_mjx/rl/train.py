"""make_train: DAPG (paper Eq. 7, mjrl NPG) and PPO as one jittable training function.

PureJaxRL shape: ``fns = make_train(config, env, observer, demos)`` gives
  fns.init(key, params=None, norm=None) -> RunnerState
  fns.update(runner) -> (runner, metrics)        one iteration: rollouts of all worlds
                                                 (physics, render every 5 steps, encoder,
                                                 features), GAE, update — no host round trip
  fns.train(key, aux) -> (runner, metrics (iters,))   init + lax.scan over iterations
  fns.evaluate(params, norm, key, object_ids, aux, starts=None) -> per-world (success, return),
                                                 deterministic
(aux: the frozen encoder variables, carried in RunnerState rather than baked in as constants.)
All are pure; jit them, and vmap ``init``/``update`` over seeds to train several seeds in
one compiled program.

DAPG (``algo='dapg'``): policy gradient on whitened GAE advantages plus the demo term, weight
lambda0 * lambda1^k on the demonstrations' mean log-likelihood (Eq. 7; ``demo_term``), natural
gradient by CG on the Fisher (KL Hessian), step alpha = sqrt(2 delta / g^T F^-1 g).
``use_demos=False`` is the from-scratch variant (Eq. 10). A physics restart is a truncation
(bootstrapped from the value). The value baseline (inputs: features and t / horizon; with
``value_state`` also the env's true state, which the policy never sees) is fitted by Adam on the GAE
returns. The projections (FC128) are frozen (trained by BC) unless
``dapg_train_projection``.
PPO (``algo='ppo'``): clipped surrogate, value loss, running observation normalisation;
the projections train too unless ``freeze_projection``.
A non-finite loss or update leaves the parameters unchanged and counts in ``nan_skipped``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import ml_collections
import optax
from flax import struct
from jax.flatten_util import ravel_pytree

from interrep_mjx.rl.networks import (LOG_STD_MIN, NORM_STD_FLOOR, Networks, Normalizer, features, gaussian_kl,
                                      init_params, log_prob, make_networks, policy_dist, value)
from interrep_mjx.rl.npg import fisher_vector_product, npg_step
from interrep_mjx.rl.rollout import Observer, Starts, collect, episode_metrics, gae


def default_config() -> ml_collections.ConfigDict:
    return ml_collections.ConfigDict(dict(
        algo="dapg",
        num_envs=64,         # trajectories per iteration (paper: 80)
        num_iters=900,
        gamma=0.995,
        gae_lambda=0.97,
        hidden=(256, 256),
        projection_width=128,
        # DAPG / NPG (paper + mjrl)
        use_demos=True,
        lambda0=0.1,         # demo term weight lambda0 * lambda1^k, relative to the RL term (see _dapg)
        lambda1=0.95,
        demo_term="mean",    # "mean": w * mean over the demos beside the RL mean; "pooled": both sets in one
                             # mean, per demo sample w * max(A) (the paper's Eq. 7 read literally)
        npg_delta=-1.0,      # NPG's KL step; < 0: the env's default at its std after BC, else 0.05 (mjrl,
                             # the paper); see npg_step_size
        cg_iters=10,
        cg_damping=1e-4,
        dapg_train_projection=False,  # NPG also moves the FC128 projections (the paper: frozen after BC)
        vf_lr=1e-3,
        vf_epochs=4,
        vf_minibatch_size=512,  # value fit: epochs x samples / size Adam steps (mjrl: 2 x 40 K / 64)
        restart_as_truncation=True,  # a physics restart bootstraps from the value (False: ends the episode)
        value_state=False,   # the value also reads obs["state"] after f_pro (object pose, fingertips, contacts),
                             # standardised per batch; the policy never sees it (an asymmetric critic)
        # PPO (Brax-style defaults)
        ppo_lr=3e-4,
        ppo_epochs=4,
        ppo_minibatches=4,
        ppo_clip=0.2,
        ppo_entropy=0.0,
        ppo_vf_coef=0.5,
        ppo_max_grad_norm=0.5,
        freeze_projection=False,
        # initial exploration std (the policy's log-std starts at their log): arm actions, hand actions;
        # < 0: the env's default after BC (config.init_action_std), 1 from scratch; see initial_log_std
        init_std_arm=-1.0,
        init_std_hand=-1.0,
    ))


class Demos(NamedTuple):
    """Demonstration (s, a) pairs: pro (N, P), vis (N, V), action (N, A); starts: where the demos'
    episodes began (D worlds), for checking a clone where it was trained (None: unknown)."""

    pro: jax.Array
    vis: jax.Array
    action: jax.Array
    starts: Starts | None = None


@struct.dataclass
class RunnerState:
    params: dict
    opt_state: Any
    norm: Normalizer
    key: jax.Array
    iteration: jax.Array
    aux: Any = None  # frozen encoder variables (never updated)


@dataclasses.dataclass(frozen=True)
class TrainFns:
    init: Callable
    update: Callable
    train: Callable
    evaluate: Callable
    gradients: Callable  # (runner, trs) -> DAPG's direction on that batch, without updating
    nets: Networks
    log_std0: jax.Array  # (A,) the policy's initial log-std (initial_log_std)
    npg_delta: float     # NPG's KL step (npg_step_size)
    value_extra: int = 0  # inputs the value reads beside the policy's features (value_state: the true state's)


def _select(ok, new, old):
    return jax.tree.map(lambda n, o: jnp.where(ok, n, o), new, old)


def _minibatch_indices(key: jax.Array, rows: int, num: int) -> jax.Array:
    """(num, rows // num) shuffled row indices. The rows % num samples that do not fill a
    minibatch are left out of this epoch (a different random few each epoch)."""
    if rows < num:
        raise ValueError(f"{rows} samples cannot fill {num} minibatches")
    return jax.random.permutation(key, rows)[: rows // num * num].reshape(num, -1)


def explained_variance(pred: jax.Array, target: jax.Array) -> jax.Array:
    """1 - Var(target - pred) / Var(target): 1 for a perfect value fit, 0 for a constant."""
    return 1.0 - jnp.var(target - pred) / (jnp.var(target) + 1e-8)


def standardise_batch(x: jax.Array | None) -> jax.Array | None:
    """x (..., S) standardised by its own mean and std over all leading axes (std floored at
    NORM_STD_FLOOR, clipped to +-10, no gradient); None stays None."""
    if x is None:
        return None
    flat = x.reshape(-1, x.shape[-1])
    z = (x - flat.mean(0)) / jnp.maximum(flat.std(0), NORM_STD_FLOOR)
    return jax.lax.stop_gradient(jnp.clip(z, -10.0, 10.0))


def value_inputs(feat: jax.Array, priv: jax.Array | None) -> jax.Array:
    """The value's features: the policy's projected features (..., F), and the standardised true
    state (..., S) after them where the value reads it (``value_state``)."""
    return feat if priv is None else jnp.concatenate([feat, priv], -1)


def std_metrics(log_std: jax.Array, num_arm: int) -> dict:
    """The policy's exploration noise: mean std over all action dims, the arm's and the hand's."""
    std = jnp.exp(jnp.maximum(log_std, LOG_STD_MIN))
    out = dict(policy_std=std.mean())
    if 0 < num_arm < std.shape[0]:
        out.update(policy_std_arm=std[:num_arm].mean(), policy_std_hand=std[num_arm:].mean())
    return out


def _cloned(config: ml_collections.ConfigDict) -> bool:
    """Whether training starts from a policy cloned from demos (DAPG with demos)."""
    return config.algo == "dapg" and config.use_demos


def initial_log_std(env, config: ml_collections.ConfigDict) -> jax.Array:
    """(A,) initial policy log-std: config.init_std_arm on the env's arm actions (its first
    ``num_arm``), config.init_std_hand on the rest. An entry < 0 takes the default: for a policy
    cloned from demos (DAPG with demos) the env's ``config.init_action_std`` (position actuators
    want small stds; mjrl likewise sets the std after BC), else 1 (from scratch: mjrl, paper)."""
    default = tuple(getattr(env, "config", {}).get("init_action_std", (1.0, 1.0))) if _cloned(config) else (1.0, 1.0)
    arm = config.init_std_arm if config.init_std_arm > 0 else default[0]
    hand = config.init_std_hand if config.init_std_hand > 0 else default[1]
    return jnp.log(env.per_part(arm, hand))


NPG_DELTA_PAPER = 0.05  # mjrl's and the paper's KL step (policies that start at std 1)


def npg_step_size(env, config: ml_collections.ConfigDict) -> float:
    """NPG's KL step: config.npg_delta if > 0; else, for a policy cloned from demos that starts at the
    env's own std (``initial_log_std``'s default), the env's ``config.npg_delta`` (a KL of the same size
    is a far smaller move of the mean at a tight std), otherwise NPG_DELTA_PAPER."""
    if config.npg_delta > 0:
        return float(config.npg_delta)
    at_env_std = _cloned(config) and config.init_std_arm <= 0 and config.init_std_hand <= 0
    return float(getattr(env, "config", {}).get("npg_delta", NPG_DELTA_PAPER)) if at_env_std else NPG_DELTA_PAPER


def _finite(tree) -> jax.Array:
    return jnp.all(jnp.stack([jnp.isfinite(x).all() for x in jax.tree.leaves(tree)]))


def make_train(config: ml_collections.ConfigDict, env, observer: Observer, demos: Demos | None = None,
               mesh=None, progress: bool = False) -> TrainFns:
    """mesh: optional 1-D jax.sharding.Mesh; worlds are split over its devices (num_envs must
    be a multiple of its size) and gradients / NPG statistics reduce across devices. progress: on the
    CPU, ``update`` says how far its rollout is ('[train] iter I: rollout step ...')."""
    cfg = config
    if mesh is not None and cfg.num_envs % mesh.size:
        raise ValueError(f"num_envs {cfg.num_envs} must be a multiple of the {mesh.size} devices")
    if cfg.algo not in ("dapg", "ppo"):
        raise ValueError(f"algo must be 'dapg' or 'ppo', got {cfg.algo!r}")
    if cfg.demo_term not in ("mean", "pooled"):
        raise ValueError(f"demo_term must be 'mean' or 'pooled', got {cfg.demo_term!r}")
    use_demos = cfg.algo == "dapg" and cfg.use_demos
    if use_demos and demos is None:
        raise ValueError("DAPG with demos needs demonstrations (or use_demos=False / --no-demos)")
    nets = make_networks(env.action_size, cfg.hidden, cfg.projection_width)
    value_extra = 0
    if cfg.value_state:
        obs = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs
        if "state" not in obs:
            raise ValueError(f"value_state: {type(env).__name__} has no obs['state'] for the value to read")
        value_extra = obs["state"].shape[-1] - observer.pro_dim
    vf_opt = optax.adam(cfg.vf_lr)
    ppo_opt = optax.chain(optax.clip_by_global_norm(cfg.ppo_max_grad_norm), optax.adam(cfg.ppo_lr))
    n = cfg.num_envs
    num_arm = env.num_arm
    log_std0 = initial_log_std(env, cfg)
    npg_delta = npg_step_size(env, cfg)

    def init(key, params=None, norm=None, aux=None) -> RunnerState:
        k_init, key = jax.random.split(key)
        if params is None:
            params = init_params(nets, k_init, observer.pro_dim, observer.vis_dim, env.action_size, log_std0,
                                 value_extra)
        if norm is None:
            norm = Normalizer.identity(observer.pro_dim, observer.vis_dim)
        opt_state = vf_opt.init(params["v"]) if cfg.algo == "dapg" else ppo_opt.init(params)
        return RunnerState(params, opt_state, norm, key, jnp.zeros((), jnp.int32), aux)

    def _flat(trs):
        return jax.tree.map(lambda x: x.reshape((x.shape[0] * x.shape[1],) + x.shape[2:]), trs)

    def _fit_value(params, opt_state, feat, time, returns, key):
        def loss(v, f, t, r):
            return jnp.mean((value(nets, {"v": v}, f, t) - r) ** 2)

        def epoch(carry, k):
            v, st = carry
            perm = _minibatch_indices(k, feat.shape[0], max(feat.shape[0] // cfg.vf_minibatch_size, 1))

            def mb(carry, idx):
                v, st = carry
                l, g = jax.value_and_grad(loss)(v, feat[idx], time[idx], returns[idx])
                upd, st = vf_opt.update(g, st, v)
                return (optax.apply_updates(v, upd), st), l
            (v, st), ls = jax.lax.scan(mb, (v, st), perm)
            return (v, st), ls.mean()

        (v, opt_state), losses = jax.lax.scan(epoch, (params["v"], opt_state),
                                             jax.random.split(key, cfg.vf_epochs))
        return v, opt_state, losses[-1]

    def _advantages(params, trs, feat):
        """GAE over the rollout: (advantage, return, value, time), each (T, B)."""
        t = jnp.broadcast_to(jnp.arange(trs.reward.shape[0])[:, None] / trs.reward.shape[0], trs.reward.shape)
        v = value(nets, params, feat, t)
        trunc = trs.physics_reset if cfg.restart_as_truncation else None
        adv, ret = gae(trs.reward, v, trs.done, cfg.gamma, cfg.gae_lambda, trunc)
        return adv, ret, v, t

    def _npg_problem(runner: RunnerState, trs) -> dict:
        """One batch's NPG problem: the flat parameters theta0 (P,) that NPG moves, with_theta (theta ->
        params), the surrogate and its RL term alone (theta -> scalar), mean_kl (theta -> scalar), the
        demo weight, and the batch flattened to (T B, ...) rows (features, returns, values, times, inputs)."""
        params, norm = runner.params, runner.norm
        feat = jax.lax.stop_gradient(features(nets, params, norm, trs.pro, trs.vis))  # (T, B, F)
        priv = standardise_batch(trs.priv)
        adv, ret, v, t = _advantages(params, trs, value_inputs(feat, priv))
        feat_f, act_f, adv_f, ret_f, v_f, t_f, pro_f, vis_f, priv_f = _flat((feat, trs.action, adv, ret, v, t,
                                                                             trs.pro, trs.vis, priv))
        adv_w = (adv_f - adv_f.mean()) / (adv_f.std() + 1e-8)
        # demo term (Eq. 7): weight lambda0 * lambda1^k on the demos' mean log-likelihood, beside the RL
        # term's mean; unlike a per-sample weight in one mean over both sets, it does not shrink as the
        # worlds (RL samples) grow, and unlike lambda0 * max(A) it does not grow with the batch either
        w_demo = cfg.lambda0 * cfg.lambda1 ** runner.iteration.astype(jnp.float32) if use_demos else jnp.zeros(())
        dfeat = features(nets, params, norm, demos.pro, demos.vis) if use_demos else None
        # NPG's parameters: the policy head and its log-std; the projections too with dapg_train_projection
        # (the paper freezes them after BC)
        moved = ("pi", "log_std") + (("proj",) if cfg.dapg_train_projection else ())
        theta0, unravel = ravel_pytree({k: params[k] for k in moved})

        def with_theta(theta):
            return {**params, **unravel(theta)}

        def dist(theta, pro, vis, frozen):
            """The policy at theta on raw inputs, or on their frozen projection ``frozen``."""
            p = with_theta(theta)
            return policy_dist(nets, p, features(nets, p, norm, pro, vis) if cfg.dapg_train_projection else frozen)

        def rl_samples(theta):
            mean, log_std = dist(theta, pro_f, vis_f, feat_f)
            return log_prob(mean, log_std, act_f) * adv_w  # (T B,)

        def rl_term(theta):
            return jnp.mean(rl_samples(theta))

        def surrogate(theta):
            rl = rl_samples(theta)
            if not use_demos:
                return jnp.mean(rl)
            mean_d, log_std_d = dist(theta, demos.pro, demos.vis, dfeat)
            lp_d = log_prob(mean_d, log_std_d, demos.action)
            if cfg.demo_term == "pooled":  # one mean over both sets, per-demo-sample weight w * max(A)
                return jnp.mean(jnp.concatenate([rl, lp_d * w_demo * adv_w.max()]))
            return jnp.mean(rl) + w_demo * jnp.mean(lp_d)

        mean0, log_std0 = policy_dist(nets, params, feat_f)
        mean0, log_std0 = jax.lax.stop_gradient(mean0), jax.lax.stop_gradient(log_std0)

        def mean_kl(theta):
            mean, log_std = dist(theta, pro_f, vis_f, feat_f)
            return jnp.mean(gaussian_kl(mean0, log_std0, mean, log_std))

        return dict(theta0=theta0, with_theta=with_theta, surrogate=surrogate, rl_term=rl_term, mean_kl=mean_kl,
                    w_demo=w_demo, feat_f=feat_f, priv_f=priv_f, t_f=t_f, ret_f=ret_f, v_f=v_f, pro_f=pro_f,
                    vis_f=vis_f)

    def _npg_direction(pb: dict, g: jax.Array) -> tuple[jax.Array, dict]:
        """NPG's step for the gradient g (P,) of the problem pb (_npg_problem) at the KL step npg_delta."""
        return npg_step(g, fisher_vector_product(pb["mean_kl"], pb["theta0"], cfg.cg_damping), npg_delta,
                        cfg.cg_iters)

    def gradients(runner: RunnerState, trs) -> dict:
        """DAPG's direction on one batch of trajectories (trs, as ``collect`` gives them), without updating:
        g, the surrogate's gradient (P,) over NPG's parameters (ravelled policy head and log-std), g_rl its
        RL term's alone, step and step_rl the NPG steps of both (step_size, step_size_rl: their KL scalings),
        the demo weight and the value's explained variance on the batch; for diagnostics of the gradient's
        noise (benchmarks/gradient_noise.py)."""
        if cfg.algo != "dapg":
            raise ValueError("gradients: DAPG's direction; this config's algo is " + repr(cfg.algo))
        pb = _npg_problem(runner, trs)
        g, g_rl = jax.grad(pb["surrogate"])(pb["theta0"]), jax.grad(pb["rl_term"])(pb["theta0"])
        step, info = _npg_direction(pb, g)
        step_rl, info_rl = _npg_direction(pb, g_rl)
        return dict(g=g, g_rl=g_rl, step=step, step_rl=step_rl, step_size_rl=info_rl["step_size"],
                    w_demo=pb["w_demo"], explained_variance=explained_variance(pb["v_f"], pb["ret_f"]), **info)

    def _dapg(runner: RunnerState, trs, k_vf):
        params, norm = runner.params, runner.norm
        pb = _npg_problem(runner, trs)
        theta0, with_theta, surrogate, mean_kl = pb["theta0"], pb["with_theta"], pb["surrogate"], pb["mean_kl"]
        feat_f, priv_f, t_f, ret_f, v_f, pro_f, vis_f = (pb[k] for k in ("feat_f", "priv_f", "t_f", "ret_f", "v_f",
                                                                          "pro_f", "vis_f"))
        g = jax.grad(surrogate)(theta0)
        step, info = _npg_direction(pb, g)
        theta1 = theta0 + step
        kl = mean_kl(theta1)
        if cfg.dapg_train_projection:  # the value is fitted on the features the next rollout will see
            feat_f = jax.lax.stop_gradient(features(nets, with_theta(theta1), norm, pro_f, vis_f))
        vin_f = value_inputs(feat_f, priv_f)
        v_new, opt_state, vf_loss = _fit_value(params, runner.opt_state, vin_f, t_f, ret_f, k_vf)
        new = {**with_theta(theta1), "v": v_new}
        ok = _finite(new) & jnp.isfinite(surrogate(theta0)) & jnp.isfinite(kl)
        params = _select(ok, new, params)
        opt_state = _select(ok, opt_state, runner.opt_state)
        v_fit = value(nets, {"v": v_new}, vin_f, t_f)
        metrics = dict(kl=kl, vf_loss=vf_loss, surrogate=surrogate(theta0), nan_skipped=1.0 - ok,
                       demo_weight=pb["w_demo"], explained_variance=explained_variance(v_f, ret_f),
                       explained_variance_after_fit=explained_variance(v_fit, ret_f), **info)
        return params, opt_state, norm, metrics

    def _ppo(runner: RunnerState, trs, key):
        params, norm = runner.params, runner.norm
        rows = trs.pro.shape[0] * trs.pro.shape[1]
        norm = norm.update(trs.pro.reshape(rows, -1), trs.vis.reshape(rows, trs.vis.shape[-1]))
        feat = features(nets, params, norm, trs.pro, trs.vis)
        priv = standardise_batch(trs.priv)
        adv, ret, v, t = _advantages(params, trs, value_inputs(jax.lax.stop_gradient(feat), priv))
        pro, vis, act, old_lp, adv, ret, v, t, priv = _flat((trs.pro, trs.vis, trs.action, trs.log_prob, adv, ret,
                                                             v, t, priv))

        def loss(p, idx):
            pp = jax.tree.map(jax.lax.stop_gradient, p["proj"]) if cfg.freeze_projection else p["proj"]
            f = features(nets, {**p, "proj": pp}, norm, pro[idx], vis[idx])
            mean, log_std = policy_dist(nets, p, f)
            lp = log_prob(mean, log_std, act[idx])
            a = adv[idx]
            a = (a - a.mean()) / (a.std() + 1e-8)
            ratio = jnp.exp(lp - old_lp[idx])
            pg = -jnp.mean(jnp.minimum(ratio * a, jnp.clip(ratio, 1 - cfg.ppo_clip, 1 + cfg.ppo_clip) * a))
            vl = jnp.mean((value(nets, p, value_inputs(f, None if priv is None else priv[idx]), t[idx])
                           - ret[idx]) ** 2)
            ent = jnp.sum(log_std + 0.5 * jnp.log(2 * jnp.pi * jnp.e))
            return pg + cfg.ppo_vf_coef * vl - cfg.ppo_entropy * ent, (pg, vl)

        def epoch(carry, k):
            p, st = carry
            perm = _minibatch_indices(k, pro.shape[0], cfg.ppo_minibatches)

            def mb(carry, idx):
                p, st = carry
                (l, aux), g = jax.value_and_grad(loss, has_aux=True)(p, idx)
                upd, st_new = ppo_opt.update(g, st, p)
                p_new = optax.apply_updates(p, upd)
                ok = jnp.isfinite(l) & _finite(p_new)
                return (_select(ok, p_new, p), _select(ok, st_new, st)), (l, *aux, 1.0 - ok)
            (p, st), out = jax.lax.scan(mb, (p, st), perm)
            return (p, st), out

        (params, opt_state), (l, pg, vl, skipped) = jax.lax.scan(
            epoch, (params, runner.opt_state), jax.random.split(key, cfg.ppo_epochs))
        return params, opt_state, norm, dict(loss=l.mean(), pg_loss=pg.mean(), vf_loss=vl.mean(),
                                             nan_skipped=skipped.sum(), explained_variance=explained_variance(v, ret))

    def update(runner: RunnerState):
        key, k_roll, k_upd = jax.random.split(runner.key, 3)
        trs, _ = collect(env, observer, nets, runner.params, runner.norm, k_roll, n, aux=runner.aux, mesh=mesh,
                         progress="[train] iter {}: rollout step" if progress else None,
                         progress_index=runner.iteration + 1, keep_state=cfg.value_state)
        step = _dapg if cfg.algo == "dapg" else _ppo
        params, opt_state, norm, m = step(runner, trs, k_upd)
        metrics = {**episode_metrics(trs), **m, **std_metrics(runner.params["log_std"], num_arm)}
        return RunnerState(params, opt_state, norm, key, runner.iteration + 1, runner.aux), metrics

    def train(key, aux=None):
        runner = init(key, aux=aux)
        return jax.lax.scan(lambda r, _: update(r), runner, None, length=cfg.num_iters)

    def evaluate(params, norm, key, object_ids, aux=None, starts: Starts | None = None, progress: str | None = None):
        """Deterministic episodes (the mean action) of the given objects at random placements, or of
        the given ``starts``: per world (success, return). progress: label of CPU progress lines."""
        trs, _ = collect(env, observer, nets, params, norm, key, object_ids.shape[0], object_ids,
                         deterministic=True, aux=aux, starts=starts, progress=progress)
        return trs.success[-1], trs.reward.sum(0)

    return TrainFns(init, update, train, evaluate, gradients, nets, log_std0, npg_delta, value_extra)
