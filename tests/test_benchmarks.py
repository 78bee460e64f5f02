"""The benchmark harness (``tfcosim bench`` / ``python -m benchmarks``) in
``--tiny`` mode: every section runs and every engine gets a row with either
a time for a verified trajectory or the reason it could not run. No timing
is asserted."""
import argparse
import json
import math

from benchmarks.mission import ENGINE_KEYS, Trial
from benchmarks.run import _plausibility, _verify, add_arguments, main


def test_tiny_benchmark_has_a_row_per_engine(ssp_path, tmp_path):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    out = tmp_path / "bench.json"
    assert main(parser.parse_args(["--tiny", "--quiet", "--ssp", str(ssp_path), "--out", str(out)])) == 0
    res = json.loads(out.read_text())
    rows = {r["key"]: r for r in res["rows"]}
    assert sorted(rows) == sorted(ENGINE_KEYS)
    for key, r in rows.items():
        if r.get("median_s") is not None:
            assert math.isfinite(r["median_s"]) and r["median_s"] > 0, key
            assert r["verified"], f"{key}: {r['verification']}"
            assert len(r["wall_s"]) == 1
        else:
            assert isinstance(r["unavailable"], str) and r["unavailable"], key
    for key in ("reference", "fmpy-master", "fmpy-master-jacobi", "reference-single", "fmpy-master-single"):
        assert rows[key].get("verified"), key          # our own rows always run
    assert res["mission"]["base_steps"] == 200 and res["mission"]["tiny"]
    m = res["machine"]
    assert m["cpu_model"] and m["cores"] >= 1 and m["python"]
    assert {"numpy", "fmpy", "pythonfmu", "libcosimpy", "ecospy"} <= set(m["packages"])
    for section in ("micro", "batch", "profile", "targets"):
        assert section in res, section
    assert "us_per_tick" in res["micro"]["per_tick"]["fmpy-master"]
    assert res["batch"]["setup_fresh"]["median_s"] > 0
    assert abs(sum(res["profile"]["bins_fraction"].values()) - 1.0) < 1e-9


def test_a_run_that_does_not_move_the_vehicle_is_caught():
    ref = {"vehicle.x": 387.0, "vehicle.y": 387.0, "vehicle.z": 90.0}
    tol = _plausibility(ref, -400.0, -400.0)
    ok, why, _ = _verify(Trial({"vehicle.x": -400.0, "vehicle.y": -400.0, "vehicle.z": 59.9}, 566.0), ref, tol, 566.0)
    assert not ok and "vehicle.x" in why
    ok, _, _ = _verify(Trial({"vehicle.x": 382.4, "vehicle.y": 382.4, "vehicle.z": 88.8}, 566.0), ref, tol, 566.0)
    assert ok                                       # jacobi / libcosim's final state passes
    ok, why, _ = _verify(Trial(dict(ref), 100.0), ref, tol, 566.0)
    assert not ok and "reached t = 100" in why


def test_component_micro_benchmark_replays_the_schedule():
    """Every component row replays exactly the calls of the reference schedule
    (50 Hz vehicle and controller, 2 Hz sounders and extractor, plus the
    initial exchange) and reproduces the recorded outputs (checked inside)."""
    from benchmarks.micro import COMPONENT_CALLS, run_components
    res = run_components(None, stop=4.0, tiny=True)
    assert set(res["rows"]) == set(COMPONENT_CALLS)
    calls = {k: r["calls"] for k, r in res["rows"].items()}
    assert calls["vehicle.step"] == 200 and calls["controller.update"] == 201
    assert calls["sounders.measure"] == calls["extractor.update"] == calls["extractor.update[method=0]"] == 9
