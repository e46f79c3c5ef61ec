"""Where scene data comes from: TOML files, bundled presets, Python dicts, ``--set`` overrides.

The lowest layer of scene loading: it parses and overrides raw data and validates nothing
(:mod:`.validate` does; :mod:`.loader` joins the two).
"""
from __future__ import annotations

import copy
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import SceneError

_INDEX = re.compile(r"^(?P<key>[^\[\]]+)(?:\[(?P<idx>\d+)\])?$")


def preset_names() -> list[str]:
    """Names of the bundled scene presets."""
    folder = resources.files("orchestrator.scene").joinpath("presets")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> Path:
    """Path of a bundled preset by name."""
    return Path(str(resources.files("orchestrator.scene").joinpath("presets", f"{name}.toml")))


def preset_summaries() -> list[tuple[str, str, str]]:
    """``(name, kind, description)`` for every bundled preset."""
    out = []
    for name in preset_names():
        data = tomllib.loads(preset_path(name).read_text())
        out.append((name, str(data.get("kind", "?")), str(data.get("description", ""))))
    return out


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors into a :class:`SceneError` naming the file."""
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise SceneError([("<file>", str(path), f"not valid TOML: {err}")], str(path)) from err
    except OSError as err:
        raise SceneError([("<file>", str(path), f"cannot be read: {err.strerror}")], str(path)) from err


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``FIELD=VALUE``; VALUE is read as a TOML value (``0.5``, ``true``, ``[1, 2]``,
    ``"text"``), and as a bare string when it is not one."""
    if "=" not in text:
        raise SceneError([("--set", text, "expected FIELD=VALUE, e.g. contact.friction=0.3")])
    field, raw = text.split("=", 1)
    field, raw = field.strip(), raw.strip()
    if not field:
        raise SceneError([("--set", text, "empty field name")])
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return field, value


def apply_override(data: dict[str, Any], field: str, value: Any) -> None:
    """Set ``data`` at the dotted path ``field`` (``a.b[2].c``), creating tables as needed."""
    parts = field.split(".")
    node: Any = data
    for depth, part in enumerate(parts):
        m = _INDEX.match(part)
        if not m:
            raise SceneError([(field, value, f"'{part}' is not a valid path element")])
        key, idx = m.group("key"), m.group("idx")
        last = depth == len(parts) - 1
        if not isinstance(node, dict):
            raise SceneError([(field, value, f"'{'.'.join(parts[:depth])}' is not a table")])
        if idx is None:
            if last:
                node[key] = value
            else:
                node = node.setdefault(key, {})
        else:
            seq = node.get(key)
            i = int(idx)
            if not isinstance(seq, list) or i >= len(seq):
                raise SceneError([(field, value, f"'{key}' has no element {i}")])
            if last:
                seq[i] = value
            else:
                node = seq[i]


def names_a_file(path: Path) -> bool:
    """Whether a scene or campaign source means a file: a ``.toml`` name, or an existing file
    (a folder of that name, such as a run root's ``runs/bed-quick/``, does not hide the
    preset by that name)."""
    return path.suffix == ".toml" or path.is_file()


def resolve_source(source: str | Path, base_dir: Path | None = None) -> str | Path:
    """Where a scene named by ``source`` (a TOML path or a preset name) is read from: a
    relative path from ``base_dir`` (the folder of the file that names it; None: the current
    directory); an absolute path, and a preset name that is no file there
    (:func:`names_a_file`), as given."""
    path = Path(source)
    if base_dir is None or path.is_absolute():
        return source
    candidate = Path(base_dir) / path
    if names_a_file(candidate):
        return candidate
    return source


def source_dir(source: str | Path | dict[str, Any], base_dir: Path | None = None) -> Path | None:
    """The folder relative paths inside the scene read from ``source`` resolve from: a file's
    own folder (absolute), the presets' folder for a preset, ``base_dir`` for a dict."""
    if isinstance(source, dict):
        return base_dir
    path = Path(source)
    if names_a_file(path):
        return path.resolve().parent
    return preset_path(str(source)).parent


def scene_data(source: str | Path | dict[str, Any]) -> tuple[dict[str, Any], str]:
    """Raw scene data and a label for messages, from a path, a preset name or a dict."""
    if isinstance(source, dict):
        return copy.deepcopy(source), "<dict>"
    path = Path(source)
    if names_a_file(path):
        return read_toml(path), str(path)
    if str(source) in preset_names():
        return read_toml(preset_path(str(source))), f"preset '{source}'"
    raise SceneError([("SCENE", str(source),
                       f"neither a TOML file nor a bundled preset ({', '.join(preset_names())})")])
