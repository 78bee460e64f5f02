"""`tfcosim run` says so where the vehicle cannot follow: the clearance floor
(status unsafe, exit 4), --altitude, the bottom search, never settling, and
the warnings, end to end through the CLI on the in-process reference loop
(the committed SSP sources, no FMU build)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tfcosim.util.csvfile import read_csv


def run(archive, out, *args):
    r = subprocess.run([sys.executable, "-m", "tfcosim", "run", "--ssp", str(archive), "--engine", "reference",
                        "--no-plots", "--out", str(out), *args], capture_output=True, text=True, timeout=600)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return r, summary


def test_default_mission_is_ok_without_warnings(sources_archive, tmp_path):
    r, s = run(sources_archive, tmp_path / "r")
    assert r.returncode == 0, r.stderr
    assert s["status"] == "ok" and s["warnings"] == [] and r.stderr == ""
    assert s["min_clearance_floor_m"] == 5.0
    assert s["min_clearance_fraction"] == pytest.approx(s["min_clearance_m"] / 10.0, rel=1e-12)
    d = read_csv(tmp_path / "r" / "results.csv")
    assert s["min_clearance_m"] == float(np.nanmin(d["altitude_true"]))


def test_paper_set_is_unsafe_under_the_default_floor(sources_archive, tmp_path):
    r, s = run(sources_archive, tmp_path / "r", "--parameter-set", "paper")
    assert r.returncode == 4, r.stderr
    assert s["status"] == "unsafe" and not s["collided"]
    d = read_csv(tmp_path / "r" / "results.csv")
    alt = d["altitude_true"]
    k0, k = int(np.argmax(alt < 5.0)), int(np.argmin(alt))
    assert s["min_clearance_m"] == pytest.approx(4.14, abs=0.01)
    assert s["min_clearance_fraction"] == pytest.approx(alt[k] / 10.0)
    assert (f"from t={d['time'][k0]:.1f} s (x={d['vehicle.x'][k0]:.1f} m, y={d['vehicle.y'][k0]:.1f} m)"
            in s["reason"])
    assert f"lowest {alt[k]:.2f} m at t={d['time'][k]:.1f} s" in s["reason"]
    assert any("below the 5.00 m floor" in w for w in s["warnings"])
    assert any(w.startswith("stern plane at its limit") for w in s["warnings"])
    assert r.stderr.strip().splitlines()[-1].startswith("tfcosim run: unsafe: ")


def test_min_clearance_option(sources_archive, tmp_path):
    r, s = run(sources_archive, tmp_path / "ok", "--min-clearance", "9.5")
    assert r.returncode == 0 and s["status"] == "ok" and s["min_clearance_floor_m"] == 9.5
    assert s["min_clearance_m"] > 9.5
    r, s = run(sources_archive, tmp_path / "bad", "--min-clearance", "12")
    assert r.returncode == 2 and s is None and not (tmp_path / "bad").exists()
    assert r.stderr.strip() == ("tfcosim run: --min-clearance 12: above the desired altitude h_d = 10 m "
                                "(no run could be ok)")


def test_altitude_flies_at_the_asked_altitude_as_set_does(sources_archive, tmp_path):
    r, s = run(sources_archive, tmp_path / "a", "--altitude", "15")
    assert r.returncode == 0, r.stderr
    assert s["h_d_m"] == 15.0 and s["overrides"]["extractor.h_d"] == 15.0 and s["min_clearance_floor_m"] == 7.5
    d = read_csv(tmp_path / "a" / "results.csv")
    k = int(np.argmax(np.abs(d["altitude_true"] - 15.0) < 0.25))
    err = d["altitude_true"][k:] - 15.0
    assert s["max_abs_altitude_error_m"] == pytest.approx(float(np.max(np.abs(err))))
    assert s["max_abs_altitude_error_m"] <= 0.75                   # measured 0.70 m
    r2, s2 = run(sources_archive, tmp_path / "b", "--set", "extractor.h_d=15")
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def test_bottom_search_finds_a_seabed_beyond_the_sounders_range(sources_archive, tmp_path):
    # Table 3 starts 40 m above the seabed; with a 25 m range nothing returns at first
    r, s = run(sources_archive, tmp_path / "r", "--set", "sounders.range_max=25")
    assert r.returncode == 0, r.stderr
    assert s["status"] == "ok" and s["overrides"]["extractor.search_range_max"] == 25.0
    d = read_csv(tmp_path / "r" / "results.csv")
    t, z, lock = d["time"], d["vehicle.z"], d["extractor.bottom_lock"]
    k_lock = int(np.argmax(lock > 0.5))
    assert 20.0 < t[k_lock] < 60.0
    # the descent rate between 10 s and the first return: the mission's 0.5 m/s (within 5 %);
    # from there to lock the start of the estimator holds level (8 points, one beam in range)
    seen = (d["sounders.valid1"] + d["sounders.valid2"] + d["sounders.valid3"]) > 0.5
    k_seen = int(np.argmax(seen))
    # (the descent stops: less than half the search rate on average from one second after the return)
    assert k_seen < k_lock and np.ptp(z[k_seen + 50:k_lock]) < 0.25 * (t[k_lock] - t[k_seen + 50])
    a, b = int(10.0 / 0.02), k_seen
    rate = (z[b] - z[a]) / (t[b] - t[a])
    assert rate == pytest.approx(0.5, rel=0.05)
    assert d["altitude_true"][k_lock] < 25.0
    assert s["min_clearance_m"] > 5.0 and s["max_abs_altitude_error_m"] < 1.0
    assert any(w.startswith("bottom lock lost for") for w in s["warnings"])


def test_without_the_search_the_mission_never_settles_and_fails(sources_archive, tmp_path):
    # held level at its start depth (40 m above the flat start) the vehicle comes within 15 m of
    # Table 3's hills and locks there; with a 12 m range it never does
    r, s = run(sources_archive, tmp_path / "r", "--set", "sounders.range_max=12",
               "--set", "extractor.search_descent_rate=0")
    assert r.returncode == 3
    assert s["status"] == "failed" and s["settle_time_s"] is None and s["reached_goal"]
    assert s["reason"].startswith("never settled into the ±0.25 m band around h_d = 10 m: "
                                  "no bottom lock for 100% of the mission")


def test_low_speed_warns_of_the_stern_plane_authority_at_the_start(sources_archive, tmp_path):
    r, s = run(sources_archive, tmp_path / "r", "--speed", "0.5", "--stop-time", "20")
    lines = r.stderr.splitlines()
    assert lines and lines[0].startswith("tfcosim run: warning: at 0.5 m/s the stern plane holds at most 11.2°")
    assert s["warnings"][0] == lines[0][len("tfcosim run: warning: "):]
    # a run cut short by --stop-time is warned about, not failed, when it has not settled yet
    assert r.returncode == 0 and s["status"] == "ok"
    assert any("asked for (--stop-time)" in w for w in s["warnings"])


def test_seabed_too_steep_for_the_vehicle_is_warned_about_before_the_flight(sources_archive, tmp_path):
    from tfcosim_physics.seabed import save_esri_ascii
    ax = np.linspace(-450.0, -250.0, 21)
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    grid = tmp_path / "wall.asc"
    save_esri_ascii(grid, ax, ax, np.where(gx + gy < -770.0, 70.0, 30.0))   # a 40 m wall 21 m ahead
    r, s = run(sources_archive, tmp_path / "r", "--set", f"sounders.terrain={grid}", "--stop-time", "30")
    assert r.returncode == 3 and s["status"] == "collided"
    first = r.stderr.splitlines()[0]
    assert first.startswith("tfcosim run: warning: the seabed along the planned track climbs at up to ")
    assert "where the vehicle can climb 30.0°" in first and first[len("tfcosim run: warning: "):] in s["warnings"]


def test_an_internal_error_exits_70(monkeypatch, capsys):
    from tfcosim import cli
    import tfcosim.commands.run as run_cmd

    def boom(args):
        raise RuntimeError("a bug")
    monkeypatch.setattr(run_cmd, "main", boom)
    assert cli.main(["run"]) == 70
    assert capsys.readouterr().err.strip() == ("tfcosim run: internal error: RuntimeError: a bug "
                                               "(set TFCOSIM_TRACEBACK=1 for the traceback)")


def test_start_altitude_sets_the_start_depth_above_the_seabed(sources_archive, tmp_path):
    """--start-altitude M: z0 = the seabed depth at the start − M (Table 3's seabed
    evaluated independently from its Gaussian features); bad values are one line, exit 2."""
    import math as _m
    from tfcosim_physics.seabed.analytic import TABLE3, TABLE3_BASE_DEPTH
    r, s = run(sources_archive, tmp_path / "a", "--no-report", "--stop-time", "1", "--start-altitude", "25")
    assert r.returncode == 0, r.stderr
    x0, y0 = s["start_xy_m"]
    depth = TABLE3_BASE_DEPTH - sum(f.height * _m.exp(-((x0 - f.x) ** 2 + (y0 - f.y) ** 2) / (2 * f.sigma ** 2))
                                    for f in TABLE3)
    assert s["overrides"]["vehicle.z0"] == pytest.approx(depth - 25.0, abs=1e-9)
    assert s["min_clearance_m"] == pytest.approx(25.0, abs=0.5)       # one second later, still about there
    for bad, needle in (("-3", "must be a positive number"), ("500", "above the sea surface")):
        r, s = run(sources_archive, tmp_path / f"b{bad}", "--stop-time", "1", "--start-altitude", bad)
        assert r.returncode == 2 and needle in r.stderr and r.stderr.count("\n") == 1, r.stderr
        assert s is None and not (tmp_path / f"b{bad}").exists()
