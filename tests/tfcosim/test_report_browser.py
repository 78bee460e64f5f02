"""Every kind of HTML report in a real headless browser (Debian's chromium
driven by Playwright), opened from disk with every non-file request
aborted: no console error and no request for anything outside the file;
each plot drawn with as many traces and points as its JSON holds; hovering
shows a value; a drag zooms (the axis range changes). The reports are those
the commands write: a default `tfcosim run`, `tfcosim report` of two runs,
`tfcosim simulate`, and the index of `tfcosim study speeds --fast` and of
`tfcosim study montecarlo --fast` (sorting its table, clicking a point).

Skipped where chromium or playwright is missing; `.ci/run` installs both and
fails before the tests if the browser cannot start."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def tfcosim(*args, cwd=None):
    r = subprocess.run([sys.executable, "-m", "tfcosim", *args], capture_output=True, text=True, cwd=cwd,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A persistent Chromium context on a new, empty profile folder."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    with sync_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(str(tmp_path_factory.mktemp("profile")), headless=True,
                                                   executable_path=CHROMIUM, args=ARGS,
                                                   viewport={"width": 1400, "height": 1000})
        yield ctx
        ctx.close()


class Opened:
    """A page opened from disk, its console errors and the requests it tried to make off disk."""

    def __init__(self, ctx, path: Path):
        self.errors, self.blocked, self.hover_texts = [], [], []
        self.page = ctx.new_page()
        self.page.set_default_timeout(180_000)      # a limit for a loaded machine, not a measurement
        self.page.route("**/*", self._route)
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(Path(path).resolve().as_uri())
        self.page.wait_for_function("document.body.getAttribute('data-rendered') !== null")

    def _route(self, route):
        if route.request.url.startswith("file:"):
            route.continue_()
        else:
            self.blocked.append(route.request.url)
            route.abort()

    def clean(self):
        assert self.errors == [] and self.blocked == [], (self.errors, self.blocked)


def check_figures(op: Opened) -> dict:
    """Each figure: rendered with the JSON's traces; every line or marker trace with all its points."""
    res = op.page.evaluate("""() => Object.fromEntries(Object.entries(window.tfcosimFigures).map(([id, f]) => {
        const gd = document.getElementById(id);
        // the points in the page's JSON: a list, or a typed array (base64 of float32 or float64)
        const len = v => !v ? 0 : v.bdata !== undefined ? atob(v.bdata).length / (v.dtype === 'f8' ? 8 : 4) : v.length;
        return [id, {want: f.data.map(t => [t.type, len(t.x || t.y)]),
                     got: gd.data.length, calc: gd.calcdata.map(c => c.length),
                     svgTraces: gd.querySelectorAll('.scatterlayer .trace').length,
                     heatmaps: gd.querySelectorAll('.heatmaplayer image, .hm image').length}];
    }))""")
    for fid, r in res.items():
        assert r["got"] == len(r["want"]) > 0, (fid, r["got"], len(r["want"]))
        scatters = [(i, n) for i, (typ, n) in enumerate(r["want"]) if typ == "scatter"]
        assert r["svgTraces"] == len(scatters), fid
        for i, n in scatters:
            assert r["calc"][i] == n, (fid, i, r["calc"][i], n)
        assert r["heatmaps"] == sum(typ == "heatmap" for typ, _ in r["want"]), fid
    return res


def hover_and_zoom(op: Opened, fid: str, point=None):
    """Hover in the middle of the figure's first subplot (or on ``point``, a
    marker): a label with a number; a horizontal drag across the subplot: a
    new, narrower x range."""
    page = op.page
    drag = page.locator(f'#{fid} .nsewdrag[data-subplot="xy"]')
    drag.scroll_into_view_if_needed()
    box = drag.bounding_box()
    cx, cy = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5
    if point is not None:
        pb = point.bounding_box()
        cx, cy = pb["x"] + pb["width"] / 2, pb["y"] + pb["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.move(cx + 2, cy)
    page.wait_for_function(f"document.querySelector('#{fid} .hoverlayer').textContent.trim().length > 0")
    text = page.evaluate(f"document.querySelector('#{fid} .hoverlayer').textContent")
    assert re.search(r"\d", text), text
    # rounded for reading (7 significant digits), not float32 digits (10.26300048828125)
    digits = [m.group(1).lstrip("0") + m.group(2) for m in re.finditer(r"(\d+)\.(\d+)", text)]
    assert max(len(d.lstrip("0")) for d in digits) <= 7 if digits else True, text
    op.hover_texts.append(text)
    before = page.evaluate(f"document.getElementById('{fid}')._fullLayout.xaxis.range.slice()")
    cy = box["y"] + box["height"] * 0.5
    page.mouse.move(box["x"] + box["width"] * 0.3, cy)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.45, cy + 2, steps=5)
    page.mouse.move(box["x"] + box["width"] * 0.6, cy + 2, steps=5)
    page.mouse.up()
    page.wait_for_function(f"document.getElementById('{fid}').layout.xaxis.autorange === false")
    after = page.evaluate(f"document.getElementById('{fid}')._fullLayout.xaxis.range.slice()")
    assert before[0] < after[0] < after[1] < before[1], (before, after)
    return after


@pytest.fixture(scope="module")
def runs(ssp_path, tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    tfcosim("run", "--ssp", str(ssp_path), "--out", str(base / "default"), "--quiet")
    tfcosim("run", "--ssp", str(ssp_path), "--out", str(base / "fast"), "--speed", "3", "--stop-time", "120",
            "--quiet", "--no-plots")
    return base


def test_the_report_of_a_default_run_opens_offline_complete(browser, runs):
    run = runs / "default"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["report"] == "written" and summary["report_time_s"] < 5
    assert (run / "report.html").stat().st_size < 8_000_000
    op = Opened(browser, run / "report.html")
    res = check_figures(op)
    assert set(res) == {"timeseries", "plan", "profile"}
    assert res["plan"]["heatmaps"] == 2                       # the seabed and its hill shade
    rng = hover_and_zoom(op, "timeseries")
    # the four panels share the zoomed time axis
    axes = op.page.evaluate("""() => { const L = document.getElementById('timeseries')._fullLayout;
        return ['yaxis', 'yaxis2', 'yaxis3', 'yaxis4'].map(a => L[a].anchor); }""")
    assert axes == ["x", "x", "x", "x"]
    assert rng[1] - rng[0] < 0.5 * summary["sim_time_s"]
    hover_and_zoom(op, "plan")
    hover_and_zoom(op, "profile")
    assert "goal reached" in op.page.inner_text("table.kv")
    op.clean()


def test_a_comparison_of_two_runs_overlays_them_with_a_legend_each(browser, runs, tmp_path):
    out = tmp_path / "cmp.html"
    tfcosim("report", str(runs / "default"), str(runs / "fast"), "--out", str(out))
    op = Opened(browser, out)
    check_figures(op)
    legend = op.page.evaluate("document.querySelector('#timeseries .legend').textContent")
    assert legend.startswith("default") and "fast" in legend      # a group per run, titled with its folder
    hover_and_zoom(op, "timeseries")
    op.clean()


def test_the_simulate_report_plots_every_numeric_output(browser, ssp_path, tmp_path):
    out = tmp_path / "sim"
    tfcosim("simulate", str(ssp_path), "--stop-time", "20", "--out", str(out), "--quiet")
    summary = json.loads((out / "summary.json").read_text())
    numeric = [c for c, t in summary["column_types"].items() if t != "String"]
    op = Opened(browser, out / "report.html")
    res = check_figures(op)
    assert res["signals"]["got"] == len(numeric) == len(summary["columns"])
    assert all(n == 1001 for _, n in res["signals"]["want"])      # 20 s at 0.02 s: fewer than a pixel each
    hover_and_zoom(op, "signals")
    op.clean()


def _sorted_column(op: Opened, table: str, header: str):
    op.page.locator(f"{table} th", has_text=header).first.click()
    return op.page.evaluate(f"""() => {{ const t = document.querySelector('{table}');
        const i = Array.from(t.querySelectorAll('th')).findIndex(th => th.textContent.trim() === '{header}');
        return Array.from(t.tBodies[0].rows).map(r => parseFloat(r.cells[i].dataset.v)); }}""")


def test_a_study_index_sorts_its_table_and_links_each_case_report(browser, ssp_path, tmp_path):
    out = tmp_path / "speeds"
    tfcosim("study", "speeds", "--fast", "--ssp", str(ssp_path), "--out", str(out), "--quiet")
    op = Opened(browser, out / "index.html")
    vals = _sorted_column(op, "#cases", "max (m)")
    assert vals == sorted(vals) and len(vals) == 3
    vals = _sorted_column(op, "#cases", "max (m)")          # a second click: descending
    assert vals == sorted(vals, reverse=True)
    hrefs = op.page.evaluate("Array.from(document.querySelectorAll('table a')).map(a => a.getAttribute('href'))")
    assert sorted(hrefs) == ["u1/report.html", "u2/report.html", "u3/report.html"]
    widths = op.page.evaluate("Array.from(document.images).map(i => i.naturalWidth)")
    assert len(widths) == 4 and min(widths) > 100                   # the study's PNGs, loaded from disk
    op.clean()
    case = Opened(browser, out / "u2" / "report.html")
    check_figures(case)
    hover_and_zoom(case, "timeseries")
    case.clean()


def test_the_montecarlo_index_shows_a_mission_when_a_point_is_clicked(browser, ssp_path, tmp_path):
    out = tmp_path / "mc"
    tfcosim("study", "montecarlo", "--fast", "--workers", "0", "--ssp", str(ssp_path), "--out", str(out), "--quiet")
    op = Opened(browser, out / "index.html")
    res = check_figures(op)
    assert {"mc_max_abs_altitude_error_m", "mc_min_clearance_m"} <= set(res)
    fid = "mc_max_abs_altitude_error_m"
    want = op.page.evaluate(f"window.tfcosimFigures['{fid}'].data[0].customdata[2]")
    point = op.page.locator(f"#{fid} .scatterlayer .trace").first.locator("path.point").nth(2)
    box = point.bounding_box()
    op.page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    op.page.wait_for_function(f"document.getElementById('mission').getAttribute('data-run') === '{want}'")
    n = op.page.evaluate("document.getElementById('mission').calcdata[0].length")
    assert n > 10
    assert want in op.page.inner_text("#mission-title")
    vals = _sorted_column(op, "#runs", "clr (m)")
    assert vals == sorted(vals) and len(vals) == 8
    hover_and_zoom(op, fid, point)
    op.clean()
