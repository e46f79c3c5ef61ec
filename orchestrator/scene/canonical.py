"""The canonical form of a scene for its case id: fields added after schema 1 are left out
while they hold their default.

A case id hashes the resolved scene (:func:`orchestrator.rundir.case_id`).  Hashing every field,
defaults included, would give every finished case a new id each time a field with a default is
added, and re-run it.  The rule, so that finished work survives upgrades:

* The fields that existed when the id schema was last set (``CASE_SCHEMA`` in
  :mod:`orchestrator.rundir`; their paths are listed per scene kind in ``id_fields_v1.txt``)
  are always hashed, as they always were, so today's ids are exactly those of run roots
  written before this rule (no migration needed).
* Any other field is hashed only when its value differs from its default.  A new field must
  therefore default to the behaviour before it existed (the project's rule for new fields),
  and its default must never change afterwards.
* Changing the meaning or the default of an existing field is a new schema: bump
  ``CASE_SCHEMA`` (every id changes; old cases are re-run) and regenerate the list with
  :func:`field_paths` (``python -m orchestrator.scene.canonical > id_fields_v2.txt``).

Paths are dotted, with ``[]`` for the items of a list of sections and ``*`` for the values
of a table of sections (``contact.pairs[].friction``, ``materials.*.density``).
"""
from __future__ import annotations

import sys
import typing
from functools import lru_cache
from importlib import resources
from typing import Any

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

#: The frozen field list of the current id schema.
FIELDS_FILE = "id_fields_v1.txt"


def _sections(annotation: Any) -> list[tuple[str, type[BaseModel]]]:
    """``(suffix, model)`` for every section type an annotation can hold: ``""`` for a
    section, ``"[]"`` for a list of them, ``".*"`` for a table of them."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [("", annotation)]
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is list:
        return [("[]" + s, m) for s, m in _sections(args[0])] if args else []
    if origin is dict:
        return [(".*" + s, m) for s, m in _sections(args[1])] if len(args) == 2 else []
    out: list[tuple[str, type[BaseModel]]] = []
    for arg in args:  # Union, Optional, Annotated
        out += _sections(arg)
    return out


def field_paths(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Every field path of a scene model class (sections recursed), sorted."""
    out: list[str] = []
    for name, info in model.model_fields.items():
        path = f"{prefix}{name}"
        out.append(path)
        for suffix, sub in _sections(info.annotation):
            out += field_paths(sub, f"{path}{suffix}.")
    return sorted(set(out))


@lru_cache(maxsize=1)
def baseline() -> frozenset[str]:
    """``"kind path"`` entries of the fields always hashed (the current schema's list)."""
    text = resources.files("orchestrator.scene").joinpath(FIELDS_FILE).read_text()
    return frozenset(line.strip() for line in text.splitlines()
                     if line.strip() and not line.startswith("#"))


def _default(info: Any) -> Any:
    value = info.get_default(call_default_factory=True)
    return PydanticUndefined if value is PydanticUndefined else _plain(value)


def _plain(value: Any) -> Any:
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json", exclude_none=True)
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _prune(model: BaseModel, data: dict[str, Any], kind: str, prefix: str,
           keep: frozenset[str]) -> None:
    """Remove from ``data`` (``model`` dumped) the fields outside ``keep`` at their default."""
    for name, info in type(model).model_fields.items():
        if name not in data:
            continue
        path = f"{prefix}{name}"
        value = getattr(model, name)
        if f"{kind} {path}" not in keep:
            default = _default(info)
            if default is not PydanticUndefined and _plain(value) == default:
                del data[name]
                continue
        if isinstance(value, BaseModel):
            _prune(value, data[name], kind, f"{path}.", keep)
        elif isinstance(value, list):
            for item, sub in zip(value, data[name]):
                if isinstance(item, BaseModel):
                    _prune(item, sub, kind, f"{path}[].", keep)
        elif isinstance(value, dict):
            for key, item in value.items():
                if isinstance(item, BaseModel):
                    _prune(item, data[name][key], kind, f"{path}.*.", keep)


def canonical_scene(scene: BaseModel, keep: frozenset[str] | None = None) -> dict[str, Any]:
    """The scene's canonical data for its case id: the resolved scene (``None`` dropped)
    without the fields added since the schema's list while they hold their default."""
    data = scene.model_dump(mode="json", exclude_none=True)
    _prune(scene, data, str(getattr(scene, "kind")), "", baseline() if keep is None else keep)
    return data


def _main() -> None:
    """Print the field list of today's models (for a new schema's ``id_fields_vN.txt``)."""
    from .model import SceneModel

    print("# scene fields hashed into case ids at every value: 'kind path' per line")
    for cls in typing.get_args(SceneModel):
        kind = typing.get_args(cls.model_fields["kind"].annotation)[0]
        for path in field_paths(cls):
            print(f"{kind} {path}")


if __name__ == "__main__":
    _main()
    sys.exit(0)
