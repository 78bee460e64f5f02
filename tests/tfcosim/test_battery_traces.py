"""The battery's per-case figures (``tfcosim study battery --traces``,
tfcosim/studies/battery_traces.py): one PNG per case, named after it, the
rows the same with and without them."""
from __future__ import annotations

import csv
import struct

import pytest

from tfcosim import cli
from tfcosim.studies.battery_report import run_battery_study
from tfcosim.studies.battery_traces import DPI, trace_path
from tfcosim.studies.tables import StudyContext


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def test_a_seeded_case_name_becomes_a_file_name(tmp_path):
    assert trace_path(tmp_path, "t-noise-u2/s3") == tmp_path / "t-noise-u2_s3.png"
    assert trace_path(tmp_path, "v-step+5") == tmp_path / "v-step+5.png"


def test_traces_are_one_figure_per_case_and_change_no_row(sources_archive, tmp_path):
    names = ["t-flat", "v-step+2"]
    rows = {}
    for tag, traces in (("with", True), ("without", False)):
        ctx = StudyContext(out=tmp_path / tag, engine="reference", ssp=sources_archive, quiet=True,
                           case_names=names, workers=0, argv=["study", "battery"], traces=traces)
        run_battery_study(ctx)
        with open(tmp_path / tag / "battery.csv") as f:
            rows[tag] = {r["case"]: r for r in csv.DictReader(f)}
    figs = sorted(p.name for p in (tmp_path / "with" / "traces").iterdir())
    assert figs == ["t-flat.png", "v-step+2.png"]
    assert not (tmp_path / "without" / "traces").exists()
    # 10 x 8.5 inches at the module's resolution
    assert _png_size(tmp_path / "with" / "traces" / "v-step+2.png") == (10 * DPI, round(8.5 * DPI))
    for name in names:
        a, b = rows["with"][name], rows["without"][name]
        for key in ("max_abs_altitude_error_m", "max_error_below_m", "bound_m", "verdict", "warnings"):
            assert a[key] == b[key], key


def test_traces_belong_to_the_battery(capsys, tmp_path):
    out = tmp_path / "never"
    assert cli.main(["study", "speeds", "--traces", "--out", str(out)]) == 2
    assert "apply to the battery study only" in capsys.readouterr().err.strip().splitlines()[-1]
    assert not out.exists()
