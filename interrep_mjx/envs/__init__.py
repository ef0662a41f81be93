"""Environments: a registry of Playground-style single-world MJX envs."""

from __future__ import annotations

from typing import Callable, Sequence

import ml_collections

from interrep_mjx.assets.pipeline import ObjectAsset
from interrep_mjx.envs.base import MjxEnv, State
from interrep_mjx.envs import drawer, grasp, point
from interrep_mjx.envs.hands import HANDS

_REGISTRY: dict[str, tuple[Callable, Callable]] = {
    "adroit_grasp": (grasp.default_config, grasp.GraspEnv),
    "allegro_grasp": (grasp.allegro_config, grasp.GraspEnv),
    "drawer_open": (drawer.default_config, lambda objects, config: drawer.DrawerEnv(config)),
    "point_reach": (point.default_config, lambda objects, config: point.PointReach(config)),
}
# envs that bring their own objects (make_env's objects argument is unused)
_OWN_OBJECTS = ("drawer_open", "point_reach")


def uses_object_set(name: str) -> bool:
    """False for envs that bring their own objects (make_env's objects argument is unused)."""
    return name not in _OWN_OBJECTS


def env_names() -> list[str]:
    return sorted(_REGISTRY)


def default_config(name: str) -> ml_collections.ConfigDict:
    """The default ConfigDict of a registered env."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown env {name!r}; have {env_names()}")
    return _REGISTRY[name][0]()


def make_env(name: str, objects: Sequence[ObjectAsset] | None = None,
             config: ml_collections.ConfigDict | dict | None = None) -> MjxEnv:
    """Builds a registered env. objects: default = the embedded procedural set.
    config: a ConfigDict, or a dict of overrides of the env's default config."""
    cfg = default_config(name)
    if isinstance(config, ml_collections.ConfigDict):
        cfg = config
    elif config:
        cfg.update(config)
    if objects is None and uses_object_set(name):
        from interrep_mjx.assets import default_objects
        objects = default_objects()
    return _REGISTRY[name][1](objects, cfg)


__all__ = ["HANDS", "MjxEnv", "State", "default_config", "env_names", "make_env", "uses_object_set"]
