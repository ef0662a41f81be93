"""Demonstration dataset: a versioned .npz with everything every feature type needs.

Layout (D demos of T steps; version DATASET_VERSION, which also reads version 1, whose f_pro is whole):
  object_names (O,) str        names of the object set the ids refer to
  object_id    (D,) int32
  qpos         (D, T, nq) f32  full physics state before each action: enough to re-render
  f_pro        (D, T, P) f32   hand/arm joint positions (the policy's proprioception); stored as
                               f_pro_tail (D, T, P - K) with f_pro_head = K where its first K columns
                               are qpos's (the joint positions: 31 % of an Adroit file, lossless)
  action       (D, T, A) f32   actions in [-1, 1]
  success      (D,) bool       met the success criterion (generated demos keep only True)
  source       (D,) str        where each demo came from (its generator: scripted_grasp_search,
                               cem_grasp_synthesis, policy); optional, default meta["generator"]
  meta         json            hand, env config, generator, per-object success rate
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from interrep_mjx.files import atomic_savez

DATASET_VERSION = 2
READABLE_VERSIONS = (1, 2)


class DemoFormatError(ValueError):
    """A file that is not a demo dataset this code reads; the message names the file."""


@dataclasses.dataclass
class DemoSet:
    object_names: list[str]
    object_id: np.ndarray
    qpos: np.ndarray
    f_pro: np.ndarray
    action: np.ndarray
    success: np.ndarray
    meta: dict
    source: np.ndarray | None = None  # (D,) str; None: every demo is of meta["generator"]

    def __len__(self) -> int:
        return int(self.object_id.shape[0])

    def sources(self) -> np.ndarray:
        """(D,) str: each demo's source."""
        if self.source is not None:
            return np.asarray(self.source, str)
        return np.full(len(self), str(self.meta.get("generator", "unknown")))

    def subset(self, idx) -> "DemoSet":
        return DemoSet(self.object_names, self.object_id[idx], self.qpos[idx], self.f_pro[idx],
                       self.action[idx], self.success[idx], self.meta, self.sources()[idx])


def shared_head(f_pro: np.ndarray, qpos: np.ndarray) -> int:
    """The largest K with f_pro[..., :K] == qpos[..., :K] exactly (0 where none)."""
    k = min(f_pro.shape[-1], qpos.shape[-1])
    same = (f_pro[..., :k] == qpos[..., :k]).reshape(-1, k).all(0)
    return int(np.argmin(np.append(same, False)))


def save_demos(path: str | os.PathLike, demos: DemoSet) -> Path:
    qpos, f_pro = demos.qpos.astype(np.float32), demos.f_pro.astype(np.float32)
    head = shared_head(f_pro, qpos)
    return atomic_savez(path, compressed=True, version=DATASET_VERSION,
                        object_names=np.array(demos.object_names), object_id=demos.object_id.astype(np.int32),
                        qpos=qpos, f_pro_head=head, f_pro_tail=f_pro[..., head:],
                        action=demos.action.astype(np.float32), success=demos.success.astype(bool),
                        meta=json.dumps(demos.meta), source=demos.sources())


ARRAYS = ("object_names", "object_id", "qpos", "action", "success", "meta")
F_PRO = {1: ("f_pro",), 2: ("f_pro_head", "f_pro_tail")}  # how each version stores f_pro


def load_demos(path: str | os.PathLike) -> DemoSet:
    """Reads a demo dataset; DemoFormatError naming the file for a missing, unreadable, other-version
    or inconsistent one (arrays missing, of other lengths, object ids outside object_names)."""
    path = Path(path)
    if not path.is_file():
        raise DemoFormatError(f"{path}: no such demo file")
    try:
        z = np.load(path, allow_pickle=False)
        version = int(z["version"])
    except Exception as e:
        raise DemoFormatError(f"{path}: not a demo dataset ({type(e).__name__}: {e})") from e
    if version not in READABLE_VERSIONS:
        raise DemoFormatError(f"{path}: dataset version {version}, this code reads "
                              f"{', '.join(map(str, READABLE_VERSIONS))}")
    missing = [k for k in ARRAYS + F_PRO[version] if k not in z.files]
    if missing:
        raise DemoFormatError(f"{path}: not a demo dataset (no {', '.join(missing)})")
    try:
        meta = json.loads(str(z["meta"]))
    except json.JSONDecodeError:
        meta = None
    if not isinstance(meta, dict):
        raise DemoFormatError(f"{path}: its meta is not a JSON object")
    qpos = z["qpos"]
    if version == 1:
        f_pro = z["f_pro"]
    else:
        head = int(z["f_pro_head"])
        f_pro = np.concatenate([qpos[..., :head], z["f_pro_tail"]], -1) if qpos.ndim == 3 else z["f_pro_tail"]
    d = DemoSet([str(s) for s in z["object_names"]], z["object_id"], qpos, f_pro, z["action"],
                z["success"], meta, z["source"] if "source" in z.files else None)
    trajectories = (d.qpos, d.f_pro, d.action)
    n = d.object_id.shape[0] if d.object_id.ndim == 1 else -1
    t = d.qpos.shape[1] if d.qpos.ndim == 3 else -1
    if (n < 0 or any(a.shape != (n,) for a in (d.success, d.sources()))
            or any(a.ndim != 3 or a.shape[:2] != (n, t) for a in trajectories)):
        shapes = ", ".join(f"{k} {np.shape(getattr(d, k))}"
                           for k in ("object_id", "success", "source", "qpos", "f_pro", "action"))
        raise DemoFormatError(f"{path}: arrays of inconsistent shapes ({shapes}); expected object_id, success "
                              "and source (D,), qpos, f_pro and action (D, T, size)")
    if len(d) and not (0 <= d.object_id.min() and d.object_id.max() < len(d.object_names)):
        raise DemoFormatError(f"{path}: object ids outside the {len(d.object_names)} object_names")
    return d


def remap_objects(demos: DemoSet, names: list[str]) -> DemoSet:
    """Re-indexes object ids to another object list; demos of objects not in it are dropped."""
    index = {n: i for i, n in enumerate(names)}
    keep = np.array([demos.object_names[i] in index for i in demos.object_id])
    if not keep.any():
        raise DemoFormatError(f"no demo is of an object in {names[:5]}...")
    d = demos.subset(np.flatnonzero(keep))
    d.object_id = np.array([index[demos.object_names[i]] for i in d.object_id], np.int32)
    d.object_names = list(names)
    return d


MERGE_KEYS = ("hand", "horizon", "physics", "action_mapping", "scene")  # meta entries every merged set must share
UNRECORDED = {"action_mapping": {"arm_action": "absolute"}}  # what files that predate an entry mean by it


def merge_demos(sets: list[DemoSet], names: list[str] | None = None) -> DemoSet:
    """One DemoSet of several (e.g. synthesised and policy demos): object ids re-indexed to the union
    of their objects (first appearance order), each demo's source kept; the sets must share hand,
    horizon, physics, action mapping and scene (DemoFormatError naming the entry otherwise) and the
    episode length."""
    if not sets:
        raise DemoFormatError("no demo sets to merge")
    first = sets[0].meta
    for d in sets[1:]:
        for k in MERGE_KEYS:
            a, b = (m.get(k, UNRECORDED.get(k)) for m in (first, d.meta))
            if a != b:
                raise DemoFormatError(f"demo sets differ in {k}: {a!r} and {b!r}")
        if d.qpos.shape[1:] != sets[0].qpos.shape[1:]:
            raise DemoFormatError(f"demo sets differ in episode shape: {sets[0].qpos.shape[1:]} and {d.qpos.shape[1:]}")
    names = list(names or dict.fromkeys(n for d in sets for n in d.object_names))
    parts = [remap_objects(d, names) for d in sets if len(d)]
    if not parts:
        raise DemoFormatError("every demo set to merge is empty")
    cat = lambda k: np.concatenate([getattr(d, k) for d in parts])
    source = np.concatenate([d.sources() for d in parts])
    meta = {k: first.get(k) for k in MERGE_KEYS}
    meta.update(generator="merged", sources={str(s): int((source == s).sum()) for s in np.unique(source)},
                parts=[d.meta for d in sets])
    return DemoSet(names, cat("object_id"), cat("qpos"), cat("f_pro"), cat("action"), cat("success"), meta, source)
