"""Bad input to the command-line programs (train.py, eval.py, demo generation, MAE pretraining): one
line on stderr that names the input and the cause, exit code 1 or 2, no traceback, and nothing new
in the run directory or output path. Every case fails before anything is compiled."""

import fcntl
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import eval as eval_cli
import train as train_cli
from interrep_mjx.assets import default_config, load_objects
from interrep_mjx.cli import train as train_module
from interrep_mjx.demos import expert, generate, synthesize
from interrep_mjx.demos.dataset import DemoSet, save_demos
from interrep_mjx.rl.checkpoint import save_state, write_config
from interrep_mjx.runs import hand_scene_digest, physics_defaults
from interrep_mjx.vision import pretrain

ROOT = Path(__file__).resolve().parents[1]
PROPRIO = ["--feature", "proprio", "--object-names", "box_small"]  # no encoder, one small cached object
POINT = ["--task", "point_reach", "--num_envs", "8"]


def files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def fails(main, argv: list, code: int, *causes: str, capsys, folder: Path) -> str:
    """Runs main(argv) ("{tmp}" in an argument stands for ``folder``), which must exit with ``code`` and
    print its error as one line naming every cause, without a traceback, and leave ``folder`` as it
    was; returns that line."""
    before = files(folder)
    with pytest.raises(SystemExit) as exit_:
        main([str(a).format(tmp=folder) for a in argv])
    err = capsys.readouterr().err
    assert exit_.value.code == code, err
    assert "Traceback" not in err, err
    line = err.strip().splitlines()[-1]
    assert all(c in line for c in causes), line
    assert files(folder) == before
    return line


def mesh_folder(folder: Path, **meshes: trimesh.Trimesh) -> Path:
    folder.mkdir()
    for name, mesh in meshes.items():
        mesh.export(folder / f"{name}.stl")
    return folder


def demo_file(path: Path, env, hand: str = "adroit", objects=("box_small",), sizes=None, **meta) -> Path:
    """Two 5-step demos of env's sizes (qpos, f_pro, action; ``sizes`` replaces some) for ``hand``, made
    under the default physics in the hand's scene; ``meta`` replaces entries of their meta."""
    n = {**dict(qpos=env.mj_model.nq, f_pro=env.pro_size, action=env.action_size), **(sizes or {})}
    meta = dict(dict(hand=hand, physics=physics_defaults("grasp", hand), scene=hand_scene_digest(hand)), **meta)
    zeros = {k: np.zeros((2, 5, v), np.float32) for k, v in n.items()}
    save_demos(path, DemoSet(list(objects), np.zeros(2, np.int32), success=np.ones(2, bool), meta=meta, **zeros))
    return path


@pytest.mark.parametrize("flags,code,causes", [
    (["--horizon", "-5"], 1, ["horizon -5 must be a positive multiple of 5"]),
    (["--horizon", "7"], 1, ["horizon 7 must be a positive multiple of 5"]),
    (POINT + ["--horizon", "12"], 1, ["horizon 12 must be"]),
    (["--set", "env.horizon=12"], 1, ["horizon 12 must be", "--set env.horizon"]),
    (["--iters", "-4"], 2, ["--iters must be >= 1, got -4"]),
    (["--checkpoint_every", "0"], 2, ["--checkpoint_every must be >= 1"]),
    (["--demo_candidates", "0"], 2, ["--demo_candidates must be >= 1"]),
    (["--bc_lr", "nan"], 2, ["--bc_lr must be > 0, got nan"]),
    (["--bc_vis_noise", "nan"], 2, ["--bc_vis_noise must be >= 0, got nan"]),
    (["--bc_weight_decay", "-0.1"], 2, ["--bc_weight_decay must be >= 0, got -0.1"]),
    (["--timestep", "nan"], 2, ["--timestep must be > 0"]),
    (["--init_std", "0.1,nan"], 2, ["--init_std must be two positive numbers"]),
    (["--image_size", "0"], 2, ["--image_size must be a positive multiple of 16"]),
    (["--devices", "0"], 2, ["--devices must be >= 1"]),
    (POINT + ["--devices", "999"], 1, ["--devices 999: only", "visible"]),
    (["--task", "drawer_open", "--object-names", "mug"], 2, ["the drawer_open task brings its own object"]),
    (["--set", "env.nosuch=1"], 1, ["--set env.nosuch", "no such key"]),
    (["--set", "train.npg_delta=big"], 1, ["--set train.npg_delta='big'"]),
    (POINT + ["--set", "env.radius=0.1"], 1, ["--set env.*: the point_reach task has no env config"]),
    (["--object-names", "nosuch"], 1, ["unknown default objects ['nosuch']"]),
])
def test_bad_settings(flags, code, causes, tmp_path, capsys):
    fails(train_cli.main, flags + ["--out", "{tmp}/run"], code, *causes, capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("flags,causes", [
    (["--encoder", "{tmp}/notes.txt"], ["--encoder", "expected a PyTorch .pth/.pt file, a compact .npz"]),
    (["--demos", "{tmp}/notes.txt", "--no-demos"], ["--demos: this run uses no demos (--no-demos)"]),
    (["--demos", "{tmp}/notes.txt", "--algo", "ppo"], ["--demos: this run uses no demos (--algo ppo)"]),
    (["--out", "{tmp}/notes.txt"], ["--out", "a file, not a run directory"]),
])
def test_input_files_of_the_wrong_kind(flags, causes, tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("not weights")
    fails(train_cli.main, flags, 2, *causes, capsys=capsys, folder=tmp_path)


def test_encoder_weights_of_another_image_size(tmp_path, capsys):
    from interrep_mjx.vision import make_encoder
    from interrep_mjx.vision.encoder import save_encoder
    save_encoder(tmp_path / "w", make_encoder("vit_s16", None, image_size=32).variables)  # 2 x 2 patches + cls
    fails(train_cli.main, ["--feature", "interrep", "--image_size", "48", "--object-names", "box_small", "--encoder",
                           "{tmp}/w", "--out", "{tmp}/run"], 1, "cannot restore encoder weights",
          "(1, 10, 384) is not compatible with the stored shape: (1, 5, 384)", capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("mesh,causes", [
    (trimesh.creation.icosphere(subdivisions=6), ["81,920 triangles, more than the limit of 20,000 (max_faces)"]),
    (trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]]), ["degenerate scale"]),
])
def test_meshes_that_cannot_become_objects(mesh, causes, tmp_path, capsys):
    folder = mesh_folder(tmp_path / "objects", thing=mesh)
    fails(train_cli.main, ["--objects", folder, "--out", tmp_path / "run"], 1, "thing.stl", *causes,
          capsys=capsys, folder=tmp_path)


NAN_TETRAHEDRON = "v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"


@pytest.mark.parametrize("text,flags,causes", [
    (NAN_TETRAHEDRON, [], ["nan.obj: 1 of 4 vertices are NaN or infinite"]),
    ("hello\n", [], ["nan.obj: empty mesh"]),
    (NAN_TETRAHEDRON, ["--object-names", "mug"], ["no mesh for ['mug']"]),
    (None, [], ["objects: no mesh files"]),
])
def test_mesh_files_that_are_not_meshes(text, flags, causes, tmp_path, capsys):
    (tmp_path / "objects").mkdir()
    if text is not None:
        (tmp_path / "objects" / "nan.obj").write_text(text)
    fails(train_cli.main, ["--objects", "{tmp}/objects", "--out", "{tmp}/run"] + flags, 1, *causes, capsys=capsys,
          folder=tmp_path)


def test_demo_generation_refuses_a_bad_mesh(tmp_path, capsys):
    (tmp_path / "objects").mkdir()
    (tmp_path / "objects" / "nan.obj").write_text(NAN_TETRAHEDRON)
    fails(generate.main, ["--objects", "{tmp}/objects", "--out", "{tmp}/demos.npz"], 2, "NaN or infinite",
          capsys=capsys, folder=tmp_path)


def test_an_open_mesh_without_networkx(tmp_path, monkeypatch, capsys):
    """trimesh.repair.fill_holes needs networkx, which is no dependency: a box with a missing side is
    closed without it. A box in millimetres is scaled to the hand, with a line saying so."""
    from trimesh.exceptions import ExceptionWrapper
    missing = ExceptionWrapper(ModuleNotFoundError("No module named 'networkx'"))  # what trimesh holds without it
    monkeypatch.setattr(trimesh.repair, "nx", missing)
    monkeypatch.setattr(trimesh.graph, "nx", missing)
    box = trimesh.creation.box((50.0, 60.0, 80.0))  # mm
    folder = mesh_folder(tmp_path / "objects", open_box=trimesh.Trimesh(box.vertices, box.faces[:-2]))
    cfg = default_config()
    cfg.cache_dir = str(tmp_path / "cache")
    (obj,) = load_objects(folder, cfg=cfg)
    err = capsys.readouterr().err
    assert obj.num_hulls == 1 and np.allclose(np.sort(obj.extent), [0.1, 0.12, 0.16])
    assert "open_box.stl: longest side 80 m is outside 0.04-0.16 m (extent_range): scaled by 0.002 to 0.16 m" in err
    assert "1 of 1 objects are not in the cache" in err and "open_box.stl: 1 convex pieces in" in err


@pytest.mark.parametrize("kwargs,causes", [
    (dict(hand="allegro"), ["are of the allegro hand, this run's is adroit"]),
    (dict(physics=dict(physics_defaults("grasp", "adroit"), timestep=0.005)), ["made under physics"]),
    (dict(scene="0123"), ["made in scene 0123"]),
    (dict(sizes=dict(f_pro=3)), ["f_pro has 3 entries per step, this run's env 30"]),
    (dict(objects=("banana",)), ["are of objects ['banana'], none of them in this run's set ['box_small']"]),
])
def test_demos_that_do_not_fit_the_run(kwargs, causes, env, tmp_path, capsys):
    """Another hand, other physics, another scene: refused before any object is processed; sizes and
    objects once the env exists."""
    path = demo_file(tmp_path / "demos.npz", env, **kwargs)
    fails(train_cli.main, PROPRIO + ["--demos", path, "--out", "{tmp}/run"], 1, f"demos {path}", *causes,
          capsys=capsys, folder=tmp_path)


DEMO_ARRAYS = dict(version=1, object_names=np.array(["box_small"]), object_id=np.zeros(2, np.int32),
                   qpos=np.zeros((2, 5, 37)), f_pro=np.zeros((2, 5, 30)), action=np.zeros((2, 5, 30)),
                   success=np.ones(2, bool), meta=json.dumps({}))


@pytest.mark.parametrize("broken,cause", [
    (dict(action=np.zeros((2, 4, 30))), "arrays of inconsistent shapes"),
    (dict(source=np.array(["scripted_grasp_search"])), "arrays of inconsistent shapes"),
    (dict(qpos=None), "not a demo dataset (no qpos)"),
    (dict(meta="[1, 2"), "its meta is not a JSON object"),
    (dict(version=7), "dataset version 7, this code reads 1, 2"),
    (dict(object_id=np.array([0, 3], np.int32)), "object ids outside the 1 object_names"),
    (None, "not a demo dataset"),
])
def test_demo_files_that_are_not_demo_sets(broken, cause, tmp_path, capsys):
    path = tmp_path / "demos.npz"
    if broken is None:
        path.write_bytes(b"garbage")
    else:
        np.savez(path, **{k: v for k, v in dict(DEMO_ARRAYS, **broken).items() if v is not None})
    fails(train_cli.main, PROPRIO + ["--demos", path, "--out", "{tmp}/run"], 1, str(path), cause, capsys=capsys,
          folder=tmp_path)


def test_resume_must_match_the_run(tmp_path, capsys):
    run = tmp_path / "run"
    fails(train_cli.main, POINT + ["--out", run, "--resume"], 1, "holds no run (no config.json)",
          capsys=capsys, folder=tmp_path)
    assert not run.exists()
    write_config(run, train_module.run_config(train_module.parse_args(POINT + ["--out", str(run)])))
    for flags, causes in [
        (["--num_envs", "16"], ["cannot resume", "num_envs: checkpoint 8 vs now 16"]),
        (["--encoder", "random"], ["encoder: checkpoint 'default' vs now 'random'"]),
    ]:
        fails(train_cli.main, POINT + flags + ["--out", run, "--resume"], 1, *causes, capsys=capsys, folder=tmp_path)
    (run / "config.json").write_text("{")
    fails(train_cli.main, POINT + ["--out", run, "--resume"], 1, "config.json: corrupt config", capsys=capsys,
          folder=tmp_path)


def test_a_run_with_a_checkpoint_is_not_restarted(tmp_path, capsys):
    run = tmp_path / "run"
    write_config(run, train_module.run_config(train_module.parse_args(POINT + ["--out", str(run)])))
    save_state(run, 1, {"w": np.zeros(3)})
    fails(train_cli.main, POINT + ["--out", run], 1, "already holds a run; pass --resume", capsys=capsys,
          folder=tmp_path)


def test_a_run_directory_in_use_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    fd = os.open(run, os.O_RDONLY)  # what a train.py running on it holds
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fails(train_cli.main, POINT + ["--out", run], 1, f"{run} is in use by another train.py", capsys=capsys,
              folder=tmp_path)
    finally:
        os.close(fd)


def test_ctrl_c_during_set_up(tmp_path, monkeypatch, capsys):
    """Ctrl-C before the first chunk: one line, exit code 130, the run directory as it was. A start
    that was killed before its first checkpoint (config.json, metrics, no checkpoint) is no obstacle
    to a new start or a resume."""
    def interrupted(*_, **__):
        raise KeyboardInterrupt
    monkeypatch.setattr(train_module, "build", interrupted)
    run = tmp_path / "run"
    fails(train_cli.main, POINT + ["--out", run], 130, "train.py: interrupted", capsys=capsys, folder=tmp_path)
    assert not run.exists()
    write_config(run, train_module.run_config(train_module.parse_args(POINT + ["--out", str(run)])))
    (run / "metrics.jsonl").write_text('{"iteration": 0}\n')
    (run / "checkpoints").mkdir()
    fails(train_cli.main, POINT + ["--out", run], 130, "interrupted", capsys=capsys, folder=tmp_path)
    fails(train_cli.main, POINT + ["--out", run, "--resume"], 130, "interrupted", capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("argv,code,causes", [
    (["{tmp}/nothing"], 2, ["not a run directory (no config.json)"]),
    (["{tmp}/run", "--object-names", "box_small"], 2, ["--object-names: needs --objects"]),
    (["{tmp}/run", "--episodes", "0"], 2, ["--episodes must be >= 1"]),
    (["{tmp}/run", "--gif", "{tmp}/no/x.gif"], 2, ["--gif: no such folder"]),
    (["{tmp}/run", "--objects", "embedded"], 1, ["--objects: the point_reach task", "brings its own object"]),
    (["{tmp}/run"], 1, ["run: no checkpoint yet"]),
])
def test_eval_of_what_it_cannot_evaluate(argv, code, causes, tmp_path, capsys):
    run = tmp_path / "run"
    write_config(run, train_module.run_config(train_module.parse_args(POINT + ["--out", str(run)])))
    fails(eval_cli.main, argv, code, *causes, capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("argv,causes", [
    (["--steps", "0"], ["--steps must be >= 1, got 0"]),  # it wrote untrained weights to the default path
    (["--image_size", "100"], ["--image_size must be a positive multiple of 16"]),
    (["--images", "{tmp}/none"], ["--images: no such folder"]),
    (["--lr", "-1"], ["--lr must be > 0"]),
])
def test_pretrain_refuses_nonsense(argv, causes, tmp_path, capsys):
    fails(pretrain.main, argv + ["--out", "{tmp}/weights"], 2, *causes, capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("argv,causes", [
    (["--candidates", "0", "--out", "{tmp}/d.npz"], ["--candidates must be >= 1"]),
    (["--noise", "0.1,nan", "--out", "{tmp}/d.npz"], ["--noise must be two numbers >= 0"]),
    (["--out", "{tmp}"], ["a folder, not a .npz file"]),
])
def test_demo_generation_refuses_nonsense(argv, causes, tmp_path, capsys):
    fails(generate.main, argv, 2, *causes, capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("argv,code,causes", [
    (["--rounds", "0", "--out", "{tmp}/d.npz"], 2, ["--rounds must be >= 1"]),
    (["--elite", "1.5", "--out", "{tmp}/d.npz"], 2, ["--elite must be in (0, 1]"]),
    (["--noise", "0.1,-1", "--out", "{tmp}/d.npz"], 2, ["--noise must be two numbers >= 0"]),
])
def test_synthesis_refuses_nonsense(argv, code, causes, tmp_path, capsys):
    fails(synthesize.main, argv, code, *causes, capsys=capsys, folder=tmp_path)


@pytest.mark.parametrize("argv,code,causes", [
    (["{tmp}/none", "--out", "{tmp}/d.npz"], 1, ["no config.json"]),
    (["{tmp}/none", "--episodes", "0", "--out", "{tmp}/d.npz"], 2, ["--episodes must be >= 1"]),
    (["{tmp}/none", "--mix", "{tmp}/missing.npz", "--out", "{tmp}/d.npz"], 1, ["no such demo file"]),
    (["{tmp}/none", "--object-names", "cup", "--out", "{tmp}/d.npz"], 2, ["--object-names: needs --objects"]),
    (["{tmp}/none", "--objects", "{tmp}/no/meshes", "--out", "{tmp}/d.npz"], 2, ["--objects: no such folder"]),
])
def test_policy_demos_refuse_nonsense(argv, code, causes, tmp_path, capsys):
    fails(expert.main, argv, code, *causes, capsys=capsys, folder=tmp_path)


def test_the_script_prints_one_line_and_debug_the_traceback(tmp_path, capsys):
    """train.py as a user runs it: one line and exit code 1; --debug (or INTERREP_MJX_DEBUG=1) adds
    the traceback."""
    argv = ["train.py", "--horizon", "7", "--out", str(tmp_path / "run")]
    out = subprocess.run([sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("train.py: error: horizon 7 must be")
    with pytest.raises(SystemExit) as exit_:
        train_cli.main(argv[1:] + ["--debug"])
    err = capsys.readouterr().err
    assert exit_.value.code == 1 and "Traceback" in err
    assert err.strip().splitlines()[-1] == out.stderr.strip().splitlines()[-1]
    assert files(tmp_path) == []
