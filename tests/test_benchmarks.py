"""The benchmark harness (``tfcosim bench`` / ``python -m benchmarks``) in
``--tiny`` mode: every section runs, every engine gets a row with either a
time for a verified trajectory or the reason it could not run, and the
report shows every figure. The plausibility checks are shown to reject
broken trajectories. No timing is asserted: the arithmetic on the times
(medians, ratios, targets) is checked on fixed times in
``test_benchmark_arithmetic.py``."""
import argparse
import json
import math
import sys

import pytest

from tfcosim_benchmarks.mission import ENGINE_KEYS, Trial
from tfcosim_benchmarks.process import paired_ratio, run_processes
from tfcosim_benchmarks.report import format_report
from tfcosim_benchmarks.run import SECTIONS, TARGETS, _plausibility, _verify, add_arguments, main


@pytest.fixture(scope="module")
def tiny(ssp_path, tmp_path_factory):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    assert main(parser.parse_args(["--tiny", "--quiet", "--ssp", str(ssp_path), "--out", str(out)])) == 0
    return json.loads(out.read_text())


def test_tiny_benchmark_has_a_row_per_engine(tiny):
    res = tiny
    rows = {r["key"]: r for r in res["rows"]}
    assert sorted(rows) == sorted(ENGINE_KEYS)
    for key, r in rows.items():
        if r.get("median_s") is not None:
            assert r["verified"], f"{key}: {r['verification']}"
            assert len(r["wall_s"]) == 1 and r["median_s"] == r["wall_s"][0] == r["min_s"]
            assert r["t_end_s"] == pytest.approx(res["mission"]["stop_time_s"]), key
        else:
            assert isinstance(r["unavailable"], str) and r["unavailable"], key
    for key in ("reference", "fmpy-master", "fmpy-master-jacobi", "reference-single", "fmpy-master-single",
                "reference-python", "fmpy-master-python"):
        assert rows[key].get("verified"), key          # our own rows always run
    assert res["mission"]["base_steps"] == 200 and res["mission"]["tiny"]
    m = res["machine"]
    assert m["cpu_model"] and m["cores"] >= 1 and m["python"]
    assert {"numpy", "fmpy", "pythonfmu", "libcosimpy", "ecospy"} <= set(m["packages"])


def test_every_section_is_there_or_says_why_not(tiny):
    for section in SECTIONS:
        assert section in tiny, section
    assert "us_per_tick" in tiny["micro"]["per_tick"]["fmpy-master"]
    batch = tiny["batch"]
    assert batch["setup_fresh"]["n"] == batch["repeats"] == 2
    assert batch["reuse_reproduces_fresh_run"] == {"max_abs_difference": 0.0, "identical": True}
    assert abs(sum(tiny["profile"]["bins_fraction"].values()) - 1.0) < 1e-9
    csv = tiny["csv"]
    assert csv["rows"] == tiny["mission"]["base_steps"] + 1 and csv["bytes"] > csv["rows"] * csv["columns"] * 5
    comp = tiny["components"]
    if "unavailable" not in comp:     # 4 s: 200 vehicle steps, 201 control updates, 9 pings
        calls = {k: r["calls"] for k, r in comp["rows"].items()}
        assert calls["vehicle.step"] == 200 and calls["controller.update"] == 201 and calls["sounders.measure"] == 9
    assert sorted(tiny["targets"]) == sorted(TARGETS)


def test_tiny_targets_are_not_judged_and_every_timed_process_was_checked(tiny):
    assert all(t["met"] is None for t in tiny["targets"].values())     # set-up dominates a tiny run
    prow = tiny["process"]["rows"]
    assert prow["ours"]["verified"] and prow["ours-plots"]["verified"]
    for eng in ("libcosim", "ecos"):
        bare = prow[f"{eng}-bare"]
        assert bare["verified"] if bare.get("median_s") is not None else bare["unavailable"], eng


def test_the_report_shows_every_figure(tiny):
    text = format_report(tiny)
    for key in ENGINE_KEYS:
        assert f"\n{key} " in text, key
    for needle in ("micro-benchmark", "batch:", "profile of fmpy-master", "results.csv:", "whole processes",
                   "with plots / without", "import of tfcosim run", "targets:"):
        assert needle in text, needle
    for name, (what, _, _) in TARGETS.items():
        assert what in text, name


def test_a_run_that_does_not_move_the_vehicle_is_caught():
    ref = {"vehicle.x": 387.0, "vehicle.y": 387.0, "vehicle.z": 90.0}
    tol = _plausibility(ref, -400.0, -400.0)
    ok, why, _ = _verify(Trial({"vehicle.x": -400.0, "vehicle.y": -400.0, "vehicle.z": 59.9}, 566.0), ref, tol, 566.0)
    assert not ok and "vehicle.x" in why
    ok, _, _ = _verify(Trial({"vehicle.x": 382.4, "vehicle.y": 382.4, "vehicle.z": 88.8}, 566.0), ref, tol, 566.0)
    assert ok                                       # jacobi / libcosim's final state passes
    ok, why, _ = _verify(Trial(dict(ref), 100.0), ref, tol, 566.0)
    assert not ok and "reached t = 100" in why
    ok, why, _ = _verify(Trial({**ref, "vehicle.z": float("nan")}, 566.0), ref, tol, 566.0)
    assert not ok and "non-finite" in why


def test_a_whole_process_with_a_wrong_trajectory_gets_no_time(tmp_path):
    """A bare run that ends where the vehicle started is flagged and left
    out of the ratios; one that ends at the reference's state is timed."""
    ref = {"vehicle.x": 100.0, "vehicle.y": 100.0, "vehicle.z": 80.0}
    good = [sys.executable, "-c", "print(120.0, 100.2, 99.9, 80.5)"]
    still = [sys.executable, "-c", "print(120.0, -400.0, -400.0, 59.9)"]
    res = run_processes(tmp_path / "x.ssp", 120.0, 1, tmp_path, ref, (-400.0, -400.0), lambda e: None,
                        warmup=False, cmds={"libcosim-bare": good, "ecos-bare": still})
    rows = res["rows"]
    assert rows["libcosim-bare"]["verified"] and rows["libcosim-bare"]["median_s"] == rows["libcosim-bare"]["wall_s"][0]
    assert rows["ecos-bare"]["verified"] is False and "vehicle.x" in rows["ecos-bare"]["verification"]
    assert "median_s" not in rows["ecos-bare"] and res["ecos_bare_over_ours"] is None
    assert len(rows["libcosim-bare"]["cpu_s"]) == 1 and res["plots_ratio_paired"] is None
    assert set(res["load_avg"]) == {"before", "after"}


def test_the_paired_ratio_is_taken_round_by_round():
    """A slow round slows both commands of the round: the paired ratio stays
    2 where the ratio of the medians (3.6 / 1.1) would not."""
    a, b = {0: 2.0, 1: 2.2, 2: 20.0, 3: 5.0}, {0: 1.0, 1: 1.1, 2: 10.0}
    assert paired_ratio(a, b) == pytest.approx(2.0)
    assert paired_ratio(a, {}) is None


def test_component_micro_benchmark_replays_the_schedule():
    """Every component row replays exactly the calls of the reference schedule
    (50 Hz vehicle and controller, 2 Hz sounders and extractor, plus the
    initial exchange) and reproduces the recorded outputs (checked inside)."""
    from tfcosim_benchmarks.micro import COMPONENT_CALLS, run_components
    res = run_components(None, stop=4.0, tiny=True)
    assert set(res["rows"]) == set(COMPONENT_CALLS)
    calls = {k: r["calls"] for k, r in res["rows"].items()}
    assert calls["vehicle.step"] == 200 and calls["controller.update"] == 201
    assert calls["sounders.measure"] == calls["extractor.update"] == calls["extractor.update[method=0]"] == 9


def test_the_startup_and_grid_sections_ran(tiny):
    from tfcosim_benchmarks.startup import PHASES
    s = tiny["startup"]
    assert s["runs"] == 1 and {name for name, _, _ in PHASES} <= set(s["phases"])
    p = s["per_run"][0]
    assert sum(p[name] for name, _, _ in PHASES) + p["other"] == pytest.approx(p["total"])
    g = tiny["grid"]
    assert g["cells"] == g["n"] ** 2 and g["t_end_s"] == pytest.approx(g["stop_time_s"])
    assert g["peak_rss_mib"] > g["baseline_peak_rss_mib"] > 0      # the grid run also loads h5py
    assert "memory per grid cell" in format_report(tiny) and "exec to the first step" in format_report(tiny)
