"""Studies (``tfcosim study ...``) in fast mode (the Monte Carlo study:
tests/tfcosim/test_montecarlo.py).

Each deterministic study runs through the command line into a temporary
folder; the test checks the files, that the table's metrics are finite, and
recomputes metrics from each case's ``results.csv`` independently of
``tfcosim.mission.evaluate.summarize``. The full studies (the numbers in
docs/results.md) are marked ``slow``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tfcosim import cli
from tfcosim.util.csvfile import read_csv
from tfcosim.studies.paper import PROFILE2D_WINDOWS
from tfcosim.studies.tables import read_table

HULL = 0.55
DS_MAX = math.radians(25.0)
CORE = ("max_abs_altitude_error_m", "max_error_above_m", "max_error_below_m", "rms_altitude_error_m",
        "min_clearance_m", "settle_time_s", "stern_plane_saturation_fraction_settled", "stern_plane_sign_flips_per_s",
        "stern_plane_mean_rate_deg_s")


def _study(ssp_path, out, name, *extra):
    rc = cli.main(["study", name, "--fast", "--quiet", "--ssp", str(ssp_path), "--out", str(out), *extra])
    return rc


def _independent(csv_path, h_d=10.0):
    """Metrics straight from results.csv (written out again on purpose)."""
    d = read_csv(csv_path)
    t, alt, ds = d["time"], d["altitude_true"], d["controller.delta_s"]
    e = alt - h_d
    k = next(i for i in range(len(e)) if abs(e[i]) < 0.25)
    tail, dtail = e[k:], ds[k:]
    flips = sum(1 for a, b in zip(dtail[:-1], dtail[1:]) if a * b < 0)
    return d, {
        "settle_time_s": t[k],
        "max_abs_altitude_error_m": max(abs(v) for v in tail),
        "max_error_below_m": -min(tail),
        "rms_altitude_error_m": math.sqrt(sum(v * v for v in tail) / len(tail)),
        "min_clearance_m": min(alt),
        "stern_plane_saturation_fraction_settled": sum(1 for v in dtail if abs(v) >= DS_MAX * (1 - 1e-9)) / len(dtail),
        "stern_plane_sign_flips_per_s": flips / (t[-1] - t[k]),
        "stern_plane_mean_rate_deg_s": math.degrees(sum(abs(b - a) for a, b in zip(dtail[:-1], dtail[1:])))
        / (t[-1] - t[k]),
        "collided": bool(min(alt) < HULL),
    }


def _check_study(out: Path, n_cases: int):
    for f in ("metrics.csv", "metrics.md", "study.json"):
        assert (out / f).is_file(), f
    study = json.loads((out / "study.json").read_text())
    assert study["fast"] is True and study["command"].startswith("tfcosim study ")
    assert study["figures"]
    for fig in study["figures"]:
        p = out / fig
        assert p.is_file() and p.stat().st_size > 5000, fig
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = read_table(out / "metrics.csv")
    assert len(rows) == n_cases
    md = (out / "metrics.md").read_text()
    for r in rows:
        # unsafe: the clearance fell below the default floor h_d / 2 (a result, not a failure)
        assert r["status"] == ("unsafe" if r["min_clearance_m"] < 0.5 * 10.0 else "ok"), r
        for key in CORE:
            assert isinstance(r[key], float) and math.isfinite(r[key]), (r["case"], key, r[key])
        assert r["collided"] in (True, False)
        csv_path = out / r["case"] / "results.csv"
        assert csv_path.is_file() and (out / r["case"] / "summary.json").is_file()
        d, ind = _independent(csv_path)
        for key, v in ind.items():
            if key == "collided":
                assert r[key] == v
            else:
                assert r[key] == pytest.approx(v, rel=1e-9, abs=1e-12), (r["case"], key)
        summ = json.loads((out / r["case"] / "summary.json").read_text())
        # the run's own summary (the same definitions) agrees with the table
        assert r["max_abs_altitude_error_m"] == pytest.approx(summ["max_abs_altitude_error_m"], abs=1e-12)
        assert r["min_clearance_m"] == pytest.approx(summ["min_clearance_m"], abs=1e-12)
        assert f"{r['max_abs_altitude_error_m']:.2f}" in md
    return rows, d


@pytest.fixture
def figures(monkeypatch):
    """The study figures as drawn: file name -> the matplotlib Figure."""
    from tfcosim.studies import figures as study_plots
    seen = {}
    real = study_plots.save

    def spy(fig, path, *a, **k):
        seen[Path(path).name] = fig
        return real(fig, path, *a, **k)

    monkeypatch.setattr(study_plots, "save", spy)
    return seen


def _lines(ax):
    """label -> (x, y) of every labelled line of an axes."""
    return {ln.get_label(): (np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float))
            for ln in ax.get_lines() if not ln.get_label().startswith("_")}


def _check_panels(fig, out, rows, h_d=10.0):
    """A track-panel figure: four panels; per case, the error, pitch and
    delta_s lines span exactly the case's extremes from its results.csv
    (decimation keeps them) and the track line covers its x range."""
    axs = fig.axes
    assert len(axs) == 4
    assert [a.get_ylabel() for a in axs[2:]] == ["pitch θ (deg)", "δs (deg)"]
    for r in rows:
        d = read_csv(out / r["case"] / "results.csv")
        lab = r["case"]
        for ax, want in ((axs[1], d["altitude_true"] - h_d), (axs[2], np.degrees(d["vehicle.theta"])),
                         (axs[3], np.degrees(d["controller.delta_s"]))):
            _, y = _lines(ax)[lab]
            assert y.max() == pytest.approx(want.max(), abs=1e-9) and y.min() == pytest.approx(want.min(), abs=1e-9)
            assert len(y) <= 3 * 3000


def test_speeds(ssp_path, tmp_path, figures):
    out = tmp_path / "speeds"
    assert _study(ssp_path, out, "speeds") == 0
    rows, _ = _check_study(out, 3)
    assert [r["case"] for r in rows] == ["u1", "u2", "u3"] and [r["speed_mps"] for r in rows] == [1.0, 2.0, 3.0]
    assert sorted(figures) == sorted(json.loads((out / "study.json").read_text())["figures"])
    assert sorted(figures) == ["speeds_compare.png", "speeds_u1.png", "speeds_u2.png", "speeds_u3.png"]
    comp = figures["speeds_compare.png"]
    _check_panels(comp, out, rows)
    assert comp.axes[0].get_title() == "profile2d at 1, 2, 3 m/s"
    for r in rows:
        one = figures[f"speeds_u{int(r['speed_mps'])}.png"]
        assert "commanded z_d" in _lines(one.axes[0]) and "actual track" in _lines(one.axes[0])
        # the error panel's scale: the largest settled error of the case, at least 2 m
        assert one.axes[1].get_ylim()[1] == pytest.approx(max(2.0, 1.2 * r["max_abs_altitude_error_m"]))


def test_angles(ssp_path, tmp_path):
    out = tmp_path / "angles"
    assert _study(ssp_path, out, "angles") == 0
    rows, _ = _check_study(out, 4)
    assert {(r["alpha1_deg"], r["alpha3_deg"]) for r in rows} == {(30, 120), (30, 150), (60, 120), (60, 150)}
    for r in rows:
        assert math.isfinite(r["stern_plane_rms_deg"])
        summ = json.loads((out / r["case"] / "summary.json").read_text())
        assert summ["overrides"] == {} and f"angles_{r['alpha1_deg']}_{r['alpha3_deg']}" in summ["parameter_sets"]


def test_table3(ssp_path, tmp_path, figures):
    out = tmp_path / "table3"
    assert _study(ssp_path, out, "table3") == 0
    rows, _ = _check_study(out, 3)
    assert [r["speed_mps"] for r in rows] == [2.0, 1.0, 3.0]
    assert sorted(figures) == ["table3_3d.png", "table3_along_track.png", "table3_error.png", "table3_pitch.png",
                               "table3_plan.png"]
    _check_panels(figures["table3_along_track.png"], out, rows)
    d = read_csv(out / rows[0]["case"] / "results.csv")
    err_ax = figures["table3_error.png"].axes[0]
    (t, e), = [(x, y) for x, y in (ln.get_data() for ln in err_ax.get_lines()) if len(x) > 2]
    assert e.max() == pytest.approx((d["altitude_true"] - 10.0).max()) and t[-1] == d["time"][-1]
    assert f"max after settling {rows[0]['max_abs_altitude_error_m']:.2f} m" in err_ax.get_title()
    plan = _lines(figures["table3_plan.png"].axes[0])
    x, y = plan["track"]     # plotted as (east y, north x)
    assert y.min() == pytest.approx(d["vehicle.x"].min()) and y.max() == pytest.approx(d["vehicle.x"].max())
    assert x.max() == pytest.approx(d["vehicle.y"].max())


def test_parameter_set_applies_to_every_case(ssp_path, tmp_path):
    # `tfcosim study baseline --parameter-set paper`: both systems with the paper's processing
    out = tmp_path / "baseline_paper"
    assert _study(ssp_path, out, "baseline", "--parameter-set", "paper") == 0
    rows, _ = _check_study(out, 4)
    assert "--parameter-set paper" in json.loads((out / "study.json").read_text())["command"]
    for r in rows:
        summ = json.loads((out / r["case"] / "summary.json").read_text())
        assert summ["parameter_sets"][0] == "paper" or summ["parameter_sets"][:2] == ["profile2d", "paper"]
        d = read_csv(out / r["case"] / "results.csv")
        # the paper's method: no seabed fit (zero curvature), the altimeter's delta_h = 0
        assert np.all(d["extractor.seabed_curvature"] == 0.0)
        if r["system"] == "altimeter":
            assert np.all(d["extractor.delta_h"] == 0.0)
    assert cli.main(["study", "montecarlo", "--fast", "--parameter-set", "paper", "--out",
                     str(tmp_path / "mc")]) == 2


def test_baseline(ssp_path, tmp_path, figures):
    out = tmp_path / "baseline"
    assert _study(ssp_path, out, "baseline") == 0
    rows, _ = _check_study(out, 4)
    systems = {(r["terrain"], r["system"]) for r in rows}
    assert systems == {(t, s) for t in ("profile2d", "table3") for s in ("three-sounder", "altimeter")}
    assert sorted(figures) == ["baseline_profile2d_u2.png", "baseline_table3_u2.png"]
    for terrain in ("profile2d", "table3"):      # each figure: the two systems on one terrain
        pair = [r for r in rows if r["terrain"] == terrain]
        _check_panels(figures[f"baseline_{terrain}_u2.png"], out, pair)
        assert set(_lines(figures[f"baseline_{terrain}_u2.png"].axes[1])) == {r["case"] for r in pair}
    for r in rows:
        summ = json.loads((out / r["case"] / "summary.json").read_text())
        assert ("baseline_altimeter" in summ["parameter_sets"]) == (r["system"] == "altimeter")
        d = read_csv(out / r["case"] / "results.csv")
        lost = (d["extractor.bottom_lock"] < 0.5).astype(int)
        # events: a loss at the first sample counts, then every rising edge
        assert r["lost_bottom_lock_events"] == int(lost[0]) + int(np.count_nonzero(np.diff(lost) == 1))
        if r["system"] == "altimeter":           # mode 1: one beam, so never three hit points
            assert np.all(d["extractor.feature_case"] == 0)
            assert np.all(d["extractor.k_ab"] == 0.0) and np.all(d["extractor.k_ac"] == 0.0)
        if r["terrain"] == "profile2d":          # the fast run crosses every steep part
            x = d["vehicle.x"]
            for w, (a, b) in PROFILE2D_WINDOWS.items():
                m = (x >= a) & (x <= b) & (d["time"] >= r["settle_time_s"])
                assert m.any(), w
                assert r[f"{w}_min_clearance_m"] == pytest.approx(float(d["altitude_true"][m].min()), abs=1e-12)
                assert r[f"{w}_max_abs_altitude_error_m"] == pytest.approx(
                    float(np.abs(d["altitude_true"][m] - 10.0).max()), abs=1e-12)


def test_rates(ssp_path, tmp_path, figures):
    out = tmp_path / "rates"
    assert _study(ssp_path, out, "rates") == 0
    rows, _ = _check_study(out, 12)
    assert sorted(figures) == ["rates_2hz_delta_s.png", "rates_profile2d.png", "rates_table3.png"]
    for terrain in ("table3", "profile2d"):     # each panel: one line per gain set, the table's values
        axs = figures[f"rates_{terrain}.png"].axes
        assert [a.get_title() for a in axs] == ["max |error| (m)", "min clearance (m)", "δs saturated fraction",
                                                "δs sign flips per s"]
        keys = ("max_abs_altitude_error_m", "min_clearance_m", "stern_plane_saturation_fraction_settled",
                "stern_plane_sign_flips_per_s")
        for ax, key in zip(axs, keys):
            lines = _lines(ax)
            assert set(lines) == {"paper", "mission", "2hz"}
            for g, (hz, v) in lines.items():
                want = sorted((r["control_hz"], r[key]) for r in rows if r["terrain"] == terrain and r["gains"] == g)
                assert list(hz) == [w[0] for w in want] == [2.0, 50.0]
                np.testing.assert_allclose(v, [w[1] for w in want], rtol=1e-12)
    assert len(figures["rates_2hz_delta_s.png"].axes) == 3     # the three gain sets at 2 Hz
    for r in rows:
        summ = json.loads((out / r["case"] / "summary.json").read_text())
        assert summ["steps_s"]["controller"] == pytest.approx(1.0 / r["control_hz"])
        assert summ["steps_s"]["sounders"] == 0.5 and summ["steps_s"]["extractor"] == 0.5
        if r["gains"] == "paper":
            assert summ["overrides"] == {"controller.c1": 1.5, "controller.c2": 5.0,
                                         "controller.c3": 2.5, "controller.p2": 3.0}
        assert r["stern_plane_sign_flips_per_tick"] == pytest.approx(
            r["stern_plane_sign_flips_per_s"] / r["control_hz"])
        if r["control_hz"] == 2:   # a 2 Hz command is held for 25 base steps
            d = read_csv(out / r["case"] / "results.csv")
            ds = d["controller.delta_s"]          # rows 25 m .. 25 m + 24 share one command
            n = (len(ds) // 25) * 25
            blocks = ds[:n].reshape(-1, 25)
            assert np.all(blocks == blocks[:, :1])


def test_bad_study_input(ssp_path, tmp_path, capsys):
    rc = cli.main(["study", "speeds", "--runs", "3", "--ssp", str(ssp_path), "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--runs" in err


def test_fmu_builds_random_seabed(ssp_path, tmp_path):
    """The SounderArray FMU builds ``random7:<seed>`` itself (no file)."""
    from tfcosim_physics.seabed import load_seabed
    from tfcosim.mission.run import RunConfig, run_mission
    res = run_mission(RunConfig(ssp=ssp_path, stop_time=5.0, sets={("sounders", "terrain"): "random7:5"},
                                progress=False, plots=False), tmp_path / "r")
    assert res.ok
    d = res.outcome.data
    sb = load_seabed("random7:5")
    tick = np.arange(len(res.outcome.time)) % 25 == 0        # the sounders' own samples
    np.testing.assert_allclose(d["sounders.seabed_depth"][tick],
                               sb.depth_array(d["vehicle.x"][tick], d["vehicle.y"][tick]), atol=1e-9)
    assert res.summary["terrain"] == "random7:5"


# ---------------------------------------------------------------------------
# full studies (the numbers in docs/results.md)
# ---------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ["speeds", "angles", "table3", "baseline", "rates"])
def test_full_study(ssp_path, tmp_path, name):
    out = tmp_path / name
    assert cli.main(["study", name, "--quiet", "--ssp", str(ssp_path), "--out", str(out)]) == 0
    rows = read_table(out / "metrics.csv")
    assert rows and all(r["status"] == ("unsafe" if r["min_clearance_m"] < 5.0 else "ok") for r in rows)
    assert all(math.isfinite(r["max_abs_altitude_error_m"]) and math.isfinite(r["min_clearance_m"]) for r in rows)


def test_track_panels_draw_the_seabed_under_the_longest_run(tmp_path, monkeypatch):
    # a short first case (a run that ended early) must not crop the seabed of the figure
    import matplotlib.axes
    from tfcosim.studies.figures import plot_track_panels
    from tfcosim.studies.paper import Case, CaseResult
    spans = []
    orig = matplotlib.axes.Axes.fill_between

    def spy(self, x, *a, **kw):
        spans.append((float(np.min(x)), float(np.max(x))))
        return orig(self, x, *a, **kw)

    monkeypatch.setattr(matplotlib.axes.Axes, "fill_between", spy)

    def result(name, x_end):
        x = np.linspace(0.0, x_end, 50)
        data = {"vehicle.x": x, "vehicle.y": np.zeros_like(x), "vehicle.z": np.full_like(x, 90.0),
                "altitude_true": np.full_like(x, 10.0), "vehicle.theta": np.zeros_like(x),
                "controller.delta_s": np.zeros_like(x), "extractor.z_d": np.full_like(x, 90.0)}
        return CaseResult(Case(name, {}), {"max_abs_altitude_error_m": 0.5}, x / 2.0, data, {})

    plot_track_panels(tmp_path / "p.png", [result("short", 100.0), result("long", 1200.0)], "t")
    assert spans == [(0.0, 1200.0)]
