"""``tfcosim simulate`` on the Modelica Reference-FMUs (built from a source
checkout, see sspkit.py), each in an SSP written here, against
``fmpy.simulate_fmu`` on the same FMU."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, ssd, write_ssp
from tfcosim.cli import main
from tfcosim.simulate import read_results_csv


def _run(capsys, tmp_path, fmus, name, *args, stop=10.0):
    ssp = write_ssp(tmp_path / f"{name}.ssp",
                    ssd(f"<ssd:Elements>{component('m', name)}</ssd:Elements>",
                        experiment=f'<ssd:DefaultExperiment stopTime="{stop!r}"/>'),
                    {f"resources/{name}.fmu": fmus[name]})
    out = tmp_path / "run"
    capsys.readouterr()
    code = main(["simulate", str(ssp), "--out", str(out), "--quiet", *map(str, args)])
    err = capsys.readouterr().err
    assert code == 0, err
    return json.loads((out / "summary.json").read_text()), read_results_csv(out / "results.csv")


def test_stair_terminate_request_records_t9_like_fmpy(reference_fmus2, tmp_path, capsys):
    """Stair counts the seconds and asks to stop when the counter reaches 10
    at t = 9 s, inside a step it completes: the rows end at 9 s with counter
    10, as fmpy records them (its last sample at the last successful time)."""
    from fmpy import simulate_fmu
    summary, res = _run(capsys, tmp_path, reference_fmus2, "Stair", "--step", 0.2)
    assert summary["status"] == "terminated" and summary["t_end"] == pytest.approx(9.0)
    ref = simulate_fmu(str(reference_fmus2["Stair"]), stop_time=10.0, output_interval=0.2)
    t_ref, keep = np.unique(np.round(ref["time"], 9), return_index=True)
    assert t_ref[-1] == pytest.approx(9.0) and ref["counter"][-1] == 10
    np.testing.assert_allclose([float(t) for t in res["time"]], t_ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal([int(v) for v in res["m.counter"]], ref["counter"][keep])
