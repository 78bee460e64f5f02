"""Run plots (tfcosim/plots/): titles say what is shown, decimation keeps the
extremes, both track layouts are written, axes are scaled to the settled phase."""
from __future__ import annotations

import numpy as np
import pytest

from components.seabed import load_seabed
from tfcosim import plots
from tfcosim.plots import mission


SUMMARY = {"scenario": "profile2d", "terrain": "/data/survey.nc", "speed_mps": 1.5, "h_d_m": 10.0,
           "engine": "fmpy", "coupling": "jacobi", "parameter_sets": ["profile2d", "speed1"],
           "build": {"key": "abc123", "git_commit": "1a2b3c4"}, "status": "collided",
           "settle_time_s": 20.0, "max_abs_altitude_error_m": 1.0, "rms_altitude_error_m": 0.5,
           "first_contact_time_s": 50.0, "goal_xy_m": [400.0, 0.0]}


def test_title_names_scenario_terrain_speed_engine_sets_build_and_a_failed_status():
    t = plots.figure_title(SUMMARY)
    for part in ("scenario profile2d", "terrain survey.nc", "u = 1.5 m/s", "engine fmpy (jacobi)",
                 "parameter sets: profile2d, speed1", "build 1a2b3c4", "status COLLIDED"):
        assert part in t, (part, t)
    assert "status" not in plots.figure_title({**SUMMARY, "status": "ok"})


def test_decimation_keeps_first_last_and_the_extremes():
    rng = np.random.default_rng(3)
    n = 100_003
    a = rng.normal(size=n)
    a[77_777] = 50.0                         # a spike
    b = np.cumsum(rng.normal(size=n))
    idx = plots.decimate(n, a, b)
    assert len(idx) <= 3 * plots.MAX_POINTS
    assert idx[0] == 0 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)
    assert a[idx].max() == a.max() and a[idx].min() == a.min()
    assert b[idx].max() == b.max() and b[idx].min() == b.min()
    assert len(plots.decimate(10, a[:10])) == 10


def _mission(thin: bool, n=3001):
    t = np.arange(n) * 0.02
    x = 2.0 * t - 400.0 if thin else np.linspace(-400.0, 300.0, n)
    y = np.zeros(n) if thin else np.linspace(-400.0, 300.0, n)
    seabed = load_seabed("profile2d" if thin else "table3")
    depth = seabed.depth_array(x, y)
    alt = 10.0 + 30.0 * np.exp(-t / 5.0)     # a descent from 40 m, then settled near 10 m
    z = depth - alt
    data = {"vehicle.x": x, "vehicle.y": y, "vehicle.z": z, "altitude_true": alt,
            "vehicle.theta": np.zeros(n), "controller.theta_d": np.zeros(n), "controller.delta_s": np.zeros(n),
            "extractor.feature_case": (t // 5 % 7), "extractor.z_d": z, "extractor.h": alt}
    return t, data, seabed


@pytest.mark.parametrize("thin", [True, False])
def test_plot_run_writes_three_titled_figures(tmp_path, thin, monkeypatch):
    t, data, seabed = _mission(thin)
    seen = []
    real = mission.save

    def spy(fig, path):
        seen.append((path.name, fig._suptitle.get_text(), [a.get_ylabel() for a in fig.axes],
                     [a.get_ylim() for a in fig.axes]))
        return real(fig, path)

    monkeypatch.setattr(mission, "save", spy)
    paths = plots.plot_run(tmp_path, t, data, seabed, 10.0, SUMMARY)
    assert sorted(p.name for p in paths.values()) == ["profile.png", "timeseries.png", "track.png"]
    for name, title, labels, _ in seen:
        assert plots.figure_title(SUMMARY) in title, name
        assert (tmp_path / name).stat().st_size > 10_000
    track = next(s for s in seen if s[0] == "track.png")
    assert ("long, thin" in track[1]) == thin
    ts = next(s for s in seen if s[0] == "timeseries.png")
    assert "pitch θ, θ_d, stern plane δs (deg)" in ts[2]
    # altitude axis scaled to the settled phase (after t = 20 s the altitude is 10 .. 10.6 m),
    # not to the 40 m descent
    lo, hi = ts[3][0]
    assert 9.0 < lo < 10.0 and 10.5 < hi < 12.0
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def _pixels(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGB"))


def test_the_background_worker_draws_the_same_figures_and_ends_cleanly(tmp_path):
    """The worker (matplotlib imported while the mission runs, the time series
    drawn by a forked copy) writes the very PNGs this process draws."""
    t, data, seabed = _mission(thin=False)
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    plots.plot_run(here, t, data, seabed, 10.0, SUMMARY)
    w = plots.start_worker()
    assert w is not None
    try:
        paths = plots.plot_run(there, t, data, seabed, 10.0, SUMMARY, worker=w)
        assert w.proc.poll() is None                     # still serving after a job
    finally:
        w.close()
    assert w.proc.returncode is not None                 # reaped
    assert sorted(p.name for p in paths.values()) == ["profile.png", "timeseries.png", "track.png"]
    for p in paths.values():
        assert p.parent == there
        assert np.array_equal(_pixels(p), _pixels(here / p.name)), p.name
    assert sorted(p.name for p in there.iterdir()) == ["profile.png", "timeseries.png", "track.png"]


def test_a_failed_figure_is_reported_and_a_dead_worker_is_replaced_by_this_process(tmp_path):
    t, data, seabed = _mission(thin=True)
    job = plots.prepare_run(t, data, seabed, 10.0, SUMMARY)
    w = plots.start_worker()
    try:
        with pytest.raises(RuntimeError, match="KeyError"):      # the worker's error, in one line
            w.draw(tmp_path, {k: v for k, v in job.items() if k != "columns"})
        w.proc.kill()
        w.proc.wait()
        paths = w.draw(tmp_path, job)                            # drawn here instead
    finally:
        w.close()
    assert all(p.stat().st_size > 10_000 for p in paths.values())
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
