"""The Monte Carlo study (``tfcosim study montecarlo``): plan, runs with the
FMU instances kept across runs, failure rows and resume, the in-process and
LocalCluster paths, and a real external dask cluster (a ``dask scheduler``
and two ``dask worker`` processes started here, in other folders) driven
through ``--scheduler``: same seeds, same numbers as in this process.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tfcosim import cli
from tfcosim.cosim.batch import Recorder, close_sessions, decimate
from tfcosim.studies.montecarlo import GOAL, aggregate, plan, run_one, run_plan
from tfcosim.studies.paper import read_table

#: keys that depend on where and how fast a run went, not on its numbers
PLACE = ("worker", "wall_time_s", "cpu_time_s")


def _numbers(row):
    return {k: v for k, v in row.items() if k not in PLACE}


def rows_worker(res):
    """The one worker (host:pid) of the rows a run_plan executed."""
    (w,) = {res["rows"][i]["worker"] for i in res["executed"]}
    return w


def _study(ssp_path, out, *extra):
    return cli.main(["study", "montecarlo", "--fast", "--quiet", "--ssp", str(ssp_path), "--out", str(out),
                     *extra])


# ---------------------------------------------------------------------------
# pieces
# ---------------------------------------------------------------------------
def test_recorder_keeps_the_asked_columns_and_reuses_its_buffers():
    rec = Recorder(["b", "c"])
    cols = ["a", "b", "c"]
    rec.start(3)
    for k in range(3):                                   # 3 blocks of 2 rows: grows past 3
        t = np.array([2 * k, 2 * k + 1], float)
        rec(t, np.column_stack([t, 10 * t, 100 * t]), cols)
    t, d = rec.arrays()
    np.testing.assert_array_equal(t, np.arange(6.0))
    np.testing.assert_array_equal(d["b"], 10 * np.arange(6.0))
    np.testing.assert_array_equal(d["c"], 100 * np.arange(6.0))
    buf = rec._buf
    rec.start(2)                                         # a shorter run: same buffer, old rows gone
    rec(np.array([7.0]), np.array([[1.0, 2.0, 3.0]]), cols)
    t, d = rec.arrays()
    assert rec._buf is buf and list(t) == [7.0] and list(d["c"]) == [3.0]
    with pytest.raises(KeyError, match="'c'"):
        Recorder(["c"])(np.zeros(1), np.zeros((1, 1)), ["a"])


def test_decimate_keeps_every_kth_row_and_the_last():
    assert decimate(10, 4).tolist() == [0, 4, 8, 9]
    assert decimate(9, 4).tolist() == [0, 4, 8]
    assert decimate(1, 50).tolist() == [0]
    assert decimate(0, 5).tolist() == []


def test_the_callbacks_switch_stops_and_restarts_a_worker_s_callbacks():
    from types import SimpleNamespace
    from tfcosim.studies.mc_dask import QUIET_CALLBACKS, _callbacks_switch

    class PC:
        def __init__(self):
            self.running = True

        def start(self):
            self.running = True

        def stop(self):
            self.running = False

        def is_running(self):
            return self.running

    pcs = {k: PC() for k in QUIET_CALLBACKS}
    other = PC()                                          # e.g. the heartbeat: left alone
    w = SimpleNamespace(periodic_callbacks={**pcs, "heartbeat": other})
    assert _callbacks_switch(False, dask_worker=w) is True
    assert not any(pc.running for pc in pcs.values()) and other.running
    assert _callbacks_switch(True, dask_worker=w) is True and all(pc.running for pc in pcs.values())
    assert _callbacks_switch(False, dask_worker=SimpleNamespace(periodic_callbacks={})) is False


def test_plan_is_prefix_stable_and_pairs_the_systems():
    a, b = plan(2, seed=4), plan(3, seed=4)
    assert b[:4] == a
    assert [s["run_id"] for s in a] == ["ts-0000", "alt-0000", "ts-0001", "alt-0001"]
    for ts, alt in zip(a[::2], a[1::2]):
        assert (ts["mode"], alt["mode"]) == (0, 1)
        assert {k: v for k, v in ts.items() if k not in ("run_id", "system", "mode")} == \
               {k: v for k, v in alt.items() if k not in ("run_id", "system", "mode")}
    assert len(plan(3, seed=4, baseline=False)) == 3
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="--runs"):
            plan(bad)


def test_system_summary_of_hand_made_rows():
    """The per-system figures of summary.json from five rows worked out by
    hand (numpy's linear percentiles): a failed row counts as a run, never
    in a distribution; a NaN is left out of its distribution."""
    from tfcosim.studies.montecarlo import system_summary
    rows = [
        {"status": "ok", "reached_goal": True, "collided": False, "contact_events": 0, "lost_bottom_lock_events": 0,
         "max_abs_altitude_error_m": 1.0, "min_clearance_m": 9.0, "max_error_below_m": 0.5},
        {"status": "ok", "reached_goal": True, "collided": True, "contact_events": 3, "lost_bottom_lock_events": 2,
         "max_abs_altitude_error_m": 0.2, "min_clearance_m": 4.0, "max_error_below_m": 0.1},
        {"status": "ok", "reached_goal": False, "collided": False, "contact_events": 0, "lost_bottom_lock_events": 5,
         "max_abs_altitude_error_m": 0.6, "min_clearance_m": 7.5, "max_error_below_m": float("nan")},
        {"status": "ok", "reached_goal": True, "collided": False, "contact_events": 0, "lost_bottom_lock_events": 0,
         "max_abs_altitude_error_m": 0.4, "min_clearance_m": 3.0, "max_error_below_m": 0.3},
        {"status": "failed", "reached_goal": True, "max_abs_altitude_error_m": 99.0, "min_clearance_m": -1.0},
    ]
    s = system_summary(rows)
    assert (s["runs"], s["ok"], s["failed"]) == (5, 4, 1)
    assert s["success"] == 2 and s["success_rate"] == pytest.approx(0.4)     # rows 1 and 4
    assert (s["reached_goal"], s["contact_runs"], s["contact_events"]) == (3, 1, 3)
    assert (s["lock_loss_runs"], s["lock_loss_events"]) == (2, 7)
    # errors 0.2 0.4 0.6 1.0: median 0.5, p95 at rank 2.85 = 0.6 + 0.85 * 0.4, max 1.0
    assert s["max_abs_err_median_m"] == pytest.approx(0.5)
    assert s["max_abs_err_p95_m"] == pytest.approx(0.94)
    assert s["max_abs_err_max_m"] == 1.0
    # clearances 3.0 4.0 7.5 9.0: min 3.0, p5 at rank 0.15 = 3.15; below h_d / 2 = 5 m: two runs
    assert s["min_clearance_min_m"] == 3.0 and s["min_clearance_p5_m"] == pytest.approx(3.15)
    assert s["runs_below_half_h_d"] == 2
    assert s["max_below_median_m"] == pytest.approx(0.3) and s["max_below_max_m"] == 0.5   # 0.1 0.3 0.5


# ---------------------------------------------------------------------------
# runs in this process: reuse, metrics, traces
# ---------------------------------------------------------------------------
def test_reused_instances_give_a_fresh_run_s_numbers_and_traces(ssp_path, tmp_path):
    from tfcosim_physics.seabed import load_seabed
    specs = plan(2, seed=8, fast=True)
    out = tmp_path / "mc"
    res = run_plan(out, specs, ssp_path, workers=0, quiet=True, trace_dt=1.0)   # one session, 4 runs
    assert res["executed"] == [s["run_id"] for s in specs]
    rows = res["rows"]
    assert {r["worker"].rsplit(":", 1)[1] for r in rows.values()} == {str(os.getpid())}
    close_sessions()                                      # the last run again, FMUs instantiated afresh
    fresh = run_one(specs[-1], ssp_path=str(ssp_path))
    assert _numbers(fresh) == _numbers(rows[specs[-1]["run_id"]])
    for s in specs:
        row = rows[s["run_id"]]
        assert row["status"] == "ok", row
        assert "trace" not in row and json.loads((out / "rows" / f"{s['run_id']}.json").read_text())["row"] == row
        tr = np.load(out / "traces" / f"{s['run_id']}.npz")
        t = tr["time"]
        np.testing.assert_allclose(np.diff(t), 1.0, atol=1e-9)          # every 1 s, the last row last
        assert t[0] == 0.0 and t[-1] == pytest.approx(row["sim_time_s"])
        sb = load_seabed(s["terrain"])                   # the true altitude, evaluated independently
        np.testing.assert_allclose(tr["altitude_true"],
                                   sb.depth_array(tr["vehicle.x"], tr["vehicle.y"]) - tr["vehicle.z"], atol=1e-9)
        assert tr["altitude_true"].min() >= row["min_clearance_m"]      # a subsample of every row
        assert tr["altitude_true"][0] == pytest.approx(s["start_altitude_m"])
        assert not row["collided"] and row["contact_events"] == 0
        assert math.isfinite(row["max_abs_altitude_error_m"])
        assert row["max_abs_altitude_error_m"] == pytest.approx(max(row["max_error_above_m"],
                                                                    row["max_error_below_m"]))
    # the baseline's one beam loses the bottom on every dropout; the three sounders rarely
    ts, alt = rows["ts-0000"], rows["alt-0000"]
    assert alt["lost_bottom_lock_events"] >= ts["lost_bottom_lock_events"]


def test_the_reference_engine_gives_the_fmu_runs_numbers(ssp_path, tmp_path):
    """``--engine reference``: the in-process loop, no FMU; its rows equal the
    FMU runs' (the master and the loop agree to 1e-9) and say which engine ran."""
    fmu = plan(1, seed=5, fast=True)
    ref = plan(1, seed=5, fast=True, engine="reference")
    assert [s["engine"] for s in fmu] == ["fmpy", "fmpy"] and [s["engine"] for s in ref] == ["reference"] * 2
    a = run_plan(tmp_path / "fmu", fmu, ssp_path, workers=0, quiet=True)["rows"]
    b = run_plan(tmp_path / "ref", ref, ssp_path, workers=0, quiet=True)["rows"]
    for run_id, ra in a.items():
        rb = b[run_id]
        assert ra["status"] == rb["status"] == "ok"
        for k, v in _numbers(ra).items():
            if k == "engine":
                assert (v, rb[k]) == ("fmpy", "reference")
            elif isinstance(v, float):
                assert rb[k] == pytest.approx(v, rel=1e-9, abs=1e-9), k
            else:
                assert rb[k] == v, k
    with pytest.raises(ValueError, match="--engine 'libcosim'"):
        plan(1, engine="libcosim")


def test_montecarlo_failure_and_resume(ssp_path, tmp_path):
    out = tmp_path / "mc"
    bad_file = tmp_path / "bad.asc"
    bad_file.write_text("this is not an ESRI ASCII grid\n")
    specs = plan(3, seed=11, fast=True, baseline=True)            # 3 seeds x 2 systems
    bad = dict(specs[0], run_id="bad-0000", terrain=str(bad_file))
    first = specs[:4] + [bad]

    r1 = run_plan(out, first, ssp_path, workers=2, quiet=True)
    assert sorted(r1["executed"]) == sorted(s["run_id"] for s in first) and r1["skipped"] == []
    rows = r1["rows"]
    assert rows["bad-0000"]["status"] == "failed"
    assert "bad.asc" in rows["bad-0000"]["reason"]
    for s in specs[:4]:
        row = rows[s["run_id"]]
        assert row["status"] == "ok", row
        assert math.isfinite(row["max_abs_altitude_error_m"]) and math.isfinite(row["min_clearance_m"])
        assert row["terrain"].startswith("random7:")
    workers = {rows[s["run_id"]]["worker"] for s in specs[:4]}
    assert all(w.rsplit(":", 1)[1] != str(os.getpid()) for w in workers)     # ran in worker processes
    tm = r1["timing"]                     # every worker warmed before its first mission, stamped apart
    assert tm["missions"] == 5 and set(tm["per_worker"]) <= {rows[s["run_id"]]["worker"] for s in first}
    assert all("warmup_s" in p for p in tm["per_worker"].values()) and tm["between_missions_s"] >= 0
    assert sum(p["missions"] for p in tm["per_worker"].values()) == 5
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "rows").iterdir()}
    assert len(mtimes) == 5

    # second invocation with the full plan: only the two new runs execute
    r2 = run_plan(out, specs + [bad], ssp_path, workers=0, quiet=True)
    assert sorted(r2["executed"]) == sorted(s["run_id"] for s in specs[4:])
    assert r2["timing"]["missions"] == 2 and list(r2["timing"]["per_worker"]) == [rows_worker(r2)]
    assert sorted(r2["skipped"]) == sorted(s["run_id"] for s in first)
    for name, m in mtimes.items():
        assert (out / "rows" / name).stat().st_mtime_ns == m, name

    # a different plan in the same folder is refused
    with pytest.raises(ValueError, match="different plan"):
        run_plan(out, plan(3, seed=12, fast=True), ssp_path, quiet=True)
    with pytest.raises(ValueError, match="--workers -1"):
        run_plan(out, specs, ssp_path, workers=-1, quiet=True)

    # --retry-failed reruns the failed run only
    r3 = run_plan(out, specs + [bad], ssp_path, workers=0, retry_failed=True, quiet=True)
    assert r3["executed"] == ["bad-0000"] and r3["rows"]["bad-0000"]["status"] == "failed"

    summ = aggregate(out, specs + [bad], r3["rows"])
    table = read_table(out / "montecarlo.csv")
    assert len(table) == 7
    assert {r["run_id"] for r in table if r["status"] == "failed"} == {"bad-0000"}
    assert summ["failed_runs"] == 1 and summ["failures"][0]["run_id"] == "bad-0000"
    ts = [r for r in table if r["system"] == "three-sounder"]
    s = summ["systems"]["three-sounder"]
    assert s["runs"] == len(ts) == 4
    assert s["contact_runs"] == sum(bool(r["collided"]) for r in ts if r["status"] == "ok")
    ok_err = sorted(r["max_abs_altitude_error_m"] for r in ts if r["status"] == "ok")
    assert s["max_abs_err_max_m"] == pytest.approx(ok_err[-1])
    assert s["max_abs_err_median_m"] == pytest.approx(float(np.median(ok_err)))
    for f in ("mc_error_hist.png", "mc_clearance_vs_speed.png", "mc_success_rate.png", "montecarlo.md"):
        assert (out / f).is_file()


def test_montecarlo_cli(ssp_path, tmp_path):
    out = tmp_path / "mc_cli"
    assert _study(ssp_path, out, "--runs", "2", "--seed", "3", "--workers", "2") == 0
    table = read_table(out / "montecarlo.csv")
    assert [r["run_id"] for r in table] == ["ts-0000", "ts-0001", "alt-0000", "alt-0001"]
    assert all(r["status"] == "ok" for r in table)
    summ = json.loads((out / "summary.json").read_text())
    assert summ["runs_recorded"] == 4 and summ["failed_runs"] == 0
    assert summ["systems"]["altimeter"]["lock_loss_events"] == sum(
        r["lost_bottom_lock_events"] for r in table if r["system"] == "altimeter")
    assert summ["executed"] == 4 and summ["skipped"] == 0
    # resumed: nothing left to do
    assert _study(ssp_path, out, "--runs", "2", "--seed", "3") == 0
    summ2 = json.loads((out / "summary.json").read_text())
    assert summ2["executed"] == 0 and summ2["skipped"] == 4
    assert summ2["systems"] == summ["systems"]


# ---------------------------------------------------------------------------
# an external cluster: dask scheduler + two dask worker processes
# ---------------------------------------------------------------------------
def _stop(procs, address=None):
    """Shut the cluster down (workers first), then make sure: SIGTERM, SIGKILL."""
    if address is not None:
        from dask.distributed import Client
        try:
            with Client(address, timeout=10) as c:
                c.retire_workers(close_workers=True)
                c.shutdown()
        except Exception:  # noqa: BLE001 - the signals below finish the job
            pass
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
    for p in reversed(procs):
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=15)


@pytest.fixture
def dask_cluster(tmp_path):
    """A dask scheduler and two single-threaded workers, each its own process
    in its own empty folder; yields (scheduler address, worker pids)."""
    procs = []
    sched_file = tmp_path / "cluster" / "scheduler.json"
    address = None

    def start(name, *args):
        d = tmp_path / "cluster" / name
        d.mkdir(parents=True)
        log = open(d / "log.txt", "wb")
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", *args], cwd=d, stdout=log,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      start_new_session=True))
        log.close()
        return d

    try:
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(sched_file))
        for i in (1, 2):
            d = start(f"worker{i}", "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                      "--no-nanny", "--no-dashboard", "--name", f"w{i}")
            (d / "dask-scratch").mkdir()
        from dask.distributed import Client
        deadline = time.monotonic() + 90
        while not sched_file.is_file():
            if time.monotonic() > deadline or procs[0].poll() is not None:
                pytest.fail("the dask scheduler did not start: "
                            + (tmp_path / "cluster" / "scheduler" / "log.txt").read_text()[-2000:])
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=90)
            pids = set(c.run(os.getpid).values())
        assert pids == {p.pid for p in procs[1:]}
        yield address, pids
    finally:
        _stop(procs, address)
        assert all(p.poll() is not None for p in procs)


def test_study_on_an_external_dask_cluster_equals_the_in_process_study(ssp_path, tmp_path, dask_cluster):
    address, pids = dask_cluster
    out = tmp_path / "remote"
    assert _study(ssp_path, out, "--runs", "2", "--seed", "5", "--scheduler", address) == 0
    table = {r["run_id"]: r for r in read_table(out / "montecarlo.csv")}
    remote = {p.stem: json.loads(p.read_text())["row"] for p in (out / "rows").glob("*.json")}
    assert sorted(remote) == sorted(table) == ["alt-0000", "alt-0001", "ts-0000", "ts-0001"]
    used = {int(r["worker"].rsplit(":", 1)[1]) for r in remote.values()}
    assert used == pids                                 # both workers ran missions, this process none
    summ = json.loads((out / "summary.json").read_text())
    assert summ["scheduler"] == address and summ["failed_runs"] == 0
    tm = summ["timing"]
    assert tm["missions"] == 4 and set(tm["per_worker"]) == {r["worker"] for r in remote.values()}
    assert "Worker time per mission" in (out / "montecarlo.md").read_text()
    from dask.distributed import Client
    from tfcosim.studies.mc_dask import QUIET_CALLBACKS
    with Client(address, timeout=60) as c:           # the study paused the workers' dashboard work, then resumed it
        running = c.run(lambda dask_worker: [dask_worker.periodic_callbacks[k].is_running()
                                             for k in QUIET_CALLBACKS])
    assert list(running.values()) == [[True] * len(QUIET_CALLBACKS)] * 2

    local = run_plan(tmp_path / "local", plan(2, seed=5, fast=True), ssp_path, workers=0, quiet=True)["rows"]
    assert sorted(local) == sorted(remote)
    for rid, row in remote.items():
        assert row["status"] == "ok", row
        assert _numbers(row) == _numbers(local[rid]), rid       # same seeds, same numbers, bit for bit
    assert len({r["max_abs_altitude_error_m"] for r in remote.values()}) == 4   # four different missions


@pytest.mark.slow
def test_full_montecarlo(ssp_path, tmp_path):
    out = tmp_path / "mc_full"
    assert cli.main(["study", "montecarlo", "--quiet", "--runs", "200", "--ssp", str(ssp_path),
                     "--out", str(out)]) == 0
    summ = json.loads((out / "summary.json").read_text())
    assert summ["failed_runs"] == 0
    table = read_table(out / "montecarlo.csv")
    ts = [r for r in table if r["system"] == "three-sounder"]
    s = summ["systems"]["three-sounder"]
    assert s["runs"] == len(ts) == 200 and len(table) == 400
    assert len({r["max_abs_altitude_error_m"] for r in ts}) > 190          # 200 different missions
    assert all(r["reached_goal"] for r in ts)
    # the summary's distribution is the table's, computed here again
    err = sorted(r["max_abs_altitude_error_m"] for r in ts)
    assert s["max_abs_err_max_m"] == pytest.approx(err[-1])
    assert s["max_abs_err_median_m"] == pytest.approx(float(np.median(err)))
    assert s["contact_runs"] == sum(bool(r["collided"]) for r in ts)
    assert GOAL == (400.0, 400.0)
