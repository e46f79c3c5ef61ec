"""Read the dumps of a tiny real LIGGGHTS run (skipped without the ``liggghts`` binary)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from orchestrator.post import DumpReader, VTKSeriesReader, summarize

LIGGGHTS = shutil.which("liggghts")

# 100 grains (r = 3 mm) inserted at step 100 by insert/pack, falling under gravity
# onto a floor; dump custom every 50 steps (frames 0 and 50 have no atoms) and
# dump custom/vtk every 100 steps.  E = 5 MPa (SI units refuse E > 1 GPa unless
# 'hard_particles yes'); seeds are distinct primes above 10000.
DECK = """\
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
region domain block 0 0.06 0 0.06 0 0.12 units box
create_box 1 domain
neighbor 0.001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 5.e6
fix m2 all property/global poissonsRatio peratomtype 0.45
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.3
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history
pair_coeff * *
timestep 1e-5
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0
fix pts1 all particletemplate/sphere 15485863 atom_type 1 density constant 2500 radius constant 0.003
fix pdd1 all particledistribution/discrete 32452843 1 pts1 1.0
region bc block 0.005 0.055 0.005 0.055 0.04 0.11 units box
fix ins all insert/pack seed 49979687 distributiontemplate pdd1 vel constant 0. 0. -0.5 &
    insert_every once overlapcheck yes all_in yes start 100 particles_in_region 100 region bc
fix integr all nve/sphere
thermo 100
thermo_modify lost ignore norm no
dump dmp all custom 50 dump.liggghts id type x y z vx vy vz radius
dump dvtk all custom/vtk 100 post/dump*.vtk id type x y z vx vy vz radius
run 300
"""


@pytest.mark.skipif(LIGGGHTS is None, reason="the 'liggghts' binary is not on PATH (Debian package liggghts)")
def test_tiny_liggghts_pour_is_read(tmp_path):
    (tmp_path / "in.deck").write_text(DECK)
    (tmp_path / "post").mkdir()
    # this Debian LIGGGHTS 3.8.0 segfaults with '-screen none' while fix insert/* runs:
    # keep the screen output and send it to a file instead
    with open(tmp_path / "screen.txt", "wb") as screen:
        proc = subprocess.run([LIGGGHTS, "-in", "in.deck", "-log", "log.lammps"], cwd=tmp_path,
                              stdout=screen, stderr=subprocess.STDOUT, timeout=120, check=False)
    out = (tmp_path / "screen.txt").read_text(errors="replace")
    assert proc.returncode == 0, out[-2000:]

    reader = DumpReader(tmp_path / "dump.liggghts")
    frames = list(reader)
    assert [f.timestep for f in frames] == [0, 50, 100, 150, 200, 250, 300]
    assert [f.n_atoms for f in frames[:2]] == [0, 0]
    assert all(f.n_atoms == 100 for f in frames[2:])
    last = reader.frame_at(300).sorted_by_id()
    assert last.names == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]
    np.testing.assert_array_equal(last["id"], np.arange(1, 101))
    np.testing.assert_array_equal(last["radius"], 0.003)
    assert last.box.boundary == ("ff", "ff", "ff")
    pos = last.positions
    assert np.all((pos >= 0) & (pos <= [0.06, 0.06, 0.12]))
    # grains fall: mean height and velocity decrease between frames
    first = frames[2].sorted_by_id()
    assert pos[:, 2].mean() < first.positions[:, 2].mean()
    assert last["vz"].mean() < first["vz"].mean() < 0

    s = summarize(tmp_path / "dump.liggghts", dt=1e-5)
    assert s["atoms"] == {"first": 0, "min": 0, "max": 100, "last": 100}

    # the custom/vtk output of the same run (float32 points, 6-digit text dump)
    vtk = VTKSeriesReader(str(tmp_path / "post" / "dump*.vtk"), sort_by_id=True)
    assert vtk.timesteps.tolist() == [0, 100, 200, 300]
    assert vtk[0].n_atoms == 0
    v300 = vtk.frame_at(300)
    np.testing.assert_array_equal(v300["id"], last["id"])
    np.testing.assert_allclose(v300.positions, pos, rtol=0, atol=2e-7)
    np.testing.assert_allclose(v300.velocities, last.velocities, rtol=1e-5, atol=1e-9)
    np.testing.assert_array_equal(v300.box.hi, [0.06, 0.06, 0.12])
