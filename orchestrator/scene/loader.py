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
                      preset_summaries, read_toml, scene_data, source_dir)
from .validate import base_dir_of, load_source, scene_to_dict


def load_scene(source: str | Path | dict[str, Any] | SceneModel,
               overrides: list[str] | None = None, base_dir: str | Path | None = None
               ) -> SceneModel:
    """Load and validate a scene.

    Parameters
    ----------
    source
        A TOML path, a preset name, a dict, or an already validated scene.
    overrides
        ``FIELD=VALUE`` strings applied by dotted path before validation.
    base_dir
        Where the relative paths of a dict's scene (an impact's ``bed.scene``) resolve from
        (None: the current directory).  A TOML file's resolve from its own folder, a preset's
        from the presets' folder, a validated scene's from where they did before.
    """
    base = Path(base_dir) if base_dir is not None else None
    if isinstance(source, (str, Path, dict)):
        return load_source(source, overrides, base_dir=base)
    return load_source(scene_to_dict(source), overrides, f"scene '{source.name}'",
                       base_dir=base_dir_of(source) if base is None else base)


def dump_scene_toml(scene: SceneModel) -> str:
    """The resolved scene as TOML text."""
    return tomli_w.dumps(scene_to_dict(scene))
