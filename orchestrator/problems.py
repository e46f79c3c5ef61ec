"""Pydantic validation errors as the ``(field, value, reason)`` triples of
:class:`~orchestrator.errors.ProblemsError`, for scenes and campaigns alike.

Each input format decides how a pydantic location reads as a dotted path (which parts are
union tags to drop, whether keys holding dots are quoted) and may reword some reasons; the rest
(missing values, nested tables shown as ``{...}``, unknown keys) is the same everywhere.
"""
from __future__ import annotations

from typing import Any, Callable

from pydantic import ValidationError

#: The value shown for a required field that is absent.
MISSING = "<missing>"
#: The reason given for a key the schema does not know.
UNKNOWN_KEY = "unknown field (misspelt, or not part of this section)"

Problem = tuple[str, object, str]
#: Rewrites one problem, given the pydantic error it came from (``None``: keep it).
Adjust = Callable[[dict[str, Any], Problem], Problem | None]


def dotted_path(loc: tuple[Any, ...], *, skip: Callable[[Any], bool] = lambda part: False,
                quote_dots: bool = False, empty: str = "<input>") -> str:
    """A pydantic location as a dotted path: ``("a", 0, "b")`` -> ``a[0].b``.

    Parameters
    ----------
    loc
        The error's ``loc``.
    skip
        True for parts to leave out (discriminated-union tags, type names).
    quote_dots
        Write a key that holds a dot in double quotes (``grid."contact.friction"``).
    empty
        The path of an error on the whole input.
    """
    out = ""
    for part in loc:
        if skip(part):
            continue
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            text = f'"{part}"' if quote_dots and "." in str(part) else str(part)
            out += ("." if out else "") + text
    return out or empty


def validation_problems(err: ValidationError, path: Callable[[tuple[Any, ...]], str], *,
                        unknown_key: str = UNKNOWN_KEY, adjust: Adjust | None = None,
                        unique: bool = False) -> list[Problem]:
    """One ``(field, value, reason)`` triple per error of ``err``.

    Parameters
    ----------
    err
        The pydantic error.
    path
        Location -> dotted field path (usually :func:`dotted_path` with the format's options).
    unknown_key
        The reason given for keys the schema forbids.
    adjust
        Called with each error and its triple; returns the triple to report.
    unique
        Report each (field, reason) once (a union of types repeats an error per member).
    """
    seen: set[tuple[str, str]] = set()
    out: list[Problem] = []
    for e in err.errors(include_url=False):
        value: object = MISSING if e["type"] == "missing" else e.get("input")
        reason = unknown_key if e["type"] == "extra_forbidden" else e["msg"]
        problem: Problem = (path(tuple(e["loc"])), value, reason)
        if adjust is not None:
            problem = adjust(e, problem) or problem
        field, value, reason = problem
        if isinstance(value, dict):
            value = "{...}"
        if unique and (field, reason) in seen:
            continue
        seen.add((field, reason))
        out.append((field, value, reason))
    return out
