"""The benchmark scripts' own arithmetic: the physics profile's trace reading and latency fit, the
physics settings they compare, the merging of protocol chunks into the repo, and the probes' fit."""

import contextlib
import importlib
import io
import json
import shutil
import sys
import tarfile
from pathlib import Path

import pytest

BENCHMARKS = str(Path(__file__).resolve().parents[1] / "benchmarks")
# examples/ has a _common too
_SCRIPT_MODULES = ("_common", "physics", "profile_physics", "protocol_chunk", "table1_state", "failures", "probe",
                   "gradient_noise")


@contextlib.contextmanager
def _benchmark_script(name: str):
    """benchmarks/NAME.py, imported without leaving benchmarks/ or its modules behind."""
    stash = {n: sys.modules.pop(n) for n in _SCRIPT_MODULES if n in sys.modules}
    sys.path.insert(0, BENCHMARKS)
    try:
        yield importlib.import_module(name)
    finally:
        sys.path.remove(BENCHMARKS)
        for n in _SCRIPT_MODULES:
            sys.modules.pop(n, None)
        sys.modules.update(stash)


@pytest.fixture(scope="module")
def pp():
    with _benchmark_script("profile_physics") as module:
        yield module


def _trace():
    meta = lambda kind, pid, name, tid=0: dict(ph="M", name=kind, pid=pid, tid=tid, args=dict(name=name))
    kernel = lambda name, ts, dur, tid=7, pid=1: dict(ph="X", name=name, pid=pid, tid=tid, ts=ts, dur=dur)
    return {"traceEvents": [
        meta("process_name", 1, "/device:GPU:0"), meta("process_name", 2, "/host:CPU"),
        meta("thread_name", 1, "Stream #7(Compute)", 7), meta("thread_name", 1, "XLA Ops", 100),
        kernel("fusion_1", 0, 5), kernel("fusion_2", 3, 5),  # overlapping: busy 0..8
        kernel("fusion_1", 20, 20),                          # busy 20..40, idle gap 8..20
        kernel("MemcpyDtoH", 45, 2),
        kernel("fusion_1", 0, 40, tid=100),                  # derived line: not a kernel
        kernel("host_op", 0, 40, tid=1, pid=2),              # host thread: not a kernel
    ]}


def test_trace_summary_counts_stream_kernels_busy_time_and_copies(pp):
    s = pp.trace_summary(_trace(), wall_s=1.0, env_steps=2)
    assert s["device_kernels"] == 3 and s["kernels_per_env_step"] == 1.5
    assert s["device_busy_s"] == pytest.approx(28e-6)
    assert s["device_span_s"] == pytest.approx(40e-6)
    assert s["busy_fraction_of_span"] == pytest.approx(0.7)
    assert s["copies"] == 1 and s["copy_kinds"] == {"MemcpyDtoH": 1}
    assert [k["name"] for k in s["top_kernels"]] == ["fusion_1", "fusion_2"]
    assert s["top_kernels"][0]["total_ms"] == pytest.approx(0.025)


def test_trace_without_device_tracks_says_so(pp):
    trace = {"traceEvents": [e for e in _trace()["traceEvents"] if e["pid"] == 2]}
    s = pp.trace_summary(trace, wall_s=1.0, env_steps=2)
    assert s["device_kernels"] == 0 and "CPU run" in s["note"]


def test_latency_fit_recovers_fixed_and_per_world_cost(pp):
    rows = [dict(batch=b, steps=10, seconds=10 * (0.004 + 3e-6 * b)) for b in (64, 256, 1024)]
    fit = pp.latency_fit(rows)
    assert fit["fixed_ms"] == pytest.approx(4.0) and fit["per_world_us"] == pytest.approx(3.0)


def test_physics_settings_are_env_configs_with_a_10ms_control_step(pp):
    from interrep_mjx.envs.hands import hand_config
    cfg = hand_config()
    for name, setting in importlib.import_module("physics").SETTINGS.items():  # on the path pp set
        assert set(setting) <= set(cfg), name
        merged = {**cfg, **setting}
        assert merged["timestep"] * merged["frame_skip"] == pytest.approx(0.01), name


def _returned(folder: Path, files: dict[str, str], log_name: str, device: str) -> Path:
    """A returned chunk: run.tar.gz of files and the job's log naming the device."""
    folder.mkdir(parents=True)
    with tarfile.open(folder / "run.tar.gz", "w:gz") as tar:
        for name, text in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(text.encode())
            tar.addfile(info, io.BytesIO(text.encode()))
    (folder / log_name).write_text(f"[train] device: {device} x 1 in 1 process(es); run dir /x\n[train] iter 5/141\n")
    return folder


_metrics = lambda n: "".join(json.dumps(dict(iteration=i + 1)) + "\n" for i in range(n))


def _chunk(folder: Path, iterations: int, device: str = "NVIDIA H100 80GB HBM3", hand: str = "adroit") -> Path:
    """A returned protocol chunk: run.tar.gz ('./'-prefixed, as `tar -C dir .` writes) and train.log."""
    config = dict(task="grasp", hand=hand, iters=141, num_envs=512, horizon=None)
    files = {"./metrics.jsonl": _metrics(iterations), "./config.json": json.dumps(config), "./curves.png": "png"}
    return _returned(folder, files, "train.log", device)


def _table1_work(work: Path, done: dict[str, int], demos: bool, complete: bool = False,
                 expert: bool = False) -> Path:
    """A table1 work directory: method directories with checkpoints 0, 5, ..., split, table, demo files."""
    files = {"split.json": "{}", "table1.json": json.dumps(dict(complete=complete)), "table1.md": "| t |",
             "calls.json": json.dumps([dict(minutes=5.0)] * (2 if complete else 1))}
    files.update({"demos.npz": "demos"} if demos else {})
    files.update({"demos_expert.npz": "expert"} if expert else {})
    for name, n in done.items():
        config = dict(task="grasp", hand="adroit", iters=60, num_envs=80, horizon=None)
        files.update({f"{name}/metrics.jsonl": _metrics(n), f"{name}/config.json": json.dumps(config)})
        files.update({f"{name}/checkpoints/{i}/state": f"ckpt {i}" for i in range(0, n + 1, 5)})
    for name, text in files.items():
        (work / name).parent.mkdir(parents=True, exist_ok=True)
        (work / name).write_text(text)
    return work


def _table1_chunk(folder: Path, done: dict[str, int], demos: bool, complete: bool = False,
                  expert: bool = False, finished: tuple[str, ...] = ()) -> Path:
    """A returned table1 chunk: the state table1_state.pack writes of such a work directory, and the log."""
    with _benchmark_script("table1_state") as ts:
        ts.pack(_table1_work(folder.with_name(folder.name + "_work"), done, demos, complete, expert), folder,
                finished=set(finished))
    (folder / "table1.log").write_text("[train] device: NVIDIA H200 x 1 in 1 process(es); run dir /x\n")
    return folder


def _names(tarball: Path) -> list[str]:
    with tarfile.open(tarball) as tar:
        return tar.getnames()


@pytest.fixture
def pc():
    with _benchmark_script("protocol_chunk") as module:
        yield module


def test_protocol_chunk_merges_in_order_and_refuses_to_go_back(pc, tmp_path):
    dest, curve = tmp_path / "protocol", tmp_path / "docs" / "curve.png"
    first = pc.take_chunk(_chunk(tmp_path / "c1", 50), dest, curve, "fresh machine", date="2026-12-14")
    assert first == dict(chunk=1, iterations=50, of=141, new_iterations=50, env_steps=50 * 512 * 200,
                         protocol_share=pytest.approx(50 * 512 * 200 / 14.4e6), finished=False)
    second = pc.take_chunk(_chunk(tmp_path / "c2", 141, "NVIDIA H200"), dest, curve, date="2026-12-15")
    assert second["chunk"] == 2 and second["new_iterations"] == 91 and second["finished"]
    assert len((dest / "metrics.jsonl").read_text().splitlines()) == 141 and curve.read_text() == "png"
    log = (dest / "train.log").read_text()
    assert "=== chunk 1 (2026-12-14, NVIDIA H100 80GB HBM3, fresh machine) ===" in log
    assert "=== chunk 2 (2026-12-15, NVIDIA H200) ===" in log and log.count("[train] iter 5/141") == 2
    with pytest.raises(SystemExit, match="refusing to go back"):
        pc.take_chunk(_chunk(tmp_path / "c3", 60), dest, curve)
    with pytest.raises(SystemExit, match="no run.tar.gz"):
        pc.take_chunk(tmp_path / "nothing", dest, curve)
    assert (dest / "train.log").read_text() == log  # a refused chunk changes nothing
    # a null horizon counts the env's own: 60 steps for the Allegro protocol
    allegro = pc.take_chunk(_chunk(tmp_path / "a1", 10, hand="allegro"), tmp_path / "allegro", curve)
    assert allegro["env_steps"] == 10 * 512 * 60


def test_table1_chunk_keeps_demos_apart_and_refuses_to_go_back(pc, tmp_path):
    dest = tmp_path / "table1"
    first = pc.take_table1_chunk(_table1_chunk(tmp_path / "c1", dict(interrep=60, mvp_glo=12), demos=True), dest,
                                 date="2026-12-18")
    assert first == dict(chunk=1, new_iterations=72, finished=False, kept={},
                         runs=dict(interrep=dict(iterations=60, of=60, env_steps=60 * 80 * 200),
                                   mvp_glo=dict(iterations=12, of=60, env_steps=12 * 80 * 200)))
    assert (dest / "demos.npz").read_text() == "demos" and (dest / "table1.md").read_text() == "| t |"
    assert len((dest / "mvp_glo" / "metrics.jsonl").read_text().splitlines()) == 12
    # one file per unfinished run with its clone and latest checkpoint; the demos on their own
    assert sorted(p.name for p in dest.glob("run*.tar.gz")) == ["run.tar.gz", "run_interrep.tar.gz",
                                                                 "run_mvp_glo.tar.gz"]
    assert "demos.npz" not in _names(dest / "run.tar.gz")
    assert {n for n in _names(dest / "run_mvp_glo.tar.gz") if n.endswith("/state")} == {
        "mvp_glo/checkpoints/0/state", "mvp_glo/checkpoints/10/state"}
    second = pc.take_table1_chunk(_table1_chunk(tmp_path / "c2", dict(interrep=60, mvp_glo=60), demos=False,
                                                complete=True, expert=True, finished=("interrep",)), dest)
    assert second["chunk"] == 2 and second["new_iterations"] == 48 and second["finished"]
    assert len(json.loads((dest / "calls.json").read_text())) == 2  # the calls' wall times, the latest record
    assert (dest / "demos.npz").read_text() == "demos" and (dest / "demos_expert.npz").read_text() == "expert"
    # a finished run travels in run.tar.gz without checkpoints, and its own file is gone
    assert sorted(p.name for p in dest.glob("run*.tar.gz")) == ["run.tar.gz", "run_mvp_glo.tar.gz"]
    main = _names(dest / "run.tar.gz")
    assert "demos_expert.npz" not in main and "interrep/metrics.jsonl" in main
    assert not any("checkpoints" in n for n in main)
    assert "=== chunk 2 (" in (dest / "table1.log").read_text()
    with pytest.raises(SystemExit, match="mvp_glo holds 0 iterations, the tracked run 60: refusing to go back"):
        pc.take_table1_chunk(_table1_chunk(tmp_path / "c3", dict(interrep=60), demos=False), dest)


def test_table1_chunk_leaves_out_unchanged_runs_and_runs_over_a_calls_limit_and_keeps_their_state(pc, tmp_path,
                                                                                                   capsys):
    """A chunk brings back MAX_TOTAL_BYTES of state at most: a run whose record equals the tracked one does not
    travel, nor a run over the limit; run.tar.gz lists both, and taking the chunk in keeps their tracked state
    (here parts of one joined file) while the run that came back advances."""
    import os
    dest = tmp_path / "table1"
    with _benchmark_script("table1_state") as ts:
        ts.MAX_FILES = 2  # chunk 1: a, b and c joined into one file beside run.tar.gz
        ts.pack(_table1_work(tmp_path / "w1", dict(a=10, b=10, c=10), demos=False), tmp_path / "c1")
        (tmp_path / "c1" / "table1.log").write_text("chunk 1\n")
        pc.take_table1_chunk(tmp_path / "c1", dest)
        assert len(list(dest.glob("run_*.tar.gz"))) == 1
        work = _table1_work(tmp_path / "w2", dict(a=10, b=20, c=20), demos=False)
        (work / "c" / "checkpoints" / "20" / "state").write_bytes(os.urandom(64 * 1024))  # gzip keeps its size
        ts.MAX_FILES, ts.MAX_TOTAL_BYTES = 7, 4096 + 32 * 1024  # room for run.tar.gz and b, not c
        files = ts.pack(work, tmp_path / "c2", tracked=dest)
        assert [f.name for f in files] == ["run.tar.gz", "run_b.tar.gz"]
        assert "c (0.1 MiB) does not fit" in capsys.readouterr().err
        with tarfile.open(files[0]) as tar:
            assert json.loads(tar.extractfile("kept.json").read()) == dict(a=10, c=20)
    (tmp_path / "c2" / "table1.log").write_text("chunk 2\n")
    got = pc.take_table1_chunk(tmp_path / "c2", dest)
    assert got["kept"] == dict(a=10, c=20) and got["new_iterations"] == 10 and set(got["runs"]) == {"b"}
    assert sorted(p.name for p in dest.glob("run*.tar.gz")) == ["run.tar.gz", "run_a.tar.gz", "run_b.tar.gz",
                                                                 "run_c.tar.gz"]
    assert "kept.json" not in _names(dest / "run.tar.gz")
    assert {n for n in _names(dest / "run_c.tar.gz") if n.endswith("/state")} == {
        "c/checkpoints/0/state", "c/checkpoints/10/state"}
    assert len((dest / "c" / "metrics.jsonl").read_text().splitlines()) == 10
    with _benchmark_script("table1_state") as ts:
        assert ts.merge(dest, tmp_path / "w3") == dict(a=10, b=20, c=10)


def test_table1_state_merges_a_state_staged_over_two_copies_and_refuses_a_missing_run(tmp_path, capsys):
    """A state that reaches the machine in two copies (run_a, then run_b beside the main file) merges into
    the same work directory as one copy; a work copy further on is kept; a run whose file never came is an
    error, not a silent restart from its clone."""
    with _benchmark_script("table1_state") as ts:
        state = tmp_path / "state"
        ts.pack(_table1_work(tmp_path / "w", dict(a=10, b=25), demos=False), state)
        for run in ("a", "b"):  # the tracked record beside the state, as protocol_chunk leaves it
            (state / run).mkdir()
            shutil.copy(tmp_path / "w" / run / "metrics.jsonl", state / run)
        first, second = tmp_path / "copy1", tmp_path / "copy2"
        for copy, runs in ((first, ("a",)), (second, ())):
            shutil.copytree(state, copy, ignore=shutil.ignore_patterns(
                *(f"run_{r}.tar.gz" for r in "ab" if r not in runs)))
        work = tmp_path / "work"
        assert ts.merge(first, work, partial=True) == dict(a=10)  # staged
        with pytest.raises(SystemExit, match=r"b \(25 iterations, here 0\).*run_b.tar.gz"):
            ts.merge(second, work)
        shutil.copy(state / "run_b.tar.gz", second)
        assert ts.merge(second, work) == dict(a=10, b=25)
        assert sorted(p.name for p in (work / "b" / "checkpoints").iterdir()) == ["0", "25"]
        assert (work / "table1.md").read_text() == "| t |"
        # a warm machine's copy further on stays
        (work / "a" / "metrics.jsonl").write_text(_metrics(15))
        assert ts.merge(state, work) == dict(a=15, b=25)
        # a run's file over the size limit leaves its clone's checkpoint to a file of its own; both merge back
        ts.MAX_FILE_BYTES = 1
        split = tmp_path / "split"
        names = sorted(p.name for p in ts.pack(tmp_path / "w", split))
        assert names == ["run.tar.gz", "run_a.clone.tar.gz", "run_a.tar.gz", "run_b.clone.tar.gz", "run_b.tar.gz"]
        assert [n for n in _names(split / "run_b.clone.tar.gz") if n.endswith("/state")] == ["b/checkpoints/0/state"]
        assert ts.merge(split, tmp_path / "work2") == dict(a=10, b=25)
        assert sorted(p.name for p in (tmp_path / "work2" / "b" / "checkpoints").iterdir()) == ["0", "25"]
        # ... also when the two files of a run reach the machine in separate copies, either first
        for first in ("run_b.clone.tar.gz", "run_b.tar.gz"):
            work3 = tmp_path / f"work3_{first}"
            for name in (first, ({"run_b.clone.tar.gz", "run_b.tar.gz"} - {first}).pop()):
                one = tmp_path / f"copy_{first}_{name}"
                one.mkdir()
                shutil.copy(split / name, one)
                ts.merge(one, work3, partial=True)
            assert sorted(p.name for p in (work3 / "b" / "checkpoints").iterdir()) == ["0", "25"]
        # more files than a call returns: the smallest are joined while a pair fits one file, else a warning
        ts.MAX_FILES = 2  # run.tar.gz and one more
        capsys.readouterr()
        assert len(ts.pack(tmp_path / "w", tmp_path / "few")) == 5  # no two files fit in 1 byte
        assert "WARNING: 5 state files, more than the 2 a call returns" in capsys.readouterr().err
        ts.MAX_FILE_BYTES = 15 * 2**20
        joined = ts.pack(tmp_path / "w", tmp_path / "joined")
        assert len(joined) == 2 and joined[0].name == "run.tar.gz"  # run_a's and run_b's files: one file
        assert joined[1].name in ("run_a.b.tar.gz", "run_b.a.tar.gz")
        assert sorted(p.name for p in (tmp_path / "joined").iterdir()) == sorted(p.name for p in joined)
        assert ts.merge(tmp_path / "joined", tmp_path / "work4") == dict(a=10, b=25)
        assert sorted(p.name for p in (tmp_path / "work4" / "b" / "checkpoints").iterdir()) == ["0", "25"]


def test_probe_ridge_recovers_a_linear_offset_and_scores_noise_as_no_information():
    """probe.py's ridge fit, on held-out samples: an offset that is a linear function of the inputs is
    read back to its noise (R^2 ~ 1, RMS ~ the noise), one that is independent of them scores R^2 ~ 0."""
    import numpy as np
    with _benchmark_script("probe") as probe:
        rng = np.random.default_rng(0)
        x = rng.normal(size=(4000, 20)) * rng.uniform(0.01, 10, 20)       # inputs of very unlike scales
        w = rng.normal(size=(20, 3)) / np.std(x, 0)[:, None] * 0.02       # offsets of ~2-5 cm
        y = x @ w + 0.1 + 0.002 * rng.normal(size=(4000, 3))              # 2 mm of noise
        model = probe._ridge(x[:2000], y[:2000], 1e-6)
        good = probe._scores(y[2000:], probe._predict(model, x[2000:]))
        assert all(r > 0.99 for r in good["r2"]) and all(0.15 < e < 0.25 for e in good["rms_cm"])
        noise = rng.normal(size=(4000, 3)) * 0.03
        bad = probe._scores(noise[2000:], probe._predict(probe._ridge(x[:2000], noise[:2000], 1.0), x[2000:]))
        assert all(abs(r) < 0.02 for r in bad["r2"]) and all(2.8 < e < 3.2 for e in bad["spread_cm"])


def test_failures_hand_lift_counts_the_grip_only_while_the_hand_is_raised():
    """failures.py's hand_lift: the arm slide's highest rise, and the mean hand parts on the object over the steps
    with the hand >= 5 cm up (NaN where it never rose that far), which tells a lost grip from a hand that stayed."""
    import numpy as np
    with _benchmark_script("failures") as failures:
        qpos = np.zeros((4, 2, 5))
        qpos[:, 0, 2] = [0.1, 0.13, 0.16, 0.2]   # rises 3, 6, 10 cm from its start
        qpos[:, 1, 2] = [0.0, 0.01, 0.02, 0.03]  # never 5 cm up
        contacts = np.array([[4, 0], [3, 1], [2, 1], [0, 1]], float)
        up = failures.hand_lift(qpos, contacts, 2)
        assert up["hand_rise_max"] == pytest.approx([0.1, 0.03])
        assert up["held_raised"][0] == pytest.approx(1.0) and np.isnan(up["held_raised"][1])  # steps 2-3: 2, 0


def test_table1_state_joins_the_smallest_file_with_the_largest_that_fits_beside_it(tmp_path):
    """Too many state files for one call: the smallest joins the largest file it fits beside (not the next
    smallest, which can leave no pair that fits), and the joined file holds both files' members."""
    import os
    with _benchmark_script("table1_state") as ts:
        files = []
        for name, kib in (("a", 1), ("b", 2), ("c", 3)):
            raw = tmp_path / name
            raw.write_bytes(os.urandom(kib * 1024))  # random bytes: gzip keeps their size
            files.append(tmp_path / f"run_{name}.tar.gz")
            with tarfile.open(files[-1], "w:gz") as tar:
                tar.add(raw, arcname=f"{name}/x")
        ts.MAX_FILE_BYTES = 5 * 1024  # a and c fit (about 4.4 KiB with their headers), b and c do not
        out = ts._join_smallest(files, 2)
        assert sorted(p.name for p in out) == ["run_a.c.tar.gz", "run_b.tar.gz"]
        assert sorted(_names(tmp_path / "run_a.c.tar.gz")) == ["a/x", "c/x"]


def test_gradient_noise_recovers_the_noise_scale_of_known_gradients():
    """K noisy estimates mu + e (e ~ N(0, c / n) per coordinate, P coordinates) have the noise scale
    n tr(Sigma_n) / |mu|^2 = P c; the estimate finds it, pooling by two halves the noise, a step along each
    batch's own gradient keeps the share |mu|^2 / (|mu|^2 + tr(Sigma_n)) of its gain on other batches, and
    pure noise shows no signal and no held-out gain."""
    import numpy as np
    with _benchmark_script("gradient_noise") as gn:
        rng = np.random.default_rng(0)
        k, p, n, c = 32, 4000, 80, 0.05  # noise scale P c = 200 trajectories
        mu = np.zeros(p)
        mu[0] = 1.0
        v = mu + rng.normal(0, np.sqrt(c / n), (k, p))
        s = gn.noise_scale(v, n)
        assert s["b_noise"] == pytest.approx(p * c, rel=0.15)
        assert s["cos"] == pytest.approx(1 / (1 + p * c / n), abs=0.05)
        assert s["cos_predicted_at"]["512"] == pytest.approx(1 / (1 + p * c / 512), abs=0.05)
        s2 = gn.noise_scale(gn.pooled(v, 2), 2 * n)
        assert s2["noise"] == pytest.approx(s["noise"] / 2, rel=0.15)
        assert gn.held_out_gain(v, v) == pytest.approx(1 / (1 + p * c / n), abs=0.05)
        noise = rng.normal(0, np.sqrt(c / n), (k, p))
        assert abs(gn.held_out_gain(noise, noise)) < 0.05
        pure = gn.noise_scale(noise, n)
        assert pure["b_noise"] is None or pure["b_noise"] > 20 * p * c
        # another estimator's steps s' on the same batches, scored on the gradients g of the first: a step twice
        # as long gains twice; of steps of one length (a KL budget, with F = I), one with a tenth of the noise
        # gains |v| / |quieter| = sqrt(1 + P c / n) / sqrt(1 + P c / 10 n) = 1.67 times more on the other batches
        assert gn.held_out_gain(v, 2 * v, s_own=v) == pytest.approx(2 * gn.held_out_gain(v, v), rel=1e-9)
        unit = lambda x: x / np.linalg.norm(x, axis=1, keepdims=True)
        quieter = mu + rng.normal(0, np.sqrt(c / (10 * n)), (k, p))
        ratio = gn.held_out_gain(v, unit(quieter), s_own=unit(v)) / gn.held_out_gain(v, unit(v))
        assert ratio == pytest.approx(np.sqrt((1 + p * c / n) / (1 + p * c / (10 * n))), rel=0.1)


def test_gradient_noise_scores_other_estimators_on_the_same_trajectories(tmp_path):
    """--estimator on a point_reach run: an estimator with the run's own settings reproduces the run's RL
    direction (its held-out gain and noise); another GAE lambda on the same trajectories takes other steps;
    an entry outside the train config is refused."""
    import train as train_cli
    run = tmp_path / "run"
    assert train_cli.main(["--task", "point_reach", "--num_envs", "8", "--iters", "2", "--out", str(run)]) == 2
    with _benchmark_script("gradient_noise") as gn:
        r = gn.main([str(run), "--num_envs", "16", "--batches", "3", "--estimator", "train.gae_lambda=0.97",
                     "--estimator", "train.gae_lambda=0.5", "--out", str(tmp_path / "gn.json")])
        with pytest.raises(SystemExit):
            gn.main([str(run), "--estimator", "env.radius=0.1"])
    same, other = r["estimators"]["train.gae_lambda=0.97"], r["estimators"]["train.gae_lambda=0.5"]
    assert same["overrides"] == {"gae_lambda": 0.97}
    assert same["held_out_gain"] == pytest.approx(r["held_out_gain"]["step_rl"], rel=1e-4)
    assert same["noise"]["16"]["noise"] == pytest.approx(r["noise"]["natural_rl"]["16"]["noise"], rel=1e-4)
    assert abs(other["held_out_gain"] - same["held_out_gain"]) > 1e-3 * abs(same["held_out_gain"])
    assert json.loads((tmp_path / "gn.json").read_text())["estimators"].keys() == r["estimators"].keys()
