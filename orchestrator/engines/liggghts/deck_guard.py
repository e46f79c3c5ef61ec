"""Defence in depth for rendered LIGGGHTS decks.

The scene model already refuses unsafe strings (:mod:`orchestrator.scene.safe`).  Two more
layers make sure that no value, whatever its origin, can add a command to a deck:

1. :func:`harden` gives the Jinja environment a ``finalize`` hook that refuses any
   interpolated value holding a line break, a control or format character, or one of the
   characters LIGGGHTS treats specially inside a line (``$`` substitution, ``#`` comment,
   ``&`` continuation, quotes).  The text of a parent block (``{{ super() }}``) is template
   text, not a value, and passes.
2. :func:`check_deck` reads the rendered deck line by line (after LIGGGHTS' own rules:
   comments stripped, ``&`` continuations joined) and accepts only the commands the bundled
   templates use, with their file arguments relative to the run directory.  ``shell``,
   ``include``, ``python``, ``variable ... getenv|python|file|atomfile|internal``, ``jump``
   to another file and output paths outside the run directory are refused.

Both raise :class:`DeckRefusedError`, a scene error: the case is refused before it runs.
"""
from __future__ import annotations

import re
import shlex
import unicodedata
from typing import Any

import jinja2
from jinja2.runtime import Context

from ...errors import ImpossibleCombinationError

#: Characters no interpolated value may hold (besides control and format characters).
FORBIDDEN_IN_VALUES = frozenset("$#&\"'`\\;\n\r")

#: Commands the templates use.
ALLOWED_COMMANDS = frozenset({
    "atom_modify", "atom_style", "boundary", "communicate", "compute", "create_atoms",
    "create_box", "dump", "dump_modify", "fix", "group", "hard_particles", "soft_particles",
    "if", "jump", "label", "neigh_modify", "neighbor", "newton", "next", "pair_coeff",
    "pair_style", "print", "processors", "read_data", "region", "run", "set", "thermo",
    "thermo_modify", "thermo_style", "timestep", "undump", "unfix", "units", "variable",
    "velocity", "write_restart",
})
#: ``variable NAME STYLE ...`` styles the templates use (``getenv``, ``python``, ``file``,
#: ``atomfile``, ``internal``, ``format`` and the rest are refused).
ALLOWED_VARIABLE_STYLES = frozenset({"equal", "string", "loop", "atom"})
#: ``fix ID GROUP STYLE`` and ``compute ID GROUP STYLE`` styles the templates use.
ALLOWED_STYLES = {
    "fix": frozenset({"check/timestep/gran", "gravity", "insert/pack", "mesh/surface",
                      "nve/sphere", "particledistribution/discrete/numberbased",
                      "particletemplate/sphere", "print", "property/global", "wall/gran"}),
    "compute": frozenset({"erotate/sphere", "ke/atom", "reduce"}),
}
_PATH = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


class DeckRefusedError(ImpossibleCombinationError):
    """A rendered deck (or a value for it) failed the deck guard."""


def _refuse(line: str | None, reason: str) -> None:
    raise DeckRefusedError([("<deck>", line, reason)])


def finalize(value: Any) -> Any:
    """Jinja ``finalize``: pass numbers and safe strings, refuse anything else."""
    if isinstance(value, _TemplateText) or value is None or isinstance(value, (int, float)):
        return value
    text = str(value)
    for ch in text:
        if ch in FORBIDDEN_IN_VALUES or (ch != " " and not ch.isprintable()):
            name = unicodedata.name(ch, unicodedata.category(ch))
            _refuse(text, f"a value interpolated into the deck holds U+{ord(ch):04X} {name}, "
                          "which could end, comment out or substitute into a LIGGGHTS command")
    return value


class _TemplateText(str):
    """Rendered template text (a parent block), exempt from :func:`finalize`."""


class _TrustedBlock:
    """``super()`` of a block: renders the parent block and marks the text as template text."""

    def __init__(self, reference: Any):
        self._reference = reference

    def __call__(self) -> _TemplateText:
        return _TemplateText(self._reference())


class GuardedContext(Context):
    """A Jinja context whose ``super()`` output is marked as template text."""

    def super(self, name: str, current: Any) -> Any:  # noqa: D102 - Jinja's hook
        ref = super().super(name, current)
        return ref if isinstance(ref, jinja2.Undefined) else _TrustedBlock(ref)


def harden(env: jinja2.Environment) -> jinja2.Environment:
    """Install :func:`finalize` and :class:`GuardedContext` on a deck environment (before any
    template is loaded); returns ``env``."""
    env.finalize = finalize
    env.context_class = GuardedContext
    return env


# ---------------------------------------------------------------------------------------------
# line-by-line allow-list

def logical_lines(text: str) -> list[tuple[int, str]]:
    """``(line number, command)`` pairs: ``#`` outside quotes starts a comment, blank lines
    are skipped.  The templates never continue a line with ``&`` nor quote with triple quotes;
    both are refused, so that the guard and LIGGGHTS cannot read a line differently."""
    out: list[tuple[int, str]] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.rstrip()
        if line.endswith("&"):
            _refuse(f"line {lineno}: {line}", "line continuation '&' is not allowed")
        if '"""' in line:
            _refuse(f"line {lineno}: {line}", "triple quotes are not allowed")
        command = _strip_comment(line).strip()
        if command:
            out.append((lineno, command))
    return out


def _strip_comment(line: str) -> str:
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line


def _words(lineno: int, command: str) -> list[str]:
    try:
        return shlex.split(command, posix=True)
    except ValueError as err:
        _refuse(f"line {lineno}: {command}", f"unbalanced quotes ({err})")
    return []  # unreachable


def _check_path(lineno: int, command: str, path: str) -> None:
    if not _PATH.fullmatch(path):
        _refuse(f"line {lineno}: {command}",
                f"file {path!r} must be a plain file name inside the run directory")


def _check_files(lineno: int, command: str, words: list[str]) -> None:
    """File arguments of the commands that read or write files."""
    cmd = words[0]
    if cmd == "dump" and len(words) > 5:
        _check_path(lineno, command, words[5])
    elif cmd in ("write_restart", "read_data") and len(words) > 1:
        _check_path(lineno, command, words[1])
    elif cmd in ("fix", "print"):
        for i, w in enumerate(words[:-1]):
            if w in ("file", "append"):
                _check_path(lineno, command, words[i + 1])
        if cmd == "print" and "universe" in words:
            _refuse(f"line {lineno}: {command}", "print to the universe screen is not allowed")


def _if_commands(words: list[str]) -> list[str]:
    """The commands of ``if "cond" then "c1" "c2" [elif "cond" "c" ...] [else "c" ...]``."""
    out: list[str] = []
    expect_condition = True
    for w in words[1:]:
        if expect_condition:
            expect_condition = False
        elif w == "elif":
            expect_condition = True
        elif w not in ("then", "else"):
            out.append(w)
    return out


def check_command(lineno: int, command: str, nested: bool = False) -> None:
    """Refuse one logical deck command unless the allow-list admits it."""
    words = _words(lineno, command)
    if not words:
        return
    cmd = words[0]
    where = f"line {lineno}: {command}"
    if cmd not in ALLOWED_COMMANDS:
        _refuse(where, f"command {cmd!r} is not one the bundled templates use")
    if cmd == "variable" and (len(words) < 3 or words[2] not in ALLOWED_VARIABLE_STYLES):
        style = words[2] if len(words) > 2 else None
        _refuse(where, f"variable style {style!r} is not allowed (only "
                       f"{', '.join(sorted(ALLOWED_VARIABLE_STYLES))})")
    if cmd in ALLOWED_STYLES and (len(words) < 4 or words[3] not in ALLOWED_STYLES[cmd]):
        style = words[3] if len(words) > 3 else None
        _refuse(where, f"{cmd} style {style!r} is not one the bundled templates use")
    if cmd == "jump" and (len(words) < 2 or words[1] != "SELF"):
        _refuse(where, "jump may only go to a label in the same deck (SELF)")
    if cmd == "if":
        if nested:
            _refuse(where, "an if inside an if is not allowed")
        for inner in _if_commands(words):
            check_command(lineno, inner, nested=True)
    _check_files(lineno, command, words)


def check_deck(text: str) -> str:
    """Check every command of a rendered deck against the allow-list; return ``text``.

    Raises
    ------
    DeckRefusedError
        Naming the deck line and the reason.
    """
    bad = next((ch for ch in text if ch not in "\n\t" and not ch.isprintable()), None)
    if bad is not None:
        _refuse(None, f"the deck holds the unprintable character U+{ord(bad):04X}")
    for lineno, command in logical_lines(text):
        check_command(lineno, command)
    return text
