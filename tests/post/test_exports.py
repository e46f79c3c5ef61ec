"""HDF5 and CSV exports, summarize/format_summary/convert."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

from orchestrator.post import (
    HDF5Reader,
    UnsupportedFormatError,
    convert,
    format_summary,
    open_frames,
    read_dump,
    read_hdf5,
    summarize,
    write_csv,
    write_hdf5,
)

DATA = Path(__file__).parent / "data"


def test_hdf5_layout_and_roundtrip(tmp_path):
    src = read_dump(DATA / "multi_changing_n.dump")
    out = write_hdf5(tmp_path / "f.h5", src, compression="gzip", source="multi")
    with h5py.File(out) as h:
        assert h.attrs["format"] == "orchestrator.post.frames" and h.attrs["version"] == 1
        assert h.attrs["n_frames"] == 3 and h.attrs["source"] == "multi"
        assert list(h.attrs["columns"]) == src[0].names
        assert h["timestep"][:].tolist() == [0, 100, 200]
        assert h["natoms"][:].tolist() == [2, 3, 1]
        assert h["offsets"][:].tolist() == [0, 2, 5, 6]
        assert h["columns/id"].dtype == np.int64 and h["columns/x"].shape == (6,)
        np.testing.assert_array_equal(h["box/hi"][2], [0.1, 0.1, 0.25])
        assert [b.decode() for b in h["box/boundary"][0]] == ["pp", "pp", "ff"]
        a, b = h["offsets"][1:3]
        np.testing.assert_array_equal(h["columns/x"][a:b], src[1]["x"])
    back = read_hdf5(out)
    assert all(x.equals(y) for x, y in zip(src, back))
    with HDF5Reader(out) as r:
        assert len(r) == 3 and r.frame_at(200).equals(src[2]) and r[-1].equals(src[2])


def test_hdf5_zero_atom_frames_triclinic_and_time(tmp_path):
    frames = read_dump(DATA / "liggghts_zero_first.dump")
    back = read_hdf5(write_hdf5(tmp_path / "z.h5", frames))
    assert [f.n_atoms for f in back] == [0, 0, 2]
    assert all(a.equals(b) for a, b in zip(frames, back))
    tri = read_dump(DATA / "triclinic_scaled.dump")
    (t,) = read_hdf5(write_hdf5(tmp_path / "t.h5", tri))
    assert t.box == tri[0].box
    timed = read_dump(DATA / "lammps_units_time.dump")
    assert [f.time for f in read_hdf5(write_hdf5(tmp_path / "u.h5", timed))] == [0.0, 0.0025]


def test_hdf5_rejects_changing_columns(tmp_path):
    frames = read_dump(DATA / "multi_changing_n.dump")
    frames[1] = frames[1].with_columns(["id", "x"])
    with pytest.raises(ValueError, match="all frames must match"):
        write_hdf5(tmp_path / "bad.h5", frames)


def test_csv_export_reads_back_exactly(tmp_path):
    src = read_dump(DATA / "multi_changing_n.dump")
    out = write_csv(tmp_path / "f.csv", src)
    df = pd.read_csv(out)
    assert list(df.columns) == ["timestep", *src[0].names]
    assert len(df) == 6
    assert df["timestep"].tolist() == [0, 0, 100, 100, 100, 200]
    for name in src[0].names:
        expected = np.concatenate([f[name] for f in src])
        assert df[name].to_numpy().tobytes() == expected.tobytes(), name


def test_summarize_and_format(tmp_path):
    s = summarize(DATA / "liggghts_zero_first.dump", dt=1e-5)
    assert s["frames"] == 3 and s["format"] == "dump"
    assert s["atoms"] == {"first": 0, "min": 0, "max": 2, "last": 2}
    assert s["timestep"] == {"first": 0, "last": 100, "span": 100, "interval": 50}
    assert s["time"]["span"] == pytest.approx(1e-3, rel=1e-12, abs=0)
    assert s["columns"][:3] == ["id", "type", "x"]
    assert s["box"]["boundary"] == ["ff", "ff", "ff"]
    json.dumps(s)
    text = format_summary(s)
    assert "frames    3" in text and "min 0, max 2" in text and "every 50" in text and "[ff ff ff]" in text
    series = summarize(str(DATA / "series" / "dump.*"))
    assert series["files"] == 3 and series["timestep"]["last"] == 1000
    assert "(3 files)" in format_summary(series)
    timed = summarize(DATA / "lammps_units_time.dump")
    assert timed["time"]["last"] == 0.0025


def test_summarize_truncated_file_warns():
    from orchestrator.post import TruncatedDumpWarning

    with pytest.warns(TruncatedDumpWarning):
        s = summarize(DATA / "truncated_last_frame.dump")
    assert s["frames"] == 2


def test_convert_by_suffix(tmp_path):
    h5 = convert(DATA / "multi_changing_n.dump", tmp_path / "m.hdf5")
    assert len(read_hdf5(h5)) == 3
    csv = convert(str(DATA / "series" / "dump.*"), tmp_path / "s.csv")
    assert pd.read_csv(csv)["timestep"].tolist() == [0, 200, 200, 1000, 1000, 1000]
    again = convert(h5, tmp_path / "again.csv")
    assert len(pd.read_csv(again)) == 6
    assert isinstance(open_frames(h5), HDF5Reader)
    with pytest.raises(UnsupportedFormatError, match=r"unknown suffix '\.parquet'.*\.csv, \.h5, \.hdf5"):
        convert(DATA / "multi_changing_n.dump", tmp_path / "x.parquet")
    with pytest.raises(UnsupportedFormatError):
        convert(DATA / "multi_changing_n.dump", tmp_path / "noext")


def test_convert_vtk_series(tmp_path):
    out = convert(str(DATA / "vtk" / "liggghts51" / "dump*.vtk"), tmp_path / "v.h5")
    frames = read_hdf5(out)
    assert [f.timestep for f in frames] == [0, 100]
    assert [f.n_atoms for f in frames] == [0, 3]
    np.testing.assert_array_equal(frames[1]["id"], [1, 2, 3])
