"""results.csv formatting: the bytes of numpy.savetxt(fmt="%.17g"), exact round trip,
streamed and one-go files identical, formatted here or in the forked worker."""
from __future__ import annotations

import io
import os
import subprocess
import sys

import numpy as np
import pytest

from tfcosim.util.csvworker import CsvWorker, can_fork
from tfcosim.util.csvfile import CsvStream, format_rows, read_csv, write_csv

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


@pytest.fixture
def needs_fork(request):
    """Run the test here when this process may fork (Linux, one thread), else
    in a fresh pytest process (threads left by earlier tests, e.g. dask's,
    forbid the fork here) and pass or fail with it; yields whether to run."""
    if can_fork():
        yield True
        return
    if not sys.platform.startswith("linux"):
        pytest.skip("the background writer is Linux only")
    assert not os.environ.get("TFCOSIM_TEST_FRESH"), "a fresh pytest process cannot fork either"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        f"{request.node.fspath}::{request.node.name}"],
                       capture_output=True, text=True, cwd=str(request.config.rootpath),
                       env={**os.environ, "TFCOSIM_TEST_FRESH": "1"})
    assert r.returncode == 0 and " passed" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]
    yield False


def _rows(n=5000, m=6):
    rng = np.random.default_rng(5)
    return np.arange(n) * 0.02, _held(rng, n, m, 25)


def test_background_stream_writes_the_same_bytes(tmp_path, needs_fork):
    if not needs_fork:
        return                                  # ran in a fresh process
    time, mat = _rows()
    cols = [f"c{i}" for i in range(mat.shape[1])]
    files = []
    for background in (True, False):
        s = CsvStream(tmp_path / f"{background}.csv", cols, background=background)
        assert (s._worker is not None) == background
        for a in range(0, len(time), 250):
            s.write(time[a:a + 250], mat[a:a + 250])
        files.append(s.commit().read_bytes())
        assert s.closed
    assert files[0] == files[1]
    assert files[0].decode() == "time," + ",".join(cols) + "\n" + _savetxt(np.column_stack([time, mat]))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["False.csv", "True.csv"]


def test_background_stream_discard_and_signals(tmp_path, needs_fork):
    if not needs_fork:
        return                                  # ran in a fresh process
    import signal
    time, mat = _rows(3000)
    cols = [f"c{i}" for i in range(mat.shape[1])]
    s = CsvStream(tmp_path / "a.csv", cols)
    pid = s._worker.pid
    s.write(time, mat)
    s._flush()
    os.kill(pid, signal.SIGINT)                 # a Ctrl-C reaches the whole process group: ignored
    os.kill(pid, signal.SIGTERM)
    s.write(time, mat)
    s.commit()
    assert len((tmp_path / "a.csv").read_text().splitlines()) == 1 + 2 * len(time)
    s = CsvStream(tmp_path / "b.csv", cols)
    pid = s._worker.pid
    s.write(time, mat)
    s.discard()
    assert s.closed and not (tmp_path / "b.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    with pytest.raises(ChildProcessError):     # reaped: no zombie left
        os.waitpid(pid, os.WNOHANG)


def test_worker_removes_its_file_when_the_parent_is_gone(tmp_path, needs_fork):
    if not needs_fork:
        return                                  # ran in a fresh process
    import tempfile
    fd, tmp = tempfile.mkstemp(dir=tmp_path)
    w = CsvWorker(fd, tmp, 3, format_rows)
    w.send(np.ones((4, 3)))
    w._pipe.close()                             # as if this process had died: no "done"
    assert w._wait() != 0
    assert list(tmp_path.iterdir()) == []


def test_worker_write_failure_is_an_oserror(tmp_path, needs_fork):
    if not needs_fork:
        return                                  # ran in a fresh process
    import errno
    import tempfile

    def full_disk(mat):
        raise OSError(errno.ENOSPC, "No space left on device")
    fd, tmp = tempfile.mkstemp(dir=tmp_path)
    w = CsvWorker(fd, tmp, 2, full_disk)
    with pytest.raises(OSError) as e:
        for _ in range(50):                      # the child fails on the first block; the pipe breaks
            w.send(np.ones((4096, 2)))
        w.finish(tmp)
    assert e.value.errno == errno.ENOSPC and w.pid is None


def test_no_fork_while_other_threads_run(tmp_path):
    import threading
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not can_fork()
        s = CsvStream(tmp_path / "t.csv", ["a"])
        assert s._worker is None
        s.write(np.arange(3.0), np.ones((3, 1)))
        assert s.commit().read_text() == "time,a\n0,1\n1,1\n2,1\n"
    finally:
        stop.set()
        t.join()
