"""How well demos and their clones grasp: open-loop replay and behaviour cloning, both under action noise.

  python benchmarks/clone.py --demos benchmarks/results/learning/demos.npz --out benchmarks/results/learning/clone_cpu.json
  python benchmarks/clone.py --demos D.npz --bc 1e-5:200,1e-3:300 --noise 0:0,0.01:0.05,0.03:0.1 --feature state
  python benchmarks/clone.py --demos D.npz --feature interrep --encoder random --image_size 64 --no-replay \
      --bc 1e-3:300,1e-3:300:wd=0.1,1e-3:300:noise=0.5
  python benchmarks/clone.py --demos D.npz --feature interrep ... --starts random:32 --seeds 0,1,2
  python benchmarks/clone.py --demos G.npz --objects ../shared/objects/grab --bc "" --noise 0:0   # replay only

For every noise level (std of Gaussian noise on the arm and hand actions, in [-1, 1] action units):
* replay: the demos' recorded actions, open loop, from each demo's own start (object, placement, yaw);
* clone: for every BC setting (lr:epochs[:wd=W][:noise=S], batch 64: Adam's rate, epochs, AdamW's weight
  decay, Gaussian noise on f_vis in normaliser stds), a policy cloned on the demos with the given feature
  (visual ones rendered and encoded as the rollouts do), then run closed loop from the same starts, its mean
  action plus the noise; or, with --starts random:N, from N random placements of the demos' objects (the
  same N for every demo file: clones of different demo sets compare there). --seeds: one clone per seed
  (initialisation and minibatch order), in one process; each setting's success is also their mean.
Success is the env's criterion. The object set is the demos' objects, the env's arm action mapping
the demos' (meta "action_mapping", absolute where not recorded). One CPU core or one GPU.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

import _common
import jax
import jax.numpy as jnp
import numpy as np

from interrep_mjx.assets import load_objects
from interrep_mjx.demos.bc import behaviour_clone
from interrep_mjx.demos.dataset import load_demos, remap_objects
from interrep_mjx.envs import make_env
from interrep_mjx.features import uses_vision
from interrep_mjx.pipeline import build_observer, demo_inputs, demo_starts, make_replay, random_starts
from interrep_mjx.rl import Normalizer, make_networks
from interrep_mjx.rl.networks import action_dist, init_params
from interrep_mjx.rl.rollout import collect
from interrep_mjx.vision import make_encoder


def _pairs(text: str) -> list[tuple[float, float]]:
    return [tuple(float(v) for v in item.split(":")) for item in text.split(",") if item]


def _bc_settings(text: str) -> list[tuple[str, dict]]:
    """'1e-3:300,1e-3:300:wd=0.1:noise=0.5' -> [(item, {lr, epochs, weight_decay, vis_noise}), ...]."""
    names = {"wd": "weight_decay", "noise": "vis_noise"}
    out = []
    for item in filter(None, text.split(",")):
        lr, epochs, *extra = item.split(":")
        row = dict(lr=float(lr), epochs=int(epochs), weight_decay=0.0, vis_noise=0.0)
        for kv in extra:
            k, _, v = kv.partition("=")
            if k not in names:
                raise SystemExit(f"--bc: unknown setting {k!r} in {item!r} (have {', '.join(names)})")
            row[names[k]] = float(v)
        out.append((item, row))
    return out


def clone_rollout(env, observer, nets, norm, starts, aux=None):
    """(params, std (A,), key) -> success rate of a policy's episodes from ``starts``: its mean action
    plus noise of that std (the mean alone where std is 0). Two compiled programs serve every policy."""
    @functools.partial(jax.jit, static_argnames="noisy")
    def run(params, std, key, noisy):
        p = {**params, "log_std": jnp.log(jnp.maximum(std, 1e-6))}
        trs, _ = collect(env, observer, nets, p, norm, key, starts.object_id.shape[0], deterministic=not noisy,
                         starts=starts, aux=aux)
        return trs.success[-1].mean()
    return lambda params, std, key: run(params, std, key, noisy=bool(std.max() > 0))


def _draws(env, repeats: int, fn, arm: float, hand: float) -> np.ndarray:
    """fn(std, key) -> success (per episode or its mean), averaged over ``repeats`` noise draws (one if no noise)."""
    reps = 1 if arm == hand == 0 else repeats
    return np.mean([np.asarray(fn(env.per_part(arm, hand), jax.random.PRNGKey(k))) for k in range(reps)], 0)


def _replays(env, demos, starts, noises, draws) -> dict:
    """The demos' actions open loop from their own starts, per noise level: overall and per-object success."""
    replay_run = make_replay(env)
    replay = lambda std, key: replay_run(key, starts, demos.action, std)[0]
    out = dict(replay={}, replay_per_object={})
    for arm, hand in noises:
        per_demo = draws(replay, arm, hand)
        out["replay"][f"{arm}:{hand}"] = rate = float(per_demo.mean())
        out["replay_per_object"][f"{arm}:{hand}"] = {
            name: float(per_demo[demos.object_id == i].mean())
            for i, name in enumerate(env.bank.names) if (demos.object_id == i).any()}
        print(f"replay, noise {arm}/{hand}: success {100 * rate:.1f} %", flush=True)
    return out


def _clones(env, demos, eval_starts, settings, seeds, noises, draws, args) -> dict:
    """One BC clone per setting and seed on the demos: its fit (loss, RMS action error per part) and its
    success from ``eval_starts`` per noise level, and the mean over seeds."""
    out = dict(clone={})
    encoder = None
    if uses_vision(args.feature):
        encoder = make_encoder("vit_s16", None if args.encoder == "random" else args.encoder,
                               image_size=args.image_size)
        out.update(encoder=encoder.source, image_size=args.image_size)
    aux = None if encoder is None else encoder.variables
    observer, _ = build_observer(env, args.feature, encoder)
    samples = demo_inputs(env, observer, demos, aux, jax.random.PRNGKey(7),
                          progress=lambda line: print(line, flush=True))
    nets = make_networks(env.action_size)
    norm = Normalizer.fit(samples.pro, samples.vis)
    run = clone_rollout(env, observer, nets, norm, eval_starts, aux)
    for text, setting in settings:
        clone = jax.jit(lambda p, k: behaviour_clone(
            nets, p, norm, samples, k, setting["epochs"], 64, setting["lr"],
            weight_decay=setting["weight_decay"], vis_noise=setting["vis_noise"]))
        per_seed = {}
        for seed in seeds:
            t0 = time.time()
            p0 = init_params(nets, jax.random.PRNGKey(2 * seed), observer.pro_dim, observer.vis_dim,
                             env.action_size)
            params, losses = clone(p0, jax.random.PRNGKey(2 * seed + 1))
            mean, _ = action_dist(nets, params, norm, samples.pro, samples.vis)
            err = np.asarray(mean - samples.action)
            row = dict(loss_first=float(losses[0]), loss_last=float(losses[-1]),
                       rms_arm=float(np.sqrt((err[:, :env.num_arm] ** 2).mean())),
                       rms_hand=float(np.sqrt((err[:, env.num_arm:] ** 2).mean())), bc_s=time.time() - t0,
                       success={})
            for arm, hand in noises:
                row["success"][f"{arm}:{hand}"] = rate = float(draws(functools.partial(run, params), arm, hand))
                print(f"clone {text} seed {seed} (rms arm {row['rms_arm']:.4f}, hand {row['rms_hand']:.4f}), "
                      f"noise {arm}/{hand}: success {100 * rate:.1f} %", flush=True)
            per_seed[str(seed)] = row
        out["clone"][text] = dict(setting, per_seed=per_seed, success={
            k: float(np.mean([r["success"][k] for r in per_seed.values()]))
            for k in per_seed[str(seeds[0])]["success"]})
    return out


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--demos", required=True)
    p.add_argument("--object-names", dest="object_names", default=None,
                   help="comma list: only the demos of these objects (default: all)")
    p.add_argument("--objects", default=None, help="the demos' object folder (default: the embedded set)")
    p.add_argument("--feature", default="state", help="the clone's inputs (any train.py --feature)")
    p.add_argument("--encoder", default="random", help="visual features: 'random' or a weights file (train.py's)")
    p.add_argument("--image_size", type=int, default=224, help="visual features: rendered image side, px")
    p.add_argument("--bc", default="1e-5:200,1e-3:300",
                   help="BC settings lr:epochs[:wd=W][:noise=S], comma list ('' for none)")
    p.add_argument("--noise", default="0:0,0.01:0.05,0.03:0.1", help="noise levels arm:hand, comma list")
    p.add_argument("--seeds", "--seed", default="0", help="comma list: one clone per seed (initialisation, "
                   "minibatch order)")
    p.add_argument("--starts", default="demos", help="the clones' episodes: 'demos' (their starts) or 'random:N'")
    p.add_argument("--repeats", type=int, default=3, help="noise draws per noisy level")
    p.add_argument("--no-replay", action="store_true")
    p.add_argument("--out", default=None, help="JSON output (default: benchmarks/results/clone_<device>.json)")
    args = p.parse_args(argv)
    seeds = [int(v) for v in args.seeds.split(",")]
    kind, _, count = args.starts.partition(":")
    if kind not in ("demos", "random") or (kind == "random") != count.isdigit():
        p.error(f"--starts: 'demos' or 'random:N', got {args.starts!r}")
    raw = load_demos(args.demos)
    if args.object_names:  # only the demos of these objects
        keep = set(args.object_names.split(","))
        raw = raw.subset(np.flatnonzero([raw.object_names[i] in keep for i in raw.object_id]))
    names = sorted({raw.object_names[i] for i in raw.object_id})
    env = make_env("adroit_grasp" if raw.meta.get("hand", "adroit") == "adroit" else "allegro_grasp",
                   load_objects(args.objects, names), raw.meta.get("action_mapping"))  # the demos' arm mapping
    demos = remap_objects(raw, list(env.bank.names))
    demos = demos.subset(np.arange(len(demos)))
    demos.qpos, demos.f_pro, demos.action = (x[:, :env.horizon] for x in (demos.qpos, demos.f_pro, demos.action))
    starts, n = demo_starts(env, demos), len(demos)
    noises = _pairs(args.noise)
    out = dict(device=_common.device_info(), demos=args.demos, demo_meta=demos.meta, num_demos=n, objects=names,
               feature=args.feature, seeds=seeds, starts=args.starts, replay={}, clone={})

    draws = functools.partial(_draws, env, args.repeats)
    if not args.no_replay:
        out.update(_replays(env, demos, starts, noises, draws))
    settings = _bc_settings(args.bc)
    if settings:  # --bc '': the replays only
        eval_starts = starts if kind == "demos" else random_starts(env, jax.random.PRNGKey(99), int(count))
        out.update(_clones(env, demos, eval_starts, settings, seeds, noises, draws, args))
    path = Path(args.out) if args.out else _common.RESULTS / f"clone_{_common.tag(out['device'])}.json"
    _common.write_json(path.name, out, path.parent)
    return out


if __name__ == "__main__":
    main()
