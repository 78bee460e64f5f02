"""A background process that imports matplotlib while a mission runs and
then draws the run's figures: importing matplotlib and drawing the first
figure (fonts, caches) take about as long as a short simulation, so a run
that plots starts the worker first (:func:`start_worker`) and hands it the
prepared job at the end (:meth:`PlotWorker.draw`). While the mission runs
the worker also lays the figures out and draws each once empty
(:func:`tfcosim.plots.mission.new_layout`: panels, labels, ticks), which
takes about a fifth off drawing them when the data comes. A layout costs
more processor time than it saves, so the worker lays out only while a
processor is idle (:data:`SPARE_PROCESSORS`) and no job is waiting yet (a
short mission). It draws the time series in a forked copy of itself while
it draws the other two figures, so the figures take about half the time on
two processors.

The worker is forked from the run (:class:`tfcosim.plots.forkproc.ForkedProcess`:
numpy and tfcosim are imported already, which saves a new interpreter's
start and those imports) where the run has a single thread, else it is a
new interpreter. Protocol: the parent (for a new interpreter, passing its
``sys.path`` as JSON, the one argument) writes ``(out_dir, job)`` pickles to
the worker's input; the worker answers each job with ``("ok", {name:
path})`` or ``("error", message)`` on its output. The worker
ignores SIGINT and SIGHUP (the parent handles them and ends the worker), a
SIGTERM ends it cleanly (a PNG being written is removed, as every PNG is
written to a temporary file and renamed), and it exits when its stdin
closes. The parent ends a worker that has answered every job with SIGKILL
(it has nothing half written; its interpreter's orderly exit would cost
the run time), a busy one with SIGTERM. If the worker cannot start or
dies, the parent draws itself.
"""
from __future__ import annotations

import json
import os
import pickle
import select
import signal
import subprocess
import sys
from pathlib import Path
from typing import Dict, Mapping, Optional

__all__ = ["PlotWorker", "start_worker", "serve"]

_BOOT = ("import json, signal, sys\n"
         "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
         "signal.signal(signal.SIGHUP, signal.SIG_IGN)\n"
         "def _stop(*a):\n    raise SystemExit(0)\n"
         "signal.signal(signal.SIGTERM, _stop)\n"
         "sys.path[:0] = json.loads(sys.argv[1])\n"
         "from tfcosim.plots.worker import serve\n"
         "serve()\n")


class PlotWorker:
    """The parent's handle on the worker process."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        #: a job was sent and not answered: the worker may be writing a PNG
        self.busy = False

    def draw(self, out_dir: Path, job: Mapping[str, object], meanwhile=None) -> Dict[str, Path]:
        """Draw a :func:`tfcosim.plots.mission.prepare_run` job into
        ``out_dir`` in the worker (in this process if the worker is gone).
        ``meanwhile()``, if given, is called once the job is sent, so this
        process works while the worker draws (after the figures if it draws
        them itself)."""
        sent = False
        try:
            self.busy = True
            pickle.dump((str(out_dir), dict(job)), self.proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self.proc.stdin.flush()
            sent = True
            if meanwhile is not None:
                meanwhile()
            status, value = pickle.load(self.proc.stdout)
            self.busy = False
        except (OSError, EOFError, pickle.UnpicklingError):   # the worker died: draw here
            self.close()
            from .mission import render_run
            paths = render_run(out_dir, job)
            if meanwhile is not None and not sent:
                meanwhile()
            return paths
        if status != "ok":
            raise RuntimeError(value)
        return {k: Path(v) for k, v in value.items()}

    def close(self) -> None:
        """End the worker (at once, also in the middle of a figure) and reap it.
        An idle worker (every job answered, so no PNG half written) is
        killed outright: its interpreter's clean exit, with matplotlib
        loaded, would cost the run a few tenths of a second; a busy one gets
        SIGTERM, which removes the PNG it is writing."""
        p = self.proc
        if p.poll() is None:
            try:
                if self.busy:
                    p.terminate()
                else:
                    p.kill()
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for f in (p.stdin, p.stdout):
            try:
                f.close()
            except OSError:
                pass


def start_worker() -> Optional[PlotWorker]:
    """Start a worker (it begins importing matplotlib at once): forked from
    this process where it has a single thread, else a new interpreter;
    ``None`` if it cannot be started (the run then draws in its own process)."""
    from ..util.csvworker import can_fork
    if can_fork():
        from .forkproc import ForkedProcess
        try:
            return PlotWorker(ForkedProcess(_serve_forked))
        except OSError:
            pass
    try:
        proc = subprocess.Popen([sys.executable, "-c", _BOOT, json.dumps(list(sys.path))], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, close_fds=True)
    except OSError:
        return None
    return PlotWorker(proc)


def _warm_up() -> None:
    """Import what the figures need and draw one small figure with text
    (loads the fonts and fills matplotlib's caches)."""
    import io

    import matplotlib.cm  # noqa: F401
    import matplotlib.colors  # noqa: F401
    from .common import new_figure, write_png
    fig = new_figure(figsize=(2, 1.5))
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label="θ δs −z")
    ax.fill_between([0, 1], [0, 1], 0)
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle("warm-up", fontsize=9)
    write_png(fig, io.BytesIO(), 30)


#: processors the machine must have had idle, on average, while the worker
#: imported matplotlib, for it to lay the figures out in advance: a layout
#: costs more processor time than it later saves, which pays only where a
#: processor is idle while the mission runs; where the mission and the
#: worker already fill the machine (two processors: the mission's master and
#: its results writer, and the worker), laying out would slow the mission
SPARE_PROCESSORS = 0.75
#: the layouts the worker makes while the mission runs, in this order: the
#: figures of a plan-view run (the thin track's layout is made when a job needs it)
PREPARED = (("timeseries", True), ("track", False), ("profile",))


def _prepare_layouts(stop=lambda: False) -> Dict[tuple, object]:
    """The figures of :data:`PREPARED`, each drawn once empty (that creates
    the axes' ticks and caches the labels' text layout for the final draw),
    until ``stop()`` says a job is waiting."""
    from .mission import new_layout
    layouts = {}
    for key in PREPARED:
        if stop():
            break
        layouts[key] = layout = new_layout(key)
        layout[0].canvas.draw()
    return layouts


def _cpu_times() -> Optional[tuple]:
    """(idle, total) time of all the machine's processors so far, in clock
    ticks (``/proc/stat``: idle and I/O wait; total without the guest
    times, which user time includes), or None where there is no /proc/stat."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return (v[3] + v[4], sum(v)) if len(v) >= 5 else None


def _idle_processors(before: Optional[tuple], after: Optional[tuple], ncpu: int) -> float:
    """How many of ``ncpu`` processors were idle on average between two
    :func:`_cpu_times` readings (0 when either is missing or no time passed)."""
    if before is None or after is None or after[1] <= before[1]:
        return 0.0
    return ncpu * (after[0] - before[0]) / (after[1] - before[1])


def _readable(f) -> bool:
    """Whether ``f``'s descriptor has data waiting (does not block; what ``f``
    has already read into its buffer does not count)."""
    try:
        return bool(select.select([f], [], [], 0)[0])
    except (OSError, ValueError):
        return False


def _render_split(out_dir: Path, job: Mapping[str, object], layouts: Dict[tuple, object]) -> Dict[str, Path]:
    """:func:`tfcosim.plots.mission.render_run` on two processors: a forked
    copy of the worker draws ``timeseries.png`` while the worker draws the
    other two (the worker has no threads, so forking it is safe). A layout
    from ``layouts`` is used once and removed."""
    from .mission import draw_figure, render_run
    ts_path = Path(out_dir) / "timeseries.png"
    try:
        pid = os.fork()
    except OSError:
        return render_run(out_dir, job, layouts)
    if pid == 0:   # the copy: one figure, then leave without running the parent's cleanup
        code = 1
        try:
            draw_figure("timeseries", ts_path, job, layouts)
            code = 0
        finally:
            os._exit(code)
    layouts.pop(("timeseries", True), None)    # the copy used it: what is left here is untouched
    done = False
    try:
        paths = {"track": draw_figure("track", Path(out_dir) / "track.png", job, layouts),
                 "profile": draw_figure("profile", Path(out_dir) / "profile.png", job, layouts)}
        done = True
    finally:
        if not done:   # ended (SIGTERM) or failed: end the copy too; its temporary PNG is removed
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        _, status = os.waitpid(pid, 0)
    if status != 0:   # draw it here to report the copy's error
        draw_figure("timeseries", ts_path, job)
    paths["timeseries"] = ts_path
    return paths


def _serve_forked(inp, out) -> None:
    """The forked worker: the signals as a new interpreter's worker sets them
    (:data:`_BOOT`), then :func:`serve` on the pipes."""
    import gc
    gc.freeze()    # the run's objects: never collected here, so the collector leaves their pages shared

    def stop(*a):
        raise SystemExit(0)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, stop)
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    sys.stdout = sys.stderr
    serve(inp, out)


def serve(inp=None, out=None) -> None:
    """The worker's loop (runs in the child process): jobs from ``inp``,
    answers to ``out`` (binary files; default: this process's stdin and
    stdout, stray prints then go to stderr)."""
    if out is None:
        out = os.fdopen(os.dup(1), "wb")   # the protocol's channel; stray prints go to stderr
        os.dup2(2, 1)
        sys.stdout = sys.stderr
    if inp is None:
        inp = sys.stdin.buffer    # nothing read from it yet: a waiting job shows on its descriptor
    before = _cpu_times()
    _warm_up()
    spare = _idle_processors(before, _cpu_times(), os.cpu_count() or 1)
    layouts = _prepare_layouts(stop=lambda: _readable(inp)) if spare >= SPARE_PROCESSORS else {}
    while True:
        try:
            out_dir, job = pickle.load(inp)
        except EOFError:
            return
        try:
            paths = _render_split(Path(out_dir), job, layouts)
            reply = ("ok", {k: str(v) for k, v in paths.items()})
        except Exception as e:  # noqa: BLE001 - reported to the parent, which records it
            reply = ("error", f"{type(e).__name__}: {e}")
        pickle.dump(reply, out)
        out.flush()
