"""The HTML reports without a browser (tfcosim/plots/html.py, report*.py):
the display decimation keeps every pixel column's extremes, the page loads
no script or style from anywhere (Plotly inline, once), the figures' JSON
holds the decimated series of the run with matching lengths, the worst
point is the largest error after settling, warnings are shown, and a
comparison has one legend group per run."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

from tfcosim_physics.seabed import load_seabed
from tfcosim.plots import html
from tfcosim.plots.report import load_run, report_html, write_report, write_run_report
from tfcosim.plots.report_figures import RunView, worst_point


def figures_of(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="tfcosim-figures">(.*?)</script>', text, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


def untyped(z) -> np.ndarray:
    """A Plotly typed array (dtype, base64 bdata, shape), or a list, as numpy."""
    import base64
    if isinstance(z, list):
        return np.array(z, dtype=float)
    a = np.frombuffer(base64.b64decode(z["bdata"]), dtype={"f4": "<f4", "f8": "<f8"}[z["dtype"]])
    return a.reshape([int(n) for n in z["shape"].split(",")]) if "shape" in z else a


def mission(n=30001, spike_at=20000, spike=-3.0, h_d=10.0):
    """A Table 3-like mission: a descent from 40 m, then near h_d with one dip."""
    t = np.arange(n) * 0.02
    x = np.linspace(-400.0, 300.0, n)
    y = np.linspace(-400.0, 300.0, n)
    seabed = load_seabed("table3")
    alt = h_d + 30.0 * np.exp(-t / 5.0) + 0.1 * np.sin(t / 7.0)
    alt[min(spike_at, n - 2)] += spike           # one sample: a decimation that loses it is wrong
    z = seabed.depth_array(x, y) - alt
    data = {"vehicle.x": x, "vehicle.y": y, "vehicle.z": z, "altitude_true": alt,
            "vehicle.theta": 0.1 * np.sin(t / 3.0), "controller.theta_d": 0.1 * np.sin(t / 3.1),
            "controller.delta_s": 0.2 * np.cos(t), "extractor.feature_case": (t // 5 % 7),
            "extractor.z_d": z + 0.1, "extractor.h": alt + 0.05}
    settle = float(t[np.flatnonzero(np.abs(alt - h_d) < 0.25)[0]])
    summary = {"status": "ok", "reason": "goal reached", "h_d_m": h_d, "settle_time_s": settle,
               "goal_xy_m": [300.0, 300.0], "terrain": "table3", "scenario": "table3", "speed_mps": 2.0,
               "max_abs_altitude_error_m": 3.0, "first_contact_time_s": None}
    return t, data, seabed, summary


def test_display_decimation_keeps_every_buckets_minimum_and_maximum():
    rng = np.random.default_rng(7)
    n, buckets = 100_003, 500
    a = rng.normal(size=n)
    a[[5, 77_777, n - 3]] = [40.0, -55.0, 60.0]
    a[1000:1200] = np.nan                              # a gap (NaN) is ignored, not kept as an extreme
    b = np.cumsum(rng.normal(size=n))
    idx = html.display_indices(n, a, b, buckets=buckets)
    assert idx[0] == 0 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)
    assert len(idx) <= 5 * buckets + 2                 # start, min and max of each of two series, + ends
    edges = np.linspace(0, n, buckets + 1).astype(int)
    for lo, hi in zip(edges[:-1], edges[1:]):          # every bucket (pixel column): its extremes are kept
        k = idx[(idx >= lo) & (idx < hi)]
        for s in (a, b):
            if np.isfinite(s[lo:hi]).any():
                assert np.nanmax(s[k]) == np.nanmax(s[lo:hi]) and np.nanmin(s[k]) == np.nanmin(s[lo:hi])
    assert np.array_equal(html.display_indices(30, a[:30], buckets=buckets), np.arange(30))


def test_array_rounds_and_turns_non_finite_values_into_gaps():
    assert html.array([1.23456, np.nan, np.inf, -2.0], 2) == [1.23, None, None, -2.0]
    assert json.dumps(html.array(np.arange(3.0))) == "[0.0, 1.0, 2.0]"


def test_the_page_loads_nothing_from_anywhere_and_embeds_plotly_once(tmp_path):
    t, data, seabed, summary = mission(n=3001)
    text = write_report(tmp_path, t, data, seabed, summary).read_text(encoding="utf-8")
    tags = re.findall(r"<(?:script|link|img|iframe)\b[^>]*>", text, re.I)
    assert tags and not [g for g in tags if re.search(r"\b(src|href)\s*=", g, re.I)], tags
    assert "plotly.js v" in text and text.count("plotly.js v") == 1           # the bundle, inline, once
    outside = text.replace(html.plotly_js().decode("utf-8"), "")             # the page we write ourselves
    assert not re.search(r"https?://", outside), re.findall(r"https?://\S{0,40}", outside)
    assert "@import" not in outside and "url(" not in outside
    assert len(text.encode()) < 8_000_000


def test_the_figures_hold_each_series_decimated_with_its_extremes(tmp_path):
    t, data, seabed, summary = mission()
    text = report_html([RunView("r", t, data, summary, seabed)]).text()
    figs = figures_of(text)
    assert set(figs) == {"timeseries", "plan", "profile"}
    ts = {tr["name"]: tr for tr in figs["timeseries"]["data"]}
    n = len(t)
    for name, col, scale in (("true altitude (m)", "altitude_true", 1.0), ("pitch θ (deg)", "vehicle.theta", 180 / np.pi),
                             ("stern plane δs (deg)", "controller.delta_s", 180 / np.pi)):
        v = data[col] * scale
        k = html.display_indices(n, v)
        tx, ty = untyped(ts[name]["x"]), untyped(ts[name]["y"])
        assert len(tx) == len(ty) == len(k) < n
        np.testing.assert_allclose(tx, t[k], rtol=1e-7)                      # float32
        assert ty.max() == pytest.approx(v.max(), abs=1e-3) and ty.min() == pytest.approx(v.min(), abs=1e-3)
    err = untyped(ts["altitude error (m)"]["y"])
    assert err.min() == pytest.approx(data["altitude_true"][20000] - 10.0, abs=1e-3)   # the one-sample dip
    k = worst_point(RunView("r", t, data, summary, seabed))
    assert k == 20000                                     # the largest |error| after settling
    worst = [tr for tr in figs["plan"]["data"] if tr["name"].startswith("worst")][0]
    assert worst["x"] == [round(data["vehicle.y"][k], 2)] and worst["y"] == [round(data["vehicle.x"][k], 2)]
    sea, shade = [tr for tr in figs["plan"]["data"] if tr["type"] == "heatmap"]
    zs, zh = untyped(sea["z"]), untyped(shade["z"])
    assert zs.shape == zh.shape == (len(sea["y"]), len(sea["x"]))
    assert 0.0 <= zh.min() and zh.max() <= 1.0 and zh.std() > 0.05
    # the seabed heatmap: rows north (the plan's y), columns east, elevation = -depth
    j, i = 37, 101
    assert zs[j, i] == pytest.approx(-seabed.depth(sea["y"][j], sea["x"][i]), abs=0.01)   # axes to 1 cm
    prof = {tr.get("name"): tr for tr in figs["profile"]["data"]}
    assert len(untyped(prof["vehicle −z (m)"]["x"])) == len(untyped(prof["vehicle −z (m)"]["y"])) > 1000
    assert figs["timeseries"]["layout"]["yaxis2"]["range"][0] < -0.25 < 0.25 < figs["timeseries"]["layout"]["yaxis2"]["range"][1]


def test_warnings_and_a_failed_status_are_shown(tmp_path):
    t, data, seabed, summary = mission(n=2001)
    summary = {**summary, "status": "collided", "first_contact_time_s": 12.0,
               "warnings": ["the terrain has <holes> & gaps"]}
    text = write_report(tmp_path, t, data, seabed, summary).read_text(encoding="utf-8")
    assert "the terrain has &lt;holes&gt; &amp; gaps" in text and 'class="status-bad">collided' in text
    names = [tr["name"] for tr in figures_of(text)["plan"]["data"]]
    assert "first contact t 12 s" in names


def test_a_comparison_overlays_the_runs_with_a_legend_group_each(tmp_path):
    from tfcosim.util.csvfile import write_csv
    from tfcosim.util.files import write_json
    dirs = []
    for i, h in enumerate((10.0, 12.0)):
        t, data, _, summary = mission(n=2001, h_d=h)
        d = tmp_path / f"run{i}"
        d.mkdir()
        write_csv(d / "results.csv", t, data, list(data))
        write_json(d / "summary.json", {**summary, "warnings": [f"w{i}"]})
        dirs.append(d)
    (dirs[0] / "report.html").write_text("x")
    out = write_run_report(tmp_path / "cmp.html", [dirs[0], dirs[1], dirs[1]])
    text = out.read_text(encoding="utf-8")
    figs = figures_of(text)
    groups = {tr.get("legendgroup") for f in figs.values() for tr in f["data"] if "legendgroup" in tr}
    assert groups == {"run0", "run1", "run1 (2)"}
    assert 'href="run0/report.html"' in text and "run0: w0" in text and "run1: w1" in text
    alt = [tr for tr in figs["timeseries"]["data"] if tr["name"] == "true altitude (m)"]
    assert len(alt) == 3 and len({tr["line"]["color"] for tr in alt}) == 3
    r = load_run(dirs[1])
    assert r.seabed is not None and len(r.time) == 2001


def test_load_run_refuses_a_folder_that_is_not_a_run(tmp_path):
    from tfcosim.plots.report import ReportError
    with pytest.raises(ReportError, match="no results.csv"):
        load_run(tmp_path)
