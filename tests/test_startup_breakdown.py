"""The start-up breakdown's arithmetic (benchmarks/startup.py) on fixed
stamps worked out by hand, and the probe's hooks exist where it wraps them.
No time of the machine is asserted."""
import pytest

from tfcosim_benchmarks.startup import PHASES, PROBE, format_startup, phases, summarize_phases

#: one run's stamps (s): every mark of PHASES, 0.1 s apart from 10.0, and the parent's
MARKS = [("start", 10.05), ("imported", 10.25), ("resolve:start", 10.26), ("resolve:end", 10.30),
         ("set_up_system:start", 10.30), ("set_up_system:end", 10.33), ("load_terrain:start", 10.33),
         ("load_terrain:end", 10.34), ("plan:start", 10.34), ("plan:end", 10.36), ("fly:start", 10.36),
         ("instantiate:start", 10.45), ("instantiate:end", 10.52), ("initialize:start", 10.52),
         ("initialize:end", 10.55), ("free:start", 10.80), ("free:end", 10.80), ("fly:end", 10.81),
         ("evaluate:start", 10.81), ("evaluate:end", 10.815), ("write_results:start", 10.815),
         ("write_results:end", 10.85), ("main:end", 10.86), ("start", 99.0)]   # a repeated name: the first counts


def test_the_phases_of_one_run_are_the_differences_of_its_stamps():
    p = phases(MARKS, 10.0, 10.87)
    assert p["interpreter start"] == pytest.approx(0.05)
    assert p["imports (cli, tfcosim.mission.run)"] == pytest.approx(0.20)
    assert p["SSP read and validation"] == pytest.approx(0.03)
    assert p["results.csv opened, master set up"] == pytest.approx(0.09)
    assert p["simulation (every step, rows streamed)"] == pytest.approx(0.25)
    assert p["interpreter exit"] == pytest.approx(0.01)
    assert p["total"] == pytest.approx(0.87)
    assert p["to_first_step"] == pytest.approx(0.55)
    assert p["after_last_step"] == pytest.approx(0.07)
    # the gaps between phases: imported -> resolve (0.01); every other phase abuts the next
    assert p["other"] == pytest.approx(0.01)
    assert sum(p[name] for name, _, _ in PHASES) + p["other"] == pytest.approx(p["total"])


def test_a_missing_mark_is_named():
    with pytest.raises(ValueError, match="free:end"):
        phases([m for m in MARKS if m[0] != "free:end"], 10.0, 10.87)


def test_medians_over_runs_and_the_report_lines():
    runs = [phases(MARKS, 10.0, t) for t in (10.87, 10.97, 10.90)]     # exits 0.01, 0.11, 0.04 s
    s = summarize_phases(runs)
    assert s["interpreter exit"] == pytest.approx({"median_s": 0.04, "min_s": 0.01, "max_s": 0.11})
    assert s["total"]["median_s"] == pytest.approx(0.90)
    lines = format_startup({"stop_time_s": 120.0, "runs": 3, "phases": s, "load_avg": {"before": [4.0], "after": [5.0]}})
    assert "load average 4.0 -> 5.0" in lines[0]
    exit_line = next(ln for ln in lines if ln.strip().startswith("interpreter exit"))
    assert "0.040 (0.010-0.110)" in exit_line and "4.4 %" in exit_line      # 0.04 / 0.90
    assert len(lines) == len(PHASES) + 4


def test_the_probe_wraps_functions_that_exist():
    import tfcosim.mission.run as mr
    from tfcosim.cosim.master import Master
    from tfcosim import cli
    for attr in ("_resolve", "_set_up_system", "_load_terrain", "_plan", "_fly", "_evaluate", "_write_results"):
        assert callable(getattr(mr, attr)) and attr in PROBE
    for attr in ("_instantiate", "_initialize", "_free"):
        assert callable(getattr(Master, attr)) and attr in PROBE
    assert callable(cli.entry) and callable(cli.main)
