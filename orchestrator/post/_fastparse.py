"""Exact, compiled parser for whitespace-separated numeric text blocks.

This is the hot path of :mod:`orchestrator.post.dump_text`: one call of the
numba-compiled :func:`parse_block` parses the whole ``ITEM: ATOMS`` block of a
frame (a zero-copy ``uint8`` view of the file's bytes) into a column-major
``float64`` table, checking on the way that every non-blank line holds exactly
``ncols`` values.  :func:`parse_numbers` wraps it, splitting blocks above 4 MiB
into line-aligned byte ranges parsed by a thread pool (the compiled code
releases the GIL).

Why a compiled parser: ``np.fromstring(block, sep=" ")`` and ``np.loadtxt``
parse at 40-60 MB/s on this kind of text, ``pandas.read_csv`` (C engine) at
150-500 MB/s; this parser runs at 400-800 MB/s per thread (see
``benchmarks/bench_dump_reader.py`` and ``orchestrator/post/README.md``).
Speed comes from a sentinel newline at the end of the block (no bounds checks
in the inner loops), eight fraction digits at a time (SWAR on an unaligned
64-bit load), a one-instruction 64x64->128-bit multiply (LLVM intrinsics), and
writing each value straight to its column.

Exactness
---------
Every value is rounded *correctly* (the same double as Python's ``float()``),
so text written with ``%.17g`` reads back bit for bit:

* a mantissa ``m <= 2**53`` with a decimal exponent ``|q| <= 22`` takes
  Clinger's fast path (``float(m) * 10**q`` or ``float(m) / 10**-q``: both
  operands are exact doubles, so the single IEEE operation rounds correctly);
* every other mantissa of up to 19 digits takes the Eisel-Lemire algorithm
  (D. Lemire, "Number parsing at a gigabyte per second", Softw. Pract. Exp.
  51 (2021); with the 128-bit product it needs no fallback for 19 digits or
  fewer: N. Mushtak & D. Lemire, Softw. Pract. Exp. 53 (2023)), using a
  table of 128-bit truncated powers of five generated here with Python's
  exact integers;
* more than 19 significant digits: the 19-digit prefix ``w`` and ``w + 1``
  are both converted; when they give the same double, that is the answer;
* anything else -- ambiguous long mantissas, subnormal results,
  ``nan``/``inf``, words -- is *not* guessed: its byte span is returned and the
  caller re-parses those few tokens with Python's ``float()`` (or, for words,
  the whole block on a slower exact path).

The tests compare this parser with ``float()`` on random doubles of all
magnitudes (``%.17g``, ``%.16g``, ``%.15g``, ``%g``, ``%.6e``, ``%.20e``,
``%.25g``, ``repr``), negatives, zeros and the classic hard cases.

``parse_block`` arguments
-------------------------
``buf`` (uint8, shape (nbytes,))
    The text block.  Its last byte must be ``b"\\n"`` (a sentinel that lets the inner loops
    run without bounds checks).  Bytes ``<= 32`` other than ``\\n`` count as blanks.
``ncols`` (int)
    Values expected on every non-blank line.  ``> 0``: ``out`` is filled column-major, value
    j of non-blank line i going to ``out[j * nrows + row0 + i]`` (so each column is a
    contiguous slice); ``<= 0``: no line check, values in text order.
``nrows``, ``row0`` (int)
    Rows of the whole table and the row of this block's first line (a block may be one of
    several chunks of a table).
``stop_at_item`` (bool)
    Stop at a line starting with ``I`` (the next ``ITEM:``): ``OK`` once ``nrows`` lines are
    read, ``SHORT`` before; ``status[STOP]`` is where.  Lets the caller parse a frame without
    first searching for its end.
``out`` (float64, shape (capacity,))
    Receives the values.  Tokens left to the caller hold NaN.
``fb_start``, ``fb_end``, ``fb_index`` (int64, shape (max_fallback,))
    For the ``status[NFALLBACK]`` tokens the parser did not convert: their byte span
    ``buf[fb_start[i]:fb_end[i]]`` and their index in ``out``.
``status`` (int64, shape (ParseStatus.SIZE,))
    See :class:`ParseStatus`.
``pow_hi``, ``pow_lo``, ``pow10``
    Tables (:data:`POW5_HI`, :data:`POW5_LO`, exact 10**k for k <= 22).

The parser is one loop over the bytes.  What it calls inside the loop is inlined
(``inline="always"``: the exponent, the check of a mantissa of more than 19 digits) or a plain
compiled function on a path taken at most once per token (Eisel-Lemire), once per block or
only on errors.  The digit loops and the conversion's fast path stay in the loop: moving them
into helpers (inlined or not) measured 20-60 % slower in ``benchmarks/bench_dump_reader.py``.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.cpython.unsafe.numbers import leading_zeros
from numba.extending import intrinsic

__all__ = ["BlockResult", "ParseStatus", "count_newlines", "default_threads", "parse_block", "parse_numbers"]

_SMALLEST_POW10 = -342
_LARGEST_POW10 = 308


def _power_of_five_table() -> tuple[np.ndarray, np.ndarray]:
    """128-bit normalised approximations of 5**q for q in [-342, 308].

    Returns the high and low 64-bit halves.  For q >= 0 the value is 5**q
    shifted so that its top bit is bit 127, truncated; for q < 0 it is
    2**b // 5**-q + 1 (rounded up), truncated to 128 bits, as in the
    reference implementation (fast_float).
    """
    hi = np.empty(_LARGEST_POW10 - _SMALLEST_POW10 + 1, dtype=np.uint64)
    lo = np.empty_like(hi)
    mask = (1 << 64) - 1
    for k, q in enumerate(range(_SMALLEST_POW10, _LARGEST_POW10 + 1)):
        if q < 0:
            power5 = 5 ** (-q)
            z = power5.bit_length()  # smallest z with 2**z >= power5 (power5 not a power of 2)
            if q >= -27:
                c = (1 << (z + 127)) // power5 + 1
            else:
                c = (1 << (2 * z + 128)) // power5 + 1
                while c >= (1 << 128):
                    c >>= 1
        else:
            c = 5**q
            if c.bit_length() < 128:
                c <<= 128 - c.bit_length()
            else:
                c >>= c.bit_length() - 128
        hi[k] = c >> 64
        lo[k] = c & mask
    return hi, lo


POW5_HI, POW5_LO = _power_of_five_table()
_POW10 = np.array([10.0**k for k in range(23)], dtype=np.float64)


class ParseStatus:
    """Indices into the ``status`` array returned by :func:`parse_block`."""

    NVALUES = 0  #: values written to ``out``
    NLINES = 1  #: non-blank lines seen
    ERROR = 2  #: one of the codes below
    ERROR_LINE = 3  #: 0-based line (counting blank lines) where parsing stopped
    NFALLBACK = 4  #: tokens left to the caller (spans in ``fb_start``/``fb_end``)
    ERROR_TOKENS = 5  #: tokens found on the offending line
    STOP = 6  #: byte offset where parsing stopped (start of the stop line, or the end)
    SIZE = 7

    OK = 0
    BAD_TOKEN_COUNT = 1  #: a line without ``ncols`` values
    OVERFLOW = 2  #: more lines than ``nrows``
    TOO_MANY_FALLBACKS = 3  #: more unconverted tokens than the span arrays hold
    SHORT = 4  #: (stop_at_item) an ``ITEM:`` line before ``nrows`` lines


@intrinsic
def _mul64(typingctx, a, b):
    """Full 64x64 -> 128-bit unsigned product ``(high, low)`` (one ``mul``)."""
    sig = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        i128 = ir.IntType(128)
        i64 = ir.IntType(64)
        prod = builder.mul(builder.zext(args[0], i128), builder.zext(args[1], i128))
        low = builder.trunc(prod, i64)
        high = builder.trunc(builder.lshr(prod, ir.Constant(i128, 64)), i64)
        return context.make_tuple(builder, signature.return_type, (high, low))

    return sig, codegen


@intrinsic
def _load_u64(typingctx, arr, i):
    """Little-endian uint64 made of ``arr[i:i+8]`` (an unaligned load)."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.uint8):
        return None
    sig = types.uint64(arr, types.intp)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [args[1]])
        ptr64 = builder.bitcast(ptr, ir.IntType(64).as_pointer())
        load = builder.load(ptr64)
        load.align = 1
        return load

    return sig, codegen


@njit(cache=True, nogil=True)
def _eisel_lemire(w, q, pow_hi, pow_lo):
    """Bits of the double nearest to ``w * 10**q`` (w > 0, w < 2**64).

    Returns ``(bits, ok)``; ``ok`` is False for results the caller must parse
    another way (subnormals).  Overflow gives the bits of +inf.
    """
    if q < -342:
        return np.uint64(0), True
    if q > 308:
        return np.uint64(0x7FF0000000000000), True
    lz = np.int64(leading_zeros(w))
    w = w << np.uint64(lz)
    idx = q + 342
    high, low = _mul64(w, pow_hi[idx])
    precision_mask = np.uint64(0x1FF)
    if (high & precision_mask) == precision_mask:
        high2, low2 = _mul64(w, pow_lo[idx])
        low = low + high2
        if high2 > low:
            high = high + np.uint64(1)
    upperbit = np.int64(high >> np.uint64(63))
    shift = np.uint64(upperbit + 9)
    mantissa = high >> shift
    power2 = ((217706 * q) >> 16) + 63 + upperbit - lz + 1023
    if power2 <= 0:
        return np.uint64(0), False
    if low <= np.uint64(1) and q >= -4 and q <= 23 and (mantissa & np.uint64(3)) == np.uint64(1):
        if (mantissa << shift) == high:
            mantissa = mantissa & ~np.uint64(1)
    mantissa = mantissa + (mantissa & np.uint64(1))
    mantissa = mantissa >> np.uint64(1)
    if mantissa >= (np.uint64(2) << np.uint64(52)):
        mantissa = np.uint64(1) << np.uint64(52)
        power2 += 1
    mantissa = mantissa & ~(np.uint64(1) << np.uint64(52))
    if power2 >= 2047:
        return np.uint64(0x7FF0000000000000), True
    return mantissa | (np.uint64(power2) << np.uint64(52)), True


@njit(cache=True, nogil=True)
def _fail(status, code, k, nlines, line, nfb, tokens, stop):
    status[0] = k
    status[1] = nlines
    status[2] = code
    status[3] = line
    status[4] = nfb
    status[5] = tokens
    status[6] = stop


@njit(cache=True, nogil=True, inline="always")
def _eight_digits(buf, i):
    """(is_eight_digits, value) of the 8 bytes at ``buf[i:i+8]`` (SWAR)."""
    v = _load_u64(buf, i)
    hi_mask = np.uint64(0xF0F0F0F0F0F0F0F0)
    test = (v & hi_mask) | (((v + np.uint64(0x0606060606060606)) & hi_mask) >> np.uint64(4))
    if test != np.uint64(0x3333333333333333):
        return False, np.uint64(0)
    v = v - np.uint64(0x3030303030303030)
    v = (v * np.uint64(10)) + (v >> np.uint64(8))
    mask = np.uint64(0x000000FF000000FF)
    mul1 = np.uint64(0x000F424000000064)
    mul2 = np.uint64(0x0000271000000001)
    v = (((v & mask) * mul1) + (((v >> np.uint64(16)) & mask) * mul2)) >> np.uint64(32)
    return True, v


@njit(cache=True, nogil=True)
def _digits_careful(buf, i):
    """Mantissa of a long digit string: 19 significant digits and the rest.

    Returns ``(i_end, m, q, ndigits, truncated)`` for the digits and optional
    fraction starting at ``buf[i]``; ``q`` is the decimal exponent of ``m``.
    """
    ten = np.uint64(10)
    zero = np.uint64(0)
    m = zero
    nd = 0
    q = 0
    ndigits = 0
    truncated = False
    d = np.int64(buf[i]) - 48
    while 0 <= d <= 9:
        if nd < 19:
            if m != zero or d != 0:
                m = m * ten + np.uint64(d)
                nd += 1
        else:
            q += 1
            if d != 0:
                truncated = True
        ndigits += 1
        i += 1
        d = np.int64(buf[i]) - 48
    if buf[i] == 46:
        i += 1
        d = np.int64(buf[i]) - 48
        while 0 <= d <= 9:
            if nd < 19:
                if m != zero or d != 0:
                    m = m * ten + np.uint64(d)
                    nd += 1
                q -= 1
            elif d != 0:
                truncated = True
            ndigits += 1
            i += 1
            d = np.int64(buf[i]) - 48
    return i, m, q, ndigits, truncated


#: Constants of the hot loop (numba freezes module-level scalars into the compiled code).
_TEN = np.uint64(10)
_E8 = np.uint64(100000000)
_ZERO = np.uint64(0)
_TWO53 = np.uint64(9007199254740992)
_SIGN_BIT = np.uint64(1) << np.uint64(63)


@njit(cache=True, nogil=True)
def _finish(status, ncols, k, nlines, line, nfb, tokens, i):
    """The status at the end of the block: its last line (without a newline) counted, or
    refused when it holds a wrong number of values."""
    if tokens != 0:
        if ncols > 0 and tokens != ncols:
            _fail(status, 1, k, nlines, line, nfb, tokens, i)
            return
        nlines += 1
    _fail(status, 0, k, nlines, line, nfb, 0, i)


@njit(cache=True, nogil=True)
def _count_rest_of_line(buf, i, tokens):
    """(values on the line, index of its newline), counting from ``buf[i]`` on (a line with
    too many values: the error path)."""
    while buf[i] != 10:
        if buf[i] > 32 and (i == 0 or buf[i - 1] <= 32):
            tokens += 1
        i += 1
    return tokens, i


@njit(cache=True, nogil=True, inline="always")
def _exponent(buf, i):
    """``(i_end, e, ok)`` of an exponent ``[eE][+-]digits`` whose ``e`` is ``buf[i]``; ``ok``
    is False when no digit follows; ``|e|`` saturates near 1e5."""
    i += 1
    c = buf[i]
    eneg = c == 45
    if c == 45 or c == 43:
        i += 1
    nexp = 0
    ev = 0
    d = np.int64(buf[i]) - 48
    while 0 <= d <= 9:
        if ev < 100000:
            ev = ev * 10 + d
        nexp += 1
        i += 1
        d = np.int64(buf[i]) - 48
    return i, -ev if eneg else ev, nexp > 0


@njit(cache=True, nogil=True, inline="always")
def _truncated_bits(m, q, pow_hi, pow_lo):
    """``(bits, ok)`` of a value with more than 19 significant digits, which lies in
    ``[m, m + 1) * 10**q``: when both ends round to the same double, that is it."""
    bits, ok = _eisel_lemire(m, q, pow_hi, pow_lo)
    bits2, ok2 = _eisel_lemire(m + np.uint64(1), q, pow_hi, pow_lo)
    return bits, ok and ok2 and bits == bits2


@njit(cache=True, nogil=True)
def parse_block(buf, ncols, nrows, row0, stop_at_item, out, fb_start, fb_end, fb_index, status,
                pow_hi, pow_lo, pow10):
    """Parse whitespace-separated numbers from ``buf`` (uint8, ending in a sentinel newline)
    into ``out`` (float64): the arguments are described under "parse_block" in the module
    docstring, the outcome in :class:`ParseStatus`."""
    n, cap, maxfb = buf.size, out.size, fb_start.size
    bits_view = out.view(np.uint64)
    k = line = nlines = tokens = nfb = i = line_start = 0  # values, lines, ..., byte index
    while i < n:
        c = buf[i]
        if c == 10:
            if tokens != 0:
                if ncols > 0 and tokens != ncols:
                    _fail(status, 1, k, nlines, line, nfb, tokens, i)
                    return
                nlines += 1
            tokens = 0
            line += 1
            i += 1
            line_start = i
            continue
        if c <= 32:
            i += 1
            continue
        start = i
        if stop_at_item and c == 73 and tokens == 0:  # 'I': the next frame's ITEM line
            _fail(status, 0 if row0 + nlines >= nrows else 4, k, nlines, line, nfb, 0, line_start)
            return
        if ncols > 0:
            if tokens >= ncols:  # too many values on this line: count them, then fail
                extra, i = _count_rest_of_line(buf, i, tokens)
                _fail(status, 1, k, nlines, line, nfb, extra, i)
                return
            idx = tokens * nrows + row0 + nlines
        else:
            idx = k
        if (row0 + nlines >= nrows) if ncols > 0 else (k >= cap):  # no room for the value
            _fail(status, 2, k, nlines, line, nfb, tokens, i)
            return
        # ---- sign, leading zeros, digits, fraction
        neg = c == 45  # '-'
        if c == 45 or c == 43:
            i += 1
        digits_start = i
        nz = 0
        while buf[i] == 48:
            i += 1
            nz += 1
        m = _ZERO
        nd = 0
        d = np.int64(buf[i]) - 48
        while 0 <= d <= 9:
            m = m * _TEN + np.uint64(d)
            nd += 1
            i += 1
            d = np.int64(buf[i]) - 48
        nfrac = 0
        if buf[i] == 46:  # '.'
            i += 1
            if nd == 0:
                while buf[i] == 48:
                    i += 1
                    nfrac += 1
            # eight fraction digits at a time (SWAR)
            while i + 8 <= n:
                is8, v8 = _eight_digits(buf, i)
                if not is8:
                    break
                m = m * _E8 + v8
                nd += 8
                nfrac += 8
                i += 8
            d = np.int64(buf[i]) - 48
            while 0 <= d <= 9:
                m = m * _TEN + np.uint64(d)
                nd += 1
                nfrac += 1
                i += 1
                d = np.int64(buf[i]) - 48
        good = nd + nz + nfrac > 0
        truncated, q = False, -nfrac
        if nd > 19:
            _, m, q, _, truncated = _digits_careful(buf, digits_start)
        c = buf[i]
        if good and (c == 101 or c == 69):  # 'e' 'E'
            i, e, good = _exponent(buf, i)
            q += e
        if buf[i] > 32:
            good = False
        # ---- to binary: Clinger's fast path, else exact bits (zero, Eisel-Lemire)
        if good:
            bits, exact = _ZERO, True
            if truncated:
                bits, good = _truncated_bits(m, q, pow_hi, pow_lo)
            elif m <= _TWO53 and -22 <= q <= 22 and m != _ZERO:
                v = np.float64(m)
                v = v / pow10[-q] if q < 0 else v * pow10[q]
                out[idx] = -v if neg else v
                exact = False
            elif m != _ZERO:
                bits, good = _eisel_lemire(m, q, pow_hi, pow_lo)
            if good and exact:  # zero, more than 19 digits, or Eisel-Lemire
                bits_view[idx] = (bits | _SIGN_BIT) if neg else bits
        if not good:
            while buf[i] > 32:
                i += 1
            if nfb >= maxfb:
                _fail(status, 3, k, nlines, line, nfb, tokens, i)
                return
            fb_start[nfb] = start
            fb_end[nfb] = i
            fb_index[nfb] = idx
            out[idx] = np.nan
            nfb += 1
        k += 1
        tokens += 1
    _finish(status, ncols, k, nlines, line, nfb, tokens, i)


@njit(cache=True, nogil=True)
def count_newlines(buf):
    """Number of ``b"\\n"`` bytes in a uint8 array (vectorised by LLVM, ~20 GB/s)."""
    n = 0
    for i in range(buf.size):
        if buf[i] == 10:
            n += 1
    return n


# --------------------------------------------------------------------------- Python side

_MAX_FALLBACK = 4096
_PARALLEL_MIN_BYTES = 4 << 20
_pool: ThreadPoolExecutor | None = None
_pool_size = 0


@dataclass
class BlockResult:
    """What :func:`parse_numbers` found in a block.

    Attributes
    ----------
    values : ndarray of float64, shape (ncols * nrows,)
        Column-major table: column j is ``values[j * nrows:(j + 1) * nrows]``;
        NaN where ``fallback`` lists a token.  Complete only when ``error == OK``
        and ``nlines == nrows``.
    nlines : int
        Non-blank lines parsed.
    error : int
        A :class:`ParseStatus` code (``OK`` = 0).
    error_line : int
        0-based line of the block (blank lines included) where the error was found.
    error_tokens : int
        Tokens found on that line (for ``BAD_TOKEN_COUNT``).
    fallback : list of (start, end, index)
        Tokens not converted: byte span relative to the block, index in ``values``.
    stop : int
        Offset (relative to the block) where parsing stopped: the end, or with
        ``stop_at_item`` the start of the next ``ITEM:`` line.
    """

    values: np.ndarray
    nlines: int
    error: int
    error_line: int
    error_tokens: int
    fallback: list[tuple[int, int, int]]
    stop: int = 0


def _get_pool(threads: int) -> ThreadPoolExecutor:
    global _pool, _pool_size
    if _pool is None or _pool_size < threads:
        if _pool is not None:
            _pool.shutdown(wait=False)
        _pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="dump-parse")
        _pool_size = threads
    return _pool


def default_threads() -> int:
    """Threads used to parse one big block: ``$ORCHESTRATOR_POST_THREADS`` or min(4, CPUs)."""
    env = os.environ.get("ORCHESTRATOR_POST_THREADS")
    if env:
        return max(1, int(env))
    return max(1, min(4, os.cpu_count() or 1))


def _new_fallback(k: int = 1) -> np.ndarray:
    return np.empty((k, 3, _MAX_FALLBACK), dtype=np.int64)


def _fallback_list(fb: np.ndarray, n: int, shift: int = 0) -> list[tuple[int, int, int]]:
    return list(zip((fb[0, :n] + shift).tolist(), (fb[1, :n] + shift).tolist(), fb[2, :n].tolist()))


def _run_serial(arr: np.ndarray, ncols: int, nrows: int, stop_at_item: bool = False) -> BlockResult:
    out = np.empty(ncols * nrows, dtype=np.float64)
    fb = _new_fallback()[0]
    status = np.zeros(ParseStatus.SIZE, dtype=np.int64)
    parse_block(arr, ncols, nrows, 0, stop_at_item, out, fb[0], fb[1], fb[2], status, POW5_HI, POW5_LO, _POW10)
    return BlockResult(
        values=out,
        nlines=int(status[ParseStatus.NLINES]),
        error=int(status[ParseStatus.ERROR]),
        error_line=int(status[ParseStatus.ERROR_LINE]),
        error_tokens=int(status[ParseStatus.ERROR_TOKENS]),
        fallback=_fallback_list(fb, int(status[ParseStatus.NFALLBACK])),
        stop=int(status[ParseStatus.STOP]),
    )


def parse_numbers(buf, start: int, end: int, ncols: int, nrows: int, threads: int = 1,
                  stop_at_item: bool = False) -> BlockResult:
    """Parse the numeric table ``buf[start:end]`` (``ncols`` values per line).

    Parameters
    ----------
    buf : bytes, bytearray, mmap or any buffer with ``find``
        Holds the block; ``buf[end - 1]`` must be ``b"\\n"``.  Not copied.
    start, end : int
        Byte range of the block.
    ncols : int
        Values per line (> 0).
    nrows : int
        Lines expected; more give ``ParseStatus.OVERFLOW``.
    threads : int
        Threads for blocks above 4 MiB, each parsing a line-aligned byte range
        (the compiled parser releases the GIL).  Any irregularity found in
        parallel is re-parsed serially, so the reported error is the first one.
    stop_at_item : bool
        ``end`` is only a bound: stop at the first line starting with ``I``
        (the next frame's ``ITEM:``), reported in ``BlockResult.stop``; serial.

    Returns
    -------
    BlockResult
    """
    if end <= start or buf[end - 1:end] != b"\n":
        raise ValueError("block must be non-empty and end with a newline")
    if ncols <= 0:
        raise ValueError("ncols must be positive")
    arr = np.frombuffer(buf, dtype=np.uint8, count=end - start, offset=start)
    nbytes = end - start
    if stop_at_item or threads <= 1 or nbytes < _PARALLEL_MIN_BYTES or nrows < 2 * threads:
        return _run_serial(arr, ncols, nrows, stop_at_item)
    bounds = [0]
    for c in range(1, threads):
        j = buf.find(b"\n", start + nbytes * c // threads, end)
        bounds.append(max(bounds[-1], j + 1 - start))
    bounds.append(nbytes)
    newlines = [int(count_newlines(arr[bounds[c]:bounds[c + 1]])) for c in range(threads)]
    rows0 = np.concatenate([[0], np.cumsum(newlines)])
    if rows0[-1] != nrows:
        return _run_serial(arr, ncols, nrows)
    out = np.empty(ncols * nrows, dtype=np.float64)
    fb = _new_fallback(threads)
    status = np.zeros((threads, ParseStatus.SIZE), dtype=np.int64)
    pool = _get_pool(threads)
    futures = [
        pool.submit(parse_block, arr[bounds[c]:bounds[c + 1]], ncols, nrows, int(rows0[c]), False, out,
                    fb[c, 0], fb[c, 1], fb[c, 2], status[c], POW5_HI, POW5_LO, _POW10)
        for c in range(threads)
    ]
    for f in futures:
        f.result()
    regular = all(
        status[c, ParseStatus.ERROR] == ParseStatus.OK and status[c, ParseStatus.NLINES] == newlines[c]
        for c in range(threads)
    )
    if not regular:
        return _run_serial(arr, ncols, nrows)
    fallback = []
    for c in range(threads):
        fallback.extend(_fallback_list(fb[c], int(status[c, ParseStatus.NFALLBACK]), bounds[c]))
    return BlockResult(values=out, nlines=nrows, error=ParseStatus.OK, error_line=0, error_tokens=0,
                       fallback=fallback, stop=nbytes)
