"""`tfcosim run` end to end through the CLI (issue 4): output layout, summary
keys, and one-line errors with non-zero exit status for bad input."""
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tfcosim.results import read_csv

SUMMARY_KEYS = {"max_abs_altitude_error_m", "rms_altitude_error_m", "settle_time_s", "min_clearance_m",
                "collided", "reached_goal", "sim_time_s", "wall_time_s", "status", "reason"}


def tfcosim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tfcosim", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_run_writes_csv_summary_and_plots(ssp_path, tmp_path):
    out = tmp_path / "run"
    r = tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "40", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["status"] == "ok" and summary["sim_time_s"] == pytest.approx(40.0)
    data = read_csv(out / "results.csv")
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and header[-1] == "altitude_true"
    for col in ("vehicle.z", "sounders.d1", "extractor.z_d", "extractor.bottom_lock", "controller.delta_s"):
        assert col in header
    assert len(data["time"]) == 2001
    np.testing.assert_allclose(np.diff(data["time"]), 0.02, atol=1e-9)
    # summary metrics recomputed from the CSV
    assert summary["min_clearance_m"] == pytest.approx(float(np.min(data["altitude_true"])), abs=1e-9)
    for png in ("track.png", "profile.png", "timeseries.png"):
        assert (out / png).stat().st_size > 10_000


def _corrupt(ssp_path, tmp_path, name, edit):
    """Copy the SSP with one member replaced (edit(member_name, bytes) -> bytes or None to drop)."""
    dst = tmp_path / name
    with zipfile.ZipFile(ssp_path) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = edit(item.filename, zin.read(item.filename))
            if data is not None:
                zout.writestr(item, data)
    return dst


def _err(r):
    assert r.returncode != 0
    lines = [l for l in r.stderr.strip().splitlines() if l.strip()]
    assert len(lines) == 1, r.stderr          # one line, no traceback
    return lines[0]


def test_corrupted_ssd(ssp_path, tmp_path):
    bad = _corrupt(ssp_path, tmp_path, "bad.ssp",
                   lambda n, b: b[: len(b) // 2] if n == "SystemStructure.ssd" else b)
    msg = _err(tfcosim("run", "--ssp", str(bad), "--stop-time", "1", "--out", str(tmp_path / "o")))
    assert "SystemStructure.ssd" in msg


def test_missing_fmu_in_archive(ssp_path, tmp_path):
    bad = _corrupt(ssp_path, tmp_path, "nofmu.ssp",
                   lambda n, b: None if n.endswith("TerrainExtractor.fmu") else b)
    msg = _err(tfcosim("run", "--ssp", str(bad), "--stop-time", "1", "--out", str(tmp_path / "o")))
    assert "TerrainExtractor.fmu" in msg


def test_connection_to_unknown_connector(ssp_path, tmp_path):
    def edit(n, b):
        if n == "SystemStructure.ssd":
            return b.replace(b'startConnector="z_d" endElement="controller" endConnector="z_d"',
                             b'startConnector="z_dd" endElement="controller" endConnector="z_d"')
        return b
    raw = zipfile.ZipFile(ssp_path).read("SystemStructure.ssd")
    assert b'startConnector="z_d" endElement="controller" endConnector="z_d"' in raw
    bad = _corrupt(ssp_path, tmp_path, "conn.ssp", edit)
    msg = _err(tfcosim("run", "--ssp", str(bad), "--stop-time", "1", "--out", str(tmp_path / "o")))
    assert "z_dd" in msg


@pytest.mark.parametrize("setting,needle", [("controller.no_such_gain=1", "no_such_gain"),
                                            ("nobody.c1=1", "nobody"),
                                            ("controller.c1", "Component.variable=value")])
def test_unknown_set_target(ssp_path, tmp_path, setting, needle):
    msg = _err(tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "1", "--set", setting,
                       "--out", str(tmp_path / "o")))
    assert needle in msg


def test_bad_rate_is_refused(ssp_path, tmp_path):
    msg = _err(tfcosim("run", "--ssp", str(ssp_path), "--sonar-rate", "3", "--out", str(tmp_path / "o")))
    assert "--sonar-rate 3" in msg and "integer multiple" in msg
