"""The dump custom reader on hand-made fixtures of every format variant."""

from __future__ import annotations

import gzip
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from orchestrator.post import (
    Box,
    DumpAtomsError,
    DumpFormatError,
    DumpHeaderError,
    DumpReader,
    EmptyDumpError,
    NotADumpError,
    TimestepNotFoundError,
    TruncatedDumpWarning,
    read_dump,
)

DATA = Path(__file__).parent / "data"


def test_multi_frame_changing_atom_count():
    frames = read_dump(DATA / "multi_changing_n.dump")
    assert [f.timestep for f in frames] == [0, 100, 200]
    assert [f.n_atoms for f in frames] == [2, 3, 1]
    f = frames[1]
    assert f.names == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]
    assert f["id"].dtype == np.int64 and f["type"].dtype == np.int64
    assert f["x"].dtype == np.float64
    np.testing.assert_array_equal(f["id"], [3, 1, 2])
    np.testing.assert_array_equal(f["vx"], [1e-3, 0.0, 0.1])
    np.testing.assert_array_equal(f["vy"], [-2.5e-4, 0.0, -0.1])
    np.testing.assert_array_equal(f.positions, [[0.07, 0.08, 0.09], [0.011, 0.021, 0.031], [0.041, 0.051, 0.061]])
    assert f.box.boundary == ("pp", "pp", "ff")
    np.testing.assert_array_equal(frames[2].box.hi, [0.1, 0.1, 0.25])
    assert frames[2]["vz"][0] == -1.5


def test_sort_by_id_and_column_selection():
    f = DumpReader(DATA / "multi_changing_n.dump", sort_by_id=True)[1]
    np.testing.assert_array_equal(f["id"], [1, 2, 3])
    np.testing.assert_array_equal(f["x"], [0.011, 0.041, 0.07])
    g = DumpReader(DATA / "multi_changing_n.dump", columns=["id", "z"])[1]
    assert g.names == ["id", "z"]


def test_zero_atom_first_frames_and_trailing_blanks():
    frames = read_dump(DATA / "liggghts_zero_first.dump")
    assert [f.n_atoms for f in frames] == [0, 0, 2]
    assert frames[0].names == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]
    assert frames[0]["id"].dtype == np.int64 and frames[0]["x"].shape == (0,)
    assert frames[0].positions.shape == (0, 3)
    np.testing.assert_array_equal(frames[2]["radius"], [0.003, 0.003])
    assert frames[2]["x"][0] == 0.0354028
    assert frames[0].box.boundary == ("ff", "ff", "ff")


def test_odd_column_order_crlf_tabs_and_flags():
    (f,) = read_dump(DATA / "odd_columns_crlf.dump")
    assert f.timestep == 7
    assert f.names == ["radius", "z", "vx", "id", "mol", "y", "x", "type", "c_ke[1]", "vz", "vy"]
    np.testing.assert_array_equal(f["id"], [12, 5, 9])
    assert f["mol"].dtype == np.int64
    np.testing.assert_array_equal(f.positions, [[1.0, 2.0, 3.0], [-1.0, -2.0, -3.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(f["c_ke[1]"], [7.5e-07, 0.0, 1.0])
    np.testing.assert_array_equal(f.velocities, [[0.1, 0.2, 0.3], [-0.1, -0.2, -0.3], [0, 0, 0]])
    assert f.box.boundary == ("fs", "mm", "pp")
    np.testing.assert_array_equal(f.box.lo, [-1, -2, -3])


def test_triclinic_box_and_scaled_coordinates():
    (f,) = read_dump(DATA / "triclinic_scaled.dump")
    box = f.box
    assert box.is_triclinic
    np.testing.assert_array_equal(box.lo, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(box.hi, [3.5, 2.5, 4.0])
    np.testing.assert_array_equal(box.tilt, [1.0, -0.5, 0.5])
    np.testing.assert_array_equal(box.bounds, [[-0.5, 4.5], [0.0, 3.0], [0.0, 4.0]])
    # x = lo + H s with H = [[lx, xy, xz], [0, ly, yz], [0, 0, lz]]
    np.testing.assert_allclose(f.positions, [[0.0, 0.0, 0.0], [2.0, 1.5, 2.0]], rtol=0, atol=1e-15)


def test_lammps_units_time_items_and_unwrapped_coordinates():
    reader = DumpReader(DATA / "lammps_units_time.dump")
    frames = list(reader)
    assert [f.timestep for f in frames] == [0, 250]
    assert [f.time for f in frames] == [0.0, 0.0025]
    np.testing.assert_array_equal(frames[1].positions, [[1.75, -0.5, 0.5]])
    assert reader.index[0].header.units == "si"
    assert reader.frame_at(250).time == 0.0025


def test_gzip_is_detected_from_content(tmp_path):
    gz = tmp_path / "dump.liggghts.gz"
    with open(DATA / "multi_changing_n.dump", "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    plain = read_dump(DATA / "multi_changing_n.dump")
    zipped = DumpReader(gz)
    assert all(a.equals(b) for a, b in zip(plain, zipped))
    assert zipped.frame_at(100).equals(plain[1])
    assert zipped[0].equals(plain[0])  # backward seek in gzip
    renamed = tmp_path / "no_suffix"
    shutil.copy(gz, renamed)
    assert len(DumpReader(renamed)) == 3


def test_one_file_per_frame_series_ordered_by_timestep():
    reader = DumpReader(str(DATA / "series" / "dump.*"))
    assert [p.name for p in reader.paths] == ["dump.0", "dump.200", "dump.1000"]
    assert reader.timesteps.tolist() == [0, 200, 1000]
    assert [f.n_atoms for f in reader] == [1, 2, 3]
    assert reader.frame_at(1000)["x"].tolist() == [0.1, 0.2, 0.3]
    liggghts = DumpReader(str(DATA / "series_liggghts" / "dump*.liggghts"))
    assert liggghts.timesteps.tolist() == [0, 5000, 10000]
    listed = DumpReader([DATA / "series" / "dump.1000", DATA / "series" / "dump.0"])
    assert listed.timesteps.tolist() == [0, 1000]


def test_random_access_by_index_and_timestep():
    reader = DumpReader(DATA / "multi_changing_n.dump")
    assert len(reader) == 3
    assert reader.timesteps.tolist() == [0, 100, 200]
    assert reader[-1].timestep == 200
    assert reader.frame_at(100).n_atoms == 3
    assert [f.timestep for f in reader[1:]] == [100, 200]
    with pytest.raises(TimestepNotFoundError, match=r"timestep 150 .*nearest"):
        reader.frame_at(150)
    with pytest.raises(IndexError):
        reader[3]
    # the index records where each frame starts
    entry = reader.index[1]
    assert entry.line == 12 and entry.header.natoms == 3
    with open(DATA / "multi_changing_n.dump", "rb") as f:
        f.seek(entry.offset)
        assert f.read(14) == b"ITEM: TIMESTEP"


def test_iteration_builds_the_index_without_a_second_pass():
    reader = DumpReader(DATA / "multi_changing_n.dump")
    assert sum(1 for _ in reader) == 3
    assert reader._file_index[0] is not None
    assert len(reader) == 3


def test_gzip_stream_reads_frame_by_frame(tmp_path, monkeypatch):
    """The chunked (gzip) path holds one frame plus one chunk: tiny chunks give the same frames."""
    from orchestrator.post import dump_text

    gz = tmp_path / "d.gz"
    gz.write_bytes(gzip.compress((DATA / "multi_changing_n.dump").read_bytes()))
    monkeypatch.setattr(dump_text, "CHUNK_BYTES", 64)
    frames = list(DumpReader(gz))
    assert [f.n_atoms for f in frames] == [2, 3, 1]
    assert frames[1]["x"].tolist() == [0.07, 0.011, 0.041]
    assert [e.line for e in DumpReader(gz).index] == [1, 12, 24]


def test_truncated_last_frame_warns_and_keeps_complete_frames():
    with pytest.warns(TruncatedDumpWarning, match=r"truncated_last_frame.dump:\d+: last frame is incomplete"):
        frames = read_dump(DATA / "truncated_last_frame.dump")
    assert [f.timestep for f in frames] == [0, 100]
    with pytest.warns(TruncatedDumpWarning):
        assert len(DumpReader(DATA / "truncated_last_frame.dump")) == 2


def test_truncated_inside_header_warns():
    with pytest.warns(TruncatedDumpWarning, match="header|box"):
        frames = read_dump(DATA / "truncated_header.dump")
    assert [f.timestep for f in frames] == [0]


def test_truncated_gzip_stream(tmp_path):
    data = (DATA / "multi_changing_n.dump").read_bytes()
    gz = tmp_path / "cut.gz"
    gz.write_bytes(gzip.compress(data[:-20]))
    with pytest.warns(TruncatedDumpWarning):
        assert len(read_dump(gz)) == 2


def test_corrupt_atom_count_names_file_and_line():
    with pytest.raises(DumpHeaderError) as info:
        read_dump(DATA / "corrupt_natoms.dump")
    err = info.value
    assert isinstance(err, DumpFormatError) and isinstance(err, ValueError)
    assert err.line == 15 and err.path.endswith("corrupt_natoms.dump")
    assert "corrupt_natoms.dump:15:" in str(err) and "'abc'" in str(err)


def test_corrupt_box_line():
    with pytest.raises(DumpHeaderError, match=r"corrupt_box.dump:18: expected 2 numbers"):
        read_dump(DATA / "corrupt_box.dump")


def test_bad_atom_line_in_middle_frame():
    with pytest.raises(DumpAtomsError, match=r"bad_atom_line.dump:23: atom line has 8 values, expected 9"):
        read_dump(DATA / "bad_atom_line.dump")


def test_unknown_item():
    with pytest.raises(DumpHeaderError, match=r"unknown_item.dump:3: unexpected 'ITEM: NUMBER OF GRAINS'"):
        read_dump(DATA / "unknown_item.dump")


def test_empty_file():
    with pytest.raises(EmptyDumpError, match="empty.dump: the file is empty"):
        read_dump(DATA / "empty.dump")


def test_not_a_dump():
    with pytest.raises(NotADumpError, match=r"not_a_dump.txt:1: not a LAMMPS/LIGGGHTS 'dump custom' text file.*LIGGGHTS \(Version"):
        read_dump(DATA / "not_a_dump.txt")
    with pytest.raises(NotADumpError):
        read_dump(DATA / "vtk" / "liggghts51" / "dump100.vtk")


def test_binary_file_is_not_a_dump(tmp_path):
    p = tmp_path / "dump.bin"
    p.write_bytes(np.arange(100, dtype=np.int64).tobytes())
    with pytest.raises(NotADumpError, match="binary data"):
        read_dump(p)


def test_missing_file_and_empty_glob(tmp_path):
    with pytest.raises(FileNotFoundError):
        DumpReader(tmp_path / "nope.dump")
    with pytest.raises(FileNotFoundError, match="no file matches"):
        DumpReader(str(tmp_path / "dump.*"))


def test_word_column_falls_back_to_strings():
    (f,) = read_dump(DATA / "element_column.dump")
    assert f["element"].tolist() == ["Si", "O"]
    np.testing.assert_array_equal(f.positions, [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    assert f["id"].dtype == np.int64


def test_special_values_inf_nan_subnormal():
    (f,) = read_dump(DATA / "special_values.dump")
    assert f["c_a"][0] == np.inf and f["c_a"][1] == -np.inf and np.isnan(f["c_a"][2])
    assert f["c_b"][0] == 5e-324 and f["c_b"][1] == float("2.2250738585072011e-308")
    assert np.isnan(f["c_b"][2])


def test_non_integer_id_is_an_error(tmp_path):
    p = tmp_path / "d.dump"
    p.write_text((DATA / "series" / "dump.0").read_text().replace("\n1 1 0.1", "\n1.5 1 0.1"))
    with pytest.raises(DumpAtomsError, match="column 'id' must hold integers"):
        read_dump(p)


def test_more_atom_lines_than_declared_is_an_error(tmp_path):
    text = (DATA / "series" / "dump.200").read_text().replace("NUMBER OF ATOMS\n2", "NUMBER OF ATOMS\n1")
    p = tmp_path / "d.dump"
    p.write_text(text + text.replace("TIMESTEP\n200", "TIMESTEP\n300"))
    with pytest.raises(DumpAtomsError, match="more than the declared 1 atom lines"):
        read_dump(p)


def test_fewer_atom_lines_than_declared_mid_file(tmp_path):
    text = (DATA / "series" / "dump.200").read_text()
    p = tmp_path / "d.dump"
    p.write_text(text.replace("NUMBER OF ATOMS\n2", "NUMBER OF ATOMS\n5") + text.replace("TIMESTEP\n200", "TIMESTEP\n300"))
    with pytest.raises(DumpAtomsError, match="declares 5 atoms but has 2 atom lines"):
        read_dump(p)


def test_last_frame_without_final_newline(tmp_path):
    p = tmp_path / "d.dump"
    p.write_bytes((DATA / "multi_changing_n.dump").read_bytes().rstrip(b"\n"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frames = read_dump(p)
        assert frames[-1]["radius"].tolist() == [0.004]
        assert DumpReader(p)[-1]["radius"].tolist() == [0.004]


def test_box_helpers():
    b = Box([0, 0, 0], [1, 2, 4], boundary=("pp", "ff", "pp"))
    assert b.volume == 8.0 and b.periodic == (True, False, True)
    assert not b.is_triclinic
    np.testing.assert_array_equal(b.bounds, [[0, 1], [0, 2], [0, 4]])


def test_large_block_is_parsed_in_parallel_identically(tmp_path):
    """Blocks above 4 MiB are split over threads; the result must not change."""
    from orchestrator.post import write_dump
    from orchestrator.post.frame import Frame

    rng = np.random.default_rng(5)
    n = 60_000
    cols = {"id": np.arange(1, n + 1), "type": rng.integers(1, 4, n),
            **{k: rng.normal(size=n) * 0.01 for k in ("x", "y", "z", "vx", "vy", "vz")}}
    p = tmp_path / "big.dump"
    write_dump(p, Frame(0, Box([0, 0, 0], [1, 1, 1]), cols))
    assert p.stat().st_size > 4 << 20
    one = DumpReader(p, threads=1)[0]
    two = DumpReader(p, threads=3)[0]
    assert one.equals(two)
    np.testing.assert_array_equal(two["vz"], cols["vz"])


@pytest.mark.parametrize("compress", [False, True])
def test_missing_atoms_item_mid_file(tmp_path, compress):
    """A header that runs into the next frame is corrupt, not truncated."""
    text = (DATA / "series" / "dump.0").read_text()
    broken = text.replace("ITEM: ATOMS id type x y z\n1 1 0.1 0.5 0.5\n", "")
    data = (broken + text.replace("TIMESTEP\n0", "TIMESTEP\n5")).encode()
    p = tmp_path / "d.dump"
    p.write_bytes(gzip.compress(data) if compress else data)
    with pytest.raises(DumpHeaderError, match=r"d.dump:(9|10): .*(new frame|file ends)"):
        read_dump(p)
    with pytest.raises(DumpHeaderError):
        len(DumpReader(p))


def test_mmap_and_gzip_paths_agree(tmp_path):
    for name in ("multi_changing_n.dump", "liggghts_zero_first.dump", "odd_columns_crlf.dump",
                 "lammps_units_time.dump", "element_column.dump", "special_values.dump"):
        plain = read_dump(DATA / name)
        gz = tmp_path / (name + ".gz")
        gz.write_bytes(gzip.compress((DATA / name).read_bytes()))
        zipped = read_dump(gz)
        assert len(plain) == len(zipped)
        for a, b in zip(plain, zipped):
            assert a.timestep == b.timestep and a.names == b.names
            for col in a.names:
                assert a[col].tobytes() == b[col].tobytes(), (name, col)
        idx_plain = [(e.offset, e.size, e.line) for e in DumpReader(DATA / name).index]
        idx_gz = [(e.offset, e.size, e.line) for e in DumpReader(gz).index]
        assert idx_plain == idx_gz
        # sequential pass and random access give the same frames
        r = DumpReader(DATA / name)
        assert all(a.timestep == r[i].timestep and a.names == r[i].names for i, a in enumerate(plain))
