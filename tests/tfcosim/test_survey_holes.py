"""`tfcosim run` over survey grids with holes (NODATA): the default track inside
the data, --start/--goal refused across a hole, a beam reaching NODATA ends the
run as failed with the place, --fill-nodata fills and says so."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from components.seabed import load_seabed, save_esri_ascii
from components.seabed.nodata import first_nodata_on_segment
from tfcosim.util.csvfile import read_csv


def tfcosim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tfcosim", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def grids(tmp_path_factory):
    """1 km x 0.8 km at 5 m: ``hole.asc`` (a hole of radius 80 m in the middle and
    one of 6 m), ``swath.asc`` (data only in a band along the diagonal)."""
    d = tmp_path_factory.mktemp("grids")
    x, y = np.arange(0, 1000.1, 5.0), np.arange(0, 800.1, 5.0)
    X, Y = np.meshgrid(x, y, indexing="ij")
    depth = 60 + 5 * np.sin(X / 150) + 3 * np.cos(Y / 120)
    hole = depth.copy()
    hole[(X - 500) ** 2 + (Y - 400) ** 2 < 80 ** 2] = np.nan
    hole[(X - 300) ** 2 + (Y - 600) ** 2 < 6 ** 2] = np.nan
    save_esri_ascii(d / "hole.asc", x, y, hole, values="depth")
    swath = depth.copy()
    swath[np.abs(X / 1000 - Y / 800) > 0.12] = np.nan
    save_esri_ascii(d / "swath.asc", x, y, swath, values="depth")
    return d


@pytest.mark.parametrize("name", ["hole", "swath"])
def test_default_track_flies_inside_the_data(ssp_path, grids, tmp_path, name):
    out = tmp_path / name
    r = tfcosim("run", "--ssp", str(ssp_path), "--terrain", f"{grids / name}.asc#depth", "--out", str(out),
                "--quiet", "--no-plots", "--no-report")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["reached_goal"]
    g = load_seabed(f"{grids / name}.asc#depth")
    assert first_nodata_on_segment(g, s["start_xy_m"], s["goal_xy_m"]) is None
    assert math.dist(s["start_xy_m"], s["goal_xy_m"]) > 0.75 * 1000     # most of the way, not a short hop
    assert s["nodata"]["nodes"] == g.nodata_nodes > 0 and "filled_nodes" not in s["nodata"]
    data = read_csv(out / "results.csv")
    assert np.isfinite(data["altitude_true"]).all()


def test_start_and_goal_across_a_hole_are_refused_naming_the_first_nodata_cell(ssp_path, grids, tmp_path):
    out = tmp_path / "across"
    r = tfcosim("run", "--ssp", str(ssp_path), "--terrain", f"{grids / 'hole'}.asc#depth", "--start", "100,100",
                "--goal", "900,700", "--out", str(out), "--quiet")
    assert r.returncode == 2 and not out.exists()
    assert len(r.stderr.strip().splitlines()) == 1
    # the track (100,100) -> (900,700) meets the 80 m hole about (500,400): its first cell there
    assert ("--start 100,100 to --goal 900,700: the track enters NODATA 416.7 m from the start, "
            "at x=433.3, y=350.0 m (first cell without data centred at x=432.5, y=352.5 m") in r.stderr
    assert "the longest straight line inside the data runs from" in r.stderr


def test_a_beam_reaching_nodata_fails_the_run_with_time_and_place(ssp_path, grids, tmp_path):
    out = tmp_path / "edge"
    # a goal 8 m before the hole's first cell (y = 320 m): the 30° forward beam reaches it first
    r = tfcosim("run", "--ssp", str(ssp_path), "--terrain", f"{grids / 'hole'}.asc#depth", "--start", "500,100",
                "--goal", "500,312", "--out", str(out), "--quiet", "--no-plots", "--no-report")
    assert r.returncode == 3, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed"
    assert "sounders: fmi2DoStep returned discard at t=" in s["reason"]
    assert "beam 1 (30°) from the vehicle at (x=500.00, y=" in s["reason"]
    assert "reaches NODATA (no survey data) at (x=500.00, y=320.00) m in the grid 'hole'" in s["reason"]
    data = read_csv(out / "results.csv")
    t_fail = float(s["reason"].split("at t=")[1].split(" s")[0])
    # the rows before it are kept (up to the last tick every component completed: one sonar period)
    assert t_fail - 0.5 < data["time"][-1] < t_fail + 0.5 and len(data["time"]) > 1000
    assert np.isfinite(data["altitude_true"]).all()


def test_fill_nodata_fills_the_small_hole_and_says_so(ssp_path, grids, tmp_path):
    out = tmp_path / "fill"
    r = tfcosim("run", "--ssp", str(ssp_path), "--terrain", f"{grids / 'hole'}.asc#depth", "--start", "300,560",
                "--goal", "300,650", "--fill-nodata", "15", "--out", str(out), "--quiet", "--no-plots", "--no-report")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    nd = s["nodata"]
    # the 6 m hole: 5 nodes, 2 x 5 sqrt(2) m from its corner nodes to data; the 80 m hole stays
    assert nd["filled_nodes"] == 5 and nd["holes_left"] == 1 and nd["fill_nodata_m"] == 15.0
    assert nd["filled_holes"] == [{"nodes": 5, "across_m": pytest.approx(10 * math.sqrt(2), abs=1e-3),
                                   "x_m": 300.0, "y_m": 600.0}]
    assert "--fill-nodata 15: interpolated 5 grid node(s) in 1 hole(s)" in r.stderr
    assert s["warnings"][0].startswith("--fill-nodata 15: interpolated 5 grid node(s)")
    assert s["terrain"].endswith("hole.asc#depth,fill=15")
    # without the fill the same track crosses the small hole: refused
    r = tfcosim("run", "--ssp", str(ssp_path), "--terrain", f"{grids / 'hole'}.asc#depth", "--start", "300,560",
                "--goal", "300,650", "--out", str(tmp_path / "nofill"), "--quiet")
    assert r.returncode == 2 and "the track enters NODATA" in r.stderr


@pytest.mark.parametrize("args, needle", [
    (["--fill-nodata", "0"], "--fill-nodata 0: must be a width in metres > 0"),
    (["--fill-nodata", "wide"], "--fill-nodata wide: not a number"),
    (["--terrain", "table3", "--fill-nodata", "5"], "--fill-nodata 5: applies to a grid file"),
])
def test_fill_nodata_bad_input(ssp_path, tmp_path, args, needle):
    r = tfcosim("run", "--ssp", str(ssp_path), *args, "--out", str(tmp_path / "o"), "--quiet")
    assert r.returncode == 2 and needle in r.stderr and not (tmp_path / "o").exists()
