"""The benchmark harness (``tfcosim bench`` / ``python -m benchmarks``) in
``--tiny`` mode: every section runs, every engine gets a row with either a
time for a verified trajectory or the reason it could not run, every ratio
is the one its medians give, and the report shows every figure. The
plausibility checks are shown to reject broken trajectories. No timing is
asserted."""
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
            assert r["rtf_median"] == pytest.approx(res["mission"]["stop_time_s"] / r["median_s"])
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
    assert tiny["batch"]["setup_fresh"]["median_s"] > 0
    assert abs(sum(tiny["profile"]["bins_fraction"].values()) - 1.0) < 1e-9
    csv = tiny["csv"]
    assert csv["rows"] == tiny["mission"]["base_steps"] + 1 and csv["bytes"] > csv["rows"] * csv["columns"] * 5
    comp = tiny["components"]
    assert "unavailable" in comp or all(r["us_per_call"] > 0 and r["python_us_per_call"] > 0
                                        for r in comp["rows"].values())
    assert sorted(tiny["targets"]) == sorted(TARGETS)


def test_ratios_are_the_ratios_of_the_medians(tiny):
    rows = {r["key"]: r for r in tiny["rows"]}
    ref = rows["reference"]["median_s"]
    for key, r in rows.items():
        if r.get("median_s") is not None:
            assert r["ratio_to_reference"] == pytest.approx(r["median_s"] / ref), key
    single = rows["reference-single"]["median_s"]
    assert rows["fmpy-master-single"]["ratio_to_physics"] == pytest.approx(rows["fmpy-master-single"]["median_s"] / single)
    py = rows["reference-python"]["median_s"]
    assert rows["fmpy-master-python"]["physics_row"] == "reference-python"
    assert rows["fmpy-master-python"]["ratio_to_physics"] == pytest.approx(rows["fmpy-master-python"]["median_s"] / py)
    assert tiny["targets"]["physics_python_over_compiled"]["measured"] == pytest.approx(py / ref)
    t = tiny["targets"]
    assert t["master_over_reference"]["measured"] == pytest.approx(rows["fmpy-master"]["median_s"] / ref)
    assert t["master_over_reference"]["met"] is None            # tiny runs are not judged
    p = tiny["process"]
    prow = p["rows"]
    assert prow["ours"]["verified"] and prow["ours-plots"]["verified"]
    assert p["plots_ratio"] == pytest.approx(prow["ours-plots"]["median_s"] / prow["ours"]["median_s"])
    assert p["import_time_s"] == pytest.approx(prow["import-run"]["median_s"] - prow["python"]["median_s"])
    for eng in ("libcosim", "ecos"):
        bare = prow[f"{eng}-bare"]
        if bare.get("median_s") is not None:
            assert bare["verified"]
            assert p[f"{eng}_bare_over_ours"] == pytest.approx(bare["median_s"] / prow["ours"]["median_s"])
            assert t[f"process_{eng}_bare_over_ours"]["measured"] == p[f"{eng}_bare_over_ours"]
        else:
            assert bare["unavailable"]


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
    assert rows["libcosim-bare"]["verified"] and rows["libcosim-bare"]["median_s"] > 0
    assert rows["ecos-bare"]["verified"] is False and "vehicle.x" in rows["ecos-bare"]["verification"]
    assert "median_s" not in rows["ecos-bare"] and res["ecos_bare_over_ours"] is None
    assert rows["libcosim-bare"]["median_cpu_s"] > 0 and res["plots_ratio_paired"] is None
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
