"""Building a training run from its JSON config: objects, env, encoder, observer, demos, BC.

Shared by train.py, eval.py and the research API (``load_run``).
"""

from __future__ import annotations

from pathlib import Path

from interrep_mjx.platform import gpu_expected


# train.py's --task -> registered env name ({hand} is filled in)
TASK_ENVS = {"grasp": "{hand}_grasp", "drawer_open": "drawer_open", "point_reach": "point_reach"}
TASKS_WITHOUT_DEMOS = ("drawer_open", "point_reach")  # trained from scratch (paper Eq. 10)
RENDER_EVERY = 5  # env steps between two rendered images (paper); a run's horizon is a multiple of it


# the env settings that make a run's physics (recorded in its config: a resume keeps them)
PHYSICS_KEYS = ("timestep", "frame_skip", "integrator", "solver", "iterations", "ls_iterations")
# the physics of runs from before it was recorded
LEGACY_PHYSICS = dict(timestep=0.002, frame_skip=5, integrator="euler", solver="newton", iterations=4,
                      ls_iterations=8)


def physics_of(env_cfg) -> dict:
    """The PHYSICS_KEYS entries of a hand env's config."""
    return {k: env_cfg[k] for k in PHYSICS_KEYS}


def action_mapping_of(env_cfg) -> dict:
    """How a hand env maps arm actions to targets (recorded in demos: their actions mean it)."""
    if env_cfg.get("arm_action", "absolute") == "absolute":
        return dict(arm_action="absolute")
    return dict(arm_action=env_cfg.arm_action, arm_delta_scale=float(env_cfg.arm_delta_scale))


def physics_defaults(task: str, hand: str) -> dict:
    """The task env's default physics settings (PHYSICS_KEYS; {} for envs without an MJX solver)."""
    from interrep_mjx.envs import default_config as default_env_config
    if task == "point_reach":
        return {}
    return physics_of(default_env_config(TASK_ENVS[task].format(hand=hand)))


def hand_scene_digest(hand: str) -> str:
    """``envs.scene.scene_digest`` of a hand's scene (recorded in the demos made in it)."""
    from interrep_mjx.envs.hands import hand_spec
    from interrep_mjx.envs.scene import scene_digest, scene_path
    return scene_digest(scene_path(hand_spec(hand)["scene"]))


def uses_objects(task: str, hand: str) -> bool:
    """Whether the task's env takes an object set (--objects, --object-names)."""
    from interrep_mjx.envs import uses_object_set
    return uses_object_set(TASK_ENVS[task].format(hand=hand))


def check_demo_physics(demo_meta: dict, env_cfg, path) -> None:
    """SystemExit where a demo file was made for another hand, under other physics than the run steps
    (files that did not record it were made under LEGACY_PHYSICS), with another arm action mapping
    (``action_mapping_of``; absolute where not recorded), or in another version of the hand's
    scene (files that did not record it predate the damped arm): their actions would not replay the same."""
    regenerate = "regenerate them (python -m interrep_mjx.demos.generate) or leave out --demos"
    if demo_meta.get("hand", env_cfg.hand) != env_cfg.hand:
        raise SystemExit(f"demos {path} are of the {demo_meta['hand']} hand, this run's is {env_cfg.hand}: "
                         f"{regenerate}")
    made, now = demo_meta.get("physics", LEGACY_PHYSICS), physics_of(env_cfg)
    if made != now:
        raise SystemExit(f"demos {path} were made under physics {made}, this run steps {now}: {regenerate}")
    from interrep_mjx.demos.dataset import UNRECORDED
    made, now = demo_meta.get("action_mapping", UNRECORDED["action_mapping"]), action_mapping_of(env_cfg)
    if made != now:
        raise SystemExit(f"demos {path} have actions of the mapping {made}, this run's env uses {now}: {regenerate}")
    scene = hand_scene_digest(env_cfg.hand)
    if demo_meta.get("scene") != scene:
        raise SystemExit(f"demos {path} were made in scene {demo_meta.get('scene', 'of before 2026-12-16')}, "
                         f"this run's {env_cfg.hand} scene is {scene}: {regenerate}")


def check_demos(demos, path, env):
    """A DemoSet read from ``path``, checked against the run's env and re-indexed to its object set:
    hand, physics and scene (``check_demo_physics``), array shapes, and at least one demo of an object
    of the set (demos of other objects are dropped). SystemExit naming the file and the cause."""
    from interrep_mjx.demos.dataset import remap_objects
    check_demo_physics(demos.meta, env.config, path)
    want = dict(qpos=env.mj_model.nq, f_pro=env.pro_size, action=env.action_size)
    for key, size in want.items():
        if getattr(demos, key).shape[-1] != size:
            raise SystemExit(f"demos {path}: {key} has {getattr(demos, key).shape[-1]} entries per step, "
                             f"this run's env {size}")
    used = sorted({demos.object_names[i] for i in demos.object_id})
    if not set(used) & set(env.bank.names):
        raise SystemExit(f"demos {path} are of objects {used}, none of them in this run's set "
                         f"{list(env.bank.names)}: pass the objects they were made for, or other demos")
    return remap_objects(demos, list(env.bank.names))


def physics_for_resume(saved: dict, physics: dict, overridden: bool) -> dict:
    """A resumed run's physics: its own (LEGACY_PHYSICS if it did not record it), even where the env
    defaults changed since. Solver flags given for the resume (overridden) must match it instead."""
    if overridden or not physics:
        return physics
    return saved.get("physics", LEGACY_PHYSICS)


OVERRIDE_TARGETS = ("env", "train")  # train.py --set env.KEY=VALUE / train.KEY=VALUE


def parse_override(item: str) -> tuple[str, str, object]:
    """'env.reward_config.scales.dist=0.2' -> ('env', 'reward_config.scales.dist', 0.2). VALUE is JSON
    or a Python literal (true, False, 0.5, [1, 2]), else a string. ValueError on a malformed item."""
    import ast
    import json
    key, sep, raw = item.partition("=")
    target, dot, path = key.strip().partition(".")
    if not sep or not dot or not path or target not in OVERRIDE_TARGETS:
        raise ValueError(f"--set {item!r}: expected env.KEY=VALUE or train.KEY=VALUE")
    for parse in (json.loads, ast.literal_eval):
        try:
            return target, path, parse(raw)
        except (ValueError, SyntaxError):
            pass
    return target, path, raw


def apply_overrides(cfg, overrides: dict, target: str):
    """Sets the dotted keys of overrides ({path: value}) on ConfigDict cfg (the ``target`` config);
    SystemExit for a key it does not have or a value of another type."""
    for path, value in overrides.items():
        *parents, leaf = path.split(".")
        node = cfg
        for name in parents:
            node = node.get(name) if hasattr(node, "get") else None
        if node is None or not hasattr(node, "get") or leaf not in node:
            raise SystemExit(f"--set {target}.{path}: the {target} config has no such key")
        try:
            node[leaf] = value
        except TypeError as e:
            raise SystemExit(f"--set {target}.{path}={value!r}: {e}") from None
    return cfg


def env_config(config: dict):
    """The ConfigDict of a hand-task run's env: the env's defaults with the run's hand, horizon,
    physics (``LEGACY_PHYSICS`` for runs that did not record it) and ``--set env.*`` overrides."""
    from interrep_mjx.envs import default_config as default_env_config
    cfg = default_env_config(TASK_ENVS[config["task"]].format(hand=config["hand"]))
    cfg.hand = config["hand"]
    if config["horizon"]:
        cfg.horizon = config["horizon"]
    cfg.update(config.get("physics", LEGACY_PHYSICS))
    apply_overrides(cfg, config.get("overrides", {}).get("env", {}), "env")
    return cfg


def train_config(config: dict):
    """The trainer's ConfigDict of a run: defaults, the run's algorithm, size, demo use, initial std
    and ``--set train.*`` overrides."""
    from interrep_mjx.rl import default_config
    cfg = default_config()
    cfg.update(algo=config["algo"], num_envs=config["num_envs"], num_iters=config["iters"],
               use_demos=not config["no_demos"])
    if config.get("init_std"):
        cfg.update(init_std_arm=config["init_std"][0], init_std_hand=config["init_std"][1])
    return apply_overrides(cfg, config.get("overrides", {}).get("train", {}), "train")


def check_config(config: dict) -> None:
    """SystemExit for a run config that would fail once built: --set entries the configs do not have,
    a horizon that is not a positive multiple of RENDER_EVERY. Builds nothing."""
    train_config(config)
    if config["task"] == "point_reach":
        if config.get("overrides", {}).get("env"):
            raise SystemExit("--set env.*: the point_reach task has no env config")
        horizon = config["horizon"]
    else:
        horizon = env_config(config).horizon
    if horizon is not None and (horizon < 1 or horizon % RENDER_EVERY):
        raise SystemExit(f"horizon {horizon} must be a positive multiple of {RENDER_EVERY}, the env steps between "
                         "two rendered images (--horizon, --set env.horizon)")


def run_encoder(config: dict, log=lambda m: None):
    """The frozen encoder (``vision.Encoder``) of a run config (encoder, encoder_kind, image_size), in the
    precision of its encoder_dtype where given ("float32" or "bfloat16", e.g. an evaluation's override),
    else the backend's (bf16 on a GPU, fp32 on the CPU), said in one log line; None for a feature
    without vision."""
    import jax.numpy as jnp

    from interrep_mjx.features import uses_vision
    from interrep_mjx.vision import make_encoder

    if not uses_vision(config["feature"]):
        return None
    gpu = gpu_expected()
    weights = None if config["encoder"] == "random" else config["encoder"]
    dtype = jnp.dtype(config.get("encoder_dtype") or ("bfloat16" if gpu else "float32"))
    encoder = make_encoder(config["encoder_kind"], weights, dtype=dtype,
                           attention="cudnn" if gpu and config["encoder_kind"] == "vit_s16" else None,
                           image_size=config["image_size"])
    log(f"encoder: {encoder.kind} ({encoder.source}), {jnp.dtype(dtype).name}")
    return encoder


def build(config: dict, run_dir: Path, log=print, mesh=None, progress: bool = False, fresh: bool = False,
          record_encoder: bool = False):
    """Env, observer, train functions, demos, encoder from a run config (mesh: device mesh for
    data parallelism over worlds, or None). The cheap checks come first: the object meshes, a demo
    file's hand and physics, then the encoder's weights (against the run's encoder.json unless fresh, a new
    run; record_encoder: write the file, ``checkpoint.check_encoder``), before the objects are decomposed
    (minutes on a cold cache). progress: progress lines of the demo search, the demo features and, on the
    CPU, of every rollout (``make_train``)."""
    import jax

    from interrep_mjx.assets import process_objects, select_objects
    from interrep_mjx.demos.dataset import load_demos, save_demos
    from interrep_mjx.demos.generate import generate_demos
    from interrep_mjx.envs import make_env
    from interrep_mjx.pipeline import build_observer, demo_inputs
    from interrep_mjx.rl import Observer, make_train
    from interrep_mjx.rl.checkpoint import check_encoder

    train_cfg = train_config(config)
    if config["task"] == "point_reach":
        env = make_env("point_reach", config=({"horizon": config["horizon"]} if config["horizon"] else None))
        observer = Observer(6, 0, RENDER_EVERY)
        train_cfg.update(hidden=(64, 64), use_demos=False)
        fns = make_train(train_cfg, env, observer, mesh=mesh, progress=progress)
        return env, observer, fns, None, None, None, train_cfg
    env_name = TASK_ENVS[config["task"]].format(hand=config["hand"])
    env_cfg = env_config(config)
    selected = None
    if uses_objects(config["task"], config["hand"]):
        names = config.get("object_names")
        log("objects: " + (config["objects"] or "embedded procedural set") + (f" ({len(names)} named)" if names else ""))
        # the hand's protocol trains on a few objects (Allegro: 4), evaluation on the others
        protocol = config.get("protocol_objects") and not names and env_cfg.train_objects
        closest_to = dict(env_cfg.train_objects) if protocol else None
        selected = select_objects(config["objects"], names, closest_to=closest_to)
        if protocol:
            log(f"objects for the {config['hand']} protocol: {', '.join(name for name, _, _ in selected)}")
    use_demos = train_cfg.algo == "dapg" and train_cfg.use_demos
    path = Path(config["demos"]) if config["demos"] else run_dir / "demos.npz"
    demoset = load_demos(path) if use_demos and path.is_file() else None
    if demoset is not None:
        check_demo_physics(demoset.meta, env_cfg, path)
    encoder = run_encoder(config, log)
    if encoder is not None:
        check_encoder(run_dir, encoder.source, encoder.variables, fresh=fresh, write=record_encoder)
    objects = None if selected is None else process_objects(selected)
    env = make_env(env_name, objects, env_cfg)
    log(f"env {env_name}: {env.num_objects} objects, {env.action_size} actions, horizon {env.horizon}")
    observer, _ = build_observer(env, config["feature"], encoder, RENDER_EVERY)
    aux = encoder.variables if encoder is not None else None
    demos = None
    if use_demos:
        if demoset is not None:
            demoset = check_demos(demoset, path, env)
        else:
            log(f"generating demos by scripted grasp search ({config['demo_candidates']} candidates/object)...")
            demoset = generate_demos(env, jax.random.PRNGKey(1234), config["demo_candidates"], keep=4, verbose=progress)
            if jax.process_index() == 0:  # every process generates the same demos; one writes them
                save_demos(path, demoset)
        if len(demoset) == 0:
            raise SystemExit("no successful demonstration; use --no-demos or --algo ppo")
        log(f"demos: {len(demoset)} trajectories from {path}")
        with _busy("demo features", log, progress):
            demos = demo_inputs(env, observer, demoset, aux, jax.random.PRNGKey(7), progress=log if progress else None)
    fns = make_train(train_cfg, env, observer, demos, mesh=mesh, progress=progress)
    return env, observer, fns, demos, aux, encoder, train_cfg


def _busy(label: str, log, on: bool):
    """``progress.busy`` where on, else nothing."""
    import contextlib
    from interrep_mjx.progress import busy
    return busy(label, log) if on else contextlib.nullcontext()


def init_runners(fns, observer, env, demos, aux, seeds, bc_epochs, bc_lr, log=print, progress: bool = False,
                 **regularisers):
    """(runner states of every seed (seeds, ...), BC losses {bc/loss_first, bc/loss_last} or {}): fresh
    policy and value nets, the observation normaliser fitted to the demos (if any), then bc_epochs of
    behaviour cloning (0: none; progress: its progress lines on the CPU; regularisers: weight_decay,
    vis_noise of ``behaviour_clone``)."""
    import jax
    import jax.numpy as jnp
    from interrep_mjx.demos.bc import behaviour_clone
    from interrep_mjx.rl import Normalizer
    from interrep_mjx.rl.networks import init_params

    clone = demos is not None and bc_epochs > 0

    def one(seed):
        key = jax.random.PRNGKey(seed)
        params = init_params(fns.nets, key, observer.pro_dim, observer.vis_dim, env.action_size, fns.log_std0,
                             fns.value_extra)
        norm = Normalizer.identity(observer.pro_dim, observer.vis_dim)
        bc = jnp.zeros(max(bc_epochs, 1))
        if demos is not None:
            norm = Normalizer.fit(demos.pro, demos.vis)
        if clone:
            params, bc = behaviour_clone(fns.nets, params, norm, demos, jax.random.fold_in(key, 1), bc_epochs,
                                         64, bc_lr, "[train] BC epoch" if progress else None, **regularisers)
        return fns.init(jax.random.fold_in(key, 2), params, norm, None), bc

    with _busy("BC" if clone else "policy init", log, progress):
        runners, bc = jax.jit(jax.vmap(one))(jnp.asarray(seeds))
    if not clone:
        return runners, {}
    loss = {"bc/loss_first": float(bc[:, 0].mean()), "bc/loss_last": float(bc[:, -1].mean())}
    log(f"BC: loss {loss['bc/loss_first']:.4f} -> {loss['bc/loss_last']:.5f} over {bc.shape[1]} epochs")
    return runners, loss


BC_CHECK_WORLDS = 32  # random placements of the BC check (a CPU run renders and encodes each of their images)


def bc_check(fns, env, runners, demos, aux, num_envs: int, key, progress: bool = False) -> dict:
    """Closed-loop, deterministic success of every seed's (cloned) policy (iteration 0 of a run):
    from the demos' own starts (at most num_envs of them, evenly spaced over the demo set), and at
    random placements of every object (min(num_envs, BC_CHECK_WORLDS) worlds, objects in turn).
    Returns the mean over seeds of each: bc/success_demo_starts, bc/success_random. progress: the
    rollout's progress lines on the CPU."""
    import jax
    import jax.numpy as jnp
    import numpy as np
    from interrep_mjx.pipeline import random_starts

    count = demos.starts.object_id.shape[0]
    picked = np.unique(np.linspace(0, count - 1, min(count, num_envs)).round().astype(int))
    d = jax.tree.map(lambda a: a[picked], demos.starts)
    with _busy("[train] BC check", print, progress):
        placed = random_starts(env, jax.random.fold_in(key, 1), min(num_envs, BC_CHECK_WORLDS))
        starts = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), d, placed)

        @jax.jit
        def run(r):
            return fns.evaluate(r.params, r.norm, key, starts.object_id, aux, starts=starts,
                                progress="[train] BC check: rollout step" if progress else None)[0]

        success = jax.vmap(run)(runners)                   # (seeds, D + num_envs)
    n = d.object_id.shape[0]
    return {"bc/success_demo_starts": float(success[:, :n].mean()), "bc/success_random": float(success[:, n:].mean())}


def object_overrides(objects: str | None, object_names: str | None) -> dict | None:
    """load_run's overrides that evaluate a run on other objects: a mesh folder (or 'embedded') and an
    optional comma list of its names; None (the run's own objects) without a folder."""
    from interrep_mjx.assets import parse_names
    return dict(objects=objects, object_names=parse_names(object_names), protocol_objects=False) if objects else None


def load_run(run_dir: str | Path, overrides: dict | None = None, log=lambda m: None,
             iteration: int | None = None, demos: str | Path | None = None) -> dict:
    """A trained run, rebuilt and restored: dict(config, env, observer, fns, runners (seeds, ...),
    aux (encoder variables), iteration, demos (the train functions' demo inputs or None), train_config
    (their ConfigDict)). overrides: config entries to change (e.g. objects);
    iteration: that checkpoint (0: the BC'd policy), else the latest; demos: a demo file for the train
    functions' demo term (default: none, so DAPG's surrogate is its RL term alone)."""
    from interrep_mjx.rl import checkpoint as ck
    run_dir = Path(run_dir)
    config = {**ck.read_config(run_dir), **(overrides or {}), "no_demos": demos is None}
    if demos is not None:
        config["demos"] = str(demos)
    env, observer, fns, demo_in, aux, _, train_cfg = build(config, run_dir, log)
    like, _ = init_runners(fns, observer, env, None, aux, config["seeds"], 0, 0.0, log)
    step, runners = ck.restore_state(run_dir, like, iteration)
    return dict(config=config, env=env, observer=observer, fns=fns, runners=runners, aux=aux, iteration=step,
                demos=demo_in, train_config=train_cfg)
