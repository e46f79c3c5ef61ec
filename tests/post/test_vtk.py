"""LIGGGHTS dump custom/vtk files through meshio, on hand-made legacy VTK fixtures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrator.post import TimestepNotFoundError, VTKFormatError, VTKSeriesReader, open_frames, read_vtk_frame
from orchestrator.post.vtk import bounding_box_path, read_vtk_box, timestep_from_name

VTK = Path(__file__).parent / "data" / "vtk"


def test_liggghts_51_polydata_with_field_data():
    f = read_vtk_frame(VTK / "liggghts51" / "dump100.vtk")
    assert f.timestep == 100
    assert f.names == ["x", "y", "z", "id", "type", "vx", "vy", "vz", "radius"]
    np.testing.assert_array_equal(f["id"], [1, 2, 3])
    assert f["id"].dtype == np.int64 and f["type"].dtype == np.int64
    np.testing.assert_array_equal(f["type"], [1, 1, 2])
    np.testing.assert_array_equal(f.velocities, [[0, 0, -0.500049], [0.25, 0, -0.5], [0, -1.5, 0]])
    np.testing.assert_array_equal(f["radius"], [0.003, 0.003, 0.004])
    # LIGGGHTS writes points as float32
    np.testing.assert_array_equal(f["x"], np.float32([0.0354028, 0.0284763, 0.051243]).astype(np.float64))
    assert f.box is not None
    np.testing.assert_array_equal(f.box.hi, [0.06, 0.06, 0.12])


def test_zero_particle_frame():
    f = read_vtk_frame(VTK / "liggghts51" / "dump0.vtk")
    assert f.n_atoms == 0 and f.positions.shape == (0, 3) and f.timestep == 0


def test_legacy_42_polydata_scalars_vectors():
    f = read_vtk_frame(VTK / "legacy_polydata.vtk", timestep=5, box=None)
    assert f.timestep == 5 and f.box is None
    np.testing.assert_array_equal(f["id"], [7, 3])
    np.testing.assert_array_equal(f.vector("omega"), [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(f.positions, [[0.5, 0.25, 0.125], [1.5, 1.25, 1.125]])
    assert f.sorted_by_id()["id"].tolist() == [3, 7]


def test_legacy_42_unstructured_grid():
    f = read_vtk_frame(VTK / "legacy_unstructured.vtk")
    assert f.names == ["x", "y", "z", "id", "type", "fx", "fy", "fz"]
    np.testing.assert_array_equal(f["fz"], [0.3, -0.3])


def test_series_skips_bounding_box_files_and_orders_by_step():
    r = VTKSeriesReader(str(VTK / "liggghts51" / "dump*.vtk"))
    assert [p.name for p in r.paths] == ["dump0.vtk", "dump100.vtk"]
    assert r.timesteps.tolist() == [0, 100] and len(r) == 2
    assert [f.n_atoms for f in r] == [0, 3]
    assert r.frame_at(100)["id"].tolist() == [1, 2, 3]
    assert r[-1].timestep == 100
    with pytest.raises(TimestepNotFoundError):
        r.frame_at(50)
    assert isinstance(open_frames(str(VTK / "liggghts51" / "dump*.vtk")), VTKSeriesReader)


def test_triclinic_bounding_box():
    box = read_vtk_box(VTK / "tri_boundingBox_5.vtk")
    np.testing.assert_array_equal(box.lo, [0, 0, 0])
    np.testing.assert_array_equal(box.hi, [2, 3, 4])
    np.testing.assert_array_equal(box.tilt, [0.5, -0.25, 0.75])


def test_names():
    assert timestep_from_name("post/dump01000.vtk") == 1000
    assert timestep_from_name("post/run2_dump350.vtk") == 350
    assert bounding_box_path("post/dump1000.vtk") == Path("post/dumpboundingBox_1000.vtk")
    assert bounding_box_path("post/dump.vtk") == Path("post/dump_boundingBox.vtk")


def test_broken_and_empty_files(tmp_path):
    with pytest.raises(VTKFormatError, match="broken.vtk:1: not a legacy VTK file"):
        read_vtk_frame(VTK / "broken.vtk")
    empty = tmp_path / "dump1.vtk"
    empty.write_bytes(b"")
    with pytest.raises(VTKFormatError, match="empty"):
        read_vtk_frame(empty)
    lines = tmp_path / "dump2.vtk"
    lines.write_text("# vtk DataFile Version 4.2\nx\nASCII\nDATASET POLYDATA\nPOINTS 2 float\n0 0 0 1 1 1\nLINES 1 3\n2 0 1\n")
    with pytest.raises(VTKFormatError, match="LINES"):
        read_vtk_frame(lines)
