"""Policy, value and projection networks (Flax), Gaussian log-probabilities and KL.

Observation (paper Eq. 8): o = [FC128(f_pro), FC128(f_vis)] — one Dense + ReLU
per input; trained by BC, then frozen for RL. f_vis is absent for Proprio.
Policy: 3-layer ReLU MLP on o -> action mean; state-independent log-std
(floored at LOG_STD_MIN). Value: 3-layer ReLU MLP on [o, t / horizon] -> scalar.
Inputs are standardised first by a fixed ``Normalizer`` (statistics of the
demonstrations, or running statistics for PPO).
"""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

LOG_STD_MIN = -5.0  # std >= 0.0067: position-actuated arms need stds of ~0.01-0.05 (design-choices)
# least per-dimension std of the fitted normaliser (rad, m, feature units): an input the demos hardly
# vary (a wrist joint they hold still, the quaternion of an upright object) would otherwise be scaled by
# up to 1000x, and the states RL reaches push it into the clip of the frozen projection
NORM_STD_FLOOR = 0.05


@struct.dataclass
class Normalizer:
    """Per-dimension mean/std of f_pro (P,) and f_vis (V,); count for running updates."""

    pro_mean: jax.Array
    pro_std: jax.Array
    vis_mean: jax.Array
    vis_std: jax.Array
    count: jax.Array

    @classmethod
    def identity(cls, pro_dim: int, vis_dim: int) -> "Normalizer":
        return cls(jnp.zeros(pro_dim), jnp.ones(pro_dim), jnp.zeros(vis_dim), jnp.ones(vis_dim), jnp.zeros(()))

    @classmethod
    def fit(cls, pro: jax.Array, vis: jax.Array) -> "Normalizer":
        """From samples pro (N, P), vis (N, V)."""
        std = lambda x: jnp.maximum(x.std(0), NORM_STD_FLOOR)
        return cls(pro.mean(0), std(pro), vis.mean(0), std(vis), jnp.asarray(pro.shape[0], jnp.float32))

    def update(self, pro: jax.Array, vis: jax.Array) -> "Normalizer":
        """Running update with a batch (N, P), (N, V) (parallel Welford on mean and variance)."""
        n = pro.shape[0]
        total = self.count + n

        def merge(mean, std, x):
            bm, bv = x.mean(0), x.var(0)
            delta = bm - mean
            m = mean + delta * n / total
            var = (std ** 2 * self.count + bv * n + delta ** 2 * self.count * n / total) / total
            return m, jnp.maximum(jnp.sqrt(var), 1e-3)

        pm, ps = merge(self.pro_mean, self.pro_std, pro)
        vm, vs = merge(self.vis_mean, self.vis_std, vis)
        return Normalizer(pm, ps, vm, vs, total)

    def __call__(self, pro: jax.Array, vis: jax.Array) -> tuple[jax.Array, jax.Array]:
        clip = lambda x: jnp.clip(x, -10.0, 10.0)
        return clip((pro - self.pro_mean) / self.pro_std), clip((vis - self.vis_mean) / self.vis_std)


class Projector(nn.Module):
    """[FC(f_pro), FC(f_vis)] with ReLU; (..., P), (..., V) -> (..., width * (1 or 2))."""

    width: int = 128

    @nn.compact
    def __call__(self, pro: jax.Array, vis: jax.Array) -> jax.Array:
        parts = [nn.relu(nn.Dense(self.width, name="pro")(pro))]
        if vis.shape[-1] > 0:
            parts.append(nn.relu(nn.Dense(self.width, name="vis")(vis)))
        return jnp.concatenate(parts, -1)


class MLP(nn.Module):
    """ReLU MLP: len(hidden) hidden layers + a linear output layer."""

    hidden: Sequence[int]
    out: int
    out_scale: float = 1.0

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for i, h in enumerate(self.hidden):
            x = nn.relu(nn.Dense(h, name=f"hidden_{i}")(x))
        init = nn.initializers.variance_scaling(self.out_scale, "fan_in", "truncated_normal")
        return nn.Dense(self.out, kernel_init=init, name="out")(x)


@struct.dataclass
class Networks:
    """Static network definitions (no parameters)."""

    projector: Projector = struct.field(pytree_node=False)
    policy: MLP = struct.field(pytree_node=False)
    value: MLP = struct.field(pytree_node=False)


def make_networks(action_size: int, hidden: Sequence[int] = (256, 256), width: int = 128) -> Networks:
    return Networks(Projector(width), MLP(tuple(hidden), action_size, 0.01), MLP(tuple(hidden), 1))


def init_params(nets: Networks, key: jax.Array, pro_dim: int, vis_dim: int, action_size: int,
                log_std: jax.Array | None = None, value_extra: int = 0) -> dict:
    """{'proj', 'pi', 'log_std', 'v'} parameters; log_std (action_size,) defaults to 0 (std 1);
    value_extra: inputs the value reads after the projected features (the true state's, ``value_state``)."""
    k1, k2, k3 = jax.random.split(key, 3)
    proj = nets.projector.init(k1, jnp.zeros((1, pro_dim)), jnp.zeros((1, vis_dim)))
    feat = nets.projector.apply(proj, jnp.zeros((1, pro_dim)), jnp.zeros((1, vis_dim)))
    log_std = jnp.zeros(action_size) if log_std is None else jnp.asarray(log_std, jnp.float32)
    return dict(proj=proj, pi=nets.policy.init(k2, feat), log_std=log_std,
                v=nets.value.init(k3, _value_input(jnp.zeros((1, feat.shape[-1] + value_extra)), jnp.zeros(1))))


def features(nets: Networks, params: dict, norm: Normalizer, pro: jax.Array, vis: jax.Array) -> jax.Array:
    p, v = norm(pro, vis)
    return nets.projector.apply(params["proj"], p, v)


def policy_dist(nets: Networks, params: dict, feat: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(mean (..., A), log_std (A,)) of the Gaussian policy on projected features."""
    return nets.policy.apply(params["pi"], feat), jnp.maximum(params["log_std"], LOG_STD_MIN)


def action_dist(nets: Networks, params: dict, norm: Normalizer, pro: jax.Array,
                vis: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(mean (..., A), log_std (A,)) of the policy straight from raw inputs pro (..., P), vis (..., V)."""
    return policy_dist(nets, params, features(nets, params, norm, pro, vis))


def _value_input(feat: jax.Array, time: jax.Array) -> jax.Array:
    return jnp.concatenate([feat, jnp.broadcast_to(time, feat.shape[:-1])[..., None]], -1)


def value(nets: Networks, params: dict, feat: jax.Array, time: jax.Array) -> jax.Array:
    """(...,) value of projected features feat (..., F) (and any ``value_extra`` inputs after them) at episode time ``time`` (...,) = step / horizon
    in [0, 1] (mjrl's baseline also reads the time: the return left depends on the steps left)."""
    return nets.value.apply(params["v"], _value_input(feat, time))[..., 0]


def log_prob(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """(...,) log N(action; mean, exp(log_std)^2), summed over action dims."""
    z = (action - mean) * jnp.exp(-log_std)
    return -0.5 * jnp.sum(z * z, -1) - jnp.sum(log_std) - 0.5 * action.shape[-1] * jnp.log(2 * jnp.pi)


def gaussian_kl(mean0, log_std0, mean1, log_std1) -> jax.Array:
    """(...,) KL(N0 || N1) of diagonal Gaussians, summed over action dims."""
    var0, var1 = jnp.exp(2 * log_std0), jnp.exp(2 * log_std1)
    return jnp.sum(log_std1 - log_std0 + (var0 + (mean0 - mean1) ** 2) / (2 * var1) - 0.5, -1)
