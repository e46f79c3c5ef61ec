"""Scenes: validated, engine-free descriptions of what to simulate."""
from .loader import dump_scene_toml, load_scene, preset_names, preset_summaries
from .materials import Material, library
from .model import EFFECTS, BedScene, PairScene, SceneModel
from .validate import resolve_material, scene_to_dict, validate_scene

__all__ = ["BedScene", "EFFECTS", "Material", "PairScene", "SceneModel", "dump_scene_toml",
           "library", "load_scene", "preset_names", "preset_summaries", "resolve_material",
           "scene_to_dict", "validate_scene"]
