"""Streaming reader for LAMMPS/LIGGGHTS ``dump custom`` text files.

Format (one frame; LAMMPS may put ``ITEM: UNITS`` and ``ITEM: TIME`` first)::

    ITEM: TIMESTEP
    1000
    ITEM: NUMBER OF ATOMS
    2
    ITEM: BOX BOUNDS pp ff fm            (triclinic: ITEM: BOX BOUNDS xy xz yz pp pp pp)
    0 0.1                                (triclinic: xlo_bound xhi_bound xy)
    0 0.1
    0 0.2
    ITEM: ATOMS id type x y z vx vy vz radius
    1 1 0.01 0.02 0.03 0 0 -0.5 0.003
    2 1 ...

What the reader accepts
-----------------------
* any columns in any order, many frames per file, the atom count changing
  between frames (including 0: the header is followed directly by the next
  frame), any boundary flags, the triclinic form, trailing blanks and CRLF;
* gzip-compressed files (detected from the magic bytes, whatever the suffix);
* one-file-per-frame series: a glob (``"post/dump.*"``, ``"dump*.liggghts"``) or
  a list of paths; files are ordered by the timestep of their first frame.

How it reads
------------
Iterating a :class:`DumpReader` streams.  A plain file is memory-mapped: frame
boundaries are found with ``mmap.find`` and each atom block is parsed in place
(no copy of the text); the pages of a frame are released
(``madvise(MADV_DONTNEED)``) once it is parsed, so resident memory stays at
about one frame whatever the file size.  A gzip file is decompressed in 16 MiB
chunks, holding one frame's text plus one chunk.  The frame index (byte
offset, line, timestep and header of every frame) is built lazily -- by
``len()``, ``reader[i]``, ``frame_at(t)`` or as a by-product of a full
iteration -- and gives random access by seeking to the frame.  (In a ``.gz``
file a backward seek decompresses again from the start.)  Note that
``list(reader)`` calls ``len()`` first (an index pass over the headers);
:func:`read_dump` does not.

Each atom block is parsed by one call of a compiled parser
(:mod:`orchestrator.post._fastparse`) over the block's bytes, exact to the last
bit (``%.17g`` text round-trips), split over threads for blocks above 4 MiB.
A block with words in it (e.g. the LAMMPS ``element`` column) falls back to a
vectorised ``bytes.split`` path; those columns come back as ``str`` arrays.
Columns are views of one column-major table per frame (integer columns are
converted copies).

Faults
------
* a truncated last frame (killed run, file still being written): a
  :class:`~orchestrator.post.errors.TruncatedDumpWarning`, and all complete frames;
* a corrupt header or atom line: :class:`~orchestrator.post.errors.DumpHeaderError` /
  :class:`~orchestrator.post.errors.DumpAtomsError` with file name and line number;
* an empty file: :class:`~orchestrator.post.errors.EmptyDumpError`; a file that is
  not a text dump: :class:`~orchestrator.post.errors.NotADumpError`.
"""

from __future__ import annotations

import glob as _glob
import gzip
import mmap
import os
import re
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from . import _fastparse
from .errors import (
    DumpAtomsError,
    DumpHeaderError,
    EmptyDumpError,
    NotADumpError,
    TimestepNotFoundError,
    TruncatedDumpWarning,
)
from .frame import INTEGER_COLUMNS, Box, Frame

__all__ = ["DumpReader", "FrameHeader", "IndexEntry", "expand_sources", "is_glob", "iter_dump", "read_dump"]

CHUNK_BYTES = 16 << 20
_TS_ITEM = b"ITEM: TIMESTEP"
_NEXT_TS = b"\nITEM: TIMESTEP"
_PRE_ITEMS = (b"ITEM: TIME", b"ITEM: UNITS")  # LAMMPS writes these before TIMESTEP
_GZIP_MAGIC = b"\x1f\x8b"
_PAGE = mmap.PAGESIZE


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class FrameHeader:
    """Everything in a frame before its atom lines.

    Attributes
    ----------
    timestep : int
    natoms : int
        Declared number of atom lines.
    box : Box
    columns : tuple of str
        Names from the ``ITEM: ATOMS`` line (duplicates get ``_2``, ``_3`` ...).
    time : float or None
        ``ITEM: TIME`` (LAMMPS ``dump_modify time yes``).
    units : str or None
        ``ITEM: UNITS`` (LAMMPS ``dump_modify units yes``).
    size : int
        Bytes of the header (offset of the first atom line in the frame).
    lines : int
        Lines of the header.
    """

    timestep: int
    natoms: int
    box: Box | None
    columns: tuple[str, ...]
    time: float | None
    units: str | None
    size: int
    lines: int


@dataclass(frozen=True)
class IndexEntry:
    """Where one frame lives: file, byte offset, size, first line and header."""

    file: int
    offset: int
    size: int
    line: int
    header: FrameHeader

    @property
    def timestep(self) -> int:
        return self.header.timestep


class _Truncated(Exception):
    """Internal: the frame ends before it is complete (only legal at end of file)."""

    def __init__(self, line: int, why: str):
        super().__init__(why)
        self.line = line
        self.why = why


# ----------------------------------------------------------------------------- sources


def is_glob(source: str | os.PathLike) -> bool:
    """True when ``source`` is a glob pattern rather than an existing path."""
    s = os.fspath(source)
    return any(ch in s for ch in "*?[") and not os.path.exists(s)


def expand_sources(source) -> list[Path]:
    """Paths named by ``source``: a path, a glob pattern, or an iterable of either.

    Raises
    ------
    FileNotFoundError
        If a path does not exist or a pattern matches nothing.
    """
    if isinstance(source, (str, os.PathLike)):
        items = [source]
    else:
        items = list(source)
    paths: list[Path] = []
    for item in items:
        if is_glob(item):
            matches = sorted(_glob.glob(os.fspath(item)))
            matches = [m for m in matches if os.path.isfile(m)]
            if not matches:
                raise FileNotFoundError(f"no file matches {os.fspath(item)!r}")
            paths.extend(Path(m) for m in matches)
        else:
            p = Path(item)
            if not p.is_file():
                raise FileNotFoundError(f"no such dump file: {p}")
            paths.append(p)
    return paths


def _open_binary(path: Path) -> IO[bytes]:
    """Open ``path`` for binary reading, transparently gunzipping."""
    f = open(path, "rb")
    magic = f.read(2)
    f.seek(0)
    if magic == _GZIP_MAGIC:
        f.close()
        return gzip.open(path, "rb")
    return f


# ----------------------------------------------------------------------------- header


def _line_at(buf, pos: int, end: int) -> tuple[bytes, int, bool]:
    """(line without EOL, position after it, whether it ended with a newline) in ``buf[:end]``."""
    e = buf.find(b"\n", pos, end)
    if e < 0:
        return bytes(buf[pos:end]).rstrip(b"\r"), end, False
    return bytes(buf[pos:e]).rstrip(b"\r"), e + 1, True


def _dedupe(names: list[str]) -> tuple[str, ...]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        if n in seen:
            seen[n] += 1
            out.append(f"{n}_{seen[n]}")
        else:
            seen[n] = 1
            out.append(n)
    return tuple(out)


def _parse_box(item: str, lines: list[bytes], path, line0: int) -> Box:
    words = item.split()[3:]  # after "ITEM: BOX BOUNDS"
    triclinic = words[:3] == ["xy", "xz", "yz"]
    if words[:1] == ["abc"]:
        raise DumpHeaderError(path, "general triclinic boxes ('ITEM: BOX BOUNDS abc origin') are not supported", line0)
    flags = words[3:] if triclinic else words
    if flags and len(flags) != 3:
        raise DumpHeaderError(path, f"expected 3 boundary flags after 'ITEM: BOX BOUNDS', found {flags}", line0)
    boundary = tuple(flags) if flags else None
    want = 3 if triclinic else 2
    bounds = np.empty((3, 2))
    tilt = np.empty(3) if triclinic else None
    for k, raw in enumerate(lines):
        parts = raw.split()
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            vals = []
        if len(vals) != want:
            what = "'lo hi tilt'" if triclinic else "'lo hi'"
            raise DumpHeaderError(path, f"expected {want} numbers ({what}) on box line {k + 1}, "
                                  f"found {raw.decode(errors='replace')!r}", line0 + 1 + k)
        bounds[k] = vals[:2]
        if tilt is not None:
            tilt[k] = vals[2]
    return Box.from_bounds(bounds, tilt, boundary)


def parse_header(buf, start: int, end: int, path, line0: int) -> FrameHeader:
    """Parse the header of the frame that starts at ``buf[start]``.

    Parameters
    ----------
    buf : bytes, mmap or bytearray
        Holds the frame in ``buf[start:end]``.
    start, end : int
        Byte range of the frame (its first ITEM line up to the next frame).
    path : str or Path
        For messages.
    line0 : int
        1-based line number of ``buf[start]`` in the file.

    Raises
    ------
    DumpHeaderError
        Corrupt header.
    _Truncated
        The range ends inside the header.
    """
    pos = start
    line = line0
    timestep = natoms = None
    box = None
    time = units = None

    def value_line(item: str) -> tuple[str, int]:
        nonlocal pos, line
        raw, pos2, complete = _line_at(buf, pos, end)
        if not complete:
            raise _Truncated(line, f"file ends inside the header ({item})")
        pos = pos2
        line += 1
        return raw.decode(errors="replace").strip(), line - 1

    while True:
        if pos >= end:
            raise _Truncated(line, "file ends before 'ITEM: ATOMS'")
        raw, pos2, complete = _line_at(buf, pos, end)
        text = raw.decode(errors="replace").strip()
        if not text:  # tolerate blank lines between items
            if not complete:
                raise _Truncated(line, "file ends before 'ITEM: ATOMS'")
            pos, line = pos2, line + 1
            continue
        if not text.startswith("ITEM:"):
            raise DumpHeaderError(path, f"expected an 'ITEM:' line, found {text[:60]!r}", line)
        item_line = line
        if not complete:
            raise _Truncated(line, f"file ends inside {text[:40]!r}")
        pos, line = pos2, line + 1
        if text.startswith("ITEM: ATOMS"):
            names = text.split()[2:]
            if not names:
                raise DumpHeaderError(path, "'ITEM: ATOMS' lists no columns", item_line)
            missing = [n for n, v in (("ITEM: TIMESTEP", timestep), ("ITEM: NUMBER OF ATOMS", natoms),
                                      ("ITEM: BOX BOUNDS", box)) if v is None]
            if missing:
                raise DumpHeaderError(path, f"'ITEM: ATOMS' before {', '.join(missing)}", item_line)
            return FrameHeader(timestep, natoms, box, _dedupe(names), time, units, pos - start, line - line0)
        if timestep is not None and text in ("ITEM: TIMESTEP", "ITEM: TIME", "ITEM: UNITS"):
            raise DumpHeaderError(path, f"{text!r} of a new frame before this frame's 'ITEM: ATOMS' "
                                  f"(timestep {timestep})", item_line)
        if text == "ITEM: TIMESTEP":
            v, vl = value_line(text)
            try:
                timestep = int(v.split()[0]) if v else int("x")
            except ValueError:
                raise DumpHeaderError(path, f"expected an integer timestep after 'ITEM: TIMESTEP', found {v!r}", vl) from None
        elif text == "ITEM: NUMBER OF ATOMS":
            v, vl = value_line(text)
            try:
                natoms = int(v)
            except ValueError:
                raise DumpHeaderError(path, f"expected an integer atom count after 'ITEM: NUMBER OF ATOMS', found {v!r}", vl) from None
            if natoms < 0:
                raise DumpHeaderError(path, f"negative atom count {natoms}", vl)
        elif text.startswith("ITEM: BOX BOUNDS"):
            box_lines = []
            for _ in range(3):
                raw, pos2, complete = _line_at(buf, pos, end)
                if not complete:
                    raise _Truncated(line, "file ends inside the box bounds")
                box_lines.append(raw)
                pos, line = pos2, line + 1
            box = _parse_box(text, box_lines, path, item_line)
        elif text == "ITEM: TIME":
            v, vl = value_line(text)
            try:
                time = float(v)
            except ValueError:
                raise DumpHeaderError(path, f"expected a number after 'ITEM: TIME', found {v!r}", vl) from None
        elif text == "ITEM: UNITS":
            units, _ = value_line(text)
        else:
            raise DumpHeaderError(
                path, f"unexpected {text[:60]!r}; expected one of ITEM: TIMESTEP, NUMBER OF ATOMS, "
                f"BOX BOUNDS, ATOMS (dump custom format)", item_line)


# ----------------------------------------------------------------------------- atoms


def _as_int(col: np.ndarray, name: str, path, line0: int) -> np.ndarray:
    as_int = col.astype(np.int64)
    bad = np.flatnonzero(as_int != col)
    if bad.size:
        raise DumpAtomsError(path, f"column {name!r} must hold integers, found {col[bad[0]]!r}", line0 + int(bad[0]))
    return as_int


def _columns_from_table(values: np.ndarray, header: FrameHeader, path, line0: int) -> dict[str, np.ndarray]:
    """Name the rows of the column-major (ncols * N,) table; integer columns become int64."""
    table = values.reshape(len(header.columns), header.natoms)
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header.columns):
        col = table[j]
        cols[name] = _as_int(col, name, path, line0) if name in INTEGER_COLUMNS else col
    return cols


def _slow_columns(block: bytes, header: FrameHeader, path, line0: int) -> dict[str, np.ndarray]:
    """Blocks with words (e.g. ``element``): C-level split, then per-column conversion."""
    names = header.columns
    tokens = block.split()
    if len(tokens) != header.natoms * len(names):
        _raise_bad_line(block, header, path, line0)
    table = np.array(tokens, dtype=bytes).reshape(header.natoms, len(names))
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        raw = table[:, j]
        try:
            col = raw.astype(np.float64)
        except ValueError:
            cols[name] = raw.astype(str)
            continue
        cols[name] = _as_int(col, name, path, line0) if name in INTEGER_COLUMNS else col
    return cols


def _raise_bad_line(block: bytes, header: FrameHeader, path, line0: int):
    """Error path only: find the first line with the wrong number of values."""
    ncols = len(header.columns)
    for k, raw in enumerate(block.split(b"\n")):
        parts = raw.split()
        if parts and len(parts) != ncols:
            raise DumpAtomsError(path, f"atom line has {len(parts)} values, expected {ncols} "
                                 f"({' '.join(header.columns)})", line0 + k)
    raise DumpAtomsError(path, f"atom block does not hold {header.natoms} lines of {ncols} values", line0)


def parse_atoms(buf, start: int, end: int, header: FrameHeader, path, line0: int, at_eof: bool,
                threads: int) -> dict[str, np.ndarray]:
    """Parse the atom block ``buf[start:end]`` of a frame into columns.

    ``line0`` is the file line of ``buf[start]``.  Raises :class:`_Truncated`
    when the block is incomplete and ``at_eof``, :class:`DumpAtomsError` otherwise.
    """
    ncols, n = len(header.columns), header.natoms
    if n == 0:
        if bytes(buf[start:end]).strip():
            raise DumpAtomsError(path, "atom lines after 'ITEM: NUMBER OF ATOMS' 0", line0)
        return {name: np.empty(0, dtype=np.int64 if name in INTEGER_COLUMNS else np.float64)
                for name in header.columns}
    if end <= start or buf[end - 1:end] != b"\n":
        buf, start, end = bytes(buf[start:end]) + b"\n", 0, end - start + 1  # rare: no final EOL
    res = _fastparse.parse_numbers(buf, start, end, ncols, n, threads)
    S = _fastparse.ParseStatus
    if res.error == S.BAD_TOKEN_COUNT:
        if at_eof and bytes(buf[start:end]).rstrip().count(b"\n") == res.error_line:
            raise _Truncated(line0 + res.error_line, "last atom line is incomplete")
        raise DumpAtomsError(path, f"atom line has {res.error_tokens} values, expected {ncols} "
                             f"({' '.join(header.columns)})", line0 + res.error_line)
    if res.error == S.OVERFLOW:
        raise DumpAtomsError(path, f"more than the declared {n} atom lines "
                             f"(timestep {header.timestep})", line0 + res.error_line)
    if res.error == S.TOO_MANY_FALLBACKS:
        return _slow_columns(bytes(buf[start:end]), header, path, line0)
    if res.nlines < n:
        if at_eof:
            raise _Truncated(line0 + res.nlines, f"{res.nlines} of {n} atom lines")
        nl = int(_fastparse.count_newlines(np.frombuffer(buf, np.uint8, end - start, start)))
        raise DumpAtomsError(path, f"timestep {header.timestep} declares {n} atoms but has "
                             f"{res.nlines} atom lines", line0 + nl)
    values = res.values
    for s, e, k in res.fallback:
        try:
            values[k] = float(buf[start + s:start + e])
        except ValueError:
            return _slow_columns(bytes(buf[start:end]), header, path, line0)
    return _columns_from_table(values, header, path, line0)


_NON_BLANK = re.compile(rb"\S")


def parse_atoms_open(buf, start: int, header: FrameHeader, path, line0: int) -> tuple[dict[str, np.ndarray], int, int]:
    """Parse the atom block starting at ``buf[start]`` without knowing where it ends.

    The compiled parser reads ``header.natoms`` lines and stops at the next
    ``ITEM:`` line (no search for the next frame first).  ``buf`` must end with
    ``b"\\n"`` and the frame must have atoms.

    Returns
    -------
    columns, end, lines
        The columns, the offset in ``buf`` where the next frame starts (or the
        end of ``buf``) and the number of lines of the block.
    """
    n_buf = len(buf)
    ncols, n = len(header.columns), header.natoms
    res = _fastparse.parse_numbers(buf, start, n_buf, ncols, n, 1, stop_at_item=True)
    S = _fastparse.ParseStatus
    stop = start + res.stop
    if res.error == S.SHORT:
        raise DumpAtomsError(path, f"timestep {header.timestep} declares {n} atoms but has "
                             f"{res.nlines} atom lines", line0 + res.error_line)
    if res.error == S.BAD_TOKEN_COUNT:
        if _NON_BLANK.search(buf, stop, n_buf) is None:
            raise _Truncated(line0 + res.error_line, "last atom line is incomplete")
        raise DumpAtomsError(path, f"atom line has {res.error_tokens} values, expected {ncols} "
                             f"({' '.join(header.columns)})", line0 + res.error_line)
    if res.error == S.OVERFLOW:
        raise DumpAtomsError(path, f"more than the declared {n} atom lines "
                             f"(timestep {header.timestep})", line0 + res.error_line)
    if res.error == S.OK and res.nlines < n:
        raise _Truncated(line0 + res.error_line, f"{res.nlines} of {n} atom lines")
    values = res.values
    slow = res.error == S.TOO_MANY_FALLBACKS
    if not slow:
        for s, e, k in res.fallback:
            try:
                values[k] = float(buf[start + s:start + e])
            except ValueError:
                slow = True
                break
    if slow:  # words in the block: find its end, then the exact split-based path
        j = buf.find(_NEXT_TS, start - 1)
        end = n_buf if j < 0 else _frame_start_before(buf, j + 1)
        cols = _slow_columns(bytes(buf[start:end]), header, path, line0)
        return cols, end, _lines_in(buf, start, end)
    return _columns_from_table(values, header, path, line0), stop, res.error_line


# ----------------------------------------------------------------------------- frames in a buffer


def parse_frame(buf, start: int, end: int, path, line0: int, at_eof: bool, threads: int = 1,
                header: FrameHeader | None = None) -> Frame:
    """Parse the whole frame ``buf[start:end]`` (from its first ITEM line to the next frame)."""
    if header is None:
        header = parse_header(buf, start, end, path, line0)
    cols = parse_atoms(buf, start + header.size, end, header, path, line0 + header.lines, at_eof, threads)
    return Frame(header.timestep, header.box, cols, header.time, f"{path}@{start}")


def _frame_start_before(buf, j: int) -> int:
    """Move a frame start at ``buf[j]`` (an ``ITEM: TIMESTEP`` line) back over
    the ``ITEM: TIME``/``ITEM: UNITS`` items LAMMPS writes before it."""
    while j > 0:
        e = j - 1  # the '\n' ending the value line
        s_val = buf.rfind(b"\n", 0, e) + 1
        if s_val <= 0:
            break
        s_item = buf.rfind(b"\n", 0, s_val - 1) + 1
        item = bytes(buf[s_item:s_val - 1]).strip()
        if item in _PRE_ITEMS:
            j = s_item
        else:
            break
    return j


def _check_start(head: bytes, path) -> None:
    """Raise EmptyDumpError / NotADumpError unless ``head`` (file start, leading
    blanks removed) begins like a text dump."""
    if not head:
        raise EmptyDumpError(path, "the file is empty; expected LAMMPS/LIGGGHTS 'dump custom' text")
    if not head.startswith(b"ITEM:"):
        if b"\x00" in head[:512] or head.startswith(_GZIP_MAGIC):
            kind = "binary data"
        else:
            kind = repr(head.split(b"\n")[0][:60].decode(errors="replace"))
        raise NotADumpError(path, f"not a LAMMPS/LIGGGHTS 'dump custom' text file: it starts with "
                            f"{kind}, expected 'ITEM: TIMESTEP'", 1)


_LEADING_BLANKS = re.compile(rb"\s*")


def _lines_in(buf, start: int, end: int) -> int:
    return int(_fastparse.count_newlines(np.frombuffer(buf, np.uint8, end - start, start)))


def _spans_mmap(mm: mmap.mmap, path) -> Iterator[tuple]:
    """Frame spans of a memory-mapped file (no copies; consumed pages are released)."""
    n = len(mm)
    start = _LEADING_BLANKS.match(mm).end()
    _check_start(mm[start:start + 512], path)
    line = 1 + _lines_in(mm, 0, start)
    while start < n:
        ts = mm.find(_TS_ITEM, start, min(n, start + 4096))
        j = mm.find(_NEXT_TS, ts + 1 if ts >= 0 else start)
        end = n if j < 0 else _frame_start_before(mm, j + 1)
        yield mm, start, end, start, line, j < 0
        line += _lines_in(mm, start, end)
        _release(mm, start, end)
        start = end


def _frames_mmap(mm: mmap.mmap, path, threads: int) -> Iterator[tuple]:
    """Parse the frames of a memory-mapped file in one sweep.

    Yields ``(offset, size, line, at_eof, header, frame)``.  Each atom block is
    parsed in place and the parser's stop position is the next frame's start,
    so the file is not searched first -- except for frames without atoms, big
    blocks parsed by several threads (whose split needs the end), and files
    without a final newline.
    """
    n = len(mm)
    pos = _LEADING_BLANKS.match(mm).end()
    _check_start(mm[pos:pos + 512], path)
    line = 1 + _lines_in(mm, 0, pos)
    open_ok = mm[n - 1:n] == b"\n"
    while pos < n:
        header = parse_header(mm, pos, n, path, line)
        bstart, bline = pos + header.size, line + header.lines
        ncols = len(header.columns)
        big = threads > 1 and header.natoms * ncols * 8 >= _fastparse._PARALLEL_MIN_BYTES
        if header.natoms and open_ok and not big:
            cols, end, block_lines = parse_atoms_open(mm, bstart, header, path, bline)
        else:
            j = mm.find(_NEXT_TS, bstart - 1)
            end = n if j < 0 else _frame_start_before(mm, j + 1)
            cols = parse_atoms(mm, bstart, end, header, path, bline, j < 0, threads)
            block_lines = _lines_in(mm, bstart, end)
        frame = Frame(header.timestep, header.box, cols, header.time, f"{path}@{pos}")
        yield pos, end - pos, line, end >= n, header, frame
        _release(mm, pos, end)
        line = bline + block_lines
        pos = end


def _release(mm: mmap.mmap, start: int, end: int) -> None:
    """Drop the fully consumed pages of [start, end) from this process's RSS."""
    a = -(-start // _PAGE) * _PAGE
    b = (end // _PAGE) * _PAGE
    if b > a and hasattr(mm, "madvise"):
        try:
            mm.madvise(mmap.MADV_DONTNEED, a, b - a)
        except (OSError, ValueError):  # pragma: no cover - platform without madvise
            pass


def _spans_stream(f: IO[bytes], path, chunk: int | None = None) -> Iterator[tuple]:
    """Frame spans of a stream (gzip), read in chunks: one frame plus one chunk in memory."""
    chunk = chunk or CHUNK_BYTES
    buf = bytearray(f.read(chunk))
    eof = len(buf) < chunk
    lead = _LEADING_BLANKS.match(buf).end()
    while lead == len(buf) and not eof:  # a file starting with many blank bytes
        more = f.read(chunk)
        eof = len(more) < chunk
        buf += more
        lead = _LEADING_BLANKS.match(buf).end()
    offset = lead
    line = 1 + bytes(buf[:lead]).count(b"\n")
    del buf[:lead]
    _check_start(bytes(buf[:512]), path)
    while buf:
        ts = buf.find(_TS_ITEM, 0, 4096)
        search = ts + 1 if ts >= 0 else 0
        while True:
            j = buf.find(_NEXT_TS, search)
            if j >= 0 or eof:
                break
            search = max(search, len(buf) - len(_NEXT_TS))
            more = f.read(chunk)
            eof = len(more) < chunk
            buf += more
        end = len(buf) if j < 0 else _frame_start_before(buf, j + 1)
        view = memoryview(buf)
        part = view[:end]
        frame = bytes(part)
        part.release()
        view.release()
        del buf[:end]
        yield frame, 0, end, offset, line, j < 0
        offset += end
        line += _lines_in(frame, 0, end)


def _is_gzip(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.read(2) == _GZIP_MAGIC


class _File:
    """One dump file opened for reading: memory-mapped if plain, a gzip stream otherwise."""

    def __init__(self, path: Path):
        self.path = path
        self.gzip = _is_gzip(path)
        self._f: IO[bytes] | None = None
        self._mm: mmap.mmap | None = None

    def spans(self) -> Iterator[tuple]:
        """``(buf, start, end, offset, line, at_eof)`` for each frame, in order (a fresh pass)."""
        if self.gzip:
            with gzip.open(self.path, "rb") as f:
                yield from _spans_stream(f, self.path)
            return
        with open(self.path, "rb") as f:
            if os.fstat(f.fileno()).st_size == 0:
                raise EmptyDumpError(self.path, "the file is empty; expected LAMMPS/LIGGGHTS 'dump custom' text")
            mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            yield from _spans_mmap(mm, self.path)
        finally:
            _close_mmap(mm)

    def frames(self, threads: int) -> Iterator[tuple]:
        """``(offset, size, line, at_eof, header, frame)`` for each frame, parsed (a fresh pass)."""
        if self.gzip:
            for buf, start, end, offset, line, at_eof in self.spans():
                try:
                    header = parse_header(buf, start, end, self.path, line)
                    frame = parse_frame(buf, start, end, self.path, line, at_eof, threads, header)
                except _Truncated as t:
                    if not at_eof:  # the next frame starts inside this one's header
                        raise DumpHeaderError(self.path, t.why, t.line) from None
                    raise
                frame.source = f"{self.path}@{offset}"
                yield offset, end - start, line, at_eof, header, frame
            return
        with open(self.path, "rb") as f:
            if os.fstat(f.fileno()).st_size == 0:
                raise EmptyDumpError(self.path, "the file is empty; expected LAMMPS/LIGGGHTS 'dump custom' text")
            mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            yield from _frames_mmap(mm, self.path, threads)
        finally:
            _close_mmap(mm)

    def read(self, offset: int, size: int) -> tuple:
        """``(buf, start, end)`` holding the bytes [offset, offset + size) (random access)."""
        if self.gzip:
            if self._f is None:
                self._f = gzip.open(self.path, "rb")
            self._f.seek(offset)
            data = self._f.read(size)
            return data, 0, len(data)
        if self._mm is None:
            with open(self.path, "rb") as f:
                self._mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        return self._mm, offset, min(offset + size, len(self._mm))

    def release(self, start: int, end: int) -> None:
        if self._mm is not None:
            _release(self._mm, start, end)

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None
        if self._mm is not None:
            _close_mmap(self._mm)
            self._mm = None


def _close_mmap(mm: mmap.mmap) -> None:
    try:
        mm.close()
    except BufferError:  # pragma: no cover - a numpy view is still alive; the GC will unmap it
        pass


class DumpReader:
    """Frames of one dump file, a gzip file, or a series of files.

    Parameters
    ----------
    source : str, PathLike, or iterable of them
        A dump file (plain or gzip), a glob pattern for a one-file-per-frame
        series, or a list of paths.  Series files are ordered by the timestep
        of their first frame.
    sort_by_id : bool
        Return every frame with its rows ordered by ``id``.
    columns : sequence of str, optional
        Keep only these columns (all are still parsed).
    threads : int, optional
        Threads for parsing a big atom block (default:
        :func:`orchestrator.post._fastparse.default_threads`).

    Examples
    --------
    >>> reader = DumpReader("run/dump.liggghts")
    >>> for frame in reader:            # streams
    ...     print(frame.timestep, frame.n_atoms)
    >>> len(reader), reader.timesteps   # builds the index
    >>> reader.frame_at(20000)["radius"]
    >>> reader[-1].positions
    """

    def __init__(self, source, *, sort_by_id: bool = False, columns: Sequence[str] | None = None,
                 threads: int | None = None):
        self.paths = expand_sources(source)
        self.sort_by_id = sort_by_id
        self.columns = list(columns) if columns is not None else None
        self.threads = _fastparse.default_threads() if threads is None else max(1, int(threads))
        self._file_index: list[list[IndexEntry] | None] = [None] * len(self.paths)
        if len(self.paths) > 1:
            self._order_series()
        self._flat: list[IndexEntry] | None = None
        self._by_timestep: dict[int, int] | None = None
        self._files: dict[int, _File] = {}

    # -- series ordering ------------------------------------------------------------
    def _order_series(self) -> None:
        keyed = []
        for k, p in enumerate(self.paths):
            keyed.append((self._first_timestep(p), k, p))
        keyed.sort()
        self.paths = [p for _, _, p in keyed]

    @staticmethod
    def _first_timestep(path: Path) -> int:
        with _open_binary(path) as f:
            head = f.read(1 << 16)
        if not head.strip():
            raise EmptyDumpError(path, "the file is empty; expected LAMMPS/LIGGGHTS 'dump custom' text")
        j = head.find(_TS_ITEM)
        if j < 0:
            raise NotADumpError(path, "no 'ITEM: TIMESTEP' in the first 64 KiB; not a 'dump custom' text file", 1)
        value = head[j:].split(b"\n", 2)
        try:
            return int(value[1].split()[0])
        except (IndexError, ValueError):
            line = head.count(b"\n", 0, j) + 2
            raise DumpHeaderError(path, "expected an integer timestep after 'ITEM: TIMESTEP'", line) from None

    # -- resources --------------------------------------------------------------------
    def close(self) -> None:
        """Close the files and maps kept for random access."""
        for f in self._files.values():
            f.close()
        self._files.clear()

    def __enter__(self) -> DumpReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # -- streaming ----------------------------------------------------------------------
    def _finish(self, frame: Frame) -> Frame:
        if self.columns is not None:
            frame = frame.with_columns(self.columns)
        if self.sort_by_id and "id" in frame.columns:
            frame = frame.sorted_by_id()
        return frame

    def _iter_file(self, k: int, parse: bool) -> Iterator[tuple[IndexEntry, Frame | None]]:
        path = self.paths[k]
        entries: list[IndexEntry] = []
        source = _File(path)
        if parse:
            items = source.frames(self.threads)
        else:
            items = ((offset, end - start, line, at_eof, _header_checked(buf, start, end, path, line, at_eof), None)
                     for buf, start, end, offset, line, at_eof in source.spans())
        try:
            for offset, size, line, _at_eof, header, frame in items:
                entry = IndexEntry(k, offset, size, line, header)
                entries.append(entry)
                yield entry, frame
        except _Truncated as t:
            warnings.warn(TruncatedDumpWarning(
                f"{path}:{t.line}: last frame is incomplete ({t.why}); "
                f"returning the {len(entries)} complete frame(s) before it"), stacklevel=4)
        # reached only when the whole file was read (not when the caller stopped early)
        if self._file_index[k] is None:
            self._file_index[k] = entries

    def __iter__(self) -> Iterator[Frame]:
        for k in range(len(self.paths)):
            for _, frame in self._iter_file(k, parse=True):
                yield self._finish(frame)

    def iter_headers(self) -> Iterator[FrameHeader]:
        """Headers of all frames, without parsing atom lines (builds the index)."""
        for entry in self.index:
            yield entry.header

    # -- index and random access ---------------------------------------------------------
    @property
    def index(self) -> list[IndexEntry]:
        """Index entries of all frames, in order (built on first use)."""
        if self._flat is None:
            for k in range(len(self.paths)):
                if self._file_index[k] is None:
                    for _ in self._iter_file(k, parse=False):
                        pass
            self._flat = [e for entries in self._file_index for e in entries]  # type: ignore[union-attr]
        return self._flat

    @property
    def timesteps(self) -> np.ndarray:
        """Timesteps of all frames, int64 (builds the index)."""
        return np.array([e.timestep for e in self.index], dtype=np.int64)

    def __len__(self) -> int:
        return len(self.index)

    def _file(self, k: int) -> _File:
        f = self._files.get(k)
        if f is None:
            f = self._files[k] = _File(self.paths[k])
        return f

    def read_entry(self, entry: IndexEntry) -> Frame:
        """Parse the frame an index entry points to."""
        f = self._file(entry.file)
        buf, start, end = f.read(entry.offset, entry.size)
        path = self.paths[entry.file]
        at_eof = self._file_index[entry.file][-1] is entry  # type: ignore[index]
        try:
            frame = parse_frame(buf, start, end, path, entry.line, at_eof, self.threads, entry.header)
        except _Truncated as t:
            raise DumpAtomsError(path, f"frame changed since it was indexed ({t.why})", t.line) from None
        finally:
            f.release(start, end)
        frame.source = f"{path}@{entry.offset}"
        return self._finish(frame)

    def __getitem__(self, i):
        index = self.index
        if isinstance(i, slice):
            return [self.read_entry(e) for e in index[i]]
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"frame index must be an int or a slice, not {type(i).__name__}; "
                            f"use frame_at(timestep) to look up by timestep")
        n = len(index)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range: the dump has {n} frames")
        return self.read_entry(index[i])

    def frame_at(self, timestep: int) -> Frame:
        """The frame written at ``timestep`` (the first one if it appears twice).

        Raises
        ------
        TimestepNotFoundError
            Naming the nearest timesteps present.
        """
        if self._by_timestep is None:
            self._by_timestep = {}
            for i, e in enumerate(self.index):
                self._by_timestep.setdefault(e.timestep, i)
        i = self._by_timestep.get(int(timestep))
        if i is None:
            ts = self.timesteps
            near = ts[np.argsort(np.abs(ts - int(timestep)))[:3]].tolist() if ts.size else []
            raise TimestepNotFoundError(f"timestep {timestep} is not in {self.describe()}; nearest: {sorted(near)}")
        return self[i]

    def describe(self) -> str:
        """A short name for messages: the path or 'N files first..last'."""
        if len(self.paths) == 1:
            return str(self.paths[0])
        return f"{len(self.paths)} files {self.paths[0]} .. {self.paths[-1]}"

    def __repr__(self) -> str:
        n = len(self._flat) if self._flat is not None else "?"
        return f"DumpReader({self.describe()!r}, frames={n})"


def _header_checked(buf, start: int, end: int, path, line: int, at_eof: bool) -> FrameHeader:
    """Index pass: the header of a frame; the last frame of a file is checked for completeness.

    Truncation is only legal at the end of a file: elsewhere it is a corrupt header.
    """
    try:
        header = parse_header(buf, start, end, path, line)
        if at_eof:
            _check_complete(buf, start, end, header, path, line)
    except _Truncated as t:
        if not at_eof:
            raise DumpHeaderError(path, t.why, t.line) from None
        raise
    return header


def _check_complete(buf, start: int, end: int, header: FrameHeader, path, line0: int) -> None:
    """Index pass, last frame of a file: raise _Truncated if its atom block is short."""
    bstart = start + header.size
    n, ncols = header.natoms, len(header.columns)
    if n == 0:
        return
    nl = _lines_in(buf, bstart, end)
    if nl >= n:
        return
    if nl == n - 1 and buf[end - 1:end] != b"\n":
        r = buf.rfind(b"\n", bstart, end)
        tail = bytes(buf[(r + 1 if r >= 0 else bstart):end])
        if len(tail.split()) == ncols:
            return
    raise _Truncated(line0 + header.lines + nl, f"{nl} of {n} atom lines")


def read_dump(source, **kwargs) -> list[Frame]:
    """All frames of ``source`` as a list (see :class:`DumpReader` for the arguments).

    One pass (``list(reader)`` would first call ``len(reader)``, an index pass).
    """
    return list(iter(DumpReader(source, **kwargs)))


def iter_dump(source, **kwargs) -> Iterator[Frame]:
    """Stream the frames of ``source`` (see :class:`DumpReader`)."""
    yield from DumpReader(source, **kwargs)
