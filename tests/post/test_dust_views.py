"""The final-state views of a dust collision: fragment ranks, the OVITO dump, the picture."""
from __future__ import annotations

import numpy as np

from orchestrator.post.dump_text import DumpReader
from orchestrator.post.dust_views import (draw_remnant, fragment_rank, largest_fragments,
                                          remnant_origin, write_remnant_dump)


def _state():
    # fragment labels 0..3 with sizes 2, 5, 1, 5: ranks by size, ties in label order
    frag = np.array([0, 0, 1, 1, 1, 1, 1, 2, 3, 3, 3, 3, 3])
    labels = np.array([0, 1, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 0])
    x = np.arange(39, dtype=float).reshape(13, 3) * 1e-7
    return x, labels, frag


def test_fragment_rank_orders_by_size_with_stable_ties():
    _, labels, frag = _state()
    assert fragment_rank(frag).tolist() == [2, 2, 0, 0, 0, 0, 0, 3, 1, 1, 1, 1, 1]
    assert largest_fragments(frag) == [5, 5, 2, 1]
    assert remnant_origin(labels, frag) == {"A": 3, "B": 2}


def test_remnant_dump_reads_back(tmp_path):
    x, labels, frag = _state()
    path = tmp_path / "remnant.dump"
    write_remnant_dump(path, x, 1e-7, labels, frag, step=1234)
    with DumpReader(path) as reader:
        (f,) = list(reader)
    assert f.timestep == 1234 and f.n_atoms == 13
    assert list(f.columns) == ["id", "type", "x", "y", "z", "radius", "origin", "fragment"]
    assert np.array_equal(f.columns["origin"], labels)
    assert np.array_equal(f.columns["type"], labels + 1)
    assert np.array_equal(f.columns["fragment"], fragment_rank(frag))
    assert np.allclose(f.columns["x"], x[:, 0], rtol=1e-9, atol=0)
    assert np.all(f.columns["radius"] == 1e-7)
    text = path.read_text().splitlines()
    assert text[8] == "ITEM: ATOMS id type x y z radius origin fragment"


def test_picture_is_written(tmp_path):
    x, labels, frag = _state()
    draw_remnant(tmp_path / "remnant.png", x, labels, frag, "test")
    data = (tmp_path / "remnant.png").read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 5_000
