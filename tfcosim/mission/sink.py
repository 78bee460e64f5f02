"""What a mission run records and watches: :class:`ResultSink` streams every
row to ``results.csv`` (all outputs plus the true altitude) and keeps the
columns the evaluation needs in memory; :func:`mission_monitor` ends a run
at the goal or at the first seabed contact. Both work chunk by chunk with
every engine (:mod:`tfcosim.engines.base`)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .runconfig import RunError

__all__ = ["ResultSink", "EVAL_COLUMNS", "altitude", "mission_monitor", "fmu_resource_dirs"]


#: columns the evaluation, the summary and the plots read (kept in memory
#: when ``RunConfig.keep_columns`` restricts the rest)
EVAL_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "vehicle.theta", "extractor.z_d", "extractor.h",
                "extractor.bottom_lock", "extractor.feature_case", "controller.delta_s",
                "controller.theta_d", "altitude_true")


class ResultSink:
    """Streams rows to ``results.csv`` (all columns plus ``altitude_true``)
    and keeps ``keep`` columns (None: all) in memory for the evaluation."""

    def __init__(self, out_dir: Path, seabed, keep: Optional[Sequence[str]]):
        self.out_dir, self.seabed, self.keep = out_dir, seabed, keep
        self.stream = None
        self.columns: List[str] = []
        self._perm = None
        self._ix: Dict[str, int] = {}
        self._merged = 0      # self._time[:_merged] (and every column's) are merged pieces
        self._time: List[np.ndarray] = []
        self._cols: Dict[str, List[np.ndarray]] = {}

    def open(self, columns: Sequence[str]) -> None:
        """Create ``results.csv`` for ``columns`` (once; later calls do nothing)."""
        from ..util.csvfile import CsvStream
        if self.stream is not None:
            return
        self.columns = list(columns) + ["altitude_true"]
        try:
            self.stream = CsvStream(self.out_dir / "results.csv", self.columns)
        except OSError as e:
            raise RunError(f"--out {self.out_dir}: cannot write there ({e.strerror or e})") from None
        kept = self.columns if self.keep is None else [c for c in self.columns if c in set(self.keep)]
        self._cols = {c: [] for c in kept}

    def __call__(self, time, block, rec_columns, canonical=None):
        if self._perm is None:
            if self.stream is None:
                self.open(canonical or rec_columns)
            pos = {c: i for i, c in enumerate(rec_columns)}
            self._perm = np.array([pos[c] for c in self.columns[:-1]], np.intp)
            self._ix = {c: i for i, c in enumerate(self.columns[:-1])}
        mat = block[:, self._perm]
        ix = self._ix
        alt = altitude(self.seabed, mat[:, ix["vehicle.x"]], mat[:, ix["vehicle.y"]], mat[:, ix["vehicle.z"]]) \
            if "vehicle.x" in ix else np.full(len(time), np.nan)
        self.stream.write(time, np.column_stack([mat, alt]))
        self._time.append(np.array(time, float))
        for c, parts in self._cols.items():
            parts.append(alt.copy() if c == "altitude_true" else mat[:, ix[c]].copy())
        if len(self._time) - self._merged >= self.CONSOLIDATE:   # few large arrays, not many small ones
            m = self._merged
            self._time[m:] = [np.concatenate(self._time[m:])]
            for parts in self._cols.values():
                parts[m:] = [np.concatenate(parts[m:])]
            self._merged = m + 1

    #: pieces between merges of the kept rows (64 chunks = 320 s of simulated time)
    CONSOLIDATE = 64

    def result(self):
        """(time, data) of every row, the kept columns; frees the chunk lists."""
        time = np.concatenate(self._time) if self._time else np.zeros(0)
        self._time = []
        data = {}
        for c in list(self._cols):
            parts = self._cols.pop(c)
            data[c] = np.concatenate(parts) if parts else np.zeros(0)
        return time, data


def altitude(seabed, x, y, z) -> np.ndarray:
    """True altitude (m) at every sample; NaN where the vehicle is outside a
    gridded seabed or over a hole in it (the run then stops with the SounderArray's error, but the
    vehicle may have left the grid up to one sonar period earlier)."""
    from tfcosim_physics.seabed import SeabedOutOfBounds
    from .evaluate import altitude_true
    x, y, z = (np.asarray(a, float) for a in (x, y, z))
    try:
        return altitude_true(seabed, x, y, z)
    except SeabedOutOfBounds:      # off the grid, or over one of its holes (NODATA)
        x0, x1, y0, y1 = seabed.bounds
        inside = (seabed.covers(x, y) if hasattr(seabed, "covers") else
                  (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
        out = np.full(x.shape, np.nan)
        if inside.any():
            out[inside] = altitude_true(seabed, x[inside], y[inside], z[inside])
        return out


def fmu_resource_dirs(desc, comp: str, dest: Path) -> Tuple[Path, ...]:
    """Unpack a component's resources (shipped terrain files) for evaluation."""
    import zipfile
    try:
        fmu = desc.component_path(comp)
        with zipfile.ZipFile(fmu) as z:
            members = [m for m in z.namelist() if m.startswith("resources/") and not m.endswith(".py")
                       and "/pythonfmu/" not in m and "/components/" not in m]
            z.extractall(dest, members)
        return (dest / "resources",)
    except Exception:  # noqa: BLE001 - evaluation falls back to cwd-relative terrain
        return ()


def mission_monitor(seabed, goal: Tuple[float, float], stop_on_contact: bool, base_step: float,
                    on_progress=None, bar=None):
    """The run's monitor (``monitor(time, data, k0, k1)``, see
    :mod:`tfcosim.engines.base`): ends the run at the first row within
    the goal tolerance (status "ok") or, with ``stop_on_contact``, at the
    first row whose true altitude is below the hull radius (status
    "collided"), whichever comes first; reports the simulated time to
    ``on_progress`` and a progress ``bar``."""
    from .evaluate import GOAL_TOLERANCE_M, HULL_RADIUS_M

    def monitor(time, data, k0, k1):
        if on_progress is not None:
            on_progress(float(time[k1]))
        if bar is not None:
            bar.update(round(float(time[k1]) / base_step) - bar.n)
        x, y = data["vehicle.x"][k0:k1 + 1], data["vehicle.y"][k0:k1 + 1]
        c_row = g_row = None
        if stop_on_contact:
            alt = altitude(seabed, x, y, data["vehicle.z"][k0:k1 + 1])
            bad = np.flatnonzero(alt < HULL_RADIUS_M)
            if bad.size:
                c_row = (k0 + int(bad[0]), float(alt[bad[0]]))
        near = np.flatnonzero(np.hypot(x - goal[0], y - goal[1]) < GOAL_TOLERANCE_M)
        if near.size:
            g_row = k0 + int(near[0])
        if c_row is not None and (g_row is None or c_row[0] <= g_row):
            row, a = c_row
            return row, f"seabed contact at t={time[row]:g} s (altitude {a:.2f} m)", "collided"
        if g_row is not None:
            return g_row, f"goal reached at t={time[g_row]:g} s", "ok"
        return None
    return monitor
