"""Validated string types for everything a scene or campaign file can put into a deck, a file
name or a command line.

Scene and campaign files are untrusted input: they travel between colleagues and are written
by scripts.  Every string field of the models is one of the types below, so that no value can
carry a line break, a control or bidirectional-override character, a LIGGGHTS variable
(``${x}``, ``$(expr)``, ``v_x``), a comment (``#``), a line continuation (``&``) or a path
outside the folder it is meant for.  Each type is a pydantic ``Annotated`` string whose
validator raises ``ValueError`` with the reason; pydantic adds the field's path, so a refused
value is reported as ``field = value: reason``.

Types
-----
SafeName
    Names that become identifiers, directory names or deck words: scene, material and campaign
    names, material keys, step names, dump columns.  ``[A-Za-z0-9][A-Za-z0-9_.-]*``, at most
    :data:`NAME_MAX` characters, no ``v_``/``c_``/``f_`` prefix (LIGGGHTS' variable, compute
    and fix references).
SafeText
    Free text that is stored but never executed (descriptions, sources): printable characters
    only (no control, format or bidi characters, no line breaks), no ``$``, backtick or
    backslash, at most :data:`TEXT_MAX` characters.
SafeRelPath
    A preset name or the path of a scene file that is read (never written): ``/``-separated
    :data:`SafeName`-like parts, no ``..`` (a relative path stays below the folder it is
    resolved from), no ``~``, at most :data:`PATH_MAX` characters.  Absolute paths are
    accepted because tests and scripts name generated bed scenes that way; the file they name
    is validated as a scene like any other, and nothing is ever written through it (outputs go
    to fixed names under the case directory).
SafeFieldPath
    A dotted scene field path as used by ``--set`` and campaign variations
    (``contact.friction``, ``container.hi[2]``, ``materials.my-glass.density``).
SafeOverride
    ``FIELD=VALUE`` with a :data:`SafeFieldPath` field and a printable value (the value is
    validated again by the scene model once applied).
"""
from __future__ import annotations

import re
import unicodedata
from typing import Annotated, Any

from pydantic import AfterValidator

#: Longest name, characters (it names directories and deck identifiers).
NAME_MAX = 80
#: Longest free text, characters.
TEXT_MAX = 1000
#: Longest relative path, characters.
PATH_MAX = 255

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_REFERENCE_PREFIX = re.compile(r"^[vcf]_", re.IGNORECASE)
_PATH_PART = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
_FIELD_PART = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]*(\[\d{1,6}\])?")
_TEXT_FORBIDDEN = frozenset("$`\\")


_CONTROL_NAMES = {"\n": "LINE FEED", "\r": "CARRIAGE RETURN", "\t": "TAB", "\x00": "NUL"}


def _describe(ch: str) -> str:
    """A character for a message: its code point and Unicode name."""
    name = _CONTROL_NAMES.get(ch) or unicodedata.name(ch, "")
    return f"U+{ord(ch):04X} {name or 'control character'} ({unicodedata.category(ch)})"


def unprintable(text: str) -> str | None:
    """The first character of ``text`` that is not printable (control, format, bidi override,
    line or paragraph separator, any whitespace but the space), described, or ``None``."""
    for ch in text:
        if ch != " " and not ch.isprintable():
            return _describe(ch)
    return None


def _check_printable(text: str, what: str) -> None:
    bad = unprintable(text)
    if bad is not None:
        raise ValueError(f"{what} must not contain control, format or line-break characters "
                         f"(found {bad})")


def check_name(value: str) -> str:
    """Validate a :data:`SafeName`; return it unchanged."""
    _check_printable(value, "a name")
    if not value:
        raise ValueError("a name must not be empty")
    if len(value) > NAME_MAX:
        raise ValueError(f"a name may have at most {NAME_MAX} characters (has {len(value)})")
    if not _NAME.fullmatch(value):
        raise ValueError("a name may contain letters A-Z a-z, digits, '_', '.', '-' only and "
                         "must start with a letter or digit (it becomes a directory name and "
                         "a word of the LIGGGHTS deck)")
    if _REFERENCE_PREFIX.match(value):
        raise ValueError("a name must not start with 'v_', 'c_' or 'f_' (LIGGGHTS reads those "
                         "as references to variables, computes and fixes)")
    return value


def check_text(value: str) -> str:
    """Validate a :data:`SafeText`; return it unchanged."""
    if len(value) > TEXT_MAX:
        raise ValueError(f"text may have at most {TEXT_MAX} characters (has {len(value)})")
    _check_printable(value, "text")
    bad = sorted(_TEXT_FORBIDDEN.intersection(value))
    if bad:
        raise ValueError(f"text must not contain {' '.join(repr(c) for c in bad)} "
                         "(shell and LIGGGHTS substitution characters)")
    return value


def check_rel_path(value: str) -> str:
    """Validate a :data:`SafeRelPath`; return it unchanged."""
    _check_printable(value, "a path")
    if not value:
        raise ValueError("a path must not be empty")
    if len(value) > PATH_MAX:
        raise ValueError(f"a path may have at most {PATH_MAX} characters (has {len(value)})")
    if value.startswith("~") or re.match(r"^[A-Za-z]:", value):
        raise ValueError("must be a preset name or a file path ('~' and drive letters are "
                         "refused)")
    parts = value.split("/")
    if value.startswith("/"):  # an absolute path to a scene file: read, never written
        parts = parts[1:]
    if any(p in ("", ".", "..") for p in parts):
        raise ValueError("a path must not contain '..', '.' or empty parts (it must stay "
                         "inside the folder it is resolved from)")
    for p in parts:
        if not _PATH_PART.fullmatch(p):
            raise ValueError(f"path part {p!r} may contain letters A-Z a-z, digits, '_', '.', "
                             "'-' only")
    return value


def check_field_path(value: str) -> str:
    """Validate a :data:`SafeFieldPath`; return it unchanged."""
    _check_printable(value, "a field path")
    if not value or len(value) > PATH_MAX:
        raise ValueError(f"a field path must have 1 to {PATH_MAX} characters")
    for part in value.split("."):
        if not _FIELD_PART.fullmatch(part):
            raise ValueError(f"field path part {part!r} is not a field name (letters, digits, "
                             "'_', '-', optionally followed by an index [N])")
    return value


def check_override(value: str) -> str:
    """Validate a :data:`SafeOverride` (``FIELD=VALUE``); return it unchanged."""
    if len(value) > TEXT_MAX:
        raise ValueError(f"an override may have at most {TEXT_MAX} characters (has {len(value)})")
    _check_printable(value, "an override")
    field, sep, _ = value.partition("=")
    if not sep:
        raise ValueError("expected FIELD=VALUE, e.g. contact.friction=0.3")
    check_field_path(field.strip())
    return value


def check_plain_data(value: Any, where: str = "") -> Any:
    """Refuse unprintable or overlong strings anywhere in nested campaign data (keys and
    values); return ``value`` unchanged.  Everything else is checked by the scene model."""
    if isinstance(value, str):
        if len(value) > TEXT_MAX:
            raise ValueError(f"{where or 'a string'} has {len(value)} characters; at most "
                             f"{TEXT_MAX}")
        _check_printable(value, where or "a string")
    elif isinstance(value, dict):
        for k, v in value.items():
            check_plain_data(k, where)
            check_plain_data(v, where)
    elif isinstance(value, (list, tuple)):
        for v in value:
            check_plain_data(v, where)
    return value


#: Largest magnitude of a real number in a scene (SI units): beyond it products of a few
#: fields overflow double precision.
REAL_MAX = 1e30
#: Smallest non-zero magnitude of a real number in a scene.
REAL_MIN = 1e-30
#: Largest integer (LIGGGHTS reads counts, steps and seeds as 32-bit integers).
INT_MAX = 2**31 - 1


def check_magnitude(value: Any) -> Any:
    """Refuse numbers (also inside lists) outside every physical scale; return ``value``.

    Reals must be 0 or of magnitude in [:data:`REAL_MIN`, :data:`REAL_MAX`]; integers at most
    :data:`INT_MAX` in magnitude.
    """
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and abs(value) > INT_MAX:
        raise ValueError(f"must be at most {INT_MAX} in magnitude (a 32-bit integer)")
    if isinstance(value, float) and value != 0.0 and not REAL_MIN <= abs(value) <= REAL_MAX:
        raise ValueError(f"magnitude must be 0 or between {REAL_MIN:g} and {REAL_MAX:g} "
                         "(SI units; beyond that products of fields overflow)")
    if isinstance(value, (list, tuple)):
        for v in value:
            check_magnitude(v)
    return value


SafeName = Annotated[str, AfterValidator(check_name)]
SafeText = Annotated[str, AfterValidator(check_text)]
SafeRelPath = Annotated[str, AfterValidator(check_rel_path)]
SafeFieldPath = Annotated[str, AfterValidator(check_field_path)]
SafeOverride = Annotated[str, AfterValidator(check_override)]
PlainData = Annotated[Any, AfterValidator(check_plain_data)]
PlainTable = Annotated[dict[str, Any], AfterValidator(check_plain_data)]
