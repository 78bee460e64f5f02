"""A run's PNGs and report.html: the page is written while the background
worker draws the PNGs and links the three of them; when the plots fail it is
written again without links to figures that are not there."""
from __future__ import annotations

import json

from tfcosim import plots
from tfcosim.mission.run import RunConfig, run_mission

PNGS = ("track.png", "profile.png", "timeseries.png")


def _links(out):
    text = (out / "report.html").read_text(encoding="utf-8")
    return [p for p in PNGS if f'href="{p}"' in text]


def test_the_report_is_written_while_the_worker_draws_and_links_every_png(ssp_path, tmp_path, monkeypatch):
    order = []
    real = plots.plot_run

    def spy(*a, meanwhile=None, **k):
        def report():
            order.append(("report", sorted(p.name for p in (tmp_path / "run").glob("*.png"))))
            meanwhile()
        paths = real(*a, meanwhile=report, **k)
        order.append(("plots", sorted(p.name for p in paths.values())))
        return paths

    monkeypatch.setattr(plots, "plot_run", spy)
    res = run_mission(RunConfig(ssp=ssp_path, stop_time=10, progress=False), tmp_path / "run")
    out = res.out_dir
    assert [o[0] for o in order] == ["report", "plots"]       # the page came first, while the worker drew
    assert order[1][1] == sorted(PNGS)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plots"] == "written" and summary["report"] == "written"
    assert _links(out) == list(PNGS) and all((out / p).stat().st_size > 10_000 for p in PNGS)


def test_failed_plots_leave_a_report_without_links_to_missing_pngs(ssp_path, tmp_path, monkeypatch):
    def failing(*a, meanwhile=None, **k):
        meanwhile()                                           # the page, as while a worker draws
        raise RuntimeError("no figures today")

    monkeypatch.setattr(plots, "plot_run", failing)
    res = run_mission(RunConfig(ssp=ssp_path, stop_time=10, progress=False), tmp_path / "run")
    out = res.out_dir
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plots"] == "failed" and "no figures today" in summary["plot_error"]
    assert summary["report"] == "written" and _links(out) == []
    assert not any((out / p).exists() for p in PNGS)
