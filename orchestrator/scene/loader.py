"""Loading scenes: TOML files, bundled presets, Python dicts, and ``--set`` overrides.

The sources are read by :mod:`.sources` and validated by :mod:`.validate`; this module is the
entry point that joins them (and writes a resolved scene back as TOML).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import tomli_w

from .model import SceneModel
from .sources import (apply_override, parse_override, preset_names, preset_path,  # noqa: F401
                      preset_summaries, read_toml, scene_data)
from .validate import load_source, scene_to_dict


def load_scene(source: str | Path | dict[str, Any] | SceneModel,
               overrides: list[str] | None = None) -> SceneModel:
    """Load and validate a scene.

    Parameters
    ----------
    source
        A TOML path, a preset name, a dict, or an already validated scene.
    overrides
        ``FIELD=VALUE`` strings applied by dotted path before validation.
    """
    if isinstance(source, (str, Path, dict)):
        return load_source(source, overrides)
    return load_source(scene_to_dict(source), overrides, f"scene '{source.name}'")


def dump_scene_toml(scene: SceneModel) -> str:
    """The resolved scene as TOML text."""
    return tomli_w.dumps(scene_to_dict(scene))
