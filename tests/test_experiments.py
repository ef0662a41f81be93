"""Table I driver: split, one tiny BC + DAPG run per method, held-out evaluation, table, resume."""

import json
import os
import shutil
import signal
import time

import pytest
import trimesh

import eval as eval_cli

from interrep_mjx.assets.procedural import default_object_meshes
from interrep_mjx.demos.dataset import load_demos, save_demos
from interrep_mjx.rl.checkpoint import read_metrics, saved_steps
from interrep_mjx.experiments import table1


def test_split_is_every_fourth_and_checked(tmp_path):
    for i in range(9):
        trimesh.creation.box((0.03, 0.03, 0.03)).export(tmp_path / f"o{i}.obj")
    train, test = table1.split_objects(tmp_path)
    assert test == ["o0", "o4", "o8"] and len(train) == 6 and not set(train) & set(test)
    with pytest.raises(SystemExit, match="not in"):
        table1.split_objects(tmp_path, ["nope"])


@pytest.mark.timeout(2700)  # its runs compile cold in CI: over 25 min in a cold 2-core run of the whole suite
def test_table1_runs_evaluates_and_resumes(tmp_path, demos, capsys):
    meshes = default_object_meshes()
    folder = tmp_path / "objects"
    folder.mkdir()
    for name in ("sphere_medium", "box_small", "cylinder_small"):  # the demos' two objects + one unseen
        meshes[name].export(folder / f"{name}.obj")
    demo_file = save_demos(tmp_path / "demos.npz", demos)
    argv = ["--objects", str(folder), "--test_names", "cylinder_small", "--features", "proprio", "--seeds", "0,1",
            "--iters", "2", "--num_envs", "4", "--horizon", "20", "--bc_epochs", "2", "--checkpoint_every", "1",
            "--episodes", "2", "--no_second_set", "--demos", str(demo_file), "--out", str(tmp_path / "t1"),
            "--expert_iters", "1", "--expert_envs", "4", "--expert_episodes", "2", "--set", "train.npg_delta=0.05"]
    # the methods' stage in child processes (--parallel): here one method, its output relayed line by line
    result = table1.main(argv + ["--parallel", "2"])
    out = capsys.readouterr().out
    assert "[proprio] exited with code 0" in out and "[proprio] [train] done: 2 iterations" in out
    assert result["complete"] and result["split"]["test"] == ["cylinder_small"]
    # the state expert trained first; its demos (none succeed in 20 steps: each object keeps its synthesised
    # ones) are every method's demos
    assert [r["iteration"] for r in read_metrics(tmp_path / "t1" / "expert_state")] == [0, 1]
    mixed = load_demos(tmp_path / "t1" / "demos_expert.npz")
    assert result["demos"] == str(tmp_path / "t1" / "demos_expert.npz") and len(mixed) == len(demos)
    objects = lambda d: sorted(d.object_names[i] for i in d.object_id)
    assert objects(mixed) == objects(demos) and set(mixed.sources()) == set(demos.sources())
    config = lambda run: json.loads((tmp_path / "t1" / run / "config.json").read_text())
    assert config("proprio")["demos"] == result["demos"]
    # --set reaches every method's run, not the expert's
    assert config("proprio")["overrides"] == {"train": {"npg_delta": 0.05}}
    assert "overrides" not in config("expert_state")
    cell = result["methods"]["proprio"]["grab_test"]
    assert 0.0 <= cell["mean"] <= 100.0
    ev = json.loads((tmp_path / "t1" / "proprio" / "eval_grab_test.json").read_text())
    assert [r["object"] for r in ev["objects"]] == ["cylinder_small"] and ev["seeds"] == [0, 1]
    # the clone's checkpoint (0) outlives the run's; the driver evaluated it beside the last (eval.py
    # --extra_iterations 0, the same compiled rollout) in place of train.py's closed-loop check at iteration 0
    run = tmp_path / "t1" / "proprio"
    assert saved_steps(run) == [0, 1, 2] and "bc/success_demo_starts" not in read_metrics(run)[0]
    assert "bc/loss_last" in read_metrics(run)[0]
    clone_eval = json.loads((run / "eval_grab_test_iter0.json").read_text())
    assert clone_eval["iteration"] == 0 and result["clones"]["proprio"]["grab_test"]["mean"] == clone_eval["mean"]
    # ... as eval.py --iteration 0 alone evaluates it: the same placements, the same outcome per object
    clone = eval_cli.main([str(run), "--objects", str(folder), "--object-names", "cylinder_small", "--episodes", "2",
                           "--iteration", "0", "--name", "alone"])
    assert clone["iteration"] == 0 and (run / "eval_alone_iter0.json").is_file()
    assert [o["success"] for o in clone["objects"]] == [o["success"] for o in clone_eval["objects"]]
    for flag in ("--iteration", "--extra_iterations"):
        with pytest.raises(SystemExit) as refused:
            eval_cli.main([str(run), "--episodes", "1", flag, "5"])
        assert refused.value.code == 1 and f"{flag} 5: " in capsys.readouterr().err
    md = (tmp_path / "t1" / "table1.md").read_text()
    assert "| proprio |" in md and "25.0 / 23.6" in md and "Their BC clones (checkpoint 0" in md
    # and per test object, to read the failures by
    assert list(result["per_object"]["proprio"]["grab_test"]) == ["cylinder_small"]
    assert "Per object, grab_test" in md and "| cylinder_small | " in md
    # the call's wall time is recorded by device, and the table says it
    assert result["calls"] == 1 and list(result["minutes_by_device"]) == ["cpu"]
    assert result["minutes_by_device"]["cpu"] > 0 and "Wall time of the 1 call(s) so far: " in md
    assert (tmp_path / "t1" / "curves.png").is_file()
    # a chunked table carries no checkpoint of a finished run: the evaluated method and the expert are finished
    assert table1.finished_runs(tmp_path / "t1") == ["proprio", "expert_state"]
    # a second call finds everything done and rebuilds the same table without training again
    mtime = (tmp_path / "t1" / "proprio" / "metrics.jsonl").stat().st_mtime
    again = table1.main(argv)
    assert again["methods"] == result["methods"] and again["clones"] == result["clones"] and again["calls"] == 2
    calls = json.loads((tmp_path / "t1" / "calls.json").read_text())
    assert [c["complete"] for c in calls] == [True, True] and again["minutes_by_device"]["cpu"] >= calls[0]["minutes"]
    assert calls[0]["children"] == {"proprio": 0} and "children" not in calls[1]  # --parallel's, then none ran
    assert (tmp_path / "t1" / "proprio" / "metrics.jsonl").stat().st_mtime == mtime
    # --expert_only stops once the expert's demos are there: no method is touched
    assert table1.main(argv + ["--expert_only"]) == dict(complete=False, stage="expert_only")
    assert (tmp_path / "t1" / "proprio" / "metrics.jsonl").stat().st_mtime == mtime
    # an evaluation starts only within the call's time: a method not evaluated yet is left out of the table
    evaluated = run / "eval_grab_test.json"
    kept = evaluated.read_text()
    evaluated.unlink()
    capsys.readouterr()
    late = table1.main(argv + ["--max_minutes", "1e-9"])
    assert "out of time before evaluating proprio on grab_test" in capsys.readouterr().out
    assert not late["complete"] and late["methods"] == {} and not evaluated.exists()
    # ... and with --eval_minutes, only with that much of it left: one cut off half way would be lost (here in a
    # --parallel child, which gets the time its driver has left; a driver refuses such flags up front)
    late = table1.main(argv + ["--max_minutes", "30", "--eval_minutes", "30", "--only", "proprio"])
    assert "out of time before evaluating proprio on grab_test (it needs 30 min)" in capsys.readouterr().out
    assert not late["complete"] and not evaluated.exists()
    evaluated.write_text(kept)
    # --teacher: the expert starts from a trained state run made on other objects (here t1's expert, on
    # another folder) and trains on for --expert_iters more iterations before its episodes become the demos
    teacher, folder2 = tmp_path / "t1" / "expert_state", tmp_path / "objects2"
    shutil.copytree(folder, folder2)
    swap = {str(folder): str(folder2), str(tmp_path / "t1"): str(tmp_path / "t2")}
    args = table1.parse_args([swap.get(a, a) for a in argv] + ["--teacher", str(teacher)])
    args.out.mkdir()
    assert table1.finished_runs(args.out) == []  # no table, no expert's demos yet
    made = table1.expert_demos(args, ["sphere_medium", "box_small"], demo_file, lambda: None)
    expert = json.loads((tmp_path / "t2" / "expert_state" / "config.json").read_text())
    assert expert["init_from"] == {"run": str(teacher), "iteration": 1} and expert["objects"] == str(folder2)
    assert [r["iteration"] for r in read_metrics(tmp_path / "t2" / "expert_state")] == [2]
    assert objects(load_demos(made)) == objects(demos)


def test_a_teacher_must_be_a_state_run_with_that_checkpoint_and_expert_only_an_expert(tmp_path, capsys):
    folder, run = tmp_path / "objects", tmp_path / "run"
    folder.mkdir()
    run.mkdir()
    for feature, ref, iters, cause in (("proprio", run, "1", "not a state-feature run"),
                                       ("state", run, "1", "holds no checkpoint"),
                                       ("state", f"{run}:3", "0", "needs --expert_iters >= 1"),
                                       ("state", tmp_path / "none", "1", "not a run directory")):
        (run / "config.json").write_text(json.dumps(dict(feature=feature)))
        with pytest.raises(SystemExit) as refused:
            table1.parse_args(["--objects", str(folder), "--teacher", str(ref), "--expert_iters", iters])
        assert refused.value.code == 2 and cause in capsys.readouterr().err
    with pytest.raises(SystemExit) as refused:
        table1.parse_args(["--objects", str(folder), "--expert_only"])
    assert refused.value.code == 2 and "--expert_only: needs --expert_iters >= 1" in capsys.readouterr().err


def test_a_call_too_short_for_an_evaluation_is_refused(tmp_path, capsys):
    """--max_minutes at or under --eval_minutes could never start an evaluation, in this call or the next: an
    error up front, not a chunk that only says to run again."""
    with pytest.raises(SystemExit) as refused:
        table1.parse_args(["--objects", str(tmp_path), "--max_minutes", "1", "--eval_minutes", "5"])
    assert refused.value.code == 2 and "--eval_minutes 5 must be under --max_minutes 1" in capsys.readouterr().err
    assert table1.parse_args(["--objects", str(tmp_path), "--max_minutes", "6", "--eval_minutes", "5"]).max_minutes == 6


def test_a_call_is_recorded_when_a_time_limit_ends_it(tmp_path):
    with pytest.raises(SystemExit) as ended:
        with table1.recorded_call(tmp_path / "t1", time.time()):
            os.kill(os.getpid(), signal.SIGTERM)  # what `timeout` sends
            time.sleep(5)
    assert ended.value.code == 128 + signal.SIGTERM
    calls = json.loads((tmp_path / "t1" / "calls.json").read_text())
    assert [(c["device"], c["complete"]) for c in calls] == [("cpu", False)] and 0 <= calls[0]["minutes"] < 0.08
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_a_run_with_only_its_clone_starts_again_with_other_encoder_weights(tmp_path, capsys):
    from interrep_mjx.rl.checkpoint import check_encoder
    from interrep_mjx.runs import run_encoder

    run = tmp_path / "mvp_glo"
    run.mkdir()
    config = dict(feature="mvp_glo", encoder="random", encoder_kind="vit_s16", image_size=32)
    (run / "config.json").write_text(json.dumps(config))
    weights = run_encoder(config)
    check_encoder(run, weights.source, weights.variables, write=True)
    for iteration in (0, 1):
        (run / "metrics.jsonl").write_text(json.dumps(dict(iteration=iteration)) + "\n")
        table1.restart_if_other_encoder(run, "random")  # the same weights: kept
        assert run.is_dir()
    saved = json.loads((run / "encoder.json").read_text())
    saved["fingerprint"] = [[mean, rms * 1.01 + 1e-3] for mean, rms in saved["fingerprint"]]
    (run / "encoder.json").write_text(json.dumps(saved))
    table1.restart_if_other_encoder(run, "random")  # other weights, but RL iterations done: kept for train.py
    assert run.is_dir()
    (run / "metrics.jsonl").write_text(json.dumps(dict(iteration=0)) + "\n")
    capsys.readouterr()
    table1.restart_if_other_encoder(run, "random")  # other weights, only the clone: starts again
    assert not run.exists() and "mvp_glo has no RL iteration yet: it starts again from BC" in capsys.readouterr().out


def test_the_table_names_each_methods_encoder_weights(tmp_path):
    """table1.md says which weights each visual method's encoder had (its run's encoder.json), so that a
    ResNet-50 pair without shipped ImageNet weights reads as the random-init one it is."""
    cell = {"grab_test": dict(mean=50.0, ci95=10.0)}
    result = dict(seeds=[0], iters=2, num_envs=4, episodes=1, complete=True, calls=1, minutes_by_device={"cpu": 1.0},
                  methods={"proprio": cell, "interrep": cell, "interrep_resnet50": cell},
                  encoders={"interrep": "weights/vit_s16_mae_int8.npz", "interrep_resnet50": "random init"})
    table1.write_table(tmp_path, result, ["grab_test"])
    md = (tmp_path / "table1.md").read_text()
    assert "Encoder weights: weights/vit_s16_mae_int8.npz (interrep); random init (interrep_resnet50)" in md
    assert "| interrep_resnet50 | 50.0 ± 10.0 | 50.0 | — |" in md
    assert json.loads((tmp_path / "table1.json").read_text())["encoders"] == result["encoders"]


def test_the_table_says_how_dapg_moved_training_success(tmp_path):
    """table1 reports each run's success under noise on its training objects over its first and last 5 RL
    iterations, per seed, so a flat stage (DAPG adding nothing to the clone) reads from the table itself."""
    rows = [dict(iteration=0)] + [dict(iteration=i, success_rate_per_seed=[0.1 + 0.01 * i, 0.2, 0.3 - 0.01 * i])
                                  for i in range(1, 13)]
    assert table1.training_change(rows[:10], 80) is None  # 9 iterations: under two windows
    t = table1.training_change(rows, 80)
    # seed 0: 11..15 % -> 18..22 %: +7; seed 1: +0; seed 2: -7; all three end at 20 %
    assert t["iterations"] == 12 and t["window"] == 5
    assert t["first"]["mean"] == pytest.approx((13 + 20 + 27) / 3)
    assert t["change"]["mean"] == pytest.approx(0.0, abs=1e-9)
    assert t["change"]["ci95"] == pytest.approx(4.302653 * 7 / 3 ** 0.5, rel=1e-5)  # t(2) x sd 7 / sqrt(3)
    one = table1.training_change([dict(iteration=i, success_rate_per_seed=[0.5]) for i in range(1, 11)], 100)
    assert one["change"]["mean"] == 0.0  # one seed: the interval of a difference of two rates of 500 episodes
    assert one["change"]["ci95"] == pytest.approx(100 * 1.959964 * (2 * 0.25 / 500) ** 0.5)
    cell = {"grab_test": dict(mean=50.0, ci95=10.0)}
    result = dict(seeds=[0, 1, 2], iters=12, num_envs=80, episodes=1, complete=True, calls=1,
                  minutes_by_device={"cpu": 1.0}, methods={"proprio": cell}, training={"proprio": t})
    table1.write_table(tmp_path, result, ["grab_test"])
    assert "| proprio | 12 | 20.0 ± 17.4 | 20.0 ± 0.0 | 0.0 ± 17.4 |" in (tmp_path / "table1.md").read_text()
