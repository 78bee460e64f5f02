"""Tests of the SSP layer (the tfcosim/ssp/ package, ssp/generate.py, the committed sources).

FMUs are built elsewhere; archives here carry small dummy files in their
place, which is all the SSP layer looks at.
"""
from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from tfcosim import ssp
from tfcosim.ssp import SspError

REPO = Path(__file__).resolve().parents[2]
SSP_DIR = REPO / "ssp"
SSD = SSP_DIR / "terrain_following.ssd"
SSV_FILES = sorted((SSP_DIR / "parameters").glob("*.ssv"))
MODELS = {"vehicle": "AuvDynamics", "sounders": "SounderArray",
          "extractor": "TerrainExtractor", "controller": "BacksteppingController"}
OSP_IS = "{http://opensimulationplatform.com/MSMI/OSPSystemStructure}"


def _links(src, dst, names):
    return {(src, n, dst, n) for n in names.split()}


#: Written from the brief, independently of the generator's table.
EXPECTED_CONNECTIONS = (
    _links("vehicle", "sounders", "x y z theta psi")
    | _links("sounders", "extractor", "d1 d2 d3 valid1 valid2 valid3 age")
    | _links("vehicle", "extractor", "z theta u")
    | {("vehicle", f"{n}_nav", dst, n) for dst in ("extractor", "controller") for n in ("x", "y", "psi")}
    | {("vehicle", "chi_nav", "controller", "chi")}
    | _links("extractor", "controller", "z_d z_d_rate")
    | _links("vehicle", "controller", "z theta q u w r")
    | _links("controller", "vehicle", "delta_s delta_r tau_u"))


def _table3_depth(north, east):
    """Independent evaluation of the Table 3 seabed (paper eq 23 and Table 3, docs/conventions.md frames)."""
    east_c = [-400, 0, 0, 0, 200, 200, 400]
    north_c = [0, -400, -300, 0, 0, 200, 200]
    height = [25, 18, 15, 26, 18, 23, 21]
    sigma = [120, 90, 60, 60, 35, 40, 50]
    return 100.0 - sum(h * math.exp(-((north - n) ** 2 + (east - e) ** 2) / (2 * s * s))
                       for e, n, h, s in zip(east_c, north_c, height, sigma))


def _load_generator():
    spec = importlib.util.spec_from_file_location("ssp_generate", SSP_DIR / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def fmus(tmp_path):
    """Dummy FMU files (any bytes) named like the real ones."""
    d = tmp_path / "fmus"
    d.mkdir()
    out = {}
    for comp, model in MODELS.items():
        p = d / f"{model}.fmu"
        p.write_bytes(b"dummy FMU " + model.encode())
        out[comp] = p
    return out


@pytest.fixture
def archive(tmp_path, fmus):
    return ssp.pack_ssp(SSD, fmus, SSV_FILES, tmp_path / "tf.ssp")


def _make_archive(tmp_path, ssd_text=None, *, drop=(), extra=None, name="bad.ssp"):
    """A zip like the real package, with the SSD replaced and entries dropped/added."""
    entries = {"SystemStructure.ssd": (ssd_text if ssd_text is not None
                                       else SSD.read_text()).encode()}
    for model in MODELS.values():
        entries[f"resources/{model}.fmu"] = b"dummy"
    for f in SSV_FILES:
        entries[f"resources/{f.name}"] = f.read_bytes()
    for d in drop:
        entries.pop(d)
    entries.update(extra or {})
    path = tmp_path / name
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in entries.items():
            zf.writestr(k, v)
    return path


def _edit(old, new, count=1):
    text = SSD.read_text()
    assert old in text, old
    return text.replace(old, new, count)


# --------------------------------------------------------------------------
# Committed sources
# --------------------------------------------------------------------------
def test_schema_dir_holds_ssp_1_0_schemas():
    xsd = (ssp.SCHEMA_DIR / "SystemStructureDescription.xsd").read_text()
    assert "SystemStructureDescription 1.0 format" in xsd
    assert "ssp2" not in str(ssp.SCHEMA_DIR)


def test_committed_ssd_validates():
    assert ssp.validate_ssd(SSD) == []
    assert ssp.validate_ssd(SSD.read_bytes()) == []


@pytest.mark.parametrize("path", SSV_FILES, ids=lambda p: p.name)
def test_committed_ssv_validates(path):
    assert ssp.validate_ssv(path) == []


def test_expected_parameter_files_exist():
    names = {p.name for p in SSV_FILES}
    expected = {f"default_{c}.ssv" for c in MODELS} | {
        "speed1.ssv", "speed2.ssv", "speed3.ssv", "angles_30_120.ssv", "angles_30_150.ssv",
        "angles_60_120.ssv", "angles_60_150.ssv", "profile2d.ssv", "baseline_altimeter.ssv",
        "paper.ssv", "slope_preview.ssv", "water10.ssv", "water20.ssv"}
    assert names == expected


def test_committed_ssd_has_engine_forms():
    assert ssp.engine_compatibility_issues(SSD) == []
    root = etree.parse(str(SSD)).getroot()
    ns = {"ssd": ssp.SSD_NS, "ssc": ssp.SSC_NS, "osp": ssp.OSP_NS}
    assert root.nsmap["osp"] == ssp.OSP_NS
    comps = root.findall("ssd:System/ssd:Elements/ssd:Component", ns)
    assert [c.get("type") for c in comps] == [ssp.FMU_MIME] * 4
    for c in comps:
        # libcosim's literal StepSizeHint form (docs/ssp.md), Annotations last (TComponent extends TElement)
        children = [etree.QName(ch).localname for ch in c]
        assert children == ["Connectors", "ParameterBindings", "Annotations"]
        ann = c.find("ssd:Annotations/ssc:Annotation", ns)
        assert ann.get("type") == "com.opensimulationplatform"
        assert ann.find("osp:StepSizeHint", ns) is not None
    alg = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                    "osp:FixedStepAlgorithm", ns)
    assert alg.get("baseStepSize") == "0.02"
    text = SSD.read_text()
    assert '<osp:StepSizeHint value="0.5"/>' in text
    assert '<ssd:DefaultExperiment startTime="0" stopTime="566">' in text


def test_units_defined():
    root = etree.parse(str(SSD)).getroot()
    ns = {"ssd": ssp.SSD_NS, "ssc": ssp.SSC_NS}
    units = {u.get("name"): dict(u.find("ssc:BaseUnit", ns).attrib)
             for u in root.findall("ssd:Units/ssc:Unit", ns)}
    assert {"m", "rad", "m/s", "rad/s", "N", "s", "deg"} <= set(units)
    assert units["m"] == {"m": "1"}
    assert units["N"] == {"kg": "1", "m": "1", "s": "-2"}
    assert float(units["deg"]["factor"]) == pytest.approx(math.pi / 180)


# --------------------------------------------------------------------------
# Generator
# --------------------------------------------------------------------------
def test_generator_matches_committed_files(tmp_path):
    out = tmp_path / "gen"
    subprocess.run([sys.executable, str(SSP_DIR / "generate.py"), "--out", str(out)],
                   check=True, capture_output=True)
    generated = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    committed = sorted([SSD.name] + [f"parameters/{p.name}" for p in SSV_FILES])
    assert generated == committed
    for rel in generated:
        assert (out / rel).read_bytes() == (SSP_DIR / rel).read_bytes(), rel


def _generate(out, hash_seed):
    env = dict(os.environ, PYTHONHASHSEED=hash_seed)
    subprocess.run([sys.executable, str(SSP_DIR / "generate.py"), "--out", str(out)],
                   check=True, capture_output=True, env=env)
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def test_generator_is_deterministic(tmp_path):
    """Two interpreters with different string hashing (set and dict orders of
    str keys differ) write the same bytes."""
    a, b = _generate(tmp_path / "a", "1"), _generate(tmp_path / "b", "4242")
    assert sorted(a) == sorted(b) and a
    for rel, data in a.items():
        assert data == b[rel], rel


def test_generator_mission_numbers():
    gen = _load_generator()
    mv = gen.mission_values()
    assert mv["z0"] == pytest.approx(_table3_depth(-400.0, -400.0) - 40.0, abs=5e-7)
    assert mv["psi0"] == pytest.approx(math.pi / 4, abs=1e-15)
    assert mv["stop_time"] == 566.0          # ceil(800*sqrt(2) / 2 m/s)


def test_generator_seabed_matches_component_model():
    seabed = pytest.importorskip("tfcosim_physics.seabed")
    gen = _load_generator()
    model = seabed.load_seabed("table3")
    for x, y in [(-400, -400), (0, 0), (200, 200), (-150, 320)]:
        assert gen.table3_seabed_depth(x, y) == pytest.approx(model.depth(x, y), abs=1e-9)
    # profile2d starts over flat seabed at its base depth: z0 is 40 m above it
    flat = seabed.load_seabed("profile2d")
    assert flat.depth(0.0, 0.0) - 40.0 == pytest.approx(gen.PROFILE2D_BASE_DEPTH - 40.0)


# --------------------------------------------------------------------------
# Packing
# --------------------------------------------------------------------------
def test_pack_is_deterministic_and_sorted(tmp_path, fmus):
    """The same bytes from another interpreter (other string hashing) given
    the parameter sets in the other order."""
    a = ssp.pack_ssp(SSD, fmus, SSV_FILES, tmp_path / "a.ssp")
    code = ("import json, sys; from pathlib import Path; from tfcosim import ssp\n"
            "fmus, ssv = json.loads(sys.argv[2]), json.loads(sys.argv[3])\n"
            "ssp.pack_ssp(Path(sys.argv[1]), {k: Path(v) for k, v in fmus.items()}, [Path(v) for v in ssv],"
            " Path(sys.argv[4]))\n")
    seed = "2" if os.environ.get("PYTHONHASHSEED") == "1" else "1"
    subprocess.run([sys.executable, "-c", code, str(SSD), json.dumps({k: str(v) for k, v in fmus.items()}),
                    json.dumps([str(v) for v in reversed(SSV_FILES)]), str(tmp_path / "b.ssp")],
                   check=True, capture_output=True, timeout=120, env=dict(os.environ, PYTHONHASHSEED=seed))
    assert a.read_bytes() == (tmp_path / "b.ssp").read_bytes()
    with zipfile.ZipFile(a) as zf:
        names = zf.namelist()
        assert names == sorted(names)
        assert names[0] == "SystemStructure.ssd"
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert zf.read("SystemStructure.ssd") == SSD.read_bytes()
        assert zf.read("resources/AuvDynamics.fmu") == fmus["vehicle"].read_bytes()
        assert {n for n in names if n.endswith(".ssv")} == \
            {f"resources/{p.name}" for p in SSV_FILES}


def test_pack_stores_the_fmus_and_deflates_the_rest(archive, fmus):
    """An FMU is a deflated zip already: stored as it is (unpacking does not
    inflate it a second time); the SSD and the parameter sets are deflated."""
    with zipfile.ZipFile(archive) as zf:
        kinds = {i.filename: i.compress_type for i in zf.infolist()}
        assert {n for n, k in kinds.items() if k == zipfile.ZIP_STORED} == \
            {f"resources/{p.name}" for p in fmus.values()}
        assert kinds["SystemStructure.ssd"] == zipfile.ZIP_DEFLATED
        assert all(kinds[n] == zipfile.ZIP_DEFLATED for n in kinds if n.endswith(".ssv"))
        assert zf.read("resources/AuvDynamics.fmu") == fmus["vehicle"].read_bytes()


def test_pack_replaces_atomically(tmp_path, fmus):
    out = tmp_path / "tf.ssp"
    out.write_bytes(b"old")
    ssp.pack_ssp(SSD, fmus, SSV_FILES, out)
    assert zipfile.is_zipfile(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fmus", "tf.ssp"]


def test_pack_accepts_file_names_as_keys(tmp_path, fmus):
    by_file = {p.name: p for p in fmus.values()}
    a = ssp.pack_ssp(SSD, by_file, SSV_FILES, tmp_path / "a.ssp")
    b = ssp.pack_ssp(SSD, fmus, SSV_FILES, tmp_path / "b.ssp")
    assert a.read_bytes() == b.read_bytes()


def test_build_ssp_from_fmu_dir(tmp_path, fmus):
    out = ssp.build_ssp(fmus["vehicle"].parent, tmp_path / "built.ssp")
    ref = ssp.pack_ssp(SSD, fmus, SSV_FILES, tmp_path / "ref.ssp")
    assert out.read_bytes() == ref.read_bytes()


@pytest.mark.parametrize("case, match", [
    ("missing_fmu", "no FMU given for component 'controller'"),
    ("extra_fmu", "unknown component"),
    ("missing_ssv", "default_vehicle.ssv"),
])
def test_pack_errors(tmp_path, fmus, case, match):
    ssvs = list(SSV_FILES)
    fm = dict(fmus)
    if case == "missing_fmu":
        fm.pop("controller")
    elif case == "extra_fmu":
        fm["propeller"] = fmus["vehicle"]
    else:
        ssvs = [p for p in ssvs if p.name != "default_vehicle.ssv"]
    with pytest.raises(SspError, match=match):
        ssp.pack_ssp(SSD, fm, ssvs, tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


# --------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------
def test_read_components_connections_schedule(archive, tmp_path):
    desc = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    assert desc.name == "terrain_following"
    assert [c.name for c in desc.components] == list(MODELS)
    for c in desc.components:
        assert c.source == f"resources/{MODELS[c.name]}.fmu"
        assert c.type == "application/x-fmu-sharedlibrary"
        assert desc.component_path(c.name).read_bytes() == b"dummy FMU " + MODELS[c.name].encode()
    assert [c.step_size for c in desc.components] == [0.02, 0.5, 0.5, 0.02]
    assert desc.base_step == 0.02
    assert desc.start_time == 0.0 and desc.stop_time == 566.0
    got = {(c.start_element, c.start_connector, c.end_element, c.end_connector)
           for c in desc.connections}
    assert got == EXPECTED_CONNECTIONS
    assert len(desc.connections) == len(EXPECTED_CONNECTIONS) == 33
    assert desc.extract_dir == tmp_path / "x"
    assert desc.warnings == []


def test_read_connectors_cover_spec_interfaces(archive, tmp_path):
    desc = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    spec = {
        "vehicle": ("x y z theta psi u v w q r x_nav y_nav psi_nav chi_nav", "delta_s delta_r tau_u"),
        "sounders": ("d1 d2 d3 valid1 valid2 valid3 h_true seabed_depth age", "x y z theta psi"),
        "extractor": ("h k_ab k_bc k_ac delta_h feature_case h_e z_d bottom_lock z_d_rate "
                      "z_seabed seabed_slope seabed_curvature",
                      "d1 d2 d3 valid1 valid2 valid3 z theta u x y psi age"),
        "controller": ("delta_s delta_r tau_u theta_d z_e",
                       "z_d z theta q u w x y psi r z_d_rate chi"),
    }
    for comp, (outs, ins) in spec.items():
        c = desc.component(comp)
        assert {k.name for k in c.connectors if k.kind == "output"} == set(outs.split())
        assert {k.name for k in c.connectors if k.kind == "input"} == set(ins.split())
    s, e = desc.component("sounders"), desc.component("extractor")
    assert s.connector("valid1").type == "Boolean"
    assert s.connector("d1") == ssp.ConnectorDesc("d1", "output", "Real", "m")
    assert s.connector("terrain") == ssp.ConnectorDesc("terrain", "parameter", "String", None)
    assert e.connector("feature_case").type == "Integer"
    assert e.connector("z_d_rate").unit == "m/s"
    assert e.connector("mode") == ssp.ConnectorDesc("mode", "parameter", "Integer", None)
    assert desc.component("vehicle").connector("tau_u").unit == "N"


def test_read_default_parameters(archive, tmp_path):
    desc = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    p = desc.parameters
    assert p[("vehicle", "x0")] == -400.0 and p[("vehicle", "y0")] == -400.0
    assert p[("vehicle", "z0")] == pytest.approx(_table3_depth(-400, -400) - 40, abs=5e-7)
    assert p[("vehicle", "psi0")] == pytest.approx(math.atan2(800, 800), abs=1e-15)
    assert p[("vehicle", "theta0")] == 0.0 and p[("vehicle", "u0")] == 2.0
    assert p[("controller", "u_ref")] == 2.0
    assert (p[("controller", "x_goal")], p[("controller", "y_goal")]) == (400.0, 400.0)
    assert p[("extractor", "h_d")] == 10.0
    assert p[("sounders", "terrain")] == "table3"
    # the mission's method (docs/results.md): the seabed estimator with its climb
    # envelope, outlier gate, bottom search and the guidance over the seabed ahead
    # (16 extractor values, docs/conventions.md D22, D27, D28, D29) and the tuned depth loop (8 controller values)
    assert p[("extractor", "method")] == 1 and p[("extractor", "preview")] == 1
    assert p[("controller", "zd_extrapolate")] == 1 and p[("controller", "pullout_curvature_gain")] == 0.015
    assert p[("controller", "c1")] == 0.2 and p[("extractor", "T")] == 0.5
    assert len(p) == 6 + 1 + (1 + 16) + (3 + 8)
    assert p[("extractor", "search_descent_rate")] == 0.5
    assert p[("extractor", "pitchover")] == 1 and p[("extractor", "curvature_lead")] == 0.5
    assert p[("extractor", "rise_guidance")] == 1 and p[("extractor", "drop_guidance")] == 1
    assert p[("extractor", "fit_break")] == 1
    assert p[("extractor", "pitchover_curvature_gain")] == 0.015 and p[("extractor", "pitchover_allowance")] == 0.3
    assert p[("controller", "tau_zd")] == 1.0
    assert p[("extractor", "outlier_gate")] == 3.0
    integers = {("extractor", "preview"), ("extractor", "method"), ("extractor", "pitchover"),
                ("extractor", "rise_guidance"), ("extractor", "drop_guidance"), ("extractor", "fit_break"),
                ("controller", "zd_extrapolate")}
    assert all(isinstance(v, int) for k, v in p.items() if k in integers)
    assert all(isinstance(v, float) for k, v in p.items()
               if k != ("sounders", "terrain") and k not in integers)
    assert desc.parameter_sources[("vehicle", "x0")].endswith("!resources/default_vehicle.ssv")


def test_read_directory_and_bare_ssd_agree(archive, tmp_path):
    a = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    b = ssp.read_ssp(tmp_path / "x")
    c = ssp.read_ssp(tmp_path / "x" / "SystemStructure.ssd")
    for d in (b, c):
        assert d.components == a.components
        assert d.connections == a.connections
        assert d.parameters == a.parameters
        assert (d.base_step, d.start_time, d.stop_time) == (a.base_step, a.start_time, a.stop_time)
        assert d.extract_dir == tmp_path / "x"


def test_read_into_temporary_dir(archive, fmus):
    """Without ``extract_dir`` the package is unpacked into a new temporary
    folder: every component's FMU is there with the bytes that were packed."""
    import tempfile
    desc = ssp.read_ssp(archive)
    try:
        assert Path(desc.extract_dir).parent == Path(tempfile.gettempdir())
        for comp, fmu in fmus.items():
            assert desc.component_path(comp).read_bytes() == fmu.read_bytes(), comp
    finally:
        import shutil
        shutil.rmtree(desc.extract_dir)


# --------------------------------------------------------------------------
# Alternative parameter sets
# --------------------------------------------------------------------------
@pytest.mark.parametrize("name, changes", [
    ("speed1", {("vehicle", "u0"): 1.0, ("controller", "u_ref"): 1.0}),
    ("speed2", {("vehicle", "u0"): 2.0, ("controller", "u_ref"): 2.0}),
    ("speed3", {("vehicle", "u0"): 3.0, ("controller", "u_ref"): 3.0}),
    ("angles_30_120", {(c, a): v for c in ("sounders", "extractor")
                       for a, v in (("alpha1_deg", 30.0), ("alpha3_deg", 120.0))}),
    ("angles_30_150", {(c, a): v for c in ("sounders", "extractor")
                       for a, v in (("alpha1_deg", 30.0), ("alpha3_deg", 150.0))}),
    ("angles_60_120", {(c, a): v for c in ("sounders", "extractor")
                       for a, v in (("alpha1_deg", 60.0), ("alpha3_deg", 120.0))}),
    ("angles_60_150", {(c, a): v for c in ("sounders", "extractor")
                       for a, v in (("alpha1_deg", 60.0), ("alpha3_deg", 150.0))}),
    ("profile2d", {("sounders", "terrain"): "profile2d", ("vehicle", "x0"): 0.0,
                   ("vehicle", "y0"): 0.0, ("vehicle", "z0"): 60.0, ("vehicle", "psi0"): 0.0,
                   ("controller", "x_goal"): 1200.0, ("controller", "y_goal"): 0.0}),
    ("baseline_altimeter", {("extractor", "mode"): 1}),
    ("paper", {("extractor", "method"): 0, ("extractor", "preview"): 0, ("extractor", "outlier_gate"): 0.0,
               ("extractor", "T"): 0.5, ("controller", "c1"): 1.5, ("controller", "c2"): 5.0,
               ("controller", "c3"): 2.5, ("controller", "p2"): 3.0,
               ("controller", "theta_max"): math.radians(25.0), ("controller", "feedforward"): 0,
               ("controller", "zd_extrapolate"): 0, ("controller", "tau_zd"): 0.0,
               ("controller", "pullout_curvature_gain"): 0.0}),
])
def test_alternative_sets_override(archive, tmp_path, name, changes):
    base = ssp.read_ssp(archive, extract_dir=tmp_path / "base").parameters
    for spec in (name, f"{name}.ssv", f"resources/{name}.ssv", SSP_DIR / "parameters" / f"{name}.ssv"):
        got = ssp.read_ssp(archive, parameter_set=spec, extract_dir=tmp_path / "x").parameters
        expected = dict(base)
        expected.update(changes)
        assert got == expected, spec
        for k, v in changes.items():
            assert type(got[k]) is type(v)


def test_parameter_sets_stack_in_order(archive, tmp_path):
    desc = ssp.read_ssp(archive, parameter_set=["profile2d", "speed3"],
                        extract_dir=tmp_path / "x")
    assert desc.parameters[("sounders", "terrain")] == "profile2d"
    assert desc.parameters[("vehicle", "u0")] == 3.0
    assert desc.parameter_sources[("vehicle", "u0")].endswith("speed3.ssv")


def test_default_parameter_set_is_the_package_bindings(archive, tmp_path):
    a = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    b = ssp.read_ssp(archive, parameter_set="default", extract_dir=tmp_path / "y")
    assert a.parameters == b.parameters


def test_unknown_parameter_set(archive, tmp_path):
    with pytest.raises(SspError, match=r"parameter set 'speed9' not found.*speed1"):
        ssp.read_ssp(archive, parameter_set="speed9", extract_dir=tmp_path / "x")


def test_list_parameter_sets(archive):
    in_archive = ssp.list_parameter_sets(archive)
    assert {"speed1", "profile2d", "baseline_altimeter", "default"} <= {n for n, _, _ in in_archive}
    assert all(rel.startswith("resources/") for _, rel, _ in in_archive)
    in_sources = ssp.list_parameter_sets(SSP_DIR / "parameters")
    assert [(n, d) for n, _, d in in_sources] == [(n, d) for n, _, d in in_archive]
    assert dict((n, d) for n, _, d in in_sources)["speed3"] == "paper section 4.1: surge speed 3 m/s"


# --------------------------------------------------------------------------
# Binding forms
# --------------------------------------------------------------------------
SSV_HEAD = ('<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
            ' version="1.0" name="{name}"><ssv:Parameters>')
SSV_TAIL = "</ssv:Parameters></ssv:ParameterSet>"


def _ssv(name, params):
    body = "".join(f'<ssv:Parameter name="{n}"><ssv:{t} value="{v}"/></ssv:Parameter>'
                   for n, t, v in params)
    return SSV_HEAD.format(name=name) + body + SSV_TAIL


def _system_binding(bindings_xml):
    """The committed SSD with system-level ParameterBindings (before Elements:
    TSystem extends TElement, whose sequence ends with ParameterBindings)."""
    return _edit('<ssd:System name="terrain_following">',
                 '<ssd:System name="terrain_following">\n    <ssd:ParameterBindings>'
                 f'{bindings_xml}</ssd:ParameterBindings>')


def test_system_level_binding_overrides_component_level(tmp_path):
    text = _system_binding('<ssd:ParameterBinding source="resources/sys.ssv"/>')
    sys_ssv = _ssv("sys", [("vehicle.x0", "Real", "-123.5"), ("sounders.seed", "Integer", "7")])
    path = _make_archive(tmp_path, text, extra={"resources/sys.ssv": sys_ssv.encode()})
    desc = ssp.read_ssp(path, extract_dir=tmp_path / "x")
    assert desc.parameters[("vehicle", "x0")] == -123.5
    assert desc.parameters[("sounders", "seed")] == 7
    assert desc.parameters[("vehicle", "y0")] == -400.0


def test_system_level_prefix_and_inline_values(tmp_path):
    inline = SSV_HEAD.format(name="inline") + \
        '<ssv:Parameter name="u_ref"><ssv:Real value="1.5"/></ssv:Parameter>' + \
        '<ssv:Parameter name="verbose"><ssv:Boolean value="true"/></ssv:Parameter>' + SSV_TAIL
    text = _system_binding(f'<ssd:ParameterBinding prefix="controller."><ssd:ParameterValues>'
                           f'{inline}</ssd:ParameterValues></ssd:ParameterBinding>')
    path = _make_archive(tmp_path, text)
    assert ssp.validate_ssd(text.encode()) == []
    desc = ssp.read_ssp(path, extract_dir=tmp_path / "x")
    assert desc.parameters[("controller", "u_ref")] == 1.5
    assert desc.parameters[("controller", "verbose")] is True


def test_component_level_inline_values_and_mapping(tmp_path):
    inline = _ssv("inline", [("h_desired", "Real", "12.5"), ("T", "Real", "2")])
    mapping = ('<ssd:ParameterMapping><ssm:ParameterMapping '
               'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
               'version="1.0"><ssm:MappingEntry source="h_desired" target="h_d">'
               '<ssc:LinearTransformation factor="2" offset="1"/></ssm:MappingEntry>'
               '</ssm:ParameterMapping></ssd:ParameterMapping>')
    text = _edit('<ssd:ParameterBinding source="resources/default_extractor.ssv"/>',
                 '<ssd:ParameterBinding source="resources/default_extractor.ssv"/>'
                 f'<ssd:ParameterBinding><ssd:ParameterValues>{inline}</ssd:ParameterValues>'
                 f'{mapping}</ssd:ParameterBinding>')
    assert ssp.validate_ssd(text.encode()) == []
    desc = ssp.read_ssp(_make_archive(tmp_path, text), extract_dir=tmp_path / "x")
    assert desc.parameters[("extractor", "h_d")] == 26.0
    assert desc.parameters[("extractor", "T")] == 2.0


def test_reversed_connection_is_normalised(tmp_path):
    text = _edit('<ssd:Connection startElement="controller" startConnector="tau_u" '
                 'endElement="vehicle" endConnector="tau_u"/>',
                 '<ssd:Connection startElement="vehicle" startConnector="tau_u" '
                 'endElement="controller" endConnector="tau_u"/>')
    desc = ssp.read_ssp(_make_archive(tmp_path, text), extract_dir=tmp_path / "x")
    got = {(c.start_element, c.start_connector, c.end_element, c.end_connector)
           for c in desc.connections}
    assert got == EXPECTED_CONNECTIONS


# --------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------
def _assert_error(path, tmp_path, *fragments, parameter_set=None):
    with pytest.raises(SspError) as info:
        ssp.read_ssp(path, parameter_set=parameter_set, extract_dir=tmp_path / "x")
    msg = str(info.value)
    assert "\n" not in msg
    for frag in fragments:
        assert frag in msg, (frag, msg)
    return msg


def test_error_not_a_zip(tmp_path):
    p = tmp_path / "junk.ssp"
    p.write_bytes(b"this is not a zip")
    _assert_error(p, tmp_path, "junk.ssp", "not a zip")


def test_error_missing_file(tmp_path):
    _assert_error(tmp_path / "nothing.ssp", tmp_path, "nothing.ssp", "no such file")


def test_error_no_system_structure(tmp_path):
    p = tmp_path / "empty.ssp"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("resources/a.fmu", b"x")
    _assert_error(p, tmp_path, "empty.ssp", "SystemStructure.ssd")


def test_error_directory_without_ssd(tmp_path):
    (tmp_path / "d").mkdir()
    _assert_error(tmp_path / "d", tmp_path, "SystemStructure.ssd")


def test_error_xml_syntax(tmp_path):
    text = _edit('<ssd:Connections>', '<ssd:Connections', 1)
    msg = _assert_error(_make_archive(tmp_path, text), tmp_path,
                        "bad.ssp!SystemStructure.ssd", "XML syntax error", "line ")
    line = text[:text.index("<ssd:Connections")].count("\n") + 1
    assert f"line {line}" in msg or f"line {line + 1}" in msg


def test_error_xsd_annotations_before_connectors(tmp_path):
    text = _edit('        <ssd:Connectors>',
                 '        <ssd:Annotations><ssc:Annotation type="x"/></ssd:Annotations>\n'
                 '        <ssd:Connectors>')
    line = text[:text.index("<ssd:Connectors>")].count("\n") + 1
    msg = _assert_error(_make_archive(tmp_path, text), tmp_path,
                        "SSP 1.0 schema", f"line {line}", "ssd:Connectors")
    assert ssp.validate_ssd(text.encode())[0].startswith(f"line {line}:")


def test_error_xsd_bad_kind(tmp_path):
    text = _edit('name="delta_s" kind="input"', 'name="delta_s" kind="sideways"')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "sideways")


def test_error_wrong_root(tmp_path):
    _assert_error(_make_archive(tmp_path, SSV_FILES[0].read_text()), tmp_path,
                  "root element is ssv:ParameterSet")


def test_error_source_missing(tmp_path):
    p = _make_archive(tmp_path, drop=["resources/SounderArray.fmu"])
    _assert_error(p, tmp_path, "'sounders'", "resources/SounderArray.fmu", "not found")


def test_error_source_missing_beside_bare_ssd(tmp_path):
    (tmp_path / "s.ssd").write_bytes(SSD.read_bytes())
    _assert_error(tmp_path / "s.ssd", tmp_path, "'vehicle'", "AuvDynamics.fmu", "not found")


@pytest.mark.parametrize("old, new, fragments", [
    ('startElement="vehicle" startConnector="x" endElement="sounders"',
     'startElement="vehicle" startConnector="x" endElement="sonar"',
     ["vehicle.x -> sonar.x", "unknown component 'sonar'"]),
    ('startElement="vehicle" startConnector="x" endElement="sounders" endConnector="x"',
     'startElement="vehicle" startConnector="x" endElement="sounders" endConnector="north"',
     ["vehicle.x -> sounders.north", "no connector 'north'"]),
    ('startElement="sounders" startConnector="valid1" endElement="extractor" endConnector="valid1"',
     'startElement="sounders" startConnector="valid1" endElement="extractor" endConnector="h_d"',
     ["sounders.valid1 -> extractor.h_d", "type Boolean does not match Real"]),
    ('startElement="vehicle" startConnector="u" endElement="extractor" endConnector="u"',
     'startElement="vehicle" startConnector="theta" endElement="extractor" endConnector="u"',
     ["vehicle.theta -> extractor.u", "unit 'rad' does not match 'm/s'"]),
    ('<ssd:Connection startElement="vehicle" startConnector="x" endElement="sounders" '
     'endConnector="x"/>',
     '<ssd:Connection startElement="vehicle" startConnector="x" endElement="sounders" '
     'endConnector="x"/><ssd:Connection startElement="vehicle" startConnector="y" '
     'endElement="sounders" endConnector="x"/>',
     ["vehicle.y -> sounders.x", "input sounders.x is already driven by vehicle.x"]),
    ('startElement="controller" startConnector="tau_u" endElement="vehicle" endConnector="tau_u"',
     'startElement="controller" startConnector="z" endElement="vehicle" endConnector="tau_u"',
     ["controller.z -> vehicle.tau_u", "kind 'input' to kind 'input'"]),
])
def test_error_connections(tmp_path, old, new, fragments):
    # unit check needs a Real-Real pair with different units
    _assert_error(_make_archive(tmp_path, _edit(old, new)), tmp_path, *fragments)


def test_error_unit_mismatch_on_connector_definition(tmp_path):
    # the extractor's z input declared in rad while vehicle.z is in m
    text = SSD.read_text()
    i = text.index('<ssd:Component name="extractor"')
    j = text.index('<ssd:Connector name="z" kind="input">', i)
    k = text.index('unit="m"', j)
    text = text[:k] + 'unit="rad"' + text[k + len('unit="m"'):]
    _assert_error(_make_archive(tmp_path, text), tmp_path,
                  "vehicle.z -> extractor.z", "unit 'm' does not match 'rad'")


def test_error_undefined_unit(tmp_path):
    text = _edit('<ssc:Real unit="N"/>', '<ssc:Real unit="lbf"/>')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "'vehicle'", "tau_u", "'lbf'",
                  "not defined")


def test_error_duplicate_component(tmp_path):
    text = _edit('<ssd:Component name="sounders"', '<ssd:Component name="vehicle"')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "'vehicle'", "duplicate component")


@pytest.mark.parametrize("value", ["0", "-0.5", "inf", "nan", "fast"])
def test_error_step_size_hint(tmp_path, value):
    text = _edit('<osp:StepSizeHint value="0.5"/>', f'<osp:StepSizeHint value="{value}"/>')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "'sounders'", "StepSizeHint",
                  repr(value))


@pytest.mark.parametrize("value", ["0", "-1", "inf"])
def test_error_base_step(tmp_path, value):
    text = _edit('baseStepSize="0.02"', f'baseStepSize="{value}"')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "baseStepSize", repr(value))


def test_error_step_not_multiple_of_base(tmp_path):
    text = _edit('<osp:StepSizeHint value="0.5"/>', '<osp:StepSizeHint value="0.03"/>')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "'sounders'", "0.03",
                  "whole multiple", "0.02")


def test_error_stop_before_start(tmp_path):
    text = _edit('stopTime="566"', 'stopTime="-1"')
    _assert_error(_make_archive(tmp_path, text), tmp_path, "stopTime='-1'")


def test_error_parameter_for_unknown_component_in_set(tmp_path, archive):
    bad = tmp_path / "bad_set.ssv"
    bad.write_text(_ssv("bad", [("propeller.rpm", "Real", "100")]))
    _assert_error(archive, tmp_path, "bad_set.ssv", "'propeller.rpm'", "unknown component "
                  "'propeller'", parameter_set=bad)


def test_error_parameter_without_component_in_set(tmp_path, archive):
    _assert_error(archive, tmp_path, "default_vehicle.ssv", "'x0'", "names no component",
                  parameter_set="default_vehicle")


def test_error_parameter_for_unknown_component_in_system_binding(tmp_path):
    text = _system_binding('<ssd:ParameterBinding source="resources/sys.ssv"/>')
    sys_ssv = _ssv("sys", [("rudder.gain", "Real", "1")])
    path = _make_archive(tmp_path, text, extra={"resources/sys.ssv": sys_ssv.encode()})
    _assert_error(path, tmp_path, "bad.ssp!resources/sys.ssv", "'rudder.gain'",
                  "unknown component 'rudder'")


def test_error_parameter_type_mismatch(tmp_path, archive):
    bad = tmp_path / "typed.ssv"
    bad.write_text(_ssv("typed", [("extractor.mode", "String", "altimeter")]))
    _assert_error(archive, tmp_path, "typed.ssv", "extractor.mode", "String", "Integer",
                  parameter_set=bad)


def test_error_invalid_ssv(tmp_path, archive):
    bad = tmp_path / "broken.ssv"
    bad.write_text(SSV_HEAD.format(name="b") + '<ssv:Parameter name="vehicle.x0">'
                   '<ssv:Real value="north"/></ssv:Parameter>' + SSV_TAIL)
    _assert_error(archive, tmp_path, "broken.ssv", "SSP 1.0 schema", "north",
                  parameter_set=bad)


def test_error_binding_source_missing(tmp_path):
    p = _make_archive(tmp_path, drop=["resources/default_controller.ssv"])
    _assert_error(p, tmp_path, "'controller'", "resources/default_controller.ssv", "not found")


def test_error_zip_slip(tmp_path):
    p = _make_archive(tmp_path, extra={"../evil.txt": b"x"})
    _assert_error(p, tmp_path, "'../evil.txt'", "outside")
    assert not (tmp_path / "evil.txt").exists()


def test_an_empty_nested_system_is_read(tmp_path):
    """A nested system (here an empty one) is flattened, not refused
    (tests/tfcosim/test_ssp_hierarchy.py runs nested systems)."""
    text = _edit('    </ssd:Elements>',
                 '      <ssd:System name="sub"/>\n    </ssd:Elements>')
    desc = ssp.read_ssp(_make_archive(tmp_path, text), extract_dir=tmp_path / "x")
    assert [c.name for c in desc.components] == ["vehicle", "sounders", "extractor", "controller"]
    assert len(desc.connections) == len(EXPECTED_CONNECTIONS) and desc.ports == {}


# --------------------------------------------------------------------------
# OSP system structure
# --------------------------------------------------------------------------
def _osp_tree(path):
    return etree.parse(str(path)).getroot()


def test_osp_system_structure(archive, tmp_path, fmus):
    desc = ssp.read_ssp(archive, parameter_set="baseline_altimeter", extract_dir=tmp_path / "x")
    out = ssp.write_osp_system_structure(desc, tmp_path / "osp" / "OspSystemStructure.xml",
                                         fmus["vehicle"].parent)
    root = _osp_tree(out)
    assert root.tag == f"{OSP_IS}OspSystemStructure" and root.get("version") == "0.1"
    assert root.findtext(f"{OSP_IS}BaseStepSize") == "0.02"
    assert root.findtext(f"{OSP_IS}StartTime") == "0.0"
    assert root.findtext(f"{OSP_IS}Algorithm") == "fixedStep"
    sims = root.findall(f"{OSP_IS}Simulators/{OSP_IS}Simulator")
    assert [s.get("name") for s in sims] == list(MODELS)
    assert [float(s.get("stepSize")) for s in sims] == [0.02, 0.5, 0.5, 0.02]
    for s in sims:
        assert (out.parent / s.get("source")).resolve() == fmus[s.get("name")].resolve()
    ivs = {(s.get("name"), iv.get("variable")): (etree.QName(iv[0]).localname, iv[0].get("value"))
           for s in sims for iv in s.iter(f"{OSP_IS}InitialValue")}
    assert ivs[("vehicle", "x0")] == ("Real", "-400.0")
    assert ivs[("sounders", "terrain")] == ("String", "table3")
    assert ivs[("extractor", "mode")] == ("Integer", "1")
    assert ivs[("extractor", "rise_guidance")] == ("Integer", "1")
    assert len(ivs) == 6 + 1 + (1 + 16 + 1) + (3 + 8)   # the default set and mode = 1
    pairs = set()
    for vc in root.iter(f"{OSP_IS}VariableConnection"):
        a, b = vc.findall(f"{OSP_IS}Variable")
        pairs.add((a.get("simulator"), a.get("name"), b.get("simulator"), b.get("name")))
    assert pairs == EXPECTED_CONNECTIONS


def test_osp_system_structure_validates_against_libcosim_xsd(archive, tmp_path):
    pytest.importorskip("libcosimpy")
    desc = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    out = ssp.write_osp_system_structure(desc, tmp_path / "OspSystemStructure.xml")
    assert ssp.osp_system_structure_xsd() is not None
    assert ssp.validate_osp_system_structure(out) == []
    broken = out.read_text().replace("<Simulators>", "<Simulators><Bogus/>")
    assert ssp.validate_osp_system_structure(broken.encode()) != []


def test_osp_linear_transformation(tmp_path):
    text = _edit('startElement="vehicle" startConnector="x" endElement="sounders" endConnector="x"/>',
                 'startElement="vehicle" startConnector="x" endElement="sounders" endConnector="x">'
                 '<ssc:LinearTransformation factor="1" offset="5"/></ssd:Connection>')
    assert ssp.validate_ssd(text.encode()) == []
    desc = ssp.read_ssp(_make_archive(tmp_path, text), extract_dir=tmp_path / "x")
    conn = next(c for c in desc.connections if (c.start_connector, c.end_element) == ("x", "sounders"))
    assert (conn.factor, conn.offset) == (1.0, 5.0)
    out = ssp.write_osp_system_structure(desc, tmp_path / "o.xml")
    root = _osp_tree(out)
    assert len(root.findall(f"{OSP_IS}Functions/{OSP_IS}LinearTransformation")) == 1
    assert len(root.findall(f"{OSP_IS}Connections/{OSP_IS}SignalConnection")) == 2
    assert len(root.findall(f"{OSP_IS}Connections/{OSP_IS}VariableConnection")) == 32
    if importlib.util.find_spec("libcosimpy"):
        assert ssp.validate_osp_system_structure(out) == []


def test_osp_missing_fmu(archive, tmp_path):
    desc = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    with pytest.raises(SspError, match="'vehicle'.*not found"):
        ssp.write_osp_system_structure(desc, tmp_path / "o.xml", tmp_path / "nowhere")


# --------------------------------------------------------------------------
# Engine compatibility checks
# --------------------------------------------------------------------------
@pytest.mark.parametrize("old, new, fragment", [
    (' type="application/x-fmu-sharedlibrary" source="resources/SounderArray.fmu"',
     ' source="resources/SounderArray.fmu"', "'sounders' has no explicit type"),
    ('<osp:Algorithm>', '<osp:Algorithm threads="2">', "no attributes"),
    ('<osp:FixedStepAlgorithm baseStepSize="0.02"/>', '', "FixedStepAlgorithm"),
    ('<ssc:Boolean/>', '', "has no type element"),
    ('<osp:StepSizeHint value="0.5"/>', '', "'sounders' has no osp:StepSizeHint"),
])
def test_engine_compatibility_detects(old, new, fragment):
    issues = ssp.engine_compatibility_issues(_edit(old, new).encode())
    assert any(fragment in i for i in issues), issues


def test_engine_compatibility_prefixes_and_system_bindings():
    text = SSD.read_text().replace("osp:", "o:").replace("xmlns:osp=", "xmlns:o=")
    assert ssp.validate_ssd(text.encode()) == []
    assert any("literal prefix 'osp:'" in i for i in ssp.engine_compatibility_issues(text.encode()))
    text = _system_binding('<ssd:ParameterBinding source="resources/sys.ssv"/>')
    assert any("system-level ParameterBindings" in i
               for i in ssp.engine_compatibility_issues(text.encode()))


# --------------------------------------------------------------------------
# Extraction directory
# --------------------------------------------------------------------------
def test_reused_extract_dir_holds_no_stale_files(archive, tmp_path):
    ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    p = _make_archive(tmp_path, drop=["resources/SounderArray.fmu"])
    _assert_error(p, tmp_path, "'sounders'", "SounderArray.fmu", "not found")


def test_foreign_extract_dir_is_refused(archive, tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(SspError, match="not empty"):
        ssp.read_ssp(archive, extract_dir=tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"


# --------------------------------------------------------------------------
# libcosim's own SSP parser (no FMUs yet: it must get as far as opening them)
# --------------------------------------------------------------------------
def _libcosim_error(path):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy._internal import get_last_error_message
    with pytest.raises(AssertionError):
        CosimExecution.from_ssp_file(str(Path(path).resolve()))
    return get_last_error_message()


def test_libcosim_parses_the_package_up_to_the_fmus(archive, tmp_path):
    """libcosim's ssp_parser reads the SSD, the SSV files and the annotations
    before it opens any FMU; with dummy FMUs the first error must therefore
    be about unzipping an FMU, not about the SSD."""
    msg = _libcosim_error(archive)
    assert "Not a zip archive" in msg and ".fmu" in msg, msg
    bad = _make_archive(tmp_path, _edit('endElement="sounders" endConnector="x"',
                                        'endElement="sonar" endConnector="x"'))
    assert "sonar" in _libcosim_error(bad)


def test_docs_connection_table_matches_ssd(archive, tmp_path):
    desc = ssp.read_ssp(archive, extract_dir=tmp_path / "x")
    rows = set()
    for line in (REPO / "docs" / "ssp.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].count(".") == 1 and cells[1].count(".") == 1 \
                and cells[2] in ("Real", "Integer", "Boolean", "String"):
            (se, sc), (ee, ec) = cells[0].split("."), cells[1].split(".")
            conn = desc.component(se).connector(sc)
            assert (conn.type, conn.unit or "") == (cells[2], cells[3]), line
            rows.add((se, sc, ee, ec))
    assert rows == {(c.start_element, c.start_connector, c.end_element, c.end_connector)
                    for c in desc.connections}


def test_package_names_resolve_and_the_data_model_needs_no_xml_library():
    """Every name ``tfcosim.ssp`` exports resolves (most load their submodule
    on first use), and importing the data model alone leaves lxml unimported:
    code that only builds or reads a SystemDescription pays no XML import."""
    for name in ssp.__all__:
        assert getattr(ssp, name) is not None, name
    assert ssp.read_ssp.__module__ == "tfcosim.ssp.read"
    assert ssp.SCHEMA_DIR.is_dir()
    code = ("import sys; from tfcosim.ssp import SystemDescription, SspError, ComponentDesc; "
            "print(sorted(m for m in sys.modules if m == 'lxml' or m.startswith('lxml.')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert r.stdout.strip() == "[]"
    with pytest.raises(AttributeError):
        ssp.no_such_name
