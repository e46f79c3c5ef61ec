"""Post-processing: dump readers and writers, exports, shared metrics.

This package knows no engine: it reads files anyone could bring (LIGGGHTS,
LAMMPS, the JKR kernel) and the kernel writes its dumps through
:class:`DumpWriter`.  See ``orchestrator/post/README.md``.

Reading
    :class:`DumpReader` (``dump custom`` text, ``.gz``, file series; streaming,
    random access by index or timestep), :class:`VTKSeriesReader` /
    :func:`read_vtk_frame` (LIGGGHTS ``dump custom/vtk``), :class:`HDF5Reader`,
    :func:`open_frames` (picks one).  All give :class:`Frame` objects.
Writing
    :class:`DumpWriter`, :func:`write_dump`, :func:`write_hdf5`, :func:`write_csv`.
Command-line verb ``post``
    :func:`summarize`, :func:`format_summary`, :func:`convert`.
Metrics
    :mod:`orchestrator.post.metrics` (porosity, coordination, surface, energy, tracking).
"""

from . import metrics
from .api import convert, format_summary, open_frames, summarize
from .csv_export import write_csv
from .dump_text import DumpReader, FrameHeader, IndexEntry, iter_dump, read_dump
from .dump_writer import DumpWriter, write_dump
from .errors import (
    DumpAtomsError,
    DumpFormatError,
    DumpHeaderError,
    EmptyDumpError,
    NotADumpError,
    TimestepNotFoundError,
    TruncatedDumpWarning,
    UnsupportedFormatError,
    VTKFormatError,
)
from .frame import Box, Frame
from .hdf5 import HDF5Reader, HDF5Writer, read_hdf5, write_hdf5
from .metrics import (
    bed_height,
    coordination_numbers,
    kinetic_energy,
    masses_from_radii,
    mean_coordination,
    porosity_in_window,
    surface_height_map,
    track_ids,
)
from .vtk import VTKSeriesReader, read_vtk_frame

__all__ = [
    "Box",
    "DumpAtomsError",
    "DumpFormatError",
    "DumpHeaderError",
    "DumpReader",
    "DumpWriter",
    "EmptyDumpError",
    "Frame",
    "FrameHeader",
    "HDF5Reader",
    "HDF5Writer",
    "IndexEntry",
    "NotADumpError",
    "TimestepNotFoundError",
    "TruncatedDumpWarning",
    "UnsupportedFormatError",
    "VTKFormatError",
    "VTKSeriesReader",
    "bed_height",
    "convert",
    "coordination_numbers",
    "format_summary",
    "iter_dump",
    "kinetic_energy",
    "masses_from_radii",
    "mean_coordination",
    "metrics",
    "open_frames",
    "porosity_in_window",
    "read_dump",
    "read_hdf5",
    "read_vtk_frame",
    "summarize",
    "surface_height_map",
    "track_ids",
    "write_csv",
    "write_dump",
    "write_hdf5",
]
