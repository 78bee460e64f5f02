"""The benchmark's arithmetic on fixed inputs: the harness is run with a
fake clock and fake engines (or fake processes) whose wall and processor
times are set here, so every median, best run, real-time factor, ratio and
target verdict it reports is compared with a number worked out by hand
below. Nothing here depends on how fast the machine is."""
from __future__ import annotations

import argparse
import subprocess
import types

import pytest

from tfcosim_benchmarks import mission, process, run as bench_run
from tfcosim_benchmarks.mission import Engine, Trial, Unavailable

#: where the reference vehicle ends (a plausible Table 3 end point), and a run that never moved
GOOD = {"vehicle.x": 387.0, "vehicle.y": 387.0, "vehicle.z": 90.0}
STILL = {"vehicle.x": -400.0, "vehicle.y": -400.0, "vehicle.z": 59.9}
STOP = 4.0

#: wall time (s) of each call of run(): the warm-up first, then the three timed rounds
WALLS = {
    "reference": (50.0, 2.0, 1.0, 4.0),            # median 2, best 1
    "fmpy-master": (50.0, 3.0, 9.0, 2.0),          # median 3 (the mean would be 4.67), best 2
    "fmpy-master-jacobi": (50.0, 5.0, 5.0, 5.0),
    "reference-single": (50.0, 4.0, 4.0, 4.0),
    "fmpy-master-single": (50.0, 6.0, 7.0, 5.0),   # median 6
    "reference-python": (50.0, 5.0, 6.0, 4.0),     # median 5, best 4
    "fmpy-master-python": (50.0, 8.0, 6.0, 7.0),   # median 7, best 6
    "libcosim": (50.0, 12.0, 10.0, 11.0),          # median 11, best 10
    "ecos": (50.0, 6.0, 6.0, 6.0),
    "ecos-bare": (50.0, 1.0, 1.0, 1.0),            # ends where it started: implausible
}


class _Clock:
    """perf_counter and process_time that move only when a fake engine or
    process says so; processor time runs at half the wall time."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        return self.now

    def process_time(self):
        return self.now / 2


class _FakeEngine(Engine):
    def __init__(self, key, clock):
        super().__init__()
        self.key, self.label, self.schedule, self.clock, self.calls = key, key, "fake", clock, 0

    def prepare(self, ctx):
        if self.key == "cofmupy":
            raise Unavailable("not installed here")

    def run(self, ctx):
        self.clock.now += WALLS[self.key][self.calls]
        self.calls += 1
        final = STILL if self.key == "ecos-bare" else GOOD
        return Trial(dict(final), ctx.stop, int(round(ctx.stop / 0.02)))


@pytest.fixture(scope="module")
def fake_bench(sources_archive):
    """``tfcosim bench --runs 3 --stop-time 4`` with every section skipped,
    on the fake engines and the fake clock."""
    clock = _Clock()
    keys = list(WALLS) + ["cofmupy"]
    parser = argparse.ArgumentParser()
    bench_run.add_arguments(parser)
    args = parser.parse_args(["--runs", "3", "--stop-time", str(STOP), "--ssp", str(sources_archive), "--quiet",
                              "--skip", ",".join(bench_run.SECTIONS)])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(bench_run, "time", clock)
        mp.setattr(mission, "make_engines", lambda _keys: [_FakeEngine(k, clock) for k in keys])
        return bench_run.run_benchmark(args)


def test_rows_report_the_median_best_run_and_real_time_factor_of_their_timed_runs(fake_bench):
    rows = {r["key"]: r for r in fake_bench["rows"]}
    m = rows["fmpy-master"]
    assert m["wall_s"] == [3.0, 9.0, 2.0] and m["warmup_s"] == 50.0       # the warm-up is not a sample
    assert (m["median_s"], m["min_s"]) == (3.0, 2.0)
    assert m["rtf_median"] == pytest.approx(STOP / 3.0) and m["rtf_best"] == pytest.approx(STOP / 2.0)
    assert m["phases_median_s"]["process_cpu_s"] == pytest.approx(1.5)    # processor time: half of 3 s
    assert (rows["reference"]["median_s"], rows["reference"]["min_s"]) == (2.0, 1.0)
    assert rows["ecos-bare"]["verified"] is False and rows["ecos-bare"]["status"] == "implausible"
    assert "vehicle.x" in rows["ecos-bare"]["verification"]
    assert rows["cofmupy"]["status"] == "unavailable" and rows["cofmupy"]["unavailable"] == "not installed here"
    assert "median_s" not in rows["cofmupy"]


def test_each_ratio_divides_by_the_right_baseline(fake_bench):
    rows = {r["key"]: r for r in fake_bench["rows"]}
    expect = {   # key: (median / reference's 2 s, its physics row, median / that row's median)
        "reference": (1.0, "reference", 1.0),
        "fmpy-master": (1.5, "reference", 1.5),
        "fmpy-master-jacobi": (2.5, "reference", 2.5),
        "fmpy-master-single": (3.0, "reference-single", 1.5),      # 6 / 4
        "fmpy-master-python": (3.5, "reference-python", 1.4),      # 7 / 5
        "libcosim": (5.5, "reference", 5.5),
    }
    for key, (to_ref, phys, to_phys) in expect.items():
        r = rows[key]
        assert r["ratio_to_reference"] == pytest.approx(to_ref), key
        assert (r["physics_row"], r["ratio_to_physics"]) == (phys, pytest.approx(to_phys)), key


def test_targets_are_judged_on_verified_rows_against_their_thresholds(fake_bench):
    t = fake_bench["targets"]

    def judged(name):
        return t[name]["measured"], t[name]["measured_min"], t[name]["met"]

    assert judged("master_over_reference") == (pytest.approx(1.5), pytest.approx(2.0), True)          # <= 1.6
    assert judged("physics_python_over_compiled") == (pytest.approx(2.5), pytest.approx(4.0), True)   # >= 2
    assert judged("master_over_reference_python") == (pytest.approx(1.4), pytest.approx(1.5), True)   # <= 1.6
    assert judged("libcosim_over_master") == (pytest.approx(11 / 3), pytest.approx(5.0), True)        # >= 3
    assert t["libcosim_over_master"]["like_for_like"] == pytest.approx(11 / 5)     # over fmpy-master-jacobi
    assert judged("ecos_over_master") == (pytest.approx(2.0), pytest.approx(3.0), False)
    assert t["ecos_over_master"]["like_for_like"] == pytest.approx(6 / 5)
    # the implausible bare Ecos row is left out: no ratio against it
    assert t["ecos_over_master"]["bare_over_master"] is None and t["ecos_over_master"]["met_against_bare"] is None
    assert judged("cofmupy_over_master") == (None, None, None) and t["cofmupy_over_master"]["unavailable"]
    assert judged("master_real_time_factor") == (pytest.approx(4 / 3), pytest.approx(2.0), False)     # >= 500
    assert judged("plots_ratio") == (None, None, None)                  # the process section was skipped


# --------------------------------------------------------------- whole processes
#: per row: (wall s, processor s) of the warm-up, then of the three timed rounds
PROCESS_TIMES = {
    "ours": ((10.0, 9.0), (2.0, 1.0), (4.0, 2.0), (3.0, 1.5)),             # median 3, best 2; cpu median 1.5
    "ours-plots": ((10.0, 9.0), (3.0, 2.0), (6.0, 3.0), (3.3, 2.5)),       # median 3.3; cpu median 2.5
    "libcosim-bare": ((10.0, 9.0), (9.0, 9.0), (12.0, 12.0), (10.0, 10.0)),
    "ecos-bare": ((10.0, 9.0), (1.0, 1.0), (1.0, 1.0), (1.0, 1.0)),       # ends where it started
    "import-run": ((1.0, 1.0), (0.5, 0.5), (0.4, 0.4), (0.6, 0.6)),        # median 0.5
    "python": ((1.0, 1.0), (0.1, 0.1), (0.2, 0.2), (0.15, 0.15)),          # median 0.15
    "mission": ((10.0, 9.0), (4.0, 3.0), (5.0, 3.5), (6.0, 4.0)),
    "mission-plots": ((10.0, 9.0), (6.0, 5.0), (6.0, 5.0), (6.6, 5.5)),    # rounds: 1.5, 1.2, 1.1
}


def test_whole_process_figures_from_fixed_times(tmp_path, monkeypatch):
    clock, cpu, calls = _Clock(), [0.0], {k: 0 for k in PROCESS_TIMES}
    work = tmp_path / "work"
    for key in ("ours", "ours-plots"):              # the results.csv each `tfcosim run` leaves
        (work / key).mkdir(parents=True)
        (work / key / "results.csv").write_text("time,vehicle.x,vehicle.y,vehicle.z\n"
                                                f"0.0,-400.0,-400.0,60.0\n{STOP},387.0,387.0,90.0\n")
    stdout = {"libcosim-bare": f"{STOP} 387.0 387.0 90.0\n", "ecos-bare": f"{STOP} -400.0 -400.0 59.9\n"}

    def fake_run(cmd, **kw):
        key = cmd[0]
        wall, used = PROCESS_TIMES[key][calls[key]]
        calls[key] += 1
        clock.now += wall
        cpu[0] += used
        return subprocess.CompletedProcess(cmd, 0, stdout.get(key, ""), "")

    monkeypatch.setattr(process, "time", clock)
    monkeypatch.setattr(process, "subprocess", types.SimpleNamespace(run=fake_run))
    monkeypatch.setattr(process, "resource", types.SimpleNamespace(
        RUSAGE_CHILDREN=0, getrusage=lambda who: types.SimpleNamespace(ru_utime=cpu[0], ru_stime=0.0)))
    res = process.run_processes(tmp_path / "x.ssp", STOP, 3, work, GOOD, (-400.0, -400.0), lambda e: None,
                                cmds={k: [k] for k in PROCESS_TIMES})
    rows = res["rows"]
    assert calls == {k: 4 for k in PROCESS_TIMES}                     # warm-up + 3 rounds each
    assert rows["ours"]["wall_s"] == [2.0, 4.0, 3.0] and rows["ours"]["warmup_s"] == 10.0
    assert (rows["ours"]["median_s"], rows["ours"]["min_s"], rows["ours"]["median_cpu_s"]) == (3.0, 2.0, 1.5)
    assert rows["ecos-bare"]["verified"] is False and "median_s" not in rows["ecos-bare"]
    assert res["libcosim_bare_over_ours"] == pytest.approx(10.0 / 3.0)
    assert res["libcosim_bare_over_ours_paired"] == pytest.approx(10.0 / 3.0)    # rounds: 9/2, 12/4, 10/3
    assert res["ecos_bare_over_ours_paired"] is None                           # never verified
    assert res["plots_ratio_mission_paired"] == pytest.approx(1.2)
    assert res["ecos_bare_over_ours"] is None
    assert res["plots_ratio"] == pytest.approx(3.3 / 3.0)               # medians: 1.1
    assert res["plots_ratio_paired"] == pytest.approx(1.5)              # rounds: 3/2, 6/4, 3.3/3
    assert res["plots_cpu_ratio"] == pytest.approx(2.5 / 1.5)
    assert res["import_time_s"] == pytest.approx(0.5 - 0.15)


# --------------------------------------------------------------- per-tick cost of a master
def test_per_tick_cost_is_the_slope_between_two_run_lengths(monkeypatch):
    """A run of n ticks that costs 0.5 s of set-up plus 20 µs a tick (one
    sample 0.1 s slower, as under load): the best of the repeats at each
    length, and 20 µs a tick from their slope; the set-up cancels out."""
    from tfcosim_benchmarks import micro
    clock, runs = _Clock(), []

    def run_ticks(n):
        runs.append(n)
        clock.now += 0.5 + 20e-6 * n + (0.1 if len(runs) == 2 else 0.0)

    monkeypatch.setattr(micro, "time", clock)
    res = micro._slope_us(run_ticks, 1000, 6000, repeats=3)
    assert runs == [1000] * 4 + [6000] * 3                  # one untimed run first
    assert res["us_per_tick"] == pytest.approx(20.0)
    assert res["wall_short_s"] == pytest.approx(0.52) and res["wall_long_s"] == pytest.approx(0.62)
    assert (res["ticks_short"], res["ticks_long"]) == (1000, 6000)


# --------------------------------------------------------------- the headline figures side by side
def test_the_headline_figures_come_from_their_sections():
    from tfcosim_benchmarks.sidebyside import format_side_by_side, side_by_side
    res = {"mission": {"stop_time_s": 500.0},
           "rows": [{"key": "reference", "verified": True, "median_s": 0.6, "phases_median_s": {"process_cpu_s": 0.5}},
                    {"key": "fmpy-master", "verified": True, "median_s": 1.0}],      # no processor time: wall
           "process": {"stop_time_s": 120.0, "libcosim_bare_over_ours_paired": 2.5, "ecos_bare_over_ours_paired": 1.6,
                       "plots_ratio_mission_paired": 1.7, "plots_ratio_paired": 2.2, "plots_cpu_ratio": 2.1,
                       "load_avg": {"before": [3.0, 2.0, 1.0]}},
           "startup": {"phases": {"imports": {"median_s": 0.2}, "simulation": {"median_s": 0.3},
                                  "interpreter start": {"median_s": 0.05}, "FMUs initialised": {"median_s": 0.03},
                                  "terrain load": {"median_s": 0.01}, "other": {"median_s": 0.5},
                                  "total": {"median_s": 0.9}, "to_first_step": {"median_s": 0.55},
                                  "after_last_step": {"median_s": 0.05}}},
           "montecarlo": {"reference": {"cpu_per_mission_s": 0.72, "simulated_s": 600.0},
                          "fmpy": {"unavailable": "RuntimeError: no FMUs"}},
           "grid": {"unavailable": "OSError: disk full"},
           "mc-workers": {"missions": 8, "workers": 2,
                          "fmpy": {"ratio": {"wall": 2.1, "cpu": 1.11}, "same_rows": True},
                          "reference": {"ratio": {"wall": 2.7, "cpu": 1.28}, "same_rows": False}}}
    d = side_by_side(res)
    assert (d["process"]["libcosim_over_ours"], d["process"]["ecos_over_ours"]) == (2.5, 1.6)
    assert d["process"]["plots_mission"] == 1.7 and d["process"]["why"] is None
    # the four largest named phases, largest first ("other" and the totals are not phases)
    assert d["startup"]["largest"] == [("simulation", 0.3), ("imports", 0.2), ("interpreter start", 0.05),
                                       ("FMUs initialised", 0.03)]
    assert d["startup"]["to_first_step"] == 0.55 and d["startup"]["total"] == 0.9
    # one reference mission of 600 s simulated: 0.5 s of processor time per 500 s -> 0.6 s; 0.72 / 0.6 = 1.2
    mc = d["montecarlo"]["reference"]
    assert mc["one_mission_s"] == pytest.approx(0.6) and mc["ratio"] == pytest.approx(1.2)
    assert d["montecarlo"]["fmpy"] == {"why": "RuntimeError: no FMUs"}
    assert d["grid"]["why"] == "OSError: disk full"
    text = "\n".join(format_side_by_side(d))
    for needle in ("libcosim 2.50x", "Ecos 1.60x", "default mission 1.70x", "exec to the first step 0.550 s",
                   "1.20x one mission of the reference row", "fmpy: RuntimeError: no FMUs",
                   "memory per grid cell: OSError: disk full", "8 missions on 2 workers",
                   "--engine fmpy 2.10x wall, 1.11x processor time;",
                   "--engine reference 2.70x wall, 1.28x processor time (rows differ!)"):
        assert needle in text, needle
    assert side_by_side({})["process"]["why"] == "not run"
    assert side_by_side({})["mc_workers"]["why"] == "not run"
