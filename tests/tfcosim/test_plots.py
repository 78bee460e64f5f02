"""Run plots (tfcosim/plots/): titles say what is shown, decimation keeps the
extremes, both track layouts are written, axes are scaled to the settled phase;
the background worker draws the same pixels, a figure laid out and drawn once
before the data comes gives the very PNG of one drawn in one go, the PNG writer
gives savefig's pixels, the worker stops laying out when a job waits, and an
idle worker is killed while a busy one is asked to end."""
from __future__ import annotations

import io
import os
import signal

import numpy as np
import pytest

from tfcosim_physics.seabed import load_seabed
from tfcosim import plots
from tfcosim.plots import common, mission, worker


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


def test_every_time_series_keeps_its_own_extremes():
    """A pitch spike or a stern-plane saturation between the samples kept for
    the altitude and the depth is still drawn: each line is decimated on its
    own values (with the time or track position of the samples it keeps)."""
    n = 30_001
    t, data, seabed = _mission(False, n)
    rng = np.random.default_rng(7)
    data["vehicle.theta"] = 0.01 * rng.normal(size=n)
    data["vehicle.theta"][12_345] = 0.4                       # a spike: not an extreme of alt or z
    data["controller.delta_s"] = 0.1 * np.sin(t)
    data["controller.delta_s"][20_001] = -0.35                # a saturation
    job = plots.prepare_run(t, data, seabed, 10.0, SUMMARY)
    assert len(job["t"]) < n / 4                              # decimated ...
    assert job["theta"].max() == 0.4 and job["t_theta"][np.argmax(job["theta"])] == t[12_345]
    ds, tds = job["columns"]["controller.delta_s"], job["t_columns"]["controller.delta_s"]
    assert ds.min() == -0.35 and tds[np.argmin(ds)] == t[20_001]
    assert ds.max() == data["controller.delta_s"].max()
    for c, v in job["columns"].items():                       # ... each line with its own positions
        assert len(v) == len(job["t_columns"][c]) == len(job["s_columns"][c]) < n / 4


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


@pytest.mark.parametrize("thin", [False, True])
def test_a_layout_drawn_in_advance_gives_the_pixels_of_a_fresh_one_and_is_used_once(tmp_path, thin, monkeypatch):
    t, data, seabed = _mission(thin)
    job = plots.prepare_run(t, data, seabed, 10.0, SUMMARY)
    fresh, ahead = tmp_path / "fresh", tmp_path / "ahead"
    fresh.mkdir()
    ahead.mkdir()
    mission.render_run(fresh, job)
    layouts = worker._prepare_layouts()
    assert sorted(layouts) == sorted(worker.PREPARED)
    made = {k: id(v[0]) for k, v in layouts.items()}
    figures = {}
    real = mission.save

    def spy(fig, path):
        figures[path.name] = id(fig)
        return real(fig, path)

    monkeypatch.setattr(mission, "save", spy)
    mission.render_run(ahead, job, layouts)
    for name in mission.FIGURES:
        assert np.array_equal(_pixels(ahead / f"{name}.png"), _pixels(fresh / f"{name}.png")), name
    # the prepared figures that match the job were drawn on (and taken out); a thin
    # track has no prepared layout, so the plan view's is left over
    used = {k for k in worker.PREPARED if mission.layout_key(k[0], job) == k}
    assert used == ({("profile",), ("timeseries", True)} if thin else set(worker.PREPARED))
    assert sorted(layouts) == sorted(set(worker.PREPARED) - used)
    for key in used:
        assert figures[f"{key[0]}.png"] == made[key]


def test_layout_key_names_the_figure_and_what_its_layout_depends_on():
    t, data, seabed = _mission(thin=True)
    job = plots.prepare_run(t, data, seabed, 10.0, SUMMARY)
    assert mission.layout_key("track", job) == ("track", True)
    assert mission.layout_key("timeseries", job) == ("timeseries", True)
    no_case = {**job, "columns": {k: v for k, v in job["columns"].items() if k != "extractor.feature_case"}}
    assert mission.layout_key("timeseries", no_case) == ("timeseries", False)
    with pytest.raises(ValueError, match="figure 'map'"):
        mission.layout_key("map", job)


def test_laying_out_stops_when_a_job_is_waiting():
    calls = []

    def stop_after(n):
        def stop():
            calls.append(1)
            return len(calls) > n
        return stop

    assert worker._prepare_layouts(stop=lambda: True) == {}
    calls.clear()
    assert list(worker._prepare_layouts(stop=stop_after(1))) == [worker.PREPARED[0]]
    r, w = os.pipe()
    with os.fdopen(r, "rb") as rf, os.fdopen(w, "wb") as wf:
        assert not worker._readable(rf)
        wf.write(b"x")
        wf.flush()
        assert worker._readable(rf)


def test_idle_processors_from_two_readings_of_the_processor_times():
    assert worker._idle_processors((100, 1000), (150, 1200), 2) == pytest.approx(0.5)   # a quarter idle
    assert worker._idle_processors((100, 1000), (300, 1200), 4) == pytest.approx(4.0)
    assert worker._idle_processors(None, (300, 1200), 2) == 0.0                          # no /proc/stat
    assert worker._idle_processors((100, 1000), (100, 1000), 2) == 0.0                   # no time passed
    now = worker._cpu_times()
    if now is not None:                                                                  # Linux
        assert 0 <= now[0] <= now[1]
        later = worker._cpu_times()
        assert later[1] >= now[1] and 0.0 <= worker._idle_processors(now, later, os.cpu_count()) <= os.cpu_count()


def _figure(transparent: bool):
    fig = common.new_figure(figsize=(3, 2), dpi=common.DPI)
    ax = fig.subplots()
    ax.plot([0, 1, 2], [0, 1, 0.5], "r-", label="θ")
    ax.legend()
    if transparent:
        fig.patch.set_alpha(0.0)
        ax.patch.set_alpha(0.0)
    return fig


@pytest.mark.parametrize("transparent", [False, True])
def test_the_png_has_savefig_pixels_rgb_when_opaque(transparent):
    from PIL import Image
    ref, got = io.BytesIO(), io.BytesIO()
    _figure(transparent).savefig(ref, format="png", dpi=common.DPI)
    common.write_png(_figure(transparent), got, common.DPI)
    a, b = Image.open(io.BytesIO(ref.getvalue())), Image.open(io.BytesIO(got.getvalue()))
    assert a.mode == "RGBA" and b.mode == ("RGBA" if transparent else "RGB")
    assert b.size == a.size == (3 * common.DPI, 2 * common.DPI)
    assert np.array_equal(np.asarray(a.convert("RGBA")), np.asarray(b.convert("RGBA")))
    assert b.info["Software"] == a.info["Software"] and b.info["dpi"] == pytest.approx(a.info["dpi"])


def test_a_figure_made_at_another_resolution_is_written_at_the_one_asked_for():
    from PIL import Image
    fig = common.new_figure(figsize=(3, 2))   # matplotlib's default resolution
    fig.subplots().plot([0, 1], [1, 0])
    f = io.BytesIO()
    common.write_png(fig, f, 50)
    assert Image.open(io.BytesIO(f.getvalue())).size == (150, 100)


def test_an_idle_worker_is_killed_and_a_busy_one_asked_to_end():
    idle = plots.start_worker()
    idle.close()
    assert idle.proc.returncode == -signal.SIGKILL
    busy = plots.start_worker()
    busy.busy = True     # as while a job is out: SIGTERM, which removes a PNG being written
    busy.close()
    # its SIGTERM handler exits with 0; before the interpreter has installed it, SIGTERM's default
    assert busy.proc.returncode in (0, -signal.SIGTERM)
