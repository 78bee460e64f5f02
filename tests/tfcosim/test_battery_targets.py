"""The terrain-following targets on every followable case of the battery's
validation set (tfcosim.studies.battery), one test per case and target:

* ``completed``: the run ends at the goal, settled;
* ``contact``: no seabed contact;
* ``too_close``: never more than 0.75 m below h_d (1.0 m at steps and on rough seabeds);
* ``error``: max |err| after settling <= the case's physical bound + 0.5 m (the
  altitude cases, h_d 3-30 m: <= bound + 0.05 h_d + 0.3 m);
* ``saturation``: stern plane at its limit <= 5 % of the settled samples.

A target not met today is a strict xfail whose reason is the number measured
(``tfcosim study battery --set-name validation``, docs/battery.md; ``python
tests/tfcosim/test_battery_targets.py`` rewrites the table), so an
estimator that meets it shows up as an unexpected pass and this table has to
be updated. The validation set runs once per module, in this process
(about 30 s).
"""
from __future__ import annotations

import pytest

from tfcosim.studies.battery import TARGETS, cases, target_checks
from tfcosim.studies.battery_report import load_mission, run_battery

#: what the current estimator misses on the validation set: case -> target -> measured
MEASURED = {
    "v-ridge20": {"error": "max err 3.65 m > 0.95 m (bound 0.45 m)",
                "saturation": "stern plane saturated 5.3 % > 5 %"},
    "v-ridge30": {"error": "max err 7.66 m > 1.83 m (bound 1.33 m)",
                "saturation": "stern plane saturated 5.4 % > 5 %"},
    "v-sin-a3-l30": {"too_close": "2.16 m too close > 0.75 m",
                "error": "max err 6.81 m > 1.28 m (bound 0.78 m)",
                "saturation": "stern plane saturated 29.9 % > 5 %"},
    "v-sin-a1-l20": {"error": "max err 1.77 m > 0.58 m (bound 0.08 m)",
                "saturation": "stern plane saturated 16.7 % > 5 %"},
    "v-step+2": {"error": "max err 1.70 m > 1.36 m (bound 0.86 m)"},
    "v-step+5": {"too_close": "1.32 m too close > 1 m",
                "saturation": "stern plane saturated 6.8 % > 5 %"},
    "v-canyon-d15-w45-x60": {"too_close": "3.67 m too close > 0.75 m",
                "error": "max err 6.62 m > 4.66 m (bound 4.16 m)",
                "saturation": "stern plane saturated 9.7 % > 5 %"},
    "v-trench-d6-w20-x90": {"error": "max err 1.09 m > 0.61 m (bound 0.11 m)",
                "saturation": "stern plane saturated 10.1 % > 5 %"},
    "v-rough-0.5": {"error": "max err 0.61 m > 0.51 m (bound 0.01 m)",
                "saturation": "stern plane saturated 9.9 % > 5 %"},
    "v-rough-0.3": {"error": "max err 0.73 m > 0.52 m (bound 0.02 m)"},
    "v-u0.5": {"too_close": "2.40 m too close > 0.75 m",
                "error": "max err 4.17 m > 2.87 m (bound 2.37 m)",
                "saturation": "stern plane saturated 67.2 % > 5 %"},
    "v-ridge16-h12-noise": {"error": "max err 1.85 m > 0.78 m (bound 0.28 m)",
                "saturation": "stern plane saturated 7.9 % > 5 %"},
    "v-ridge14-h9-spikes": {"error": "max err 1.34 m > 0.72 m (bound 0.22 m)",
                "saturation": "stern plane saturated 7.4 % > 5 %"},
    "v-step+3.5-noise": {"error": "max err 2.80 m > 2.71 m (bound 2.21 m)",
                "saturation": "stern plane saturated 7.9 % > 5 %"},
    "v-step-3-u3": {"error": "max err 2.40 m > 2.21 m (bound 1.71 m)"},
    "v-sin-a3-l90-noise": {"error": "max err 0.53 m > 0.50 m (bound 0.00 m)"},
    "v-canyon-d12-w30-x40-noise": {"error": "max err 0.82 m > 0.61 m (bound 0.11 m)"},
    "v-rough-0.4-spikes": {"error": "max err 0.60 m > 0.57 m (bound 0.07 m)"},
    "v-hd20-noise": {"saturation": "stern plane saturated 14.3 % > 5 %"},
    "v-ridge10-h15-u1": {"saturation": "stern plane saturated 6.0 % > 5 %"},
}

VALIDATION = [c.name for c in cases("validation")]


def _params():
    out = []
    for name in VALIDATION:
        for target in TARGETS:
            why = MEASURED.get(name, {}).get(target)
            marks = [pytest.mark.xfail(strict=True, reason=f"measured: {why}")] if why else []
            out.append(pytest.param(name, target, marks=marks, id=f"{name}-{target}"))
    return out


@pytest.fixture(scope="module")
def rows(sources_archive, tmp_path_factory):
    base, schedule = load_mission(sources_archive, work=tmp_path_factory.mktemp("battery"))
    return {r["case"]: r for r in run_battery(cases("validation"), base, schedule, workers=0, quiet=True)}


def test_measured_names_exist():
    assert set(MEASURED) <= set(VALIDATION)
    assert all(set(v) <= set(TARGETS) for v in MEASURED.values())


@pytest.mark.parametrize("case,target", _params())
def test_validation_target(rows, case, target):
    row = rows[case]
    assert row["status"] == "ok", row.get("reason")
    if not row["followable"]:
        pytest.skip(f"not followable: bound {row['bound_m']:.2f} m > h_d/2")
    assert target_checks(row)[target] is None, target_checks(row)[target]


README = __import__("pathlib").Path(__file__).resolve().parents[2] / "README.md"


def readme_table(rows) -> str:
    """The README's case-by-case table of the validation set from the battery's rows."""
    def short(row):
        missed = [t for t, v in target_checks(row).items() if v] if row.get("followable", True) else ["followable"]
        return "pass" if not missed else "misses: " + ", ".join(t.replace("_", " ") for t in missed)
    lines = ["| case | bound (m) | ours (m) | too close (m) | stern plane saturated | targets |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['bound_m']:.2f} | {r['max_abs_altitude_error_m']:.2f} | "
                     f"{max(0.0, r['max_error_below_m']):.2f} | "
                     f"{100 * r['stern_plane_saturation_fraction_settled']:.1f} % | {short(r)} |")
    return "\n".join(lines) + "\n"


def test_the_readme_quotes_the_table(rows):
    # the README's table is this run's, case by case (python tests/tfcosim/test_battery_targets.py rewrites it)
    assert readme_table([rows[n] for n in VALIDATION]) in README.read_text()


if __name__ == "__main__":      # rewrite MEASURED and the README's table from a run of the validation set
    import sys
    import tempfile
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from helpers import pack_sources
    tmp = Path(tempfile.mkdtemp())
    (tmp / "work").mkdir()
    base, schedule = load_mission(pack_sources(tmp), work=tmp / "work")
    lines = ["MEASURED = {"]
    run = run_battery(cases("validation"), base, schedule, workers=2, quiet=True)
    text = README.read_text()
    a = text.index("| case | bound (m) | ours (m) | too close (m) | stern plane saturated | targets |")
    b = text.index("\n\n", a) + 1
    README.write_text(text[:a] + readme_table(run) + text[b:])
    for r in run:
        missed = {k: v for k, v in target_checks(r).items() if v} if r.get("followable", True) else {}
        if missed:
            lines.append(f'    "{r["case"]}": {{' + ",\n                ".join(f'"{k}": "{v}"' for k, v in missed.items()) + "},")
    me = Path(__file__)
    s = me.read_text()
    a = s.index("MEASURED = {")
    b = s.index("\n}\n", a) + 3
    me.write_text(s[:a] + "\n".join(lines) + "\n}\n" + s[b:])
