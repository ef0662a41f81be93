"""Behaviour cloning (paper Eq. 6): fit the policy mean and the FC128 projections to demos.

Paper settings: Adam, lr 1e-5, 200 epochs, minibatch 64. The loss is the mean squared
L2 error between the policy mean and the demo action. The projections are frozen
afterwards (make_train never updates params['proj'] under DAPG).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from interrep_mjx.progress import scan as scan_reported
from interrep_mjx.rl.networks import Networks, Normalizer, action_dist
from interrep_mjx.rl.train import Demos


def bc_loss(nets: Networks, params: dict, norm: Normalizer, pro, vis, action) -> jax.Array:
    mean, _ = action_dist(nets, params, norm, pro, vis)
    return jnp.mean(jnp.sum((mean - action) ** 2, -1))


def behaviour_clone(nets: Networks, params: dict, norm: Normalizer, demos: Demos, key: jax.Array,
                    epochs: int = 200, batch: int = 64, lr: float = 1e-5, progress: str | None = None,
                    weight_decay: float = 0.0, vis_noise: float = 0.0) -> tuple[dict, jax.Array]:
    """Returns (params with trained 'proj' and 'pi', per-epoch mean loss (epochs,)). Jittable.
    progress: label of progress lines with the loss, on the CPU (``progress.scan``).
    Regularisers, both off by default: weight_decay (AdamW's decoupled decay, per step, times lr);
    vis_noise: Gaussian noise on f_vis of every minibatch, std in units of the normaliser's std (the
    clone then cannot key its actions on feature differences smaller than that)."""
    n = demos.pro.shape[0]
    steps = max(n // batch, 1)
    opt = optax.adamw(lr, weight_decay=weight_decay) if weight_decay else optax.adam(lr)
    trainable = {"proj": params["proj"], "pi": params["pi"]}

    def loss(tr, idx, k):
        vis = demos.vis[idx]
        if vis_noise:
            vis = vis + vis_noise * norm.vis_std * jax.random.normal(k, vis.shape, vis.dtype)
        return bc_loss(nets, {**params, **tr}, norm, demos.pro[idx], vis, demos.action[idx])

    def epoch(carry, k):
        tr, st = carry
        perm = jax.random.permutation(k, n)[: steps * batch].reshape(steps, -1)

        def mb(carry, x):
            tr, st = carry
            l, g = jax.value_and_grad(loss)(tr, *x)
            upd, st = opt.update(g, st, tr)
            return (optax.apply_updates(tr, upd), st), l
        (tr, st), ls = jax.lax.scan(mb, (tr, st), (perm, jax.random.split(jax.random.fold_in(k, 1), steps)))
        return (tr, st), ls.mean()

    (trainable, _), losses = scan_reported(epoch, (trainable, opt.init(trainable)), jax.random.split(key, epochs),
                                           progress, lambda _, loss: loss, value_name="loss")
    return {**params, **trainable}, losses
