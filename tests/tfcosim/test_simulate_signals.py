"""`tfcosim simulate` under SIGINT, SIGTERM and SIGHUP (as `tfcosim run`: the
partial rows kept, status `interrupted`, exit 128 + the signal) and its refusal
of a step count too large to be meant. The signal is sent at a simulated time
by a hook on the master's chunks, not after a sleep."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

#: runs `tfcosim ARGS` in this process with simulate() wrapped: at the first chunk
#: ending at or after simulated time AT the process sends itself SIGNAL (AT < 0:
#: from inside the report writer, after the results are written)
SIGNAL_AT = """
import os, signal, sys
from tfcosim import cli
from tfcosim.cosim import simulate as sim
from tfcosim.plots import simreport
SIG, AT = getattr(signal, sys.argv[1]), float(sys.argv[2])
_simulate = sim.simulate
def simulate(*a, **k):
    sent = []
    def hook(time, data, k0, k1):
        if AT >= 0 and float(time[k1]) >= AT and not sent:
            sent.append(1)
            os.kill(os.getpid(), SIG)
    return _simulate(*a, observers=[hook], **k)
sim.simulate = simulate
if AT < 0:
    _report = simreport.write_simulate_report
    def write_simulate_report(*a, **k):
        os.kill(os.getpid(), SIG)
        return _report(*a, **k)
    simreport.write_simulate_report = write_simulate_report
sys.exit(cli.main(sys.argv[3:]))
"""


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)      # a background test run inherits SIGINT ignored


def _signal_simulate(args, tmpdir, signame, at):
    env = dict(os.environ, TMPDIR=str(tmpdir))
    return subprocess.run([sys.executable, "-c", SIGNAL_AT, signame, str(at), "simulate", *args],
                          capture_output=True, text=True, env=env, timeout=300, preexec_fn=_default_sigint)


@pytest.mark.parametrize("signame, code, who", [("SIGINT", 130, "the user"), ("SIGTERM", 143, "SIGTERM"),
                                                 ("SIGHUP", 129, "SIGHUP")])
def test_signal_stops_simulate_with_the_partial_rows(ssp_path, tmp_path, signame, code, who):
    """The signal arrives after the chunk ending at t = 30 s; the master stops at the next check (5 s on)."""
    out, tmpdir = tmp_path / "sim", tmp_path / "tmp"
    tmpdir.mkdir()
    r = _signal_simulate([str(ssp_path), "--stop-time", "3000", "--out", str(out), "--quiet", "--no-report"],
                         tmpdir, signame, 30.0)
    assert r.returncode == code, r.stderr
    assert r.stderr.strip().count("\n") == 0 and f"interrupted by {who} at t=35 s" in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["signal"] == getattr(signal, signame)
    assert s["t_end"] == pytest.approx(35.0)
    lines = (out / "results.csv").read_text().splitlines()
    assert float(lines[-1].split(",")[0]) == pytest.approx(35.0) and len(lines) - 1 == round(35.0 / 0.02) + 1
    assert len({len(line.split(",")) for line in lines}) == 1
    assert sorted(f.name for f in out.iterdir()) == ["results.csv", "summary.json"]
    assert list(tmpdir.iterdir()) == []                                # the SSP's extraction folder removed


def test_signal_while_writing_the_report_keeps_the_complete_results(ssp_path, tmp_path):
    out, tmpdir = tmp_path / "sim", tmp_path / "tmp"
    tmpdir.mkdir()
    r = _signal_simulate([str(ssp_path), "--stop-time", "4", "--out", str(out), "--quiet"], tmpdir, "SIGTERM", -1)
    assert r.returncode == 143, r.stderr
    assert "interrupted by SIGTERM while writing the report (results complete)" in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["interrupted_after_run"] and s["report"] == "interrupted"
    assert s["t_end"] == pytest.approx(4.0) and s["signal"] == signal.SIGTERM
    assert len((out / "results.csv").read_text().splitlines()) - 1 == 201


@pytest.mark.parametrize("args, needle", [
    (["--step", "1e-12", "--stop-time", "1e9"],
     "--stop-time 1e+09: 1e+09 s in base steps of 1e-12 s is 1e+21 steps, more than 1e+09"),
    (["--stop-time", "2.1e7"], "2.1e+07 s in base steps of 0.02 s is 1.05e+09 steps, more than 1e+09"),
])
def test_a_step_count_too_large_to_be_meant_is_refused(ssp_path, tmp_path, args, needle):
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "tfcosim", "simulate", str(ssp_path), *args, "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and needle in r.stderr
    assert not out.exists()
