"""The second hand (Allegro) and the second task (drawer opening) through the shared env,
renderer, features and training code."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import train as train_cli
from conftest import TEST_OBJECTS
from interrep_mjx.assets import MeshShape, closest_shapes, default_config, default_objects, load_objects
from interrep_mjx.assets.procedural import default_object_meshes
from interrep_mjx.demos.scripted import default_params, jit_rollout
from interrep_mjx.envs import make_env
from interrep_mjx.features import make_visual_pipeline
from interrep_mjx.render import Renderer
from interrep_mjx.render.renderer import HAND, OBJECT
from interrep_mjx.vision.vit import ViT


@pytest.fixture(scope="module", params=["adroit", "allegro"])
def drawer(request):
    """The drawer task with each hand (the cabinet is attached to that hand's scene)."""
    return make_env("drawer_open", None, dict(hand=request.param))


def _visual_check(env, state):
    """Renders one world at 96 px: hand and object pixels present, InterRep finite. (96, not
    64: at the Allegro start pose its fingertips hide most of the drawer handle, of which only
    5 pixels show at 64 px.)"""
    size = 96
    renderer = Renderer.for_env(env, size, size)
    _, depth, _, label = jax.jit(renderer.render_data)(state.data, state.info["object_id"])
    label = np.asarray(label)
    assert (label == HAND).sum() > 20 and (label == OBJECT).sum() > 5
    assert np.isfinite(np.asarray(depth)).all()
    vit = ViT(img_size=size, dim=32, depth=1, heads=2)
    variables = vit.init(jax.random.PRNGKey(0), jnp.zeros((1, size, size, 3)))
    feature = make_visual_pipeline("interrep", renderer, vit.apply, m=8, n=16)
    batched = jax.tree.map(lambda x: x[None], state.data)
    f = jax.jit(feature)(batched, state.info["object_id"][None], jax.random.PRNGKey(0), variables)
    assert f.shape == (1, 32) and np.isfinite(np.asarray(f)).all()


def test_allegro_scene_protocol_and_physics(allegro_env):
    env = allegro_env
    assert env.action_size == 22 and env.num_pro == 22 and env.horizon == 60
    assert env.part_names == ("ff", "mf", "rf", "th", "palm")
    mj = env.mj_model
    assert [mj.joint(j).name for j in range(6)] == ["ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz"]
    assert np.allclose(mj.body_mass[env._object_body], 0.03)      # protocol mass override
    state = jax.jit(env.reset)(jax.random.PRNGKey(0), jnp.array(0))
    assert state.obs["fingertips"].shape == (5, 3) and state.obs["contacts"].shape == (5,)
    lo, hi = mj.jnt_range[:22].T
    q = np.asarray(state.data.qpos[:22])
    assert ((q >= lo - 1e-6) & (q <= hi + 1e-6))[6:].all()          # home pose inside the hand's limits
    # flexion commands close the fingers: index proximal joint (qpos 7) follows its actuator
    action = jnp.zeros(22).at[7].set(1.0)
    step = jax.jit(env.step)
    for _ in range(15):
        state = step(state, action)
    assert float(state.data.qpos[7]) > 1.0
    _visual_check(env, state)


def test_allegro_scripted_grasp_lifts(allegro_env):
    env = allegro_env
    ids = jnp.array([0, 0, 1, 1], jnp.int32)
    params = jax.tree.map(lambda x: jnp.repeat(x[None], 4, 0), default_params())
    final, traj = jit_rollout(env)(jax.random.PRNGKey(0), ids, params)
    z = np.asarray(traj["state"][:, :, env.pro_size + 2])
    assert (z.max(0) > 0.1).sum() >= 2, z.max(0)                 # lifted in at least 2 of 4 worlds
    assert np.asarray(final.metrics["success"]).sum() >= 1       # and held at the target > 10 steps


def test_closest_shapes_prefers_names_then_proportions(tmp_path):
    meshes = default_object_meshes()
    shapes = [MeshShape(k, meshes[k].extents) for k in ("sphere_medium", "banana", "box_small", "bottle")]
    got = [o.name for o in closest_shapes(shapes, {"banana": (1, .25, .2), "apple": (1, .95, .9)})]
    assert got[0] == "banana" and got[1] in ("sphere_medium", "box_small")
    assert len(closest_shapes(shapes[:1], {"a": (1, 1, 1), "b": (1, 1, 1)})) == 1
    # load_objects picks on the raw meshes and processes only the picked ones, in the wanted order
    cfg = default_config()
    cfg.cache_dir = str(tmp_path)
    picked = load_objects(None, ("sphere_medium", "banana", "box_small", "bottle"), cfg,
                          closest_to={"box_small": (1, 1, 1), "apple": (1, .95, .9)})
    assert [o.name for o in picked] == ["box_small", "sphere_medium"]
    assert len(list((tmp_path / "objects").glob("*.npz"))) == 2     # banana and bottle were never decomposed
    assert [o.name for o in closest_shapes(picked, {"sphere_medium": (1, .25, .2)})] == ["sphere_medium"]


def test_drawer_handle_is_the_object_and_success_logic(drawer):
    env = drawer
    assert env.num_objects == 1 and env.bank.names == ("drawer_handle",)
    reset = jax.jit(jax.vmap(env.reset))
    states = reset(jax.random.split(jax.random.PRNGKey(0), 3))
    xs = np.asarray(states.obs["object_pos"][:, 0])
    assert xs.std() > 1e-3                                         # cabinet placement is randomised
    state = jax.tree.map(lambda x: x[0], states)
    assert float(state.obs["opening"][0]) == 0.0
    _visual_check(env, state)
    # a still hand leaves the drawer shut; a pulled drawer moves the handle along -y; held
    # open, the episode succeeds
    step = jax.jit(env.step)
    still = state
    for _ in range(env.config.success_steps):
        still = step(still, jnp.zeros(env.action_size))
    assert abs(float(still.obs["opening"][0])) < 1e-3 and float(still.metrics["success"]) == 0.0
    slide = env._slide
    pulled = state.replace(data=state.data.replace(qvel=state.data.qvel.at[slide].set(-1.0)))
    pulled = step(pulled, jnp.zeros(env.action_size))
    moved = 0.4 * 1.0 * env.config.timestep * env.config.frame_skip   # m: 40 % of 1 m/s over one env step
    assert float(pulled.obs["opening"][0]) > moved
    assert float(pulled.obs["object_pos"][1]) < float(state.obs["object_pos"][1]) - moved
    opened = state.replace(data=state.data.replace(qpos=state.data.qpos.at[slide].set(-0.12)))
    for _ in range(env.config.success_steps):
        opened = step(opened, jnp.zeros(env.action_size))
    assert float(opened.metrics["success"]) == 1.0 and float(opened.metrics["reward/pull"]) > 1.9
    assert float(pulled.metrics["success"]) == 0.0


@pytest.mark.parametrize("flags", [
    # from scratch (Eq. 10): the hand has to learn to reach the handle; 32 worlds for a clear signal
    ["--task", "drawer_open", "--hand", "adroit", "--horizon", "20", "--num_envs", "32", "--iters", "8"],
    # the test objects: the protocol's banana and mug cost ~2 min of convex decomposition on a cold cache
    # (their pick is tested above) and step slower with 4 hulls each
    ["--hand", "allegro", "--no-demos", "--object-names", ",".join(TEST_OBJECTS), "--horizon", "20",
     "--num_envs", "16", "--iters", "8"],
])
def test_short_cpu_training_improves_return(flags, tmp_path):
    run = tmp_path / "run"
    train_cli.main(flags + ["--feature", "proprio", "--checkpoint_every", "10", "--out", str(run)])
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    returns = [r["episode_return"] for r in rows]
    assert len(returns) == int(flags[flags.index("--iters") + 1])
    assert np.mean(returns[-2:]) > returns[0], returns
