"""Errors and warnings of the post-processor.

Every format error names the file and, where it is known, the 1-based line,
what was found and what was expected::

    DumpHeaderError: run/dump.liggghts:7: expected an integer atom count after
    'ITEM: NUMBER OF ATOMS', found 'abc'

Hierarchy::

    ValueError
      DumpFormatError            any malformed input (text dump, VTK, HDF5 export)
        EmptyDumpError           the file has no bytes (or only blanks)
        NotADumpError            the file is not a dump of the expected kind
        DumpHeaderError          a corrupt frame header (ITEM lines, counts, box)
        DumpAtomsError           a corrupt atom block (wrong number of values, bad number)
        VTKFormatError           a VTK file meshio cannot read or that has no points
      UnsupportedFormatError     an export target with an unknown suffix
    KeyError
      TimestepNotFoundError      ``reader.frame_at(t)`` for a timestep not in the dump
    UserWarning
      TruncatedDumpWarning       the last frame of a file is incomplete (it is dropped)
"""

from __future__ import annotations

from os import PathLike

__all__ = [
    "DumpAtomsError",
    "DumpFormatError",
    "DumpHeaderError",
    "EmptyDumpError",
    "NotADumpError",
    "TimestepNotFoundError",
    "TruncatedDumpWarning",
    "UnsupportedFormatError",
    "VTKFormatError",
]


class DumpFormatError(ValueError):
    """Malformed post-processing input.

    Parameters
    ----------
    path : str or PathLike or None
        The offending file.
    message : str
        What was found and what was expected.
    line : int, optional
        1-based line number in the (uncompressed) file.

    Attributes
    ----------
    path, line, message
        As given; ``str(error)`` is ``"path:line: message"``.
    """

    def __init__(self, path: str | PathLike | None, message: str, line: int | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.message = message
        where = self.path or "<stream>"
        if line is not None:
            where = f"{where}:{line}"
        super().__init__(f"{where}: {message}")


class EmptyDumpError(DumpFormatError):
    """The file is empty (no frames at all)."""


class NotADumpError(DumpFormatError):
    """The file does not start like a dump of the expected kind."""


class DumpHeaderError(DumpFormatError):
    """A frame header is corrupt (missing/unknown ITEM, bad count, bad box line)."""


class DumpAtomsError(DumpFormatError):
    """An atom block is corrupt (wrong number of values on a line, non-numeric value)."""


class VTKFormatError(DumpFormatError):
    """A VTK file could not be read into a frame."""


class UnsupportedFormatError(ValueError):
    """An export target whose suffix names no supported format."""


class TimestepNotFoundError(KeyError):
    """``frame_at(timestep)`` for a timestep that the dump does not hold."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0]) if self.args else ""


class TruncatedDumpWarning(UserWarning):
    """The last frame of a file is incomplete (the run was killed or is still writing).

    The complete frames before it are returned; the incomplete one is dropped.
    """
