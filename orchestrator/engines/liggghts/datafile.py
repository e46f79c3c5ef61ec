"""LAMMPS data files for ``atom_style granular``: how prepared grains enter a LIGGGHTS deck."""
from __future__ import annotations

import io

import numpy as np


def data_file_text(ids: np.ndarray, types: np.ndarray, radii: np.ndarray, densities: np.ndarray,
                   x: np.ndarray, v: np.ndarray, w: np.ndarray, ntypes: int,
                   lo: list[float], hi: list[float]) -> str:
    """A LAMMPS data file for ``atom_style granular`` (id type diameter density x y z), with
    velocities (id vx vy vz omegax omegay omegaz), written at full precision."""
    out = io.StringIO()
    out.write("LAMMPS data file written by dem-orchestrator\n\n")
    out.write(f"{len(ids)} atoms\n{ntypes} atom types\n\n")
    for k, axis in enumerate("xyz"):
        out.write(f"{lo[k]!r} {hi[k]!r} {axis}lo {axis}hi\n")
    out.write("\nAtoms\n\n")
    atoms = np.column_stack([ids, types, 2.0 * radii, densities, x])
    np.savetxt(out, atoms, fmt=["%d", "%d"] + ["%.17g"] * 5)
    out.write("\nVelocities\n\n")
    np.savetxt(out, np.column_stack([ids, v, w]), fmt=["%d"] + ["%.17g"] * 6)
    return out.getvalue()
