"""dem-orchestrator: validated scenes, LIGGGHTS decks, a numba JKR kernel, one post-processor.

The Python API mirrors the command line::

    from orchestrator import load_scene, run
    result = run("bed-quick")            # a preset name, a TOML path, a dict or a scene
    print(result.metrics["porosity"])
"""
from .version import __version__

from .api import Result, render, run  # noqa: E402
from .scene import load_scene  # noqa: E402
from . import kinds  # noqa: E402,F401  (registers the scene kinds)

__all__ = ["Result", "__version__", "load_scene", "render", "run"]
