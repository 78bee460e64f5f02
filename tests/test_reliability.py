"""Catalogue of bad inputs, each through a public surface.

ONE parametrised test, :func:`test_bad_input`, runs every case of
:data:`CASES` and checks what a user of an industrial tool expects:

* ``cli``: ``python -m tfcosim run ...`` (or another subcommand: ``simulate``,
  ``report``, ``cache``) in a subprocess exits with the
  documented status (2 = bad input detected before anything ran, 3 = the run
  failed and wrote partial results, 4 = unsafe), prints exactly one line on stderr
  (after the one-line warnings found before the flight, if any) that
  names the thing and the value (no traceback), and leaves nothing behind:
  no folder in the private ``TMPDIR`` of the run (SSP and fmpy extraction
  folders), no output folder for status 2, complete ``results.csv`` and
  ``summary.json`` for status 3;
* ``api``: the Python API raises the documented exception (or returns a
  failed outcome) with that one line, and ``tfcosim.cosim.master.live_instances()``
  is the same before and after;
* ``fmu``: the FMU, driven through fmpy, returns the status of
  ``docs/fmus.md`` (fmi2Fatal or fmi2Discard), logs an error message that
  names the variable and the value, and can still be terminated and freed.

``docs/reliability.md`` holds the table of these cases; regenerate it with
``python tests/test_reliability.py`` (``test_catalogue_table_is_in_the_docs``
fails when it is out of date).
"""
from __future__ import annotations

import io
import json
import math
import os
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, NamedTuple, Tuple

import pytest

ROOT = Path(__file__).resolve().parents[1]
STOP = "1"                       # simulated seconds of a CLI case unless it says otherwise


class Case(NamedTuple):
    id: str
    surface: str                 #: cli | api | fmu
    what: str                    #: the bad input, for the table
    setup: Callable              #: see the three runners below
    expect: Tuple[str, ...]      #: fragments of the one-line message
    code: object                 #: cli: exit status; api: exception name or outcome status; fmu: fatal/discard


# --------------------------------------------------------------------------- inputs
class Files:
    """Bad input files, written once per module into ``root``."""

    def __init__(self, root: Path, ssp: Path, fmus: Path):
        self.root, self.ssp, self.fmus = root, ssp, fmus
        root.mkdir(parents=True, exist_ok=True)

    def path(self, name: str) -> Path:
        return self.root / name

    def ssp_variant(self, name, ssd=None, drop=(), replace=None) -> Path:
        """A copy of the built SSP with the SSD edited, members dropped or replaced."""
        out = self.path(name + ".ssp")
        if not out.exists():
            with zipfile.ZipFile(self.ssp) as zi, zipfile.ZipFile(out, "w") as zo:
                for info in zi.infolist():
                    if info.filename in drop:
                        continue
                    data = zi.read(info.filename)
                    if info.filename == "SystemStructure.ssd" and ssd is not None:
                        new = ssd(data.decode())
                        assert new != data.decode(), f"{name}: SSD edit did not apply"
                        data = new.encode()
                    data = (replace or {}).get(info.filename, data)
                    zo.writestr(info.filename, data)
        return out

    def fmu_variant(self, model, drop=(), replace=None) -> bytes:
        """The bytes of a built FMU with members dropped or replaced."""
        src = (self.fmus / f"{model}.fmu").read_bytes()
        buf = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(src)) as zi, zipfile.ZipFile(buf, "w") as zo:
            for info in zi.infolist():
                if info.filename not in drop:
                    zo.writestr(info.filename, (replace or {}).get(info.filename, zi.read(info.filename)))
        return buf.getvalue()

    def write(self, name, data) -> Path:
        p = self.path(name)
        if isinstance(data, bytes):
            p.write_bytes(data)
        else:
            p.write_text(data)
        return p

    def small_grid(self) -> Path:
        """A flat 70 m ESRI grid 50 m x 50 m around the Table 3 start: the
        vehicle (z0 = 60 m) starts 10 m above it and leaves it after ~21 s."""
        p = self.path("small.asc")
        if not p.exists():
            import numpy as np
            from tfcosim_physics.seabed import save_esri_ascii
            ax = np.linspace(-420.0, -370.0, 11)
            save_esri_ascii(p, ax, ax, np.full((11, 11), 70.0))
        return p

    def wall_grid(self) -> Path:
        """A 200 m ESRI grid around the Table 3 start: 70 m deep, then a
        40 m wall across the track 21 m ahead, too steep and too close to
        climb: the hull touches it after about 9 s."""
        p = self.path("wall.asc")
        if not p.exists():
            import numpy as np
            from tfcosim_physics.seabed import save_esri_ascii
            ax = np.linspace(-450.0, -250.0, 21)
            gx, gy = np.meshgrid(ax, ax, indexing="ij")
            save_esri_ascii(p, ax, ax, np.where(gx + gy < -770.0, 70.0, 30.0))
        return p

    def hole_grid(self) -> Path:
        """A flat 70 m ESRI grid (depths) 200 m x 200 m at 5 m around the Table 3
        start, with no data north of x = -335 m (NODATA nodes from x = -330 m)."""
        p = self.path("holes.asc")
        if not p.exists():
            import numpy as np
            from tfcosim_physics.seabed import save_esri_ascii
            ax = np.arange(-450.0, -249.0, 5.0)
            d = np.full((ax.size, ax.size), 70.0)
            d[ax >= -330.0, :] = np.nan
            save_esri_ascii(p, ax, ax, d, values="depth")
        return p

    def not_a_mission_ssp(self) -> Path:
        """The built SSP with its component ``vehicle`` renamed ``auv`` (a valid
        system, but not the terrain-following mission)."""
        return self.ssp_variant("not_a_mission", ssd=lambda t: t.replace('"vehicle"', '"auv"'))

    def asc(self, name, header, rows) -> Path:
        return self.write(name, "\n".join(header + [" ".join(map(str, r)) for r in rows]) + "\n")

    def earlier_run(self) -> Path:
        """A folder holding the files of an earlier run."""
        p = self.path("earlier_run")
        p.mkdir(exist_ok=True)
        (p / "summary.json").write_text("{}\n")
        return p

    def geo_nc(self, file, lat=(59.99, 60.01), name="elevation") -> Path:
        """A 3 x 3 geographic CF grid (lat/lon degrees), 100 m deep."""
        p = self.path(file)
        if not p.exists():
            import h5netcdf
            import numpy as np
            with h5netcdf.File(p, "w") as f:
                f.dimensions = {"lat": 3, "lon": 3}
                v = f.create_variable("lat", ("lat",), float)
                v[:] = np.linspace(lat[0], lat[1], 3)
                v.attrs["standard_name"] = "latitude"
                v = f.create_variable("lon", ("lon",), float)
                v[:] = [10.0, 10.01, 10.02]
                v.attrs["standard_name"] = "longitude"
                f.create_variable(name, ("lat", "lon"), float)[:] = np.full((3, 3), -100.0)
        return p

    def non_monotonic_nc(self) -> Path:
        p = self.path("non_monotonic.nc")
        if not p.exists():
            import h5netcdf
            import numpy as np
            with h5netcdf.File(p, "w") as f:
                f.dimensions = {"x": 4, "y": 4}
                f.create_variable("x", ("x",), float)[:] = [0.0, 10.0, 5.0, 30.0]
                f.create_variable("y", ("y",), float)[:] = [0.0, 10.0, 20.0, 30.0]
                f.create_variable("depth", ("x", "y"), float)[:] = np.full((4, 4), 50.0)
        return p


def _ssd_sub(old, new):
    return lambda s: s.replace(old, new, 1)


GRID_HEADER = ["ncols 4", "nrows 4", "xllcorner -450", "yllcorner -450", "cellsize 100"]


# --------------------------------------------------------------------------- the catalogue
def _cli(*args, ssp=None, stop=STOP):
    """A CLI case: ``setup(files) -> (ssp path or None, extra args, stop time)``."""
    return lambda f: (ssp(f) if ssp else None, [a(f) if callable(a) else a for a in args], stop)


def _cmd(command, *args):
    """A CLI case of another subcommand: ``tfcosim COMMAND ARGS`` exactly (``{out}``
    in an argument: the case's output path, which must not exist afterwards)."""
    def setup(f):
        return command, [a(f) if callable(a) else a for a in args]
    setup.command = command
    return setup


CASES = [
    # ---- SSP package and SSD
    Case("ssp_missing", "cli", "`--ssp` names no file", _cli(ssp=lambda f: f.path("nosuch.ssp")),
         ("nosuch.ssp", "no such file"), 2),
    Case("ssp_not_a_zip", "cli", "SSP is not a zip archive",
         _cli(ssp=lambda f: f.write("garbage.ssp", "not an archive")), ("garbage.ssp", "not an SSP archive"), 2),
    Case("ssp_truncated", "cli", "SSP archive cut after 300 kB",
         _cli(ssp=lambda f: f.write("truncated.ssp", f.ssp.read_bytes()[:300_000])),
         ("truncated.ssp", "not an SSP archive"), 2),
    Case("ssd_malformed", "cli", "SystemStructure.ssd truncated (not well-formed XML)",
         _cli(ssp=lambda f: f.ssp_variant("malformed", ssd=lambda s: s[:5000])),
         ("SystemStructure.ssd", "XML syntax error", "Premature end of data"), 2),
    Case("ssd_fails_xsd", "cli", "SSD with an attribute the SSP 1.0 XSD does not allow",
         _cli(ssp=lambda f: f.ssp_variant("xsd", ssd=_ssd_sub(
             '<ssd:Connection startElement="vehicle"', '<ssd:Connection bogus="1" startElement="vehicle"'))),
         ("does not validate against the SSP 1.0 schema", "'bogus'"), 2),
    Case("parameter_set_unknown", "cli", "`--parameter-set` names no set",
         _cli("--parameter-set", "nosuch"), ("parameter set 'nosuch' not found",), 2),
    Case("fmu_missing", "cli", "component source FMU missing from the archive",
         _cli(ssp=lambda f: f.ssp_variant("missing_fmu", drop=("resources/SounderArray.fmu",))),
         ("component 'sounders'", "'resources/SounderArray.fmu' not found"), 2),
    Case("fmu_not_a_zip", "cli", "FMU inside the archive is not a zip file",
         _cli(ssp=lambda f: f.ssp_variant("fmu_garbage", replace={"resources/SounderArray.fmu": b"junk"})),
         ("sounders: cannot read FMU SounderArray.fmu", "not a zip file"), 2),
    Case("fmu_bad_model_description", "cli", "FMU with a corrupted modelDescription.xml",
         _cli(ssp=lambda f: f.ssp_variant("fmu_md", replace={"resources/SounderArray.fmu": f.fmu_variant(
             "SounderArray", replace={"modelDescription.xml": b"<fmiModelDescription"})})),
         ("sounders: cannot read FMU SounderArray.fmu", "modelDescription.xml"), 2),
    Case("fmu_no_binary", "cli", "FMU without its linux64 binary",
         _cli(ssp=lambda f: f.ssp_variant("fmu_nobin", replace={"resources/SounderArray.fmu": f.fmu_variant(
             "SounderArray", drop=("binaries/linux64/SounderArray.so",))})),
         ("sounders: cannot instantiate SounderArray.fmu", "binaries/linux64/SounderArray.so"), 2),
    Case("fmu_broken_binary", "cli", "FMU whose binary is not a shared library",
         _cli(ssp=lambda f: f.ssp_variant("fmu_badbin", replace={"resources/SounderArray.fmu": f.fmu_variant(
             "SounderArray", replace={"binaries/linux64/SounderArray.so": b"\x7fELF junk"})})),
         ("sounders: cannot instantiate SounderArray.fmu", "binaries/linux64/SounderArray.so"), 2),
    Case("fmu_no_wrapper_module", "cli", "pythonfmu FMU without its Python module (the runtime would crash)",
         _cli(ssp=lambda f: f.ssp_variant("fmu_nomod", replace={"resources/SounderArray.fmu": f.fmu_variant(
             "SounderArray", drop=("resources/tfcosim_sounder_array.py",))})),
         ("sounders: SounderArray.fmu", "resources/tfcosim_sounder_array.py is missing"), 2),
    Case("fmu_wrapper_import_error", "cli", "pythonfmu FMU whose module fails to import",
         _cli(ssp=lambda f: f.ssp_variant("fmu_imperr", replace={"resources/SounderArray.fmu": f.fmu_variant(
             "SounderArray", replace={"resources/tfcosim_sounder_array.py": b"import no_such_dependency\n"})})),
         ("sounders: cannot instantiate SounderArray.fmu", "No module named 'no_such_dependency'"), 2),
    Case("connection_unknown_connector", "cli", "connection to a connector the component does not have",
         _cli(ssp=lambda f: f.ssp_variant("unknown_conn", ssd=_ssd_sub(
             'endElement="sounders" endConnector="x"', 'endElement="sounders" endConnector="nope"'))),
         ("vehicle.x -> sounders.nope", "component 'sounders' has no connector 'nope'"), 2),
    Case("connection_type_mismatch", "cli", "Boolean output connected to a Real input",
         _cli(ssp=lambda f: f.ssp_variant("type_mismatch", ssd=_ssd_sub(
             '<ssd:Connector name="valid1" kind="input">\n            <ssc:Boolean/>',
             '<ssd:Connector name="valid1" kind="input">\n            <ssc:Real unit="m"/>'))),
         ("sounders.valid1 -> extractor.valid1", "type Boolean does not match Real"), 2),
    Case("connection_unit_mismatch", "cli", "m connected to rad",
         _cli(ssp=lambda f: f.ssp_variant("unit_mismatch", ssd=_ssd_sub(
             '<ssd:Connector name="x" kind="input">\n            <ssc:Real unit="m"/>',
             '<ssd:Connector name="x" kind="input">\n            <ssc:Real unit="rad"/>'))),
         ("vehicle.x -> sounders.x", "unit 'm' does not match 'rad'"), 2),
    Case("component_duplicate_name", "cli", "two components named vehicle",
         _cli(ssp=lambda f: f.ssp_variant("duplicate", ssd=_ssd_sub(
             '<ssd:Component name="sounders"', '<ssd:Component name="vehicle"'))),
         ("component 'vehicle'", "duplicate component name"), 2),
    Case("step_hint_nan", "cli", "osp:StepSizeHint NaN",
         _cli(ssp=lambda f: f.ssp_variant("step_nan", ssd=_ssd_sub(
             '<osp:StepSizeHint value="0.5"/>', '<osp:StepSizeHint value="NaN"/>'))),
         ("component 'sounders'", "'NaN' is not a positive finite number"), 2),
    Case("step_hint_zero", "cli", "osp:StepSizeHint 0",
         _cli(ssp=lambda f: f.ssp_variant("step_zero", ssd=_ssd_sub(
             '<osp:StepSizeHint value="0.5"/>', '<osp:StepSizeHint value="0"/>'))),
         ("component 'sounders'", "'0' is not a positive finite number"), 2),
    Case("step_hint_not_a_multiple", "cli", "osp:StepSizeHint 0.33 s on a 0.02 s base step",
         _cli(ssp=lambda f: f.ssp_variant("step_033", ssd=_ssd_sub(
             '<osp:StepSizeHint value="0.5"/>', '<osp:StepSizeHint value="0.33"/>'))),
         ("component 'sounders'", "step size 0.33 is not a whole multiple of the base step 0.02"), 2),
    # ---- command line options
    Case("sonar_rate_not_integer_ratio", "cli", "`--sonar-rate 3` (50/3 is not an integer)",
         _cli("--sonar-rate", "3"), ("--sonar-rate 3 Hz", "not an integer multiple of the 0.02 s base step"), 2),
    Case("control_rate_zero", "cli", "`--control-rate 0`", _cli("--control-rate", "0"),
         ("--control-rate 0.0", "must be a positive rate"), 2),
    Case("stop_time_zero", "cli", "`--stop-time 0`", _cli(stop="0"), ("--stop-time 0.0", "must be a positive"), 2),
    Case("stop_time_negative", "cli", "`--stop-time -5`", _cli(stop="-5"),
         ("--stop-time -5.0", "must be a positive"), 2),
    Case("stop_time_nan", "cli", "`--stop-time nan`", _cli(stop="nan"), ("--stop-time nan", "must be a positive"), 2),
    Case("speed_negative", "cli", "`--speed -1`", _cli("--speed", "-1"), ("--speed -1.0", "must be > 0"), 2),
    Case("alpha3_180", "cli", "`--alpha3 180`", _cli("--alpha3", "180"), ("--alpha3 180.0", "(0, 180)"), 2),
    Case("set_unknown_component", "cli", "`--set nope.m=1`", _cli("--set", "nope.m=1"),
         ("--set nope.m", "unknown component 'nope'"), 2),
    Case("set_unknown_variable", "cli", "`--set vehicle.nope=1`", _cli("--set", "vehicle.nope=1"),
         ("vehicle.nope", "component 'vehicle' has no variable 'nope'"), 2),
    Case("set_not_a_number", "cli", "`--set vehicle.m=abc`", _cli("--set", "vehicle.m=abc"),
         ("vehicle.m='abc'", "is not a valid Real"), 2),
    Case("set_an_output", "cli", "`--set vehicle.x=1` (an output)", _cli("--set", "vehicle.x=1"),
         ("vehicle.x", "causality 'output'", "cannot be set"), 2),
    Case("set_malformed", "cli", "`--set m=1` (no component)", _cli("--set", "m=1"),
         ("--set 'm=1'", "expected Component.variable=value"), 2),
    # ---- parameters out of range (rejected by the FMU at initialisation)
    Case("vehicle_mass_zero", "cli", "`--set vehicle.m=0`", _cli("--set", "vehicle.m=0"),
         ("vehicle:", "parameter m=0.0 is invalid: must be > 0"), 2),
    Case("vehicle_mass_negative", "cli", "`--set vehicle.m=-5000`", _cli("--set", "vehicle.m=-5000"),
         ("vehicle:", "parameter m=-5000.0 is invalid: must be > 0"), 2),
    Case("vehicle_mass_nan", "cli", "`--set vehicle.m=nan`", _cli("--set", "vehicle.m=nan"),
         ("vehicle:", "parameter m=nan is invalid: must be a finite number"), 2),
    Case("alpha1_zero", "cli", "`--set sounders.alpha1_deg=0`", _cli("--set", "sounders.alpha1_deg=0"),
         ("sounders:", "parameter alpha1_deg=0.0 is invalid: must lie in (0.0, 180.0)"), 2),
    Case("alpha3_above_180", "cli", "`--set extractor.alpha3_deg=190`", _cli("--set", "extractor.alpha3_deg=190"),
         ("extractor:", "parameter alpha3_deg=190.0 is invalid: must lie in (0.0, 180.0)"), 2),
    Case("range_min_not_below_max", "cli", "`--set sounders.range_min=100` (= range_max)",
         _cli("--set", "sounders.range_min=100"),
         ("sounders:", "parameter range_max=100.0 is invalid: must be > range_min = 100.0"), 2),
    Case("desired_altitude_zero", "cli", "`--set extractor.h_d=0`", _cli("--set", "extractor.h_d=0"),
         ("--set extractor.h_d=0", "must be at least the hull radius 0.55 m"), 2),
    Case("desired_altitude_below_hull", "cli", "`--set extractor.h_d=0.3` (inside the hull)",
         _cli("--set", "extractor.h_d=0.3"), ("--set extractor.h_d=0.3", "at least the hull radius 0.55 m"), 2),
    Case("desired_altitude_not_a_number", "cli", "`--set extractor.h_d=ten`",
         _cli("--set", "extractor.h_d=ten"), ("--set extractor.h_d=ten", "not a number"), 2),
    Case("altitude_below_hull", "cli", "`--altitude 0.3`", _cli("--altitude", "0.3"),
         ("--altitude 0.3", "at least the hull radius 0.55 m"), 2),
    Case("altitude_negative", "cli", "`--altitude=-5`", _cli("--altitude=-5"),
         ("--altitude -5", "at least the hull radius 0.55 m"), 2),
    Case("altitude_not_a_number", "cli", "`--altitude ten`", _cli("--altitude", "ten"),
         ("--altitude ten", "not a number"), 2),
    Case("altitude_infinite", "cli", "`--altitude inf`", _cli("--altitude", "inf"),
         ("--altitude inf", "must be a finite number"), 2),
    Case("altitude_and_set_disagree", "cli", "`--altitude 15 --set extractor.h_d=12`",
         _cli("--altitude", "15", "--set", "extractor.h_d=12"),
         ("--altitude 15 and --set extractor.h_d=12", "choose one"), 2),
    Case("min_clearance_negative", "cli", "`--min-clearance=-1`", _cli("--min-clearance=-1"),
         ("--min-clearance -1", "must be >= 0 m"), 2),
    Case("min_clearance_not_a_number", "cli", "`--min-clearance half`", _cli("--min-clearance", "half"),
         ("--min-clearance half", "not a number"), 2),
    Case("min_clearance_above_altitude", "cli", "`--min-clearance 12` (h_d = 10 m)", _cli("--min-clearance", "12"),
         ("--min-clearance 12", "above the desired altitude h_d = 10 m"), 2),
    Case("min_clearance_above_set_altitude", "cli", "`--min-clearance 9 --set extractor.h_d=8`",
         _cli("--min-clearance", "9", "--set", "extractor.h_d=8"),
         ("--min-clearance 9", "above the desired altitude h_d = 8 m"), 2),
    Case("start_above_sea_surface", "cli", "`--set vehicle.z0=-5` (5 m in the air)", _cli("--set", "vehicle.z0=-5"),
         ("--set vehicle.z0=-5", "5 m above the sea surface"), 2),
    Case("start_inside_seabed", "cli", "`--set vehicle.z0=99.8` (Table 3 is 99.90 m deep at the start)",
         _cli("--set", "vehicle.z0=99.8"),
         ("--set vehicle.z0=99.8", "inside the seabed", "altitude 0.10 m", "hull radius 0.55 m"), 2),
    Case("sounder_range_below_altitude", "cli", "`--set sounders.range_max=8` (h_d = 10 m)",
         _cli("--set", "sounders.range_max=8"),
         ("sounders.range_max=8", "not above the desired altitude h_d = 10 m"), 2),
    Case("pitch_limit_negative", "cli", "`--set controller.theta_max=-0.1`",
         _cli("--set", "controller.theta_max=-0.1"),
         ("controller:", "parameter theta_max=-0.1 is invalid: must be > 0"), 2),
    Case("noise_negative", "cli", "`--set sounders.noise_std=-1`", _cli("--set", "sounders.noise_std=-1"),
         ("sounders:", "parameter noise_std=-1.0 is invalid: must be >= 0"), 2),
    Case("dropout_above_one", "cli", "`--set sounders.dropout_prob=1.5`",
         _cli("--set", "sounders.dropout_prob=1.5"),
         ("sounders:", "parameter dropout_prob=1.5 is invalid: must lie in [0.0, 1.0]"), 2),
    Case("outlier_gate_negative", "cli", "`--set extractor.outlier_gate=-3`",
         _cli("--set", "extractor.outlier_gate=-3"),
         ("extractor:", "parameter outlier_gate=-3.0 is invalid: must be >= 0"), 2),
    Case("fit_window_zero", "cli", "`--set extractor.fit_behind=0` (seabed estimator window)",
         _cli("--set", "extractor.fit_behind=0"),
         ("extractor:", "parameter fit_behind=0.0 is invalid: must be > 0"), 2),
    Case("fit_margin_negative", "cli", "`--set extractor.fit_margin=-0.5`",
         _cli("--set", "extractor.fit_margin=-0.5"),
         ("extractor:", "parameter fit_margin=-0.5 is invalid: must be >= 0"), 2),
    Case("extractor_method_unknown", "cli", "`--set extractor.method=2`",
         _cli("--set", "extractor.method=2"),
         ("extractor:", "parameter method=2 is invalid: must be 0 (paper, eq 6-9) or 1 (seabed estimator)"), 2),
    Case("pullout_gain_negative", "cli", "`--set controller.pullout_curvature_gain=-1`",
         _cli("--set", "controller.pullout_curvature_gain=-1"),
         ("controller:", "parameter pullout_curvature_gain=-1.0 is invalid: must be >= 0 (0 = off)"), 2),
    # ---- terrain files
    Case("terrain_unknown_name", "cli", "`--set sounders.terrain=atlantis`",
         _cli("--set", "sounders.terrain=atlantis"),
         ("terrain 'atlantis'", "unknown terrain name", "<SounderArray.fmu>/resources/atlantis"), 2),
    Case("terrain_file_missing", "cli", "terrain file does not exist",
         _cli("--set", lambda f: f"sounders.terrain={f.path('nosuch.asc')}"), ("nosuch.asc", "file not found"), 2),
    Case("terrain_file_unreadable", "cli", "terrain file is binary junk",
         _cli("--set", lambda f: f"sounders.terrain={f.write('junk.asc', bytes(range(256)))}"),
         ("junk.asc", "cannot read ESRI ASCII grid"), 2),
    Case("terrain_wrong_shape", "cli", "ESRI grid declares 4 x 4 cells, holds 12",
         _cli("--set", lambda f: "sounders.terrain=" + str(f.asc("shape.asc", GRID_HEADER, [[-50] * 4] * 3))),
         ("shape.asc", "declares 4 x 4 = 16 values but holds 12"), 2),
    Case("terrain_no_cell_with_data", "cli", "ESRI grid in which every cell has a NODATA node",
         _cli("--set", lambda f: "sounders.terrain=" + str(f.asc(
             "nodata.asc", GRID_HEADER + ["NODATA_value -9999"],
             [[-50, -50, -50, -50], [-50, -9999, -9999, -50], [-50, -9999, -9999, -50], [-50] * 4]))),
         ("nodata.asc", "4 of 16 depth cells are NaN", "no grid cell has data at all four of its nodes"), 2),
    Case("track_crosses_nodata", "cli", "`--start`/`--goal` whose straight track crosses a survey's NODATA",
         _cli("--terrain", lambda f: f"{f.hole_grid()}#depth", "--start", "-440,-350", "--goal", "-300,-350"),
         ("--start -440,-350 to --goal -300,-350: the track enters NODATA 105.0 m from the start",
          "first cell without data centred at x=-332.5, y=-347.5 m", "the longest straight line inside the data"), 2),
    Case("start_over_nodata", "cli", "`--start` in a survey's NODATA",
         _cli("--terrain", lambda f: f"{f.hole_grid()}#depth", "--start", "-300,-350", "--goal", "-440,-350"),
         ("--start -300,-350 to --goal -440,-350: the track starts over NODATA",), 2),
    Case("fill_nodata_zero", "cli", "`--fill-nodata 0`",
         _cli("--terrain", lambda f: f"{f.hole_grid()}#depth", "--fill-nodata", "0"),
         ("--fill-nodata 0: must be a width in metres > 0",), 2),
    Case("fill_nodata_builtin_terrain", "cli", "`--fill-nodata 5` on the built-in Table 3 seabed",
         _cli("--fill-nodata", "5"), ("--fill-nodata 5: applies to a grid file (--terrain FILE)",), 2),
    Case("terrain_fill_suffix_negative", "cli", "`--terrain grid.asc#depth,fill=-1`",
         _cli("--terrain", lambda f: f"{f.hole_grid()}#depth,fill=-1"),
         ("#depth,fill=-1", "'#fill=-1' must be a width in metres > 0"), 2),
    Case("terrain_non_monotonic_axis", "cli", "NetCDF grid whose x axis goes 0, 10, 5, 30",
         _cli("--set", lambda f: f"sounders.terrain={f.non_monotonic_nc()}"),
         ("non_monotonic.nc", "x (north) axis is not strictly monotonic"), 2),
    # ---- failures during the run (partial results, status 3)
    Case("vehicle_leaves_terrain_grid", "cli", "vehicle drives off a 50 m x 50 m grid (SeabedOutOfBounds)",
         _cli("--set", lambda f: f"sounders.terrain={f.small_grid()}", stop="40"),
         ("sounders: fmi2DoStep returned discard at t=21 s", "outside the grid 'small'", "partial results in"), 3),
    Case("seabed_contact", "cli", "a 40 m wall 21 m ahead: the hull touches the seabed (a contact ends the run)",
         _cli("--set", lambda f: f"sounders.terrain={f.wall_grid()}", stop="30"),
         ("seabed contact at t=", " s (altitude 0.", "partial results in"), 3),
    Case("seabed_contact_keep_flying", "cli", "the same with `--keep-flying`: flies on, still a failure",
         _cli("--keep-flying", "--set", lambda f: f"sounders.terrain={f.wall_grid()}", stop="30"),
         ("seabed contact at t=", "kept flying:", "contact(s)", "partial results in"), 3),
    Case("beam_reaches_nodata", "cli", "the forward beam reaches a survey's NODATA (the track itself has data)",
         _cli("--terrain", lambda f: f"{f.hole_grid()}#depth", "--start", "-440,-350", "--goal", "-338,-350",
              stop="70"),
         ("sounders: fmi2DoStep returned discard at t=", "beam 1 (30°) from the vehicle at (x=",
          "reaches NODATA (no survey data) at (x=-335.00, y=-350.00) m in the grid 'holes'", "partial results in"), 3),
    Case("clearance_below_floor", "cli", "a start 3.9 m above the seabed, below the 5 m floor: unsafe",
         _cli("--set", "vehicle.z0=96", stop="20"),
         ("unsafe: true clearance below the 5.00 m floor (--min-clearance) from t=0.0 s", "results in"), 4),
    # ---- output folder (checked before anything is simulated)
    Case("out_not_empty", "cli", "`--out` names a folder holding an earlier run",
         _cli("--out", lambda f: f.earlier_run()), ("earlier_run", "folder exists and is not empty", "--overwrite"), 2),
    Case("out_is_a_file", "cli", "`--overwrite --out FILE`", _cli("--overwrite", "--out", lambda f: f.write("afile", "x")),
         ("afile", "is a file, not a folder"), 2),
    Case("out_cannot_be_created", "cli", "`--out /proc/...` (cannot be created)",
         _cli("--out", "/proc/tfcosim-no/run"), ("--out /proc/tfcosim-no/run", "cannot create the folder"), 2),
    Case("keep_flying_and_stop_on_contact", "cli", "`--keep-flying --stop-on-contact`",
         _cli("--keep-flying", "--stop-on-contact"), ("--keep-flying and --stop-on-contact",), 2),
    Case("stop_time_below_base_step", "cli", "`--stop-time 0.001`", _cli(stop="0.001"),
         ("--stop-time 0.001", "shorter than one base step (0.02 s)"), 2),
    # ---- --terrain, --start, --goal
    Case("terrain_option_missing_file", "cli", "`--terrain` names a missing .nc file",
         _cli("--terrain", lambda f: str(f.path("nosuch.nc"))), ("nosuch.nc", "file not found"), 2),
    Case("terrain_option_unreadable", "cli", "`--terrain` names a .nc file that is not NetCDF",
         _cli("--terrain", lambda f: str(f.write("junk.nc", "plain text"))), ("junk.nc", "cannot read NetCDF file"), 2),
    Case("terrain_no_elevation_variable", "cli", "geographic NetCDF without an elevation variable",
         _cli("--terrain", lambda f: str(f.geo_nc("sst.nc", name="sst"))),
         ("sst.nc", "no elevation variable", "sst"), 2),
    Case("terrain_latitude_out_of_range", "cli", "geographic NetCDF with latitudes up to 95 deg",
         _cli("--terrain", lambda f: str(f.geo_nc("lat95.nc", lat=(89.0, 95.0)))),
         ("lat95.nc", "latitude values 89 .. 95 lie outside [-90, 90] degrees"), 2),
    Case("terrain_depths_as_elevations", "cli", "ESRI grid of positive depths read as elevations",
         _cli("--terrain", lambda f: str(f.asc("depths.asc", GRID_HEADER, [[80] * 4] * 4))),
         ("depths.asc", "above the sea surface", "look like depths", "depths.asc#depth"), 2),
    Case("terrain_bag_not_hdf5", "cli", "`--terrain` names a .bag file that is not HDF5",
         _cli("--terrain", lambda f: str(f.write("junk.bag", b"not hdf5"))), ("junk.bag", "cannot read BAG file"), 2),
    Case("start_outside_grid", "cli", "`--start 0,0` outside a 50 m grid",
         _cli("--terrain", lambda f: str(f.small_grid()), "--start", "0,0"),
         ("--start 0,0", "outside the terrain grid", "x north -420 .. -370 m"), 2),
    Case("goal_outside_grid", "cli", "`--goal 1000,1000` outside a 50 m grid",
         _cli("--terrain", lambda f: str(f.small_grid()), "--goal", "1000,1000"),
         ("--goal 1000,1000", "outside the terrain grid"), 2),
    Case("start_equals_goal", "cli", "`--start -400,-400 --goal -400,-400`",
         _cli("--start", "-400,-400", "--goal", "-400,-400"),
         ("--goal -400,-400", "less than 20 m from the start -400,-400"), 2),
    Case("start_malformed", "cli", "`--start abc`", _cli("--start", "abc"),
         ("--start 'abc'", "expected X,Y in metres (x north, y east)"), 2),
    Case("goal_three_numbers", "cli", "`--goal 1,2,3`", _cli("--goal", "1,2,3"),
         ("--goal '1,2,3'", "expected X,Y"), 2),
    Case("heading_nan", "cli", "`--heading nan`", _cli("--heading", "nan"),
         ("--heading nan", "must be a finite angle in degrees (0 north, 90 east)"), 2),
    Case("ssp_not_a_mission", "cli", "`--ssp` names a valid SSP that is not the mission (no `vehicle`)",
         _cli(ssp=lambda f: f.not_a_mission_ssp()),
         ("not_a_mission.ssp: not a terrain-following mission (no component 'vehicle')", "tfcosim simulate"), 2),
    # ---- the other subcommands
    Case("simulate_too_many_steps", "cli", "`tfcosim simulate SSP --step 1e-12 --stop-time 1e9` (1e21 steps)",
         _cmd("simulate", lambda f: str(f.ssp), "--step", "1e-12", "--stop-time", "1e9", "--out", "{out}"),
         ("--stop-time 1e+09", "1e+21 steps, more than 1e+09", "give a larger --step or a shorter --stop-time"), 2),
    Case("report_no_run_folder", "cli", "`tfcosim report` of a folder that does not exist",
         _cmd("report", lambda f: str(f.path("no_such_run")), "--out", "{out}"), ("no_such_run: no such run folder",), 2),
    Case("report_not_a_run_folder", "cli", "`tfcosim report` of a folder without results.csv",
         _cmd("report", lambda f: str(f.earlier_run()), "--out", "{out}"),
         ("earlier_run: no results.csv (not a tfcosim run folder)",), 2),
    Case("report_out_is_a_folder", "cli", "`tfcosim report RUN --out FOLDER`",
         _cmd("report", lambda f: str(f.earlier_run()), "--out", lambda f: str(f.root)),
         ("is a folder; give a file name",), 2),
    Case("cache_max_size_malformed", "cli", "`tfcosim cache prune --max-size lots`",
         _cmd("cache", "prune", "--max-size", "lots"),
         ("--max-size 'lots': expected a size such as 2G, 500M or 800000 (bytes)",), 2),
    # ---- Python API
    Case("api_step_size_zero", "api", "`Master(desc, step_sizes={'sounders': 0.0})`",
         lambda c: c.master(step_sizes={"sounders": 0.0}),
         ("sounders: step size 0.0 must be a positive finite number",), "MasterError"),
    Case("api_step_size_nan", "api", "`Master(desc, step_sizes={'controller': nan})`",
         lambda c: c.master(step_sizes={"controller": math.nan}),
         ("controller: step size nan must be a positive finite number",), "MasterError"),
    Case("api_step_size_not_a_multiple", "api", "`Master(desc, step_sizes={'sounders': 0.03})`",
         lambda c: c.master(step_sizes={"sounders": 0.03}),
         ("sounders: step size 0.03 s is not an integer multiple of the base step 0.02 s",), "MasterError"),
    Case("api_stop_time_nan", "api", "`Master(desc).run(nan)`", lambda c: c.master().run(math.nan),
         ("stop time nan must be a finite number",), "MasterError"),
    Case("api_stop_time_negative", "api", "`Master(desc).run(-1.0)`", lambda c: c.master().run(-1.0),
         ("stop time -1.0 must be greater than the start time 0.0",), "MasterError"),
    Case("api_unknown_parameter", "api", "`Master(desc, parameters={('vehicle', 'nope'): 1})`",
         lambda c: c.master(parameters={("vehicle", "nope"): 1.0}),
         ("component 'vehicle' has no variable 'nope'",), "MasterError"),
    Case("api_mass_zero", "api", "`run_mission(RunConfig(sets={('vehicle', 'm'): 0.0}))`",
         lambda c: c.mission(sets={("vehicle", "m"): 0.0}),
         ("vehicle: fmi2ExitInitializationMode returned fatal at t=0 s: parameter m=0.0 is invalid: must be > 0",),
         "SetupError"),
    Case("api_fmu_discard_mid_run", "api", "an FMU's doStep returns fmi2Discard at t = 1 s",
         lambda c: c.mocks(faulty={"fail_at": 1.0}),
         ("faulty: fmi2DoStep returned discard at t=1 s: MockFaulty: deliberate failure",), "failed"),
    Case("api_fmu_fatal_mid_run", "api", "an FMU's doStep raises (fmi2Fatal) at t = 1 s",
         lambda c: c.mocks(raiser={"fail_at": 1.0}),
         ("raiser: fmi2DoStep returned fatal at t=1 s: deliberate exception in do_step",), "failed"),
    Case("api_nan_output", "api", "an FMU output becomes NaN at t = 2.02 s",
         lambda c: c.mocks(faulty={"nan_at": 2.0}), ("non-finite value in faulty.y at t=2.02 s",), "failed"),
    Case("api_nan_input_reaches_fmu", "api", "that NaN is connected to AuvDynamics.delta_s",
         lambda c: c.mocks(faulty={"nan_at": 2.0}, feed_vehicle=True),
         ("vehicle: fmi2DoStep returned discard at t=2 s: input delta_s=nan is not finite",), "failed"),
    # ---- FMUs through fmpy
    Case("fmu_mass_zero", "fmu", "AuvDynamics `m = 0`", lambda c: c.fmu("AuvDynamics", {"m": 0.0}),
         ("parameter m=0.0 is invalid: must be > 0",), "fatal"),
    Case("fmu_alpha1_180", "fmu", "SounderArray `alpha1_deg = 180`",
         lambda c: c.fmu("SounderArray", {"alpha1_deg": 180.0}),
         ("parameter alpha1_deg=180.0 is invalid: must lie in (0.0, 180.0)",), "fatal"),
    Case("fmu_range_min_above_max", "fmu", "SounderArray `range_min = 150 > range_max`",
         lambda c: c.fmu("SounderArray", {"range_min": 150.0}),
         ("parameter range_max=100.0 is invalid: must be > range_min = 150.0",), "fatal"),
    Case("fmu_desired_altitude_negative", "fmu", "TerrainExtractor `h_d = -1`",
         lambda c: c.fmu("TerrainExtractor", {"h_d": -1.0}), ("parameter h_d=-1.0 is invalid: must be > 0",),
         "fatal"),
    Case("fmu_pitch_limit_zero", "fmu", "BacksteppingController `theta_max = 0`",
         lambda c: c.fmu("BacksteppingController", {"theta_max": 0.0}),
         ("parameter theta_max=0.0 is invalid: must be > 0",), "fatal"),
    Case("fmu_terrain_missing", "fmu", "SounderArray `terrain` names a missing file",
         lambda c: c.fmu("SounderArray", {"terrain": "/no/such/grid.asc"}),
         ("parameter terrain='/no/such/grid.asc' is invalid", "file not found"), "fatal"),
    Case("fmu_nan_input_at_init", "fmu", "BacksteppingController input `z_d = NaN` at initialisation",
         lambda c: c.fmu("BacksteppingController", {"z_d": math.nan}), ("input z_d=nan is not finite",), "fatal"),
    Case("fmu_nan_input_vehicle", "fmu", "AuvDynamics input `tau_u = NaN` at a step",
         lambda c: c.fmu("AuvDynamics", step_inputs={"tau_u": math.nan}), ("input tau_u=nan is not finite",),
         "discard"),
    Case("fmu_inf_input_sounders", "fmu", "SounderArray input `x = inf` at a step",
         lambda c: c.fmu("SounderArray", step_inputs={"x": math.inf}), ("input x=inf is not finite",), "discard"),
    Case("fmu_nan_input_extractor", "fmu", "TerrainExtractor input `d2 = NaN` at a step",
         lambda c: c.fmu("TerrainExtractor", step_inputs={"d2": math.nan}), ("input d2=nan is not finite",),
         "discard"),
    Case("fmu_nan_input_controller", "fmu", "BacksteppingController input `theta = -inf` at a step",
         lambda c: c.fmu("BacksteppingController", step_inputs={"theta": -math.inf}),
         ("input theta=-inf is not finite",), "discard"),
    Case("fmu_step_size_zero", "fmu", "AuvDynamics `fmi2DoStep(0, 0)`",
         lambda c: c.fmu("AuvDynamics", step=0.0), ("communication step size 0.0 must be finite and > 0",),
         "discard"),
    Case("fmu_step_size_nan", "fmu", "TerrainExtractor `fmi2DoStep(0, NaN)`",
         lambda c: c.fmu("TerrainExtractor", step=math.nan), ("communication step size nan must be finite and > 0",),
         "discard"),
    Case("fmu_leaves_grid_at_step", "fmu", "SounderArray over the small grid, `x = -300` at a step",
         lambda c: c.fmu("SounderArray", {"terrain": str(c.files.small_grid())},
                         inputs={"x": -400.0, "y": -400.0, "z": 60.0}, step_inputs={"x": -300.0}),
         ("failed: point (x=-300.0, y=-400.0) m is outside the grid 'small'",), "discard"),
    Case("fmu_outside_grid_at_init", "fmu", "SounderArray over the small grid, `x = 0` at initialisation",
         lambda c: c.fmu("SounderArray", {"terrain": str(c.files.small_grid())},
                         inputs={"x": 0.0, "y": -400.0, "z": 60.0}),
         ("point (x=0.0, y=-400.0) m is outside the grid 'small'",), "fatal"),
    Case("fmu_set_fixed_after_init", "fmu", "TerrainExtractor `h_d` set after initialisation",
         lambda c: c.fmu("TerrainExtractor", after_init={"h_d": 5.0}),
         ("parameter h_d has variability fixed and cannot be set after fmi2ExitInitializationMode",), "fatal"),
    Case("fmu_unknown_value_reference", "fmu", "`fmi2GetReal` of value reference 9999",
         lambda c: c.fmu("AuvDynamics", get_vr=9999), ("value reference(s) [9999] are not Real variables",),
         "fatal"),
]

CLI_CASES = [c for c in CASES if c.surface == "cli"]


# --------------------------------------------------------------------------- runners
def _leftovers(tmpdir: Path):
    return sorted(p.name for p in tmpdir.iterdir())


def _run_cli(case: Case, files: Files, work: Path, ssp: Path):
    d = work / case.id
    tmpdir, out = d / "tmp", d / "out"
    tmpdir.mkdir(parents=True)
    setup = case.setup(files)
    if len(setup) == 2:                    # another subcommand (_cmd)
        command, extra = setup
        argv = [sys.executable, "-m", "tfcosim", command, *(a.replace("{out}", str(out)) for a in extra)]
    else:
        ssp_arg, extra, stop = setup
        argv = [sys.executable, "-m", "tfcosim", "run", "--ssp", str(ssp_arg or ssp), "--out", str(out),
                "--stop-time", stop, "--quiet", "--no-plots", *extra]
    env = dict(os.environ, TMPDIR=str(tmpdir), PYTHONDONTWRITEBYTECODE="1")
    r = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=d, timeout=300)
    return r, out, tmpdir


@pytest.fixture(scope="module")
def files(built, tmp_path_factory):
    return Files(tmp_path_factory.mktemp("bad_inputs"), built / "terrain_following.ssp", built / "fmus")


@pytest.fixture(scope="module")
def cli_results(files, ssp_path, tmp_path_factory):
    """All CLI cases, run up front four at a time (each is a subprocess)."""
    work = tmp_path_factory.mktemp("cli_cases")
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {c.id: pool.submit(_run_cli, c, files, work, ssp_path) for c in CLI_CASES}
        return {k: f.result() for k, f in futures.items()}


MOCK_RAISER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

_KEEP = []   # references parked before raising: see fmus/_base.py (pythonfmu 0.7 drops them)


class MockRaiser(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_at = 1e9
        self.y = 0.0
        self.register_variable(Real("fail_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.fail_at + 1e-12:
            self.log("deliberate exception in do_step", Fmi2Status.error)
            _KEEP.append((self, self.log_queue, type(self)))
            raise RuntimeError("deliberate exception in do_step")
        self.y = current_time
        return True
'''


class ApiContext:
    def __init__(self, built: Path, tmp: Path, files: Files):
        self.built, self.tmp, self.files = built, tmp, files
        self._mock_dir = None

    def desc(self):
        from tfcosim import ssp
        d = self.tmp / f"ssp{len(list(self.tmp.glob('ssp*')))}"
        return ssp.read_ssp(self.built / "terrain_following.ssp", extract_dir=d)

    def master(self, **kw):
        from tfcosim.cosim.master import Master
        return Master(self.desc(), **kw)

    def mission(self, **kw):
        from tfcosim.mission.run import RunConfig, run_mission
        cfg = RunConfig(ssp=self.built / "terrain_following.ssp", stop_time=1.0, progress=False, plots=False, **kw)
        return run_mission(cfg, self.tmp / "mission")

    def _mock_fmus(self):
        if self._mock_dir is None:
            from pythonfmu import FmuBuilder
            d = self.tmp / "mocks"
            d.mkdir()
            src = self.tmp / "mock_src"
            src.mkdir()
            (src / "mock_raiser.py").write_text(MOCK_RAISER)
            FmuBuilder.build_FMU(ROOT / "tests" / "tfcosim" / "mocks" / "mock_faulty.py", dest=d)
            FmuBuilder.build_FMU(src / "mock_raiser.py", dest=d)
            shutil.copy(self.built / "fmus" / "AuvDynamics.fmu", d)
            self._mock_dir = d
        return self._mock_dir

    def mocks(self, feed_vehicle=False, **params):
        """A system of mock FMUs (and the vehicle), run for 3 s; returns the outcome."""
        from tfcosim.cosim.master import Master
        from tfcosim.ssp import ComponentDesc, ConnectionDesc, SystemDescription
        d = self._mock_fmus()
        mime = "application/x-fmu-sharedlibrary"
        comps = [ComponentDesc(name, f"{'MockFaulty' if name == 'faulty' else 'MockRaiser'}.fmu", mime, 0.02, [])
                 for name in params]
        conns = []
        if feed_vehicle:
            comps.append(ComponentDesc("vehicle", "AuvDynamics.fmu", mime, 0.02, []))
            conns.append(ConnectionDesc("faulty", "y", "vehicle", "delta_s"))
        desc = SystemDescription(name="mocks", components=comps, connections=conns, parameters={},
                                 base_step=0.02, start_time=0.0, stop_time=None, extract_dir=d)
        pars = {(name, k): v for name, kv in params.items() for k, v in kv.items()}
        return Master(desc, parameters=pars).run(3.0)

    def fmu(self, model, params=None, inputs=None, step_inputs=None, step=0.5, after_init=None, get_vr=None):
        return _drive_fmu(self.built / "fmus" / f"{model}.fmu", self.tmp, params or {}, inputs or {},
                          step_inputs, step, after_init, get_vr)


def _drive_fmu(path, tmp, params, inputs, step_inputs, step, after_init, get_vr):
    """Drive one FMU through fmpy until a call fails; returns (status, log text).
    The instance is terminated and freed in any case."""
    from fmpy import calloc, extract, free, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    unzip = extract(str(path), unzipdir=str(tmp / f"unzip_{path.stem}_{len(list(tmp.glob('unzip_*')))}"))
    md = read_model_description(unzip)
    vars_ = {v.name: v for v in md.modelVariables}
    log = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: log.append((st, msg.decode())))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="case")
    fmu.instantiate(callbacks=cb, loggingOn=True)

    def put(values):
        for name, value in values.items():
            v = vars_[name]
            {"Real": lambda: fmu.setReal([v.valueReference], [float(value)]),
             "String": lambda: fmu.setString([v.valueReference], [str(value)])}[v.type]()

    status = None
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        put(params)
        put(inputs)
        fmu.exitInitializationMode()
        if after_init:
            put(after_init)
        if get_vr is not None:
            fmu.getReal([get_vr])
        if step_inputs:
            put(step_inputs)
        fmu.doStep(0.0, step)
    except FMICallException as e:
        status = {2: "discard", 3: "error", 4: "fatal"}.get(e.status, str(e.status))
    finally:
        try:
            fmu.terminate()
        except FMICallException:
            pass
        fmu.freeInstance()                        # must not crash after any of the failures
    errors = [m for st, m in log if st >= 3]
    return status, errors[0] if errors else ""


@pytest.fixture(scope="module")
def api(built, tmp_path_factory, files):
    return ApiContext(built, tmp_path_factory.mktemp("api_cases"), files)


# --------------------------------------------------------------------------- the test
def _one_line(msg: str) -> str:
    msg = msg.strip()
    assert msg, "no message"
    assert "\n" not in msg, f"more than one line:\n{msg}"
    assert "Traceback" not in msg
    return msg


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case, request):
    if case.surface == "cli":
        r, out, tmpdir = request.getfixturevalue("cli_results")[case.id]
        # the warnings found before the flight come first, one line each; then the one error line
        warnings = [line for line in r.stderr.splitlines() if line.startswith("tfcosim run: warning: ")]
        msg = _one_line("\n".join(line for line in r.stderr.splitlines() if line not in warnings))
        assert msg.startswith(f"tfcosim {_command(case)}: "), msg
        assert r.returncode == case.code, (r.returncode, msg)
        assert _leftovers(tmpdir) == [], "temporary files left behind"
        if case.code == 2:
            assert not out.exists(), "bad input must not leave an output folder"
        else:                                      # partial results, complete files
            text = (out / "results.csv").read_text()
            lines = text.splitlines()
            assert text.endswith("\n") and lines[0].startswith("time,")
            assert len({len(line.split(",")) for line in lines}) == 1
            summary = json.loads((out / "summary.json").read_text())
            assert summary["status"] in {3: ("failed", "collided"), 4: ("unsafe",)}[case.code]
            assert summary["reason"] in msg
            assert all(w[len("tfcosim run: warning: "):] in summary["warnings"] for w in warnings)
            assert summary["collided"] == (summary["status"] == "collided")    # never ok with a contact
            assert summary["t_end_s"] == pytest.approx(float(lines[-1].split(",")[0]))
            assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
    elif case.surface == "api":
        from tfcosim.cosim.master import live_instances
        ctx = request.getfixturevalue("api")
        before = live_instances()
        try:
            result = case.setup(ctx)
        except Exception as e:  # noqa: BLE001 - the documented exception is checked below
            # the documented type or a subclass of it (ScheduleError is a MasterError)
            assert case.code in [c.__name__ for c in type(e).__mro__], repr(e)
            msg = _one_line(str(e))
        else:
            assert result.status == case.code, result.reason
            msg = _one_line(result.reason)
            assert all(v.size == len(result.time) for v in result.data.values())
        assert live_instances() == before, "FMU instances leaked"
    else:
        status, msg = case.setup(request.getfixturevalue("api"))
        assert status == case.code, (status, msg)
        msg = _one_line(msg)
    for fragment in case.expect:
        assert fragment in msg, f"{fragment!r} not in {msg!r}"


def _command(case: Case) -> str:
    """The subcommand of a CLI case (``run`` unless it is a :func:`_cmd` case)."""
    return getattr(case.setup, "command", "run")


# --------------------------------------------------------------------------- the table in the docs
def catalogue_markdown() -> str:
    """The table of docs/reliability.md, from :data:`CASES`."""
    surface = {"cli": "CLI", "api": "Python API", "fmu": "FMU (fmpy)"}
    surface = dict(surface, **{f"cli {c}": f"CLI `{c}`" for c in ("simulate", "report", "cache")})
    rows = ["| # | case | surface | bad input | result | message contains |", "|---:|---|---|---|---|---|"]
    for i, c in enumerate(CASES, 1):
        result = {"cli": lambda: f"exit {c.code}", "api": lambda: f"`{c.code}`",
                  "fmu": lambda: f"fmi2{c.code.capitalize()}"}[c.surface]()
        msg = " … ".join(f"`{e}`" for e in c.expect).replace("|", "\\|")
        kind = c.surface if _command(c) == "run" else f"cli {_command(c)}"
        rows.append(f"| {i} | `{c.id}` | {surface[kind]} | {c.what.replace('|', chr(92) + '|')} | "
                    f"{result} | {msg} |")
    return "\n".join(rows) + "\n"


BEGIN, END = "<!-- BEGIN CATALOGUE (python tests/test_reliability.py) -->", "<!-- END CATALOGUE -->"


def test_catalogue_table_is_in_the_docs():
    doc = (ROOT / "docs" / "reliability.md").read_text()
    i, j = doc.index(BEGIN) + len(BEGIN), doc.index(END)
    assert doc[i:j].strip() == catalogue_markdown().strip(), "run `python tests/test_reliability.py`"
    assert len(CASES) >= 30


if __name__ == "__main__":          # rewrite the table in docs/reliability.md
    sys.path[0] = str(ROOT)         # not tests/ (tests/components would shadow the package)
    doc_path = ROOT / "docs" / "reliability.md"
    doc = doc_path.read_text()
    i, j = doc.index(BEGIN) + len(BEGIN), doc.index(END)
    doc_path.write_text(doc[:i] + "\n" + catalogue_markdown() + doc[j:])
    print(f"{doc_path}: {len(CASES)} cases")
