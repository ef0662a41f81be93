"""Every example runs (tiny sizes; the test objects, 3 worlds and 48 px as in test_env and test_render,
so the compile cache can serve their step and render programs)."""

import sys
from pathlib import Path

import numpy as np

from conftest import TEST_OBJECTS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))
SMALL = ["--objects", ",".join(TEST_OBJECTS), "--num-slots", "2"]


def test_random_rollout_video(tmp_path):
    import random_rollout_video
    out = tmp_path / "r.gif"
    state = random_rollout_video.main(SMALL + ["--worlds", "3", "--steps", "4", "--size", "48", "--out", str(out)])
    assert out.stat().st_size > 0 and np.isfinite(np.asarray(state.reward)).all()


def test_render_batch_grid(tmp_path):
    import render_batch_grid
    out = tmp_path / "g.png"
    label = render_batch_grid.main(SMALL + ["--worlds", "3", "--size", "48", "--out", str(out)])
    assert out.is_file() and (np.asarray(label) == 1).any()


def test_features_example():
    import features_interrep_vs_mvpglo
    feats, visible = features_interrep_vs_mvpglo.main(SMALL + ["--worlds", "3", "--size", "48", "--encoder", "random"])
    assert feats["interrep"].shape == feats["mvp_glo"].shape == (3, 384)
    # where hand and object are both visible InterRep pools local patches, not the global token
    for i in np.flatnonzero(visible):
        assert not np.allclose(feats["interrep"][i], feats["mvp_glo"][i])


def test_custom_encoder_train():
    import custom_encoder_train
    m = custom_encoder_train.main(SMALL + ["--worlds", "2", "--iters", "2", "--size", "32", "--horizon", "10"])
    assert np.isfinite(np.asarray(m["episode_return"])).all()


def test_new_object_folder(tmp_path):
    import new_object_folder
    from interrep_mjx.assets.procedural import default_object_meshes
    meshes = default_object_meshes()
    for name in TEST_OBJECTS:  # the test objects, as files: same hulls, same compiled program
        meshes[name].export(tmp_path / f"{name}.obj")
    objects, state = new_object_folder.main(["--folder", str(tmp_path), "--num-slots", "2"])
    assert [o.name for o in objects] == sorted(TEST_OBJECTS)
    assert np.isfinite(np.asarray(state.data.qpos)).all()


def test_readme_library_snippet(monkeypatch):
    """The README's library snippet runs as written, at the tests' sizes (3 worlds, 48 px, the test objects,
    2 hull slots: the programs the other tests compile) and with a random-init encoder."""
    import re

    from interrep_mjx import default_objects
    readme = (EXAMPLES.parent / "README.md").read_text()
    code = re.search(r"## As a library\s+```python\n(.*?)```", readme, re.S).group(1)
    for old, new in [("n, size = 16, 224", "n, size = 3, 48"),
                     ('make_env("adroit_grasp")',
                      'make_env("adroit_grasp", default_objects(names=TEST_OBJECTS), dict(num_slots=2))')]:
        assert code.count(old) == 1, f"the README snippet no longer holds {old!r}"
        code = code.replace(old, new)
    monkeypatch.setenv("INTERREP_MJX_WEIGHTS", str(EXAMPLES / "no-such-weights"))  # random init, whatever is installed
    scope = {"default_objects": default_objects, "TEST_OBJECTS": TEST_OBJECTS}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["rgb"].shape == (3, 48, 48, 3) and scope["tokens"].shape == (3, 10, 384)
    assert scope["f_inter"].shape == (3, 384) and np.isfinite(np.asarray(scope["f_inter"])).all()
