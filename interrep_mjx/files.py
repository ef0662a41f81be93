"""Crash- and concurrency-safe file writes for the caches (processed objects, demo sets)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def atomic_savez(path: str | os.PathLike, compressed: bool = False, **arrays) -> Path:
    """np.savez(path, **arrays) through a temporary file of this process, then an atomic rename:
    an interrupted run never leaves a half-written file, and two processes filling the same cache
    entry at once (parallel test workers, several runs) both end with a whole one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp.npz")
    (np.savez_compressed if compressed else np.savez)(tmp, **arrays)
    os.replace(tmp, path)
    return path
