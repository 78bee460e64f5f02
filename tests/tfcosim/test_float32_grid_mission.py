"""A mission over a float32 NetCDF grid gives the same results.csv, byte for
byte, as over the same values stored as doubles (the representation every
grid had before float32 cells were kept: a float64 variable is still read as
it was), through the FMUs, whose SounderArray shares the run's grid."""
from __future__ import annotations

import json
import subprocess
import sys

import h5netcdf
import numpy as np


def _write(path, depth, dtype):
    n = depth.shape[0]
    ax = np.linspace(-600.0, 600.0, n)
    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"north": n, "east": n}
        f.create_variable("north", ("north",), float)[:] = ax
        f.create_variable("east", ("east",), float)[:] = ax
        v = f.create_variable("depth", ("north", "east"), dtype)
        v[...] = depth
        v.attrs["positive"] = "down"
    return path


def _run(ssp_path, terrain, out):
    r = subprocess.run([sys.executable, "-m", "tfcosim", "run", "--ssp", str(ssp_path), "--terrain", str(terrain),
                        "--stop-time", "60", "--no-plots", "--no-report", "--quiet", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return (out / "results.csv").read_bytes(), json.loads((out / "summary.json").read_text())


def test_a_float32_grid_flies_bit_for_bit_as_its_doubles(ssp_path, tmp_path):
    rng = np.random.default_rng(21)
    ax = np.linspace(-600.0, 600.0, 241)
    N, E = np.meshgrid(ax, ax, indexing="ij")
    d32 = (70.0 + 6.0 * np.sin(N / 80.0) * np.cos(E / 60.0) + rng.normal(0.0, 0.3, N.shape)).astype(np.float32)
    csv32, s32 = _run(ssp_path, _write(tmp_path / "f32.nc", d32, np.float32), tmp_path / "r32")
    csv64, s64 = _run(ssp_path, _write(tmp_path / "f64.nc", d32.astype(float), float), tmp_path / "r64")
    assert s32["status"] == s64["status"] == "ok" and s32["t_end_s"] == 60
    assert csv32.count(b"\n") > 1000
    assert csv32 == csv64
    for k in ("max_abs_altitude_error_m", "rms_altitude_error_m", "min_clearance_m"):
        assert s32[k] == s64[k]
