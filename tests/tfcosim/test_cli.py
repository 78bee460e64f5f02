"""`tfcosim run` end to end through the CLI: output layout, summary
keys, and one-line errors with non-zero exit status for bad input."""
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tfcosim.util.csvfile import read_csv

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
    # every key is documented in the README's summary.json table
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    table = readme[readme.index("`summary.json` keys"):readme.index("## Fly your own bathymetry")]
    missing = [k for k in summary if f"`{k}`" not in table]
    assert not missing, f"summary.json keys not documented in README.md: {missing}"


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


# ---------------------------------------------------------------------------
def test_overwrite_replaces_an_earlier_run_and_leaves_no_old_plots(ssp_path, tmp_path):
    out = tmp_path / "run"
    r = tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "10", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(out)                  # --quiet still says where the results went
    assert (out / "track.png").exists()
    (out / "notes.txt").write_text("mine")
    r = tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "4", "--out", str(out), "--quiet", "--no-plots")
    assert r.returncode == 2 and "folder exists and is not empty" in _err(r)
    assert json.loads((out / "summary.json").read_text())["t_end_s"] == pytest.approx(10.0)   # untouched
    r = tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "4", "--out", str(out), "--quiet", "--no-plots",
                "--overwrite")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "results.csv", "summary.json"]
    assert json.loads((out / "summary.json").read_text())["t_end_s"] == pytest.approx(4.0)
    for name in ("results.csv", "summary.json"):
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~_umask()


def _umask():
    import os
    m = os.umask(0)
    os.umask(m)
    return m


def test_unwritable_out_is_found_before_any_fmu_is_loaded(ssp_path, tmp_path, monkeypatch):
    """The results file is opened before the FMUs are instantiated: a folder that refuses
    it (read-only file system, no permission) is bad input, not a lost run."""
    import tempfile as tf
    from tfcosim.cosim import master
    from tfcosim.util import csvfile as results
    from tfcosim.mission.run import RunConfig, RunError, run_mission
    real = tf.mkstemp

    def refuse(*a, dir=None, **k):
        if dir is not None and Path(dir) == tmp_path / "ro":
            raise OSError(30, "Read-only file system")
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(results.tempfile, "mkstemp", refuse)
    monkeypatch.setattr(master.Master, "_instantiate", lambda self: pytest.fail("FMUs instantiated"))
    with pytest.raises(RunError, match=r"--out .*ro: cannot write there \(Read-only file system\)"):
        run_mission(RunConfig(ssp=ssp_path, stop_time=600, progress=False, plots=False), tmp_path / "ro")
    assert not (tmp_path / "ro").exists()                 # the folder it created is removed again


@pytest.mark.skipif(not hasattr(__import__("os"), "geteuid") or __import__("os").geteuid() == 0,
                    reason="root writes into read-only folders")
def test_read_only_out_folder_is_refused(ssp_path, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    r = tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "4", "--out", str(ro), "--quiet")
    assert r.returncode == 2 and "not writable" in _err(r)


def test_long_stop_time_ends_at_the_goal(ssp_path, tmp_path):
    """--stop-time 1e9 does not allocate anything for 1e9 s: the mission ends at the goal."""
    out = tmp_path / "run"
    r = tfcosim("run", "--ssp", str(ssp_path), "--stop-time", "1e9", "--start", "-400,-400",
                "--goal", "-300,-300", "--out", str(out), "--quiet", "--no-plots")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["reached_goal"] and s["reason"].startswith("goal reached at t=")
    assert s["start_xy_m"] == [-400.0, -400.0] and s["goal_xy_m"] == [-300.0, -300.0]
    # 141 m at 2 m/s: the goal tolerance (10 m) is reached after roughly 65 s of flight
    assert 55.0 < s["t_end_s"] < 90.0
    data = read_csv(out / "results.csv")
    assert np.hypot(data["vehicle.x"][-1] + 300.0, data["vehicle.y"][-1] + 300.0) < 10.0


def test_streamed_results_equal_the_in_memory_rows(ssp_path, tmp_path):
    """Master.run with a sink hands over every row once, in order, identical to the
    rows it returns without one; a monitor stop inside the third chunk cuts both alike."""
    from tfcosim import ssp as sspmod
    from tfcosim.cosim.master import CHUNK, Master
    desc = sspmod.read_ssp(ssp_path, extract_dir=tmp_path / "x")

    def stop_at(row_abs):
        def monitor(time, data, k0, k1):
            hits = np.flatnonzero(np.isclose(time[k0:k1 + 1], row_abs * 0.02))
            return (k0 + int(hits[0]), "stop", "stopped") if hits.size else None
        return monitor

    full = Master(desc).run(20.0, monitor=stop_at(2 * CHUNK + 17))
    got_t, got = [], []

    def sink(t, block, cols):
        got_t.append(t.copy())
        got.append(block.copy())
        sink.cols = cols

    part = Master(desc).run(20.0, monitor=stop_at(2 * CHUNK + 17), sink=sink)
    t = np.concatenate(got_t)
    rows = np.concatenate(got)
    assert full.status == part.status == "stopped" and full.t_end == part.t_end
    np.testing.assert_array_equal(t, full.time)
    assert len(t) == 2 * CHUNK + 18 and len(part.time) <= CHUNK + 1
    for j, c in enumerate(sink.cols):
        np.testing.assert_array_equal(rows[:, j], full.data[c], err_msg=c)


def test_cli_polish(ssp_path, tmp_path):
    r = tfcosim("--version")
    assert r.returncode == 0 and r.stdout.startswith("tfcosim ")
    import tfcosim as package
    assert r.stdout.split() == ["tfcosim", package.__version__]
    r = tfcosim("run", "--engin", "libcosim", "--ssp", str(ssp_path))   # no silent abbreviation
    assert r.returncode == 2 and "usage: tfcosim run" in r.stderr and "unrecognized arguments: --engin" in r.stderr
    r = tfcosim("run", "--help")
    assert "(default: gauss-seidel)" in r.stdout and "(m/s" in r.stdout and "--keep-flying" in r.stdout


def test_geographic_netcdf_flown_in_metres(ssp_path, tmp_path):
    """A GEBCO-like grid in degrees (written here), flown with `--terrain FILE` along its
    diagonal from 10 % to 90 %, in the local metric frame about the grid centre."""
    import h5netcdf
    lat = np.linspace(59.997, 60.003, 13)           # 0.006 deg = 668 m
    lon = np.linspace(9.994, 10.006, 13)            # 0.012 deg at 60 deg N = 670 m
    LA, LO = np.meshgrid(lat, lon, indexing="ij")
    depth = 150.0 + 6.0 * np.sin((LA - 60.0) * 900.0) + 4.0 * np.cos((LO - 10.0) * 500.0)
    p = tmp_path / "gebco_tile.nc"
    with h5netcdf.File(p, "w") as f:
        f.dimensions = {"lat": 13, "lon": 13}
        for name, vals, std in (("lat", lat, "latitude"), ("lon", lon, "longitude")):
            v = f.create_variable(name, (name,), float)
            v[:] = vals
            v.attrs["standard_name"] = std
        f.create_variable("elevation", ("lat", "lon"), float)[...] = -depth
    out = tmp_path / "run"
    r = tfcosim("run", "--ssp", str(ssp_path), "--terrain", str(p), "--out", str(out), "--quiet", "--no-plots")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["reached_goal"] and not s["collided"]
    half_n, half_e = 0.003 * 111_412.24, 0.006 * 55_800.97   # WGS 84 degree lengths at 60 deg N
    assert s["start_xy_m"] == pytest.approx([-0.8 * half_n, -0.8 * half_e], rel=1e-3)
    assert s["goal_xy_m"] == pytest.approx([0.8 * half_n, 0.8 * half_e], rel=1e-3)
    assert s["terrain_frame"]["origin_lat_lon_deg"] == pytest.approx([60.0, 10.0])
    assert s["max_abs_altitude_error_m"] < 3.0


def test_default_build_lives_in_the_cache_keyed_by_the_sources(tmp_path, monkeypatch):
    """`tfcosim run` without --ssp builds once into the per-user cache, whatever the
    working directory, and a changed source gives a new key (a fresh build)."""
    import os
    from tfcosim.build import cache as runmod
    cache, cwd = tmp_path / "cache", tmp_path / "elsewhere"
    cwd.mkdir()
    env = dict(os.environ, TFCOSIM_CACHE=str(cache))
    r = subprocess.run([sys.executable, "-m", "tfcosim", "run", "--stop-time", "1", "--no-plots", "--quiet",
                        "--out", str(tmp_path / "r")], capture_output=True, text=True, cwd=cwd, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert list(cwd.iterdir()) == []                       # no ./build beside the user's files
    r = subprocess.run([sys.executable, "-m", "tfcosim", "validate"], capture_output=True, text=True, cwd=cwd,
                       env=env, timeout=300)               # validates the FMUs that run used
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["AuvDynamics:", "OK", "BacksteppingController:", "OK", "SounderArray:", "OK",
                                "TerrainExtractor:", "OK"]
    assert "building" not in r.stderr                      # same key: no rebuild
    monkeypatch.setenv("TFCOSIM_CACHE", str(cache))
    ssp = runmod.default_ssp_path()
    assert ssp.parent.name == f"build-{runmod.build_key()}" and ssp.is_file()
    assert ssp.stat().st_mode & 0o777 == 0o666 & ~_umask()
    # the key follows the sources
    src = tmp_path / "seabed.py"
    src.write_text("A = 1\n")
    monkeypatch.setattr(runmod, "build_sources", lambda: [src])
    k1 = runmod.build_key()
    src.write_text("A = 2\n")
    assert runmod.build_key() != k1
    monkeypatch.undo()
    names = {p.name for p in runmod.build_sources()}
    assert {"registry.py", "terrain_following.ssd", "builder.py", "tfcosim_sounder_array.py"} <= names


def test_the_version_constant_is_the_distributions():
    """tfcosim.__version__ (what `tfcosim --version` prints without reading package
    metadata) is the version pyproject.toml declares, and the installed one."""
    import re
    from importlib.metadata import version
    import tfcosim as package
    text = (Path(__file__).resolve().parents[2] / "pyproject.toml").read_text()
    project = text[text.index("[project]"):]
    declared = re.search(r'^version\s*=\s*"([^"]+)"', project, re.M).group(1)
    assert package.__version__ == declared
    assert version("tfcosim") == declared, "the installed metadata is stale: pip install -e ."


def test_default_output_folders_are_new_and_named_by_command(tmp_path, monkeypatch):
    # one rule for `tfcosim run`, `simulate` and `study`: runs/[<name>-]<stamp>[-i], never an existing folder
    from tfcosim.util.files import new_run_dir
    monkeypatch.chdir(tmp_path)
    a = new_run_dir("study-speeds")
    assert a.parent == tmp_path / "runs" and a.name.startswith("study-speeds-") and not a.exists()
    a.mkdir(parents=True)
    b = new_run_dir("study-speeds")
    assert b != a and b.name.startswith(a.name) and not b.exists()
    assert new_run_dir().name[:8].isdigit()


def test_the_cli_loads_only_the_subcommand_that_runs():
    """`tfcosim run` imports neither the other subcommands nor the plotting,
    schema, dask or scipy stacks nor the benchmark suite (a tool on top of
    tfcosim, registered as the `bench` subcommand through an entry point)."""
    code = ("import sys\nfrom tfcosim import cli\np = cli.build_parser('run')\n"
            "p.parse_args(['run', '--engine', 'reference'])\nimport tfcosim.mission.run\n"
            "print(' '.join(sorted(sys.modules)))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    loaded = set(r.stdout.split())
    for heavy in ("tfcosim_benchmarks", "matplotlib", "xmlschema", "lxml", "dask", "scipy", "tfcosim.studies",
                  "tfcosim.commands.simulate", "tfcosim.plots", "importlib.metadata"):
        assert heavy not in loaded, heavy
    from importlib.metadata import entry_points
    assert [ep.value for ep in entry_points(group="tfcosim.commands") if ep.name == "bench"] == \
        ["tfcosim_benchmarks.run"], "the bench entry point is not installed: pip install -e ."
    r = tfcosim("--help")
    assert r.returncode == 0 and "bench" in r.stdout and "benchmarks side by side" in r.stdout
    r = tfcosim("bench", "--skip", "nope")
    assert r.returncode == 2 and "tfcosim bench: --skip nope: choose from micro" in r.stderr


def test_a_bug_is_an_internal_error_not_bad_input(monkeypatch, capsys):
    """Bad input (the BadInput family, the physics' parameter and seabed
    errors, a missing file) is exit 2; any other exception -- a KeyError or
    an OSError from a bug -- is exit 70 with the traceback hint."""
    from tfcosim import cli
    from tfcosim.commands import build as build_cmd
    from tfcosim.mission.runconfig import RunError
    from tfcosim_physics._params import ParameterError

    for exc, code in ((RunError("--speed -1: must be > 0 m/s"), 2), (ParameterError("m", 0.0, "must be > 0"), 2),
                      (FileNotFoundError("no.asc"), 2), (KeyError("missing_key"), 70),
                      (OSError(28, "No space left on device"), 70), (ValueError("math domain error"), 70),
                      (ZeroDivisionError("division by zero"), 70)):
        def boom(args, exc=exc):
            raise exc
        monkeypatch.setattr(build_cmd, "main", boom)
        assert cli.main(["build"]) == code, exc
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        assert ("internal error" in err[0]) == (code == 70), err
        if code == 70:
            assert type(exc).__name__ in err[0] and "TFCOSIM_TRACEBACK=1" in err[0]


def test_a_builtin_command_that_cannot_import_is_an_internal_error(monkeypatch, capsys):
    """A broken built-in command never vanishes from the parser."""
    from tfcosim import cli
    monkeypatch.setitem(cli.COMMANDS, "validate", ("tfcosim.commands.no_such_module", "broken"))
    assert cli.main(["validate"]) == 70
    assert "internal error: ModuleNotFoundError" in capsys.readouterr().err
    with pytest.raises(ModuleNotFoundError):
        cli.build_parser(None)


def test_a_broken_plugin_is_listed_as_unavailable(monkeypatch, capsys):
    from tfcosim import cli
    monkeypatch.setattr(cli, "_plugins", lambda: {"brokenplug": "tfcosim_no_such_plugin.cmd"})
    p = cli.build_parser(None)
    sub = next(a for a in p._actions if a.dest == "command")
    assert "brokenplug" in sub.choices and "build" in sub.choices
    assert cli.main(["brokenplug"]) == 2
    assert "tfcosim brokenplug: unavailable: ModuleNotFoundError" in capsys.readouterr().err
