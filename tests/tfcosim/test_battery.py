"""The scenario battery: its cases (two disjoint sets, seabeds that hold what
their names claim, measured on the seabed), a CI-sized run end to end and the
command line's bad input."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from tfcosim import cli
from tfcosim.studies.battery import CASES, LEAD_IN_M, cases, seabed_of, target_checks
from tfcosim.studies.battery_report import run_battery_study
from tfcosim.studies.tables import StudyContext


def _key(c):
    return (c.family, c.geometry, c.speed, c.h_d, c.faults, c.heading_deg)


def test_two_disjoint_sets():
    tun, val = cases("tuning"), cases("validation")
    assert len(tun) >= 20 and len(val) >= 30 and len(tun) + len(val) == len(CASES) == len(cases("all"))
    assert len({c.name for c in CASES}) == len(CASES)
    assert not {c.seed for c in tun} & {c.seed for c in val}
    # no validation case repeats a tuning case's geometry and conditions, except
    # where only the seed differs (roughness and noise draws) or the layout does (hills)
    tkeys = {_key(c) for c in tun}
    for c in val:
        if c.family in ("ridge", "sinusoid", "step", "canyon", "flat"):
            assert _key(c) not in tkeys, c.name
    fams = {c.family for c in val}
    assert {"flat", "ridge", "sinusoid", "step", "canyon", "rough", "hills"} <= fams
    assert {c.h_d for c in val} >= {5.0, 15.0, 30.0} and min(c.speed for c in val) == 0.5
    assert max(c.speed for c in val) == 4.0 and any(c.heading_deg for c in val)


def _profile(c, ds=0.05):
    sb = seabed_of(c)
    x = np.arange(0.0, c.length, ds)
    e = 100.0 - sb.depth_array(x, np.zeros_like(x))
    return x, e, np.degrees(np.arctan(np.abs(np.diff(e)) / ds))


@pytest.mark.parametrize("case", [c for c in CASES if c.family in ("ridge", "sinusoid", "step", "canyon", "flat")],
                         ids=lambda c: c.name)
def test_case_seabed_holds_its_claims(case):
    g = case.geo
    x, e, steep = _profile(case)
    assert np.abs(e[x < LEAD_IN_M - 0.5]).max() < 1e-9           # flat lead-in: the vehicle settles there
    if case.family == "flat":
        assert np.abs(e).max() < 1e-12
    elif case.family == "ridge":
        assert steep.max() == pytest.approx(g["flank_deg"], abs=1e-6)
        assert e.max() == pytest.approx(g["height"], abs=0.25 * math.tan(math.radians(g["flank_deg"])))
    elif case.family == "sinusoid":
        assert e.max() == pytest.approx(2 * g["amplitude"], rel=1e-3)
        assert steep.max() == pytest.approx(math.degrees(math.atan(2 * math.pi * g["amplitude"]
                                                                    / g["wavelength"])), rel=0.01)
    elif case.family == "step":
        assert e[-1] == pytest.approx(g["rise"]) and np.count_nonzero(steep > 45.0) * 0.05 <= 0.55
    elif case.family == "canyon":
        assert e.min() == pytest.approx(-g["depth"], abs=1e-9)
        want = math.degrees(math.atan(math.tan(math.radians(g["wall_deg"])) * math.sin(math.radians(g["cross_deg"]))))
        assert np.median(steep[steep > 0.2 * steep.max()]) == pytest.approx(want, abs=1.0)


def test_hill_and_rough_cases_differ_between_the_sets():
    t = seabed_of(next(c for c in CASES if c.name == "t-rough-0.5"))
    v = seabed_of(next(c for c in CASES if c.name == "v-rough-0.5"))
    assert t.depth_grid.shape == v.depth_grid.shape and np.abs(t.depth_grid - v.depth_grid).max() > 5.0


def test_a_few_cases_end_to_end(sources_archive, tmp_path):
    # flat (the estimator within 0.5 m of a zero bound), a 2 m step and a canyon not followable
    names = ["t-flat", "v-step+2", "t-canyon-d12-w60-x45"]
    ctx = StudyContext(out=tmp_path / "b", engine="reference", ssp=sources_archive, quiet=True, case_names=names,
                       workers=0, argv=["study", "battery"])
    summ = run_battery_study(ctx)
    with open(tmp_path / "b" / "battery.csv") as f:
        rows = {r["case"]: r for r in csv.DictReader(f)}
    assert set(rows) == set(names) and summ["cases"] == 3 and not summ["failed"]
    flat, step, canyon = rows["t-flat"], rows["v-step+2"], rows["t-canyon-d12-w60-x45"]
    assert float(flat["bound_m"]) == pytest.approx(0.0, abs=1e-6) and flat["verdict"] == "pass"
    # the 2 m step, one 0.5 m cell wide: D = 2 - tan(30°) 0.5 = 1.71 m over the ±e band (e < L = 1 m);
    # the flown path's 0.5 m samples fall anywhere on the cell: within 1 %
    assert float(step["bound_m"]) == pytest.approx((2.0 - math.tan(math.radians(30.0)) * 0.5) / 2, rel=1e-2)
    assert "slopes at" in step["warnings"] and step["followable"] == "True"
    assert canyon["followable"] == "False" and canyon["verdict"] == "not followable"
    assert "not followable" in canyon["warnings"]
    for r in rows.values():
        assert float(r["gap_m"]) == pytest.approx(float(r["max_abs_altitude_error_m"]) - float(r["bound_m"]))
    md = (tmp_path / "b" / "battery.md").read_text()
    assert "| t-flat | tuning |" in md and "median / p95 / worst" in md
    assert (tmp_path / "b" / "battery.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["not_followable"] == ["t-canyon-d12-w60-x45"]


def test_target_checks_name_what_was_missed():
    row = {"status": "ok", "reached_goal": True, "collided": False, "max_abs_altitude_error_m": 1.2,
           "max_error_below_m": 0.8, "too_close_limit_m": 0.75, "bound_m": 0.5, "h_d_m": 10.0,
           "stern_plane_saturation_fraction_settled": 0.02, "altitude_case": False}
    got = target_checks(row)
    assert got["too_close"] and got["error"] and not got["saturation"] and not got["contact"]
    assert not target_checks({**row, "max_abs_altitude_error_m": 1.0, "max_error_below_m": 0.7})["error"]
    # altitude cases: 0.05 h_d + 0.3 m above the bound
    alt = {**row, "altitude_case": True, "h_d_m": 30.0, "bound_m": 0.0, "max_abs_altitude_error_m": 1.79}
    assert not target_checks(alt)["error"] and target_checks({**alt, "max_abs_altitude_error_m": 1.81})["error"]


@pytest.mark.parametrize("argv,msg", [
    (["study", "battery", "--case", "nope"], "unknown battery case 'nope'"),
    (["study", "battery", "--set-name", "tuning", "--case", "v-flat-u3"], "not in the tuning set"),
    (["study", "speeds", "--set-name", "tuning"], "apply to the battery study only"),
    (["study", "battery", "--seeds", "0"], "must be a positive integer"),
    (["study", "battery", "--set-name", "other"], "invalid choice"),
])
def test_bad_input_is_one_line_exit_2(argv, msg, capsys, tmp_path):
    out = tmp_path / "never"
    try:
        code = cli.main(argv + ["--out", str(out)])
    except SystemExit as e:                      # argparse's own refusals
        code = e.code
    err = capsys.readouterr().err
    assert code == 2 and msg in err.strip().splitlines()[-1]          # one line (argparse: after its usage)
    assert not out.exists()


@pytest.mark.slow
def test_full_battery_from_the_command_line(ssp_path, tmp_path):
    out = tmp_path / "all"
    assert cli.main(["study", "battery", "--quiet", "--workers", "2", "--ssp", str(ssp_path), "--out", str(out)]) == 0
    with open(out / "battery.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["case"] for r in rows] == [c.name for c in CASES]
    assert all(r["status"] == "ok" and math.isfinite(float(r["bound_m"])) for r in rows)
    summ = json.loads((out / "summary.json").read_text())
    assert set(summ["distributions"]) == {"tuning", "validation"} and not summ["failed"]


def test_seeds_repeat_the_faulted_cases_with_disjoint_seeds():
    many = cases("all", seeds=5)
    faulted = [c for c in CASES if c.random_faults]
    assert len(many) == len(CASES) + 4 * len(faulted) and len({c.name for c in many}) == len(many)
    tun = {c.seed for c in many if c.set == "tuning"}
    val = {c.seed for c in many if c.set == "validation"}
    assert not tun & val
    assert [c for c in cases("validation", ["v-stuck3"], seeds=5)] == cases("validation", ["v-stuck3"])
    with pytest.raises(ValueError):
        cases("all", seeds=0)
