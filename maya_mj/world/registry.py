"""The scenes by name: each one's config type and map builder. Every command, backend and
environment looks a scene up here, so that a new scene is one entry."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields

from maya_mj.record.cli import check_field_types
from maya_mj.world.hd_map import HDMap
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban

SCENES = {"highway": (HighwayConfig, build_highway), "urban": (UrbanConfig, build_urban)}


def scene_config_type(name: str) -> type:
    """The config dataclass of scene ``name``; a ValueError naming the scenes if none."""
    if name not in SCENES:
        raise ValueError(f"scene={name!r} is not a scene; have {sorted(SCENES)}")
    return SCENES[name][0]


def build_scene_map(name: str, options: Mapping | None = None) -> HDMap:
    """The HD map of scene ``name``, with those of ``options`` its config takes (only
    those keys are read: a run's whole config may be passed)."""
    config_type = scene_config_type(name)
    options = options or {}
    chosen = {f.name: options[f.name] for f in fields(config_type) if f.name in options}
    check_field_types(config_type, chosen)
    config = config_type(**chosen)
    return SCENES[name][1](config)
