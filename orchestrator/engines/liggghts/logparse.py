"""Reading what LIGGGHTS says: ERROR and WARNING lines, thermo rows, the version banner."""
from __future__ import annotations

import re
from dataclasses import dataclass, field

_VERSION = re.compile(r"LIGGGHTS \(Version ([^,)]+)")
_ERROR = re.compile(r"^ERROR(?: on proc \d+)?: ?(.*)$")
_WARNING = re.compile(r"^WARNING: ?(.*)$")
_LOST = re.compile(r"Lost atoms: original (\d+) current (\d+)")
_DANGEROUS = re.compile(r"^Dangerous builds = (\d+)")
_SOURCE = re.compile(r"\s*\(\.?/?src/[^)]*\)\s*$")


def parse_version(text: str) -> str | None:
    """The version from LIGGGHTS' banner, e.g. ``'LIGGGHTS-PUBLIC 3.8.0'``."""
    m = _VERSION.search(text)
    return m.group(1).strip() if m else None


def _clean(message: str) -> str:
    return _SOURCE.sub("", message).strip()


def first_error(text: str) -> tuple[int, str] | None:
    """``(line index, full ERROR line)`` of the first error, or ``None``."""
    for i, line in enumerate(text.splitlines()):
        if _ERROR.match(line.strip()):
            return i, line.strip()
    return None


def warnings_from(text: str) -> list[str]:
    """Distinct warnings (continuation lines joined), with a repeat count when repeated."""
    lines = text.splitlines()
    found: list[str] = []
    for i, line in enumerate(lines):
        m = _WARNING.match(line.strip())
        if not m:
            continue
        msg = m.group(1).strip()
        j = i + 1
        while j < len(lines) and lines[j].startswith("\t"):
            msg += " " + lines[j].strip()
            j += 1
        found.append(_clean(msg))
    for line in lines:
        d = _DANGEROUS.match(line.strip())
        if d and int(d.group(1)) > 0:
            found.append(f"{d.group(1)} dangerous neighbour-list builds (raise the skin or lower dt)")
    return collapse_numeric_variants(found)


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def collapse_numeric_variants(messages: list[str]) -> list[str]:
    """One line per message shape: messages that differ only in their numbers collapse into
    the one with the largest first number, with a repeat count ("time-step is 4.2 % of hertz
    time (x312, largest shown)")."""
    groups: dict[str, list[str]] = {}
    for m in messages:
        groups.setdefault(_NUMBER.sub("#", m), []).append(m)
    out = []
    for items in groups.values():
        if len(items) == 1:
            out.append(items[0])
            continue

        def first_number(msg: str) -> float:
            found = _NUMBER.search(msg)
            return float(found.group()) if found else 0.0

        worst = max(items, key=first_number)
        same = all(i == items[0] for i in items)
        out.append(f"{worst} (x{len(items)}{'' if same else ', largest shown'})")
    return out


def lost_atoms(text: str) -> int:
    """Atoms lost according to LIGGGHTS' ``Lost atoms`` warnings (the largest loss reported)."""
    worst = 0
    for m in _LOST.finditer(text):
        worst = max(worst, int(m.group(1)) - int(m.group(2)))
    return worst


def deck_line_before_error(log_text: str, deck_text: str) -> tuple[str | None, int | None]:
    """The deck command LIGGGHTS was executing when it stopped, and its 1-based line number.

    LIGGGHTS echoes each input command into its log file before executing it, so the last
    echoed line before the ERROR that also appears in the deck is the culprit.
    """
    err = first_error(log_text)
    if err is None:
        return None, None
    deck_lines = [ln.strip() for ln in deck_text.splitlines()]
    log_lines = log_text.splitlines()[: err[0]]
    for line in reversed(log_lines):
        s = line.strip()
        if s and s in deck_lines:
            return s, deck_lines.index(s) + 1
    return None, None


@dataclass
class Thermo:
    """Thermo rows: column names and rows of floats."""

    columns: list[str] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)

    def last(self, column: str) -> float | None:
        """The last value of a column, or ``None``."""
        if column not in self.columns or not self.rows:
            return None
        return self.rows[-1][self.columns.index(column)]


def parse_thermo(text: str) -> Thermo:
    """Thermo rows from a screen or log text (header lines start with ``Step``)."""
    th = Thermo()
    header: list[str] | None = None
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            header = header if header else None
            continue
        if parts[0] == "Step":
            header = parts
            if not th.columns:
                th.columns = parts
            continue
        if header is not None and len(parts) == len(header):
            try:
                row = [float(p) for p in parts]
            except ValueError:
                continue
            if header == th.columns:
                th.rows.append(row)
    return th


_STEP_LINE = re.compile(r"^\s*(\d+)\s+\d+\s")


def last_step(text_tail: str) -> int | None:
    """The step of the last thermo row in a piece of screen output (for progress)."""
    step = None
    for line in text_tail.splitlines():
        m = _STEP_LINE.match(line)
        if m:
            step = int(m.group(1))
    return step
