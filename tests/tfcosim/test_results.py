"""results.csv formatting: the bytes of numpy.savetxt(fmt="%.17g"), exact round trip,
streamed and one-go files identical."""
from __future__ import annotations

import io

import numpy as np
import pytest

from tfcosim.results import CsvStream, format_rows, read_csv, write_csv

ODD = [0.0, -0.0, np.nan, np.inf, -np.inf, 1e-300, 5e-324, -5e-324, 1e17, 123456789012345678.0,
       0.1, 1 / 3, -2.5, 1e16, 9007199254740993.0, 1.0, -1.0]


def _savetxt(mat) -> str:
    f = io.StringIO()
    np.savetxt(f, mat, delimiter=",", fmt="%.17g")
    return f.getvalue()


def _held(rng, n, m, hold):
    """Columns that change every row and columns held for ``hold`` rows (as the
    2 Hz outputs on the 50 Hz grid), with special values mixed in."""
    mat = rng.standard_normal((n, m)) * 10.0 ** rng.integers(-5, 6, size=m)
    for j in range(0, m, 2):
        mat[:, j] = np.repeat(mat[::hold, j], hold)[:n]
    mat[rng.integers(0, n, size=n // 7), rng.integers(0, m, size=n // 7)] = \
        rng.choice(ODD, size=n // 7)
    return mat


@pytest.mark.parametrize("n,m,hold", [(1, 1, 1), (2, 3, 2), (257, 9, 25), (1000, 38, 25), (50, 4, 1)])
def test_format_rows_is_savetxt_byte_for_byte(n, m, hold):
    mat = _held(np.random.default_rng(n * 100 + m), n, m, hold)
    assert format_rows(mat) == _savetxt(mat)


def test_format_rows_special_values_and_signed_zero():
    mat = np.array([ODD, ODD[::-1], [-0.0] * len(ODD), [0.0] * len(ODD)])
    text = format_rows(mat)
    assert text == _savetxt(mat)
    assert text.splitlines()[2].split(",") == ["-0"] * len(ODD)      # -0.0 is not merged with 0.0
    assert text.splitlines()[3].split(",") == ["0"] * len(ODD)


def test_format_rows_empty():
    assert format_rows(np.zeros((0, 5))) == ""
    assert format_rows(np.zeros((3, 0))) == "\n\n\n"


def test_streamed_equals_one_go_and_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(7)
    n, cols = 3001, ["a", "b", "c", "d"]
    mat = _held(rng, n, len(cols), 25)
    time = np.arange(n) * 0.02
    write_csv(tmp_path / "one.csv", time, {c: mat[:, i] for i, c in enumerate(cols)}, cols)
    s = CsvStream(tmp_path / "streamed.csv", cols)
    for a, b in ((0, 1), (1, 700), (700, 701), (701, n)):     # uneven chunks, runs cut by chunk ends
        s.write(time[a:b], mat[a:b])
    s.commit()
    one = (tmp_path / "one.csv").read_bytes()
    assert one == (tmp_path / "streamed.csv").read_bytes()
    assert one.split(b"\n", 1)[1].decode() == _savetxt(np.column_stack([time, mat]))
    back = read_csv(tmp_path / "one.csv")
    assert np.array_equal(back["time"], time)
    for i, c in enumerate(cols):
        assert np.array_equal(back[c], mat[:, i], equal_nan=True)
        assert np.array_equal(np.signbit(back[c]), np.signbit(mat[:, i]))


def test_format_rows_blocks_of_held_columns():
    """Adjacent held columns (the 2 Hz outputs sit side by side in results.csv) with
    runs that start at different rows, one changing every row in between, NaN and
    signed zeros inside held runs, and a column held for the whole chunk."""
    rng = np.random.default_rng(3)
    n = 700
    cols = [rng.standard_normal(n)]                                   # changes every row
    for hold, offset in ((25, 0), (25, 7), (50, 3), (1000, 0), (13, 12)):
        v = rng.standard_normal(n // hold + 2) * 1e3
        cols.append(np.repeat(v, hold)[offset:offset + n])
    cols.append(rng.standard_normal(n))
    cols += [np.repeat([0.0, -0.0, np.nan, 1e-300, -np.inf], 140), np.full(n, 5e-324)]
    mat = np.column_stack(cols)
    assert format_rows(mat) == _savetxt(mat)
    for a, b in ((0, 1), (1, 26), (3, 700)):
        assert format_rows(mat[a:b]) == _savetxt(mat[a:b])


def test_stream_buffers_and_reuses_nothing_of_the_callers(tmp_path):
    """The stream keeps its own copy of each block (the caller reuses its arrays), in
    blocks smaller and larger than its buffer, and writes everything at commit."""
    rng = np.random.default_rng(11)
    n, cols = 20_000, ["a", "b", "c"]
    mat = _held(rng, n, len(cols), 25)
    time = np.arange(n) * 0.02
    s = CsvStream(tmp_path / "s.csv", cols)
    t_buf, m_buf = np.empty(250), np.empty((250, len(cols)))
    bounds = [0, 250, 500, 9500, 9750, n]
    for a, b in zip(bounds, bounds[1:]):
        if b - a == 250:                                   # the master's way: one reused chunk array
            t_buf[:], m_buf[:] = time[a:b], mat[a:b]
            s.write(t_buf, m_buf)
            t_buf[:], m_buf[:] = np.nan, np.nan
        else:
            s.write(time[a:b], mat[a:b])
    assert s.rows == n
    s.commit()
    text = (tmp_path / "s.csv").read_text()
    assert text == "time,a,b,c\n" + _savetxt(np.column_stack([time, mat]))
