"""``tfcosim run --current FILE``: the gridded current reaches the vehicle FMU
(a uniform grid flies the same track, to the last bit, as the same constant
current given by parameters), a planned track off the grid is refused before
the flight, and a vehicle that leaves the grid fails with the place."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import h5netcdf
import numpy as np
import pytest

from tfcosim.util.csvfile import read_csv


def tfcosim(*args):
    return subprocess.run([sys.executable, "-m", "tfcosim", *args], capture_output=True, text=True, timeout=600)


def _write(path, north, east, vn, ve):
    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"north": len(north), "east": len(east)}
        for name, vals in (("north", north), ("east", east)):
            f.create_variable(name, (name,), float)[:] = vals
        for name, vals, std in (("u", ve, "eastward_sea_water_velocity"), ("v", vn, "northward_sea_water_velocity")):
            var = f.create_variable(name, ("north", "east"), float)
            var[...] = vals
            var.attrs["standard_name"] = std
            var.attrs["units"] = "m s-1"
    return path


SPEED, DIR = 0.5, 90.0
QUICK = ("--stop-time", "20", "--no-plots", "--no-report", "--quiet")


def test_uniform_grid_flies_the_constant_currents_track(ssp_path, tmp_path):
    north, east = np.linspace(-600, 600, 7), np.linspace(-600, 600, 5)
    vn, ve = SPEED * math.cos(math.radians(DIR)), SPEED * math.sin(math.radians(DIR))
    f = _write(tmp_path / "uniform.nc", north, east, np.full((7, 5), vn), np.full((7, 5), ve))
    a = tfcosim("run", "--ssp", str(ssp_path), "--current", str(f), "--out", str(tmp_path / "grid"), *QUICK)
    assert a.returncode == 0, a.stderr
    b = tfcosim("run", "--ssp", str(ssp_path), "--set", f"vehicle.current_speed={SPEED}",
                "--set", f"vehicle.current_dir_deg={DIR}", "--out", str(tmp_path / "param"), *QUICK)
    assert b.returncode == 0, b.stderr
    ga, gb = read_csv(tmp_path / "grid" / "results.csv"), read_csv(tmp_path / "param" / "results.csv")
    assert np.array_equal(ga["vehicle.y"], gb["vehicle.y"]) and np.array_equal(ga["vehicle.x"], gb["vehicle.x"])
    # the current set the vehicle east of its still-water track
    still = tfcosim("run", "--ssp", str(ssp_path), "--out", str(tmp_path / "still"), *QUICK)
    gs = read_csv(tmp_path / "still" / "results.csv")
    assert ga["vehicle.y"][-1] - gs["vehicle.y"][-1] > 0.5 * SPEED * 20.0 * 0.5
    summ = json.loads((tmp_path / "grid" / "summary.json").read_text())
    assert summ["overrides"]["vehicle.current_file"] == str(f.resolve())


def test_planned_track_off_the_grid_is_refused_before_the_flight(ssp_path, tmp_path):
    north, east = np.linspace(-500, 100, 4), np.linspace(-500, 500, 4)     # the goal (400, 400) is north of it
    f = _write(tmp_path / "small.nc", north, east, np.zeros((4, 4)), np.zeros((4, 4)))
    out = tmp_path / "never"
    r = tfcosim("run", "--ssp", str(ssp_path), "--current", str(f), "--out", str(out), *QUICK)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "leaves the current grid" in lines[0] and "goal x=400, y=400" in lines[0]
    assert not out.exists()
    r = tfcosim("run", "--ssp", str(ssp_path), "--current", str(tmp_path / "nope.nc"), *QUICK)
    assert r.returncode == 2 and "file not found" in r.stderr


@pytest.mark.parametrize("engine", ["fmpy", "reference"])
def test_vehicle_leaving_the_grid_fails_with_the_place(ssp_path, tmp_path, engine):
    north, east = np.linspace(-410, 410, 5), np.linspace(-410, 410, 5)
    f = _write(tmp_path / "tight.nc", north, east, np.zeros((5, 5)), np.zeros((5, 5)))
    out = tmp_path / engine
    r = tfcosim("run", "--ssp", str(ssp_path), "--current", str(f), "--heading", "225", "--engine", engine,
                "--out", str(out), *QUICK)           # heading away from the goal, out of the grid's corner
    assert r.returncode == 3, r.stderr
    summ = json.loads((out / "summary.json").read_text())
    assert summ["status"] == "failed"
    assert "left the current grid" in summ["reason"], summ["reason"]
    place = summ["reason"].split("at x=")[1]
    x, y = float(place.split(" m")[0]), float(place.split("y=")[1].split(" m")[0])
    assert -410.5 <= min(x, y) <= -410.0 and max(x, y) > -410.5    # the first step outside (0.1 m printed)
