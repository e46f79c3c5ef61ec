"""The dump writer: exact round trips through the reader."""

from __future__ import annotations

import gzip
import io
from pathlib import Path

import numpy as np
import pytest

from orchestrator.post import Box, DumpReader, DumpWriter, Frame, read_dump, write_dump

DATA = Path(__file__).parent / "data"


def _random_frame(rng, n: int, timestep: int, box: Box) -> Frame:
    bits = rng.integers(0, 2**63, n, dtype=np.uint64)
    wild = bits.view(np.float64)
    wild[~np.isfinite(wild)] = 1.0
    cols = {
        "id": rng.permutation(np.arange(1, n + 1)),
        "type": rng.integers(1, 4, n),
        "x": rng.random(n) * 0.1,
        "y": (rng.random(n) - 0.5) * 1e-7,
        "z": rng.normal(size=n) * 1e3,
        "vx": -rng.random(n) * 1e-12,
        "radius": np.full(n, 0.003),
        "c_wild": wild,
    }
    return Frame(timestep, box, cols)


@pytest.fixture
def frames():
    rng = np.random.default_rng(42)
    box = Box([0.0, -0.05, 0.0], [0.1, 0.05, 0.3], boundary=("pp", "pp", "fm"))
    return [_random_frame(rng, 0, 0, box), _random_frame(rng, 500, 1000, box), _random_frame(rng, 37, 2000, box)]


def test_roundtrip_is_bit_exact(tmp_path, frames):
    p = tmp_path / "out.dump"
    assert write_dump(p, frames) == 3
    back = read_dump(p)
    assert len(back) == 3
    for a, b in zip(frames, back):
        assert a.equals(b), (a, b)
        assert b["id"].dtype == np.int64 and b["c_wild"].dtype == np.float64


def test_roundtrip_gzip_and_incremental_writer(tmp_path, frames):
    p = tmp_path / "out.dump.gz"
    with DumpWriter(p) as w:
        for f in frames:
            w.write_frame(f.timestep, f.box, f.columns)
        assert w.frames_written == 3
    with gzip.open(p, "rt") as fh:
        assert fh.readline() == "ITEM: TIMESTEP\n"
    reader = DumpReader(p)
    assert all(a.equals(b) for a, b in zip(frames, reader))
    assert reader.frame_at(2000).equals(frames[2])


def test_triclinic_box_roundtrip(tmp_path):
    box = Box([0.0, 0.0, 0.0], [2.0, 3.0, 4.0], tilt=[0.5, -0.25, 0.75], boundary=("pp", "pp", "pp"))
    f = Frame(7, box, {"id": np.array([1, 2]), "x": np.array([0.1, 0.2])})
    p = tmp_path / "tri.dump"
    write_dump(p, f)
    assert "ITEM: BOX BOUNDS xy xz yz pp pp pp" in p.read_text()
    (g,) = read_dump(p)
    assert g.box == box and g.equals(f)
    # writing a box read from a file reproduces its printed bounds exactly
    write_dump(tmp_path / "tri2.dump", g)
    assert (tmp_path / "tri2.dump").read_text() == p.read_text()


def test_rewriting_a_liggghts_dump_keeps_every_value(tmp_path):
    src = read_dump(DATA / "liggghts_zero_first.dump")
    write_dump(tmp_path / "copy.dump", src)
    back = read_dump(tmp_path / "copy.dump")
    assert all(a.equals(b) for a, b in zip(src, back))
    assert back[0].n_atoms == 0 and back[0].names == src[0].names


def test_writer_accepts_plain_boxes_and_file_objects():
    buf = io.StringIO()
    w = DumpWriter(buf)
    w.write_frame(3, [[0, 1], [0, 2], [0, 3]], {"id": np.array([1]), "x": np.array([0.5])}, time=0.25)
    w.close()
    text = buf.getvalue()
    assert text.startswith("ITEM: TIME\n0.25\nITEM: TIMESTEP\n3\n")
    assert "ITEM: BOX BOUNDS pp pp pp\n0 1\n0 2\n0 3\n" in text
    assert text.endswith("ITEM: ATOMS id x\n1 0.5\n")
    raw = io.BytesIO()
    DumpWriter(raw, boundary=("ff", "ff", "ff")).write_frame(0, ([0, 0, 0], [1, 1, 1]), {"id": np.array([1, 2])})
    assert b"ITEM: BOX BOUNDS ff ff ff" in raw.getvalue()


def test_writer_rejects_bad_columns(tmp_path):
    w = DumpWriter(tmp_path / "x.dump")
    with pytest.raises(ValueError, match="has 2 rows, expected 3"):
        w.write_frame(0, [[0, 1]] * 3, {"id": np.arange(3), "x": np.zeros(2)})
    with pytest.raises(ValueError, match="1-D"):
        w.write_frame(0, [[0, 1]] * 3, {"pos": np.zeros((3, 3))})
    with pytest.raises(ValueError, match="cannot make a box"):
        w.write_frame(0, [0, 1], {"id": np.arange(3)})
    w.close()
