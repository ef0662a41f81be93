"""train.py / eval.py: one-line errors, checkpoints, exact resume, corrupt checkpoints."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

import eval as eval_cli
import train as train_cli
from interrep_mjx.cli import train as train_module
from interrep_mjx.cli.evaluate import interval95
from interrep_mjx.envs import default_config as default_env_config
from interrep_mjx.rl.checkpoint import CheckpointMismatch, check_resume
from interrep_mjx.runs import LEGACY_PHYSICS, env_config, physics_for_resume, physics_of

ROOT = Path(__file__).resolve().parents[1]


def _returns(run: Path):
    return [json.loads(line)["episode_return_per_seed"] for line in (run / "metrics.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("flags,message", [
    (["--num_envs", "0"], "--num_envs must be >= 1"),
    (["--objects", "/no/such/dir"], "no such folder"),
    (["--encoder", "/no/such.pth"], "no such checkpoint"),
    (["--feature", "clip"], "invalid choice"),
    (["--seeds", "1,x"], "comma list of integers"),
    (["--ls_iterations", "0"], "--ls_iterations must be >= 1"),
    (["--timestep", "0"], "--timestep must be > 0"),
    (["--task", "point_reach", "--solver_iterations", "5"], "the point_reach task has no MJX solver"),
    (["--iters", "0"], "--iters must be >= 1"),
    (["--init_std", "0.1"], "--init_std must be two positive numbers"),
    (["--set", "dist_clip=0.2"], "expected env.KEY=VALUE or train.KEY=VALUE"),
])
def test_bad_flags_give_one_line_errors(flags, message):
    out = subprocess.run([sys.executable, "train.py", *flags], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2
    assert message in out.stderr.strip().splitlines()[-1]


def test_run_records_its_physics_and_a_resume_must_match():
    default = default_env_config("adroit_grasp")
    run = train_module.run_config(train_module.parse_args(["--hand", "adroit"]))
    assert run["physics"] == physics_of(default)
    other = train_module.run_config(train_module.parse_args(["--hand", "adroit", "--ls_iterations", "3"]))
    assert env_config(other).ls_iterations == 3 and env_config(other).iterations == default.iterations
    longer = train_module.run_config(train_module.parse_args(  # every physics key has its flag
        ["--timestep", "0.005", "--frame_skip", "2", "--solver_iterations", "5", "--ls_iterations", "4"]))
    assert physics_of(env_config(longer)) == dict(physics_of(default), timestep=0.005, frame_skip=2, iterations=5,
                                                   ls_iterations=4) != physics_of(default)
    with pytest.raises(CheckpointMismatch, match="physics: checkpoint"):  # flags that differ from the run's
        check_resume(run, dict(other, physics=physics_for_resume(run, other["physics"], overridden=True)))
    # without flags a resume takes the run's own physics, even where the env defaults changed since
    assert physics_for_resume(other, run["physics"], overridden=False) == other["physics"]
    # a run that did not record its physics gets the physics of its time
    old = {k: v for k, v in run.items() if k != "physics"}
    assert physics_of(env_config(old)) == LEGACY_PHYSICS
    assert physics_for_resume(old, run["physics"], overridden=False) == LEGACY_PHYSICS


def test_cpu_defaults_apply_only_to_flags_not_given_and_are_recorded(monkeypatch, tmp_path):
    cpu = train_module.run_config(train_module.parse_args(["--hand", "adroit"]))
    assert (cpu["iters"], cpu["num_envs"], cpu["image_size"], cpu["checkpoint_every"], cpu["demo_candidates"]) == \
        (4, 16, 64, 1, 4)
    assert cpu["object_names"] == train_module.CPU_OBJECTS.split(",")
    assert cpu["demos"] == train_module.EXPERT_DEMOS and cpu["bc_epochs"] == 150
    assert cpu["cpu_defaults"] == ["iters", "num_envs", "image_size", "checkpoint_every", "demo_candidates",
                                   "object_names", "demos", "bc_epochs"]
    given = train_module.run_config(train_module.parse_args(["--image_size", "224", "--iters", "5", "--demo_candidates",
                                                             "8", "--objects", "embedded", "--object-names", "mug",
                                                             "--num_envs", "64"]))
    assert (given["iters"], given["num_envs"], given["image_size"], given["checkpoint_every"]) == (5, 64, 224, 1)
    assert given["object_names"] == ["mug"] and given["demos"] is None  # other objects: demos searched for them
    assert given["cpu_defaults"] == ["checkpoint_every", "bc_epochs"]  # searched demos are cloned too
    for flags in (["--no-demos"], ["--algo", "ppo"], ["--task", "drawer_open"], ["--objects", str(tmp_path)]):
        assert train_module.run_config(train_module.parse_args(flags))["demos"] is None, flags
    scratch = train_module.run_config(train_module.parse_args(["--no-demos"]))  # nothing cloned: the GPU's value
    assert scratch["bc_epochs"] == 300 and "bc_epochs" not in scratch["cpu_defaults"]
    allegro = train_module.run_config(train_module.parse_args(["--hand", "allegro"]))  # its protocol's 4 objects
    assert allegro["object_names"] is None and "object_names" not in allegro["cpu_defaults"]
    assert allegro["demos"] is None
    monkeypatch.setattr(train_module, "gpu_expected", lambda: True)
    gpu = train_module.run_config(train_module.parse_args(["--hand", "adroit"]))
    assert (gpu["iters"], gpu["num_envs"], gpu["image_size"], gpu["checkpoint_every"], gpu["demo_candidates"]) == \
        (900, 64, 224, 10, 8)
    assert gpu["bc_epochs"] == 300 and gpu["object_names"] is None and gpu["demos"] is None and "cpu_defaults" not in gpu


def test_the_shipped_expert_demos_fit_the_cpu_default_run():
    """The CPU default demos load, are of the Adroit hand in the current scene and physics, and cover
    every CPU default object (``runs.check_demo_physics`` is what a run checks them with)."""
    from interrep_mjx.demos.dataset import load_demos
    from interrep_mjx.runs import check_demo_physics, env_config
    args = train_module.parse_args(["--hand", "adroit"])
    demos = load_demos(args.demos)
    check_demo_physics(demos.meta, env_config(train_module.run_config(args)), args.demos)
    assert demos.meta["hand"] == "adroit" and demos.meta["noise"]["arm"] > 0 and demos.success.all()
    assert sorted({demos.object_names[i] for i in demos.object_id}) == sorted(train_module.CPU_OBJECTS.split(","))


def test_a_cpu_run_reports_its_rollouts_and_saves_every_iteration(tmp_path, capsys):
    """CPU defaults: a checkpoint, metrics and curves after every iteration, progress lines from inside
    the compiled rollouts; a resume keeps the run's own values of the flags not given."""
    run = tmp_path / "run"
    assert train_cli.main(["--task", "point_reach", "--num_envs", "4", "--iters", "2", "--out", str(run)]) == 2
    out = capsys.readouterr().out
    assert "[train] CPU defaults (no GPU found; a flag given overrides them): --image_size 64, --checkpoint_every 1, " \
           "--demo_candidates 4; on a GPU: --image_size 224, --checkpoint_every 10, --demo_candidates 8" in out
    for it in (1, 2):
        assert f"[train] iter {it}: rollout step 5/50, " in out and f"[train] iter {it}: rollout step 50/50, " in out
        assert out.index(f"iter {it}: rollout step 50/50") < out.index(f"[train] iter {it}/2 ")
    assert sorted(int(d.name) for d in (run / "checkpoints").iterdir() if d.name.isdigit()) == [1, 2]
    assert [json.loads(line)["iteration"] for line in (run / "metrics.jsonl").read_text().splitlines()] == [1, 2]
    assert (run / "curves.png").is_file()
    assert json.loads((run / "config.json").read_text())["cpu_defaults"] == ["image_size", "checkpoint_every",
                                                                              "demo_candidates"]
    (run / "config.json").write_text((run / "config.json").read_text().replace('"image_size": 64', '"image_size": 32'))
    assert train_cli.main(["--task", "point_reach", "--num_envs", "4", "--iters", "3", "--out", str(run),
                           "--resume"]) == 3
    saved = json.loads((run / "config.json").read_text())
    assert saved["image_size"] == 32 and saved["cpu_defaults"] == ["checkpoint_every", "demo_candidates"]


def test_resume_reproduces_the_same_iterations(tmp_path, capsys):
    base = ["--task", "point_reach", "--seeds", "0,1", "--num_envs", "16", "--checkpoint_every", "2"]
    full, part = tmp_path / "full", tmp_path / "part"
    train_cli.main(base + ["--iters", "3", "--out", str(full)])  # chunks of 2: the last one stops at 3
    train_cli.main(base + ["--iters", "2", "--out", str(part)])  # "killed" after its checkpoint at 2
    train_cli.main(base + ["--iters", "3", "--out", str(part), "--resume"])
    assert _returns(full) == _returns(part)
    assert len(_returns(full)) == 3 and len(_returns(full)[0]) == 2  # 3 iterations x 2 seeds
    assert max(int(d.name) for d in (full / "checkpoints").iterdir() if d.name.isdigit()) == 3
    assert (full / "curves.png").is_file() and (full / "config.json").is_file()
    # a different setting cannot resume this run
    with pytest.raises(SystemExit) as refused:
        train_cli.main(["--task", "point_reach", "--seeds", "0,1", "--num_envs", "8", "--iters", "6",
                        "--out", str(full), "--resume"])
    assert refused.value.code == 1 and "num_envs: checkpoint 16 vs now 8" in capsys.readouterr().err
    # and a fresh run refuses to overwrite it
    with pytest.raises(SystemExit) as refused:
        train_cli.main(base + ["--iters", "4", "--out", str(full)])
    assert refused.value.code == 1 and "already holds a run" in capsys.readouterr().err
    # evaluation writes the per-object table
    eval_cli.main([str(full), "--episodes", "3"])
    table = json.loads((full / "eval_train_objects.json").read_text())
    assert table["episodes"] == 3 and table["objects"][0]["object"] == "point"


def test_a_run_started_from_another_continues_it_and_records_the_change(tmp_path, capsys):
    """--init_from: a new run from another's checkpoint; without a change it repeats that run's next
    iteration exactly; with a --set override and other worlds it records both; other settings are refused
    in one line."""
    base = ["--task", "point_reach", "--num_envs", "8", "--checkpoint_every", "1"]
    src, same, changed = tmp_path / "src", tmp_path / "same", tmp_path / "changed"
    train_cli.main(base + ["--iters", "3", "--out", str(src)])
    assert train_cli.main(base + ["--iters", "3", "--out", str(same), "--init_from", f"{src}:2"]) == 3
    assert [json.loads(r)["iteration"] for r in (same / "metrics.jsonl").read_text().splitlines()] == [3]
    assert _returns(same) == _returns(src)[2:]
    assert json.loads((same / "config.json").read_text())["init_from"] == dict(run=str(src), iteration=2)
    change = ["--set", "train.npg_delta=0.2", "--num_envs", "4"]
    assert train_cli.main(base + change + ["--iters", "4", "--out", str(changed), "--init_from", str(src)]) == 4
    saved = json.loads((changed / "config.json").read_text())
    assert saved["init_from"]["iteration"] == 3 and saved["overrides"] == {"train": {"npg_delta": 0.2}}
    assert train_cli.main(base + change + ["--iters", "5", "--out", str(changed), "--resume"]) == 5
    assert json.loads((changed / "config.json").read_text())["init_from"]["iteration"] == 3
    rows = [json.loads(r) for r in (changed / "metrics.jsonl").read_text().splitlines()]
    steps = [json.loads(r)["env_steps"] for r in (src / "metrics.jsonl").read_text().splitlines()]
    per_iter = (steps[1] - steps[0]) // 2  # half the worlds
    assert [r["iteration"] for r in rows] == [4, 5]
    assert [r["env_steps"] for r in rows] == [steps[2] + per_iter, steps[2] + 2 * per_iter]  # counted on from src
    with pytest.raises(SystemExit) as refused:  # other worlds are fine, other seeds are not
        train_cli.main(base + ["--seeds", "0,1", "--iters", "3", "--out", str(tmp_path / "x"), "--init_from", str(src)])
    assert refused.value.code == 1 and f"cannot start from {src}" in capsys.readouterr().err


def _damage(checkpoint: Path, how) -> None:
    for f in checkpoint.rglob("*"):
        if f.is_file() and f.stat().st_size > 0 and "metadata" not in f.name:
            f.write_bytes(how(f.read_bytes()))


def test_a_broken_checkpoint_falls_back_to_an_intact_one(tmp_path, capsys):
    """A truncated newest checkpoint: eval and resume say so in one line and use the one before;
    with every checkpoint broken, one line says so."""
    run = tmp_path / "run"
    flags = ["--task", "point_reach", "--num_envs", "8", "--checkpoint_every", "1", "--out", str(run)]
    train_cli.main(flags + ["--iters", "2"])
    _damage(run / "checkpoints" / "2", lambda b: b[: len(b) // 2])
    capsys.readouterr()
    assert eval_cli.main([str(run), "--episodes", "1"])["iteration"] == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "ERROR" not in err
    assert f"{run}: checkpoint 2 is corrupt or does not match this model" in err
    assert "falling back to checkpoint 1" in err
    assert train_cli.main(flags + ["--iters", "3", "--resume"]) == 3  # from 1: iterations 2 and 3 again
    assert [json.loads(line)["iteration"] for line in (run / "metrics.jsonl").read_text().splitlines()] == [1, 2, 3]
    for step in (1, 2, 3):
        _damage(run / "checkpoints" / str(step), lambda b: b"\0garbage" * 8)
    capsys.readouterr()
    with pytest.raises(SystemExit) as refused:
        train_cli.main(flags + ["--iters", "4", "--resume"])
    err = capsys.readouterr().err
    assert refused.value.code == 1 and "Traceback" not in err
    assert "checkpoint 1 is corrupt or does not match" in err.strip().splitlines()[-1]


def test_the_encoders_weights_are_checked_on_resume_and_eval(tmp_path):
    """encoder.json: the same weights (to rounding, as CPU and GPU give for one random init) pass, other
    weights (a new pretraining) are refused; a fresh run replaces the file, an old run without one gets it."""
    import jax
    import numpy as np

    from interrep_mjx.rl.checkpoint import check_encoder
    from interrep_mjx.vision import make_encoder
    weights = make_encoder("vit_s16", None, image_size=32).variables
    check_encoder(tmp_path, "random init", weights, fresh=True, write=True)
    assert json.loads((tmp_path / "encoder.json").read_text())["source"] == "random init"
    rounded = jax.tree.map(lambda x: np.asarray(x) * (1 + 1e-7), weights)
    check_encoder(tmp_path, "random init", rounded)
    other = make_encoder("vit_s16", None, image_size=32, seed=1).variables
    with pytest.raises(CheckpointMismatch, match=r"not those the run was trained with \(random init\)"):
        check_encoder(tmp_path, "/tmp/mae", other, write=True)
    check_encoder(tmp_path, "/tmp/mae", other, fresh=True, write=True)  # a new run on the same folder
    check_encoder(tmp_path, "/tmp/mae", other)
    (tmp_path / "encoder.json").unlink()
    check_encoder(tmp_path, "/tmp/mae", weights)  # eval of a run from before the file: nothing to compare
    assert not (tmp_path / "encoder.json").exists()
    check_encoder(tmp_path, "/tmp/mae", weights, write=True)  # its resume writes it
    assert (tmp_path / "encoder.json").is_file()


def test_a_run_refuses_other_encoder_weights_before_it_builds_the_env(tmp_path):
    """runs.build records the run's encoder and refuses other weights right after making the encoder:
    the objects are not processed, no env is built."""
    from interrep_mjx.runs import build
    from interrep_mjx.vision import make_encoder
    from interrep_mjx.vision.encoder import save_encoder
    run, weights = tmp_path / "run", tmp_path / "other_weights"
    save_encoder(weights, make_encoder("vit_s16", None, image_size=32, seed=1).variables)
    flags = ["--feature", "interrep", "--image_size", "32", "--no-demos", "--object-names", "sphere_medium",
             "--num_envs", "2", "--out", str(run)]
    config = train_module.run_config(train_module.parse_args(flags + ["--encoder", "random"]))
    lines = []
    build(config, run, log=lines.append, fresh=True, record_encoder=True)
    assert json.loads((run / "encoder.json").read_text())["source"] == "random init"
    assert any(line.startswith("env adroit_grasp") for line in lines)
    lines.clear()
    with pytest.raises(CheckpointMismatch, match="not those the run was trained with"):
        build(dict(config, encoder=str(weights)), run, log=lines.append)
    assert not any(line.startswith("env ") for line in lines)


def test_a_call_stopped_in_the_clones_check_keeps_the_clone_and_its_resume_checks_it(tmp_path, demos, monkeypatch):
    """Checkpoint 0 and the BC losses are saved before the closed-loop check of the clone; a resume from
    iteration 0 whose row 0 lacks that check runs it (once) and keeps the losses."""
    from interrep_mjx.demos.dataset import save_demos
    from interrep_mjx.rl.checkpoint import read_metrics, saved_steps
    run = tmp_path / "run"
    flags = ["--hand", "adroit", "--feature", "proprio", "--num_envs", "2", "--horizon", "10", "--bc_epochs", "2",
             "--demos", str(save_demos(tmp_path / "demos.npz", demos)), "--object-names", "sphere_medium,box_small",
             "--iters", "1", "--max_minutes", "1e-9", "--out", str(run)]  # out of time: no RL iteration

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_module, "bc_check", killed)
    with pytest.raises(SystemExit) as stopped:  # Ctrl-C during the check
        train_cli.main(flags)
    assert stopped.value.code == 130 and saved_steps(run) == [0]
    (row,) = read_metrics(run)
    assert row["iteration"] == 0 and row["bc/loss_last"] < row["bc/loss_first"] and "bc/success_random" not in row
    checks = []
    check = {"bc/success_demo_starts": 0.5, "bc/success_random": 0.25}
    monkeypatch.setattr(train_module, "bc_check", lambda *args, **kwargs: checks.append(args[4]) or check)
    train_cli.main(flags + ["--resume"])
    assert len(checks) == 1 and read_metrics(run) == [{**row, **check}]
    train_cli.main(flags + ["--resume"])  # checked: not again
    assert len(checks) == 1 and read_metrics(run) == [{**row, **check}]


def test_the_success_interval_is_binomial_for_one_seed_and_over_seeds_for_several():
    """One seed: 1.96 sqrt(p (1 - p) / n) over its episodes (0 at p = 0 or 1); several: the t-interval."""
    mean, half = interval95([50.0], episodes=100)
    assert mean == 50.0 and abs(half - 9.8) < 0.01
    assert interval95([100.0], episodes=10) == (100.0, 0.0)
    mean, half = interval95([40.0, 60.0], episodes=100)
    assert mean == 50.0 and abs(half - 12.706 * 10) < 0.01  # s = 14.1, s / sqrt(2) = 10


def test_a_resnet50_run_trains_on_its_2048_features(tmp_path):
    """Fig. 4's encoder in the RL path: InterRep on ResNet-50 feature maps (2048 channels) trains one
    iteration, and its run records the encoder it was made with (eval.py and resumes rebuild it from there)."""
    run = tmp_path / "r50"
    assert train_cli.main(["--feature", "interrep", "--encoder-kind", "resnet50", "--encoder", "random",
                           "--num_envs", "4", "--horizon", "10", "--image_size", "32", "--iters", "1",
                           "--bc_epochs", "1", "--no_bc_check", "--out", str(run)]) == 1
    meta = json.loads((run / "checkpoints" / "1" / "default" / "_METADATA").read_text())["tree_metadata"]
    vis = next(v for k, v in meta.items() if "'vis'" in k and "'kernel'" in k and "proj" in k)["value_metadata"]
    assert vis["write_shape"][-2:] == [2048, 128]
    assert json.loads((run / "config.json").read_text())["encoder_kind"] == "resnet50"
    assert json.loads((run / "encoder.json").read_text())["source"] == "random init"
