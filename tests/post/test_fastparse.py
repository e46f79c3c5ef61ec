"""The compiled number parser must agree with Python's float() bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.post import _fastparse as fp


def _parse(tokens: list[str]):
    """(values, indices left to Python, status) for blank-separated tokens."""
    text = (" ".join(tokens) + "\n").encode()
    arr = np.frombuffer(text, dtype=np.uint8)
    out = np.empty(len(tokens) + 1)
    fb = np.empty((3, 8192), dtype=np.int64)
    st = np.zeros(fp.ParseStatus.SIZE, dtype=np.int64)
    fp.parse_block(arr, 0, 0, 0, False, out, fb[0], fb[1], fb[2], st, fp.POW5_HI, fp.POW5_LO, fp._POW10)
    return out[: st[0]].copy(), set(fb[2, : st[4]].tolist()), st


def _check(tokens: list[str]) -> int:
    vals, fallback, st = _parse(tokens)
    assert st[fp.ParseStatus.ERROR] == 0
    assert st[fp.ParseStatus.NVALUES] == len(tokens)
    ref = np.array([float(t) for t in tokens])
    conv = np.array([k not in fallback for k in range(len(tokens))])
    mismatch = np.flatnonzero(conv & (vals.view(np.uint64) != ref.view(np.uint64)))
    assert mismatch.size == 0, [tokens[k] for k in mismatch[:10]]
    return len(fallback)


@pytest.fixture(scope="module")
def random_doubles() -> np.ndarray:
    rng = np.random.default_rng(20240601)
    bits = rng.integers(0, 2**64 - 1, 60_000, dtype=np.uint64, endpoint=True)
    vals = bits.view(np.float64)
    vals = vals[np.isfinite(vals)]
    physical = (rng.random(20_000) - 0.5) * 10.0 ** rng.integers(-12, 12, 20_000)
    return np.concatenate([vals, physical, -physical])


@pytest.mark.parametrize("fmt", ["%.17g", "%.16g", "%.15g", "%g", "%.6e", "%.20e", "%.25g", "repr"])
def test_bit_exact_against_float(random_doubles, fmt):
    tokens = [repr(float(v)) for v in random_doubles] if fmt == "repr" else [fmt % v for v in random_doubles]
    nfb = _check(tokens)
    # only subnormals (and rare ambiguous >19-digit strings) go back to Python
    assert nfb < 0.01 * len(tokens)


def test_hard_cases_and_syntax():
    hard = ["2.2250738585072014e-308", "1.7976931348623157e308", "1.7976931348623158e308", "0.1",
            "9007199254740993", "9007199254740992", "9007199254740991", "1e23", "8.41e21", "-0", "-0.0",
            "0.000", "123456789012345678901234", "7.3177701707893310e+15", "+3", ".5", "5.", "-.5e-3",
            "1E+05", "00000123", "1e-400", "1e400", "0.00012345678901234567", "4.35679e-05",
            "1.00000000000000011102230246251565404236316680908203124",
            "1.00000000000000011102230246251565404236316680908203126",
            "3.0517578125e-05", "1448997445238699", "2.2250738585072011e-308"]
    _check(hard)
    vals, fallback, _ = _parse(["1.5", "abc", "1e", "inf", "nan", "1.2.3", "2"])
    assert vals[0] == 1.5 and vals[-1] == 2.0
    assert fallback >= {1, 2, 3, 5}
    assert np.signbit(_parse(["-0.0"])[0][0])


def test_line_structure_is_checked():
    text = b"1 2 3\n4 5 6\n7 8\n"
    res = fp.parse_numbers(text, 0, len(text), 3, 3)
    assert res.error == fp.ParseStatus.BAD_TOKEN_COUNT and res.error_line == 2 and res.error_tokens == 2
    text = b"1 2 3\n4 5 6 7 8\n"
    res = fp.parse_numbers(text, 0, len(text), 3, 2)
    assert res.error == fp.ParseStatus.BAD_TOKEN_COUNT and res.error_line == 1 and res.error_tokens == 5
    res = fp.parse_numbers(b"1 2 3\n\n4 5 6\n", 0, 13, 3, 2)
    assert res.error == 0 and res.nlines == 2
    assert res.values.tolist() == [1, 4, 2, 5, 3, 6]  # column-major
    res = fp.parse_numbers(b"1 2 3\n4 5 6\n", 0, 12, 3, 1)
    assert res.error == fp.ParseStatus.OVERFLOW
    res = fp.parse_numbers(b"xx\n9 8\n", 3, 7, 2, 1)  # a block inside a bigger buffer
    assert res.values.tolist() == [9, 8]
    with pytest.raises(ValueError):
        fp.parse_numbers(b"1 2 3", 0, 5, 3, 1)


def test_threads_split_gives_same_values():
    rng = np.random.default_rng(3)
    v = rng.normal(size=(400_000, 3))
    text = "".join("%.17g %.17g %.17g\n" % tuple(row) for row in v.tolist()).encode()
    assert len(text) > 4 << 20
    one = fp.parse_numbers(text, 0, len(text), 3, len(v), threads=1)
    four = fp.parse_numbers(text, 0, len(text), 3, len(v), threads=4)
    assert one.error == four.error == 0 and four.nlines == len(v)
    assert one.values.tobytes() == four.values.tobytes() == v.T.ravel().tobytes()


def test_stop_at_next_item_line():
    text = b"1 2\n3 4\nITEM: TIMESTEP\n5\n"
    res = fp.parse_numbers(text, 0, len(text), 2, 2, stop_at_item=True)
    assert res.error == 0 and res.nlines == 2 and text[res.stop:].startswith(b"ITEM:")
    assert res.values.tolist() == [1, 3, 2, 4]
    short = fp.parse_numbers(text, 0, len(text), 2, 3, stop_at_item=True)
    assert short.error == fp.ParseStatus.SHORT and short.nlines == 2 and short.stop == 8
    whole = fp.parse_numbers(b"1 2\n3 4\n", 0, 8, 2, 2, stop_at_item=True)
    assert whole.error == 0 and whole.stop == 8


def test_count_newlines():
    assert fp.count_newlines(np.frombuffer(b"a\nb\n\nc", dtype=np.uint8)) == 3
