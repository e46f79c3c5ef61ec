"""Placeholders ``${steps.<step>.<path>}``: how a later step refers to an earlier step's result.

A placeholder is substituted into any string of a step's scene (after the variations are
applied, before validation).  ``<path>`` is a dotted path into the earlier case's
``result.json`` (``run_dir``, ``case_id``, ``metrics.restitution_normal``, ``timestep.dt``, ...).
When a string is exactly one placeholder the value keeps its type (a number stays a number);
inside a longer string it is formatted with ``str``.  ``$${`` writes a literal ``${``.
``${campaign.name}`` is the campaign's name.
"""
from __future__ import annotations

import re
from typing import Any, Callable, Iterator

PATTERN = re.compile(r"(?<!\$)\$\{([^{}]+)\}")
_WHOLE = re.compile(r"^\$\{([^{}]+)\}$")
_ELEMENT = re.compile(r"^(?P<key>[^\[\]]+)(?:\[(?P<idx>\d+)\])?$")

Lookup = Callable[[str], Any]
"""Turns the inside of a placeholder (``steps.bed.run_dir``) into its value."""


class PlaceholderError(LookupError):
    """A placeholder cannot be resolved; the message names the placeholder and why."""


def references(text: str) -> list[str]:
    """The insides of every placeholder in ``text``."""
    return [m.group(1).strip() for m in PATTERN.finditer(text)]


def walk_strings(data: Any, prefix: str = "") -> Iterator[tuple[str, str]]:
    """``(dotted path, string)`` for every string inside nested dicts and lists."""
    if isinstance(data, str):
        yield prefix, data
    elif isinstance(data, dict):
        for key, value in data.items():
            yield from walk_strings(value, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from walk_strings(value, f"{prefix}[{i}]")


def placeholder_fields(data: Any) -> dict[str, list[str]]:
    """Dotted paths of the strings holding placeholders, with the references in each."""
    return {path: refs for path, text in walk_strings(data) if (refs := references(text))}


def step_references(data: Any) -> set[str]:
    """Names of the steps referred to (``${steps.NAME...}``) anywhere in ``data``."""
    out = set()
    for _, refs in placeholder_fields(data).items():
        for ref in refs:
            parts = ref.split(".")
            if parts[0] == "steps" and len(parts) >= 2:
                out.add(parts[1])
    return out


def substitute(data: Any, lookup: Lookup) -> Any:
    """A copy of ``data`` with every placeholder replaced through ``lookup``."""
    if isinstance(data, str):
        return _substitute_text(data, lookup)
    if isinstance(data, dict):
        return {key: substitute(value, lookup) for key, value in data.items()}
    if isinstance(data, list):
        return [substitute(value, lookup) for value in data]
    return data


def _substitute_text(text: str, lookup: Lookup) -> Any:
    whole = _WHOLE.match(text)
    if whole and "$${" not in text:
        return lookup(whole.group(1).strip())
    if not PATTERN.search(text):
        return text.replace("$${", "${")
    out = PATTERN.sub(lambda m: str(lookup(m.group(1).strip())), text)
    return out.replace("$${", "${")


def get_path(data: Any, dotted: str) -> Any:
    """The value at a dotted path (``a.b[2].c``) of nested dicts and lists.

    Raises
    ------
    KeyError
        Naming the first element that is missing and what was there instead.
    """
    node = data
    done: list[str] = []
    for part in dotted.split("."):
        m = _ELEMENT.match(part)
        if not m:
            raise KeyError(f"'{part}' is not a valid path element")
        key, idx = m.group("key"), m.group("idx")
        if not isinstance(node, dict) or key not in node:
            have = sorted(node) if isinstance(node, dict) else type(node).__name__
            where = ".".join(done) or "the result"
            raise KeyError(f"{where} has no '{key}' (has: {have})")
        node = node[key]
        if idx is not None:
            if not isinstance(node, list) or int(idx) >= len(node):
                raise KeyError(f"'{key}' has no element {idx}")
            node = node[int(idx)]
        done.append(part)
    return node
