"""Run-time reliability: Ctrl-C, determinism, sensor-fault
survival of the Table 3 mission, and checkpoint / resume of the four FMUs
through fmpy. Bad inputs and run-time failures of single FMUs are in
``test_reliability.py``; the numbers are discussed in docs/reliability.md."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

FAULTS = ["--set", "sounders.dropout_prob=0.5", "--set", "sounders.noise_std=0.5", "--set", "sounders.seed=1"]


def _as_from_a_terminal():
    """In the child before it execs: SIGINT back to its default action. A test
    run started in the background (``cmd &`` in a script, ``nohup``) inherits
    SIGINT ignored, and Python then installs no KeyboardInterrupt handler: a
    Ctrl-C test would see its signal ignored and the run fly on to the goal."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _tfcosim(args, tmpdir, **kw):
    env = dict(os.environ, TMPDIR=str(tmpdir))
    return subprocess.Popen([sys.executable, "-m", "tfcosim", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_as_from_a_terminal, **kw)


#: runs `tfcosim` in this process after wrapping run_mission: at the first checked
#: chunk at or after simulated time AT the process sends itself SIGNAL (or, with
#: AT < 0, it does so from inside plot_run). Driven by simulated time, not by sleeps.
SIGNAL_AT = """
import os, signal, sys
from tfcosim import cli, plots
from tfcosim.mission import run
SIG, AT = getattr(signal, sys.argv[1]), float(sys.argv[2])
_run = run.run_mission
def run_mission(cfg, out=None):
    sent = []
    def hook(t):
        if AT >= 0 and t >= AT and not sent:
            sent.append(t)
            os.kill(os.getpid(), SIG)
    cfg.on_progress = hook
    return _run(cfg, out)
run.run_mission = run_mission
if AT < 0:
    _plot = plots.plot_run
    def plot_run(*a, **k):
        os.kill(os.getpid(), SIG)
        return _plot(*a, **k)
    plots.plot_run = plot_run
sys.exit(cli.main(sys.argv[3:]))
"""


def _signal_run(args, tmpdir, signame, at):
    env = dict(os.environ, TMPDIR=str(tmpdir))
    return subprocess.run([sys.executable, "-c", SIGNAL_AT, signame, str(at), *args], capture_output=True,
                          text=True, env=env, timeout=300, preexec_fn=_as_from_a_terminal)


@pytest.mark.parametrize("signame, code, who", [("SIGINT", 130, "the user"), ("SIGTERM", 143, "SIGTERM"),
                                                 ("SIGHUP", 129, "SIGHUP")])
def test_signal_stops_cleanly_with_complete_partial_results(ssp_path, tmp_path, signame, code, who):
    """Ctrl-C, `kill`/`timeout` and a closed terminal: the signal arrives after the chunk
    ending at t = 30 s; the master notices it at the next check (every 250 ticks = 5 s)."""
    out, tmpdir = tmp_path / "run", tmp_path / "tmp"
    tmpdir.mkdir()
    r = _signal_run(["run", "--ssp", str(ssp_path), "--out", str(out), "--stop-time", "3000", "--no-plots",
                     "--quiet"], tmpdir, signame, 30.0)
    assert r.returncode == code, r.stderr
    assert r.stderr.strip().count("\n") == 0 and f"interrupted by {who} at t=35 s" in r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["signal"] == getattr(signal, signame)
    assert summary["t_end_s"] == pytest.approx(35.0) and "t=35 s" in summary["reason"]
    text = (out / "results.csv").read_text()
    assert text.endswith("\n")                                  # no half line
    lines = text.splitlines()
    assert len({len(line.split(",")) for line in lines}) == 1
    assert float(lines[-1].split(",")[0]) == pytest.approx(35.0)
    assert len(lines) - 1 == round(35.0 / 0.02) + 1
    assert sorted(f.name for f in out.iterdir()) == ["results.csv", "summary.json"]   # no temporary files
    assert list(tmpdir.iterdir()) == []                         # extraction folders removed


def test_signal_while_plotting_is_recorded_and_keeps_the_results(ssp_path, tmp_path):
    out, tmpdir = tmp_path / "run", tmp_path / "tmp"
    tmpdir.mkdir()
    r = _signal_run(["run", "--ssp", str(ssp_path), "--out", str(out), "--stop-time", "20", "--quiet"],
                    tmpdir, "SIGTERM", -1)
    assert r.returncode == 143, r.stderr
    assert "interrupted by SIGTERM while plotting (results complete)" in r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["plots"] == "interrupted"
    assert summary["t_end_s"] == pytest.approx(20.0)
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) - 1 == round(20.0 / 0.02) + 1
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []   # no half PNG
    assert list(tmpdir.iterdir()) == []


def test_signal_while_plotting_a_collided_run_keeps_collided(ssp_path, tmp_path):
    import numpy as np
    from tfcosim_physics.seabed import save_esri_ascii
    out, tmpdir = tmp_path / "run", tmp_path / "tmp"
    tmpdir.mkdir()
    ax = np.linspace(-450.0, -250.0, 21)              # a 40 m wall across the track 21 m ahead
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    save_esri_ascii(tmp_path / "wall.asc", ax, ax, np.where(gx + gy < -770.0, 70.0, 30.0))
    r = _signal_run(["run", "--ssp", str(ssp_path), "--out", str(out), "--stop-time", "30", "--quiet",
                     "--set", f"sounders.terrain={tmp_path / 'wall.asc'}"], tmpdir, "SIGINT", -1)
    assert r.returncode == 130, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "collided" and summary["collided"] and summary["plots"] == "interrupted"
    assert summary["interrupted_after_run"] and summary["signal"] == signal.SIGINT
    assert summary["reason"].startswith("seabed contact at t=")
    assert summary["reason"].endswith("; interrupted by the user while plotting (results complete)")


def test_same_ssp_parameters_and_seed_give_byte_identical_results(ssp_path, tmp_path):
    runs = []
    for name, seed in (("a", "1"), ("b", "1"), ("c", "2")):
        out = tmp_path / name
        args = ["run", "--ssp", str(ssp_path), "--out", str(out), "--stop-time", "60", "--no-plots",
                "--quiet", *FAULTS[:-1], f"sounders.seed={seed}", "--set", "sounders.spike_prob=0.1"]
        runs.append((out, _tfcosim(args, tmp_path)))
    for out, p in runs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    a, b, c = ((out / "results.csv").read_bytes() for out, _ in runs)
    assert a == b                       # summary.json holds the wall time: compare results.csv only
    assert a != c                       # and the seed matters


def test_table3_mission_survives_half_dropout_and_half_metre_noise(ssp_path, tmp_path):
    """`tfcosim run --set sounders.dropout_prob=0.5 --set sounders.noise_std=0.5
    --set sounders.seed=1` (the numbers are in docs/reliability.md)."""
    from tfcosim.mission.evaluate import onsets
    from tfcosim.mission.run import RunConfig, parse_set, run_mission
    cfg = RunConfig(ssp=ssp_path, sets=parse_set(FAULTS[1::2]), progress=False, plots=False)
    res = run_mission(cfg, tmp_path / "faults")
    s = res.summary
    assert res.ok and s["reached_goal"] and not s["collided"], s["reason"]
    assert s["min_clearance_m"] > 8.0
    assert s["max_error_below_m"] < 1.5           # the unsafe side stays small
    assert s["rms_altitude_error_m"] < 2.0
    # the faults were there: pings (2 Hz) with no valid return on any beam ...
    d = res.outcome.data
    none = (d["sounders.valid1"] < 0.5) & (d["sounders.valid2"] < 0.5) & (d["sounders.valid3"] < 0.5)
    assert onsets(none) > 50
    # ... and the seabed estimate bridged them: far fewer losses of bottom lock
    assert s["lost_bottom_lock_events"] < onsets(none) / 10


# --------------------------------------------------------------------------- checkpoint / resume
class _System:
    """The four FMUs run by hand with fmpy on the gauss-seidel schedule of
    docs/architecture.md (tick n: due components step over their period,
    in data-flow order, reading what their sources produced in this tick)."""

    ORDER = ("vehicle", "sounders", "extractor", "controller")

    def __init__(self, desc, tmp):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        self.desc = desc
        self.fmu, self.vars, self.ratio = {}, {}, {}
        for name in self.ORDER:
            c = desc.component(name)
            unzip = extract(str(desc.component_path(name)), unzipdir=str(tmp / name))
            md = read_model_description(unzip)
            self.vars[name] = {v.name: v for v in md.modelVariables}
            self.ratio[name] = int(round(c.step_size / desc.base_step))
            f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=name)
            f.instantiate(loggingOn=False)
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            self.fmu[name] = f
        for (comp, var), value in desc.parameters.items():
            self._set(comp, var, value)
        self.links = [(cn.start_element, cn.start_connector, cn.end_element, cn.end_connector)
                      for cn in desc.connections]
        for name in self.ORDER:
            self._inputs(name)
            self.fmu[name].exitInitializationMode()
        self.n = 0

    def _set(self, comp, var, value):
        v, f = self.vars[comp][var], self.fmu[comp]
        {"Real": f.setReal, "Integer": f.setInteger, "Boolean": f.setBoolean,
         "String": f.setString}[v.type]([v.valueReference], [value])

    def _get(self, comp, var):
        v, f = self.vars[comp][var], self.fmu[comp]
        return {"Real": f.getReal, "Integer": f.getInteger, "Boolean": f.getBoolean}[v.type]([v.valueReference])[0]

    def _inputs(self, name):
        for s, sv, d, dv in self.links:
            if d == name:
                self._set(d, dv, self._get(s, sv))

    def step(self, ticks):
        """Advance ``ticks`` base steps; returns the vehicle state and the
        command after each tick."""
        dt, rows = self.desc.base_step, []
        for _ in range(ticks):
            n1 = self.n + 1
            for name in self.ORDER:
                r = self.ratio[name]
                if n1 % r == 0:
                    self._inputs(name)
                    self.fmu[name].doStep(currentCommunicationPoint=(n1 - r) * dt, communicationStepSize=r * dt)
            self.n = n1
            rows.append([self._get("vehicle", v) for v in ("x", "z", "theta", "w")]
                        + [self._get("extractor", "z_d"), self._get("controller", "delta_s"),
                           self._get("sounders", "d1")])
        return np.array(rows)

    def get_state(self):
        return {name: f.getFMUState() for name, f in self.fmu.items()}, self.n

    def set_state(self, snapshot):
        states, self.n = snapshot
        for name, f in self.fmu.items():
            f.setFMUState(states[name])

    def close(self):
        for f in self.fmu.values():
            f.terminate()
            f.freeInstance()


def test_system_checkpoint_and_resume_through_fmpy_gives_the_same_numbers(ssp_path, tmp_path):
    """Run 30 s, take fmi2GetFMUstate of all four FMUs, run 20 s, restore,
    run the same 20 s again: bit-identical, also with noise and dropouts
    (the sounders' random generator is part of the state)."""
    from tfcosim import ssp
    desc = ssp.read_ssp(ssp_path, extract_dir=tmp_path / "ssp")
    desc.parameters.update({("sounders", "noise_std"): 0.5, ("sounders", "dropout_prob"): 0.3,
                            ("sounders", "seed"): 7})
    system = _System(desc, tmp_path)
    try:
        system.step(1500)
        snap = system.get_state()
        first = system.step(1000)
        system.set_state(snap)
        again = system.step(1000)
        assert np.array_equal(first, again)
        assert np.ptp(first[:, 1]) > 0.1              # the vehicle did move in depth meanwhile
        # and a second restore of the same snapshot still works
        system.set_state(snap)
        assert np.array_equal(system.step(250), first[:250])
    finally:
        system.close()


# --------------------------------------------------------------------------- survey for the docs
SURVEY = [   # (scenario, --set overrides) on the Table 3 mission, fmpy master
    ("no faults", []),
    ("noise 0.5 m", ["sounders.noise_std=0.5"]),
    ("dropout 50 %", ["sounders.dropout_prob=0.5"]),
    ("noise 0.5 m + dropout 50 %", ["sounders.noise_std=0.5", "sounders.dropout_prob=0.5"]),
    ("spikes 20 % (+-10 m)", ["sounders.spike_prob=0.2"]),
    ("stuck forward beam", ["sounders.stuck_beam=1", "sounders.noise_std=0.1"]),
    ("stuck middle beam", ["sounders.stuck_beam=2", "sounders.noise_std=0.1"]),
    ("stuck back beam", ["sounders.stuck_beam=3", "sounders.noise_std=0.1"]),
    ("range window 0.5-25 m, start 15 m up", ["sounders.range_max=25", "vehicle.z0=85"]),
    ("noise 0.5 + dropout 50 % + spikes 10 %", ["sounders.noise_std=0.5", "sounders.dropout_prob=0.5",
                                               "sounders.spike_prob=0.1"]),
]


def survey(ssp_path, seeds=(1,), scenarios=SURVEY, out=None):
    """Markdown rows: each scenario with the outlier gate off and on (mission default)."""
    import tempfile
    from tfcosim.mission.run import RunConfig, parse_set, run_mission
    rows = []
    for name, sets in scenarios:
        for seed in seeds:
            cells = []
            for gate in ("0", None):
                items = sets + [f"sounders.seed={seed}"] + ([f"extractor.outlier_gate={gate}"] if gate else [])
                cfg = RunConfig(ssp=Path(ssp_path), sets=parse_set(items), progress=False, plots=False)
                with tempfile.TemporaryDirectory() as d:
                    s = run_mission(cfg, Path(d) / "run").summary
                f = (lambda v: "n/a" if v is None else f"{v:.2f}")
                cells.append(f"{f(s['max_abs_altitude_error_m'])} / {f(s['rms_altitude_error_m'])} / "
                             f"{f(s['max_error_below_m'])} / {f(s['min_clearance_m'])} / "
                             f"{100 * s['stern_plane_saturation_fraction']:.0f} %"
                             + ("" if s["reached_goal"] and not s["collided"] else
                                f" ({'contact' if s['collided'] else 'goal not reached'})"))
            rows.append(f"| {name} | {seed} | {cells[0]} | {cells[1]} |")
            print(rows[-1], flush=True)
    return rows


if __name__ == "__main__":   # python tests/test_reliability_runtime.py [--headline] [seeds...]
    sys.path[0] = str(Path(__file__).resolve().parents[1])   # not tests/ (tests/components would shadow)
    args = sys.argv[1:]
    headline = "--headline" in args
    seeds = tuple(int(a) for a in args if a != "--headline") or (1,)
    survey(Path("build/terrain_following.ssp"), seeds, [SURVEY[3]] if headline else SURVEY)
