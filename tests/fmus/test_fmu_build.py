"""Reproducible archives, the GUID policy, shipped terrain files and the
generated documentation."""
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from tfcosim_physics.seabed import load_seabed
from fmu_harness import Fmu
from tfcosim.build.builder import (
    FMU_MODULES, BuildError, archive_files, build_fmu, build_fmus, guid_members, wrapper_class)
from tfcosim.build.fmudoc import update_fmus_doc, variables_markdown
from tfcosim.build.modeldesc import fmu_guid

REPO = Path(__file__).resolve().parents[2]


def test_two_builds_are_byte_identical(fmu_paths, tmp_path):
    again = build_fmus(tmp_path / "again")
    for name, path in fmu_paths.items():
        a, b = zipfile.ZipFile(path), zipfile.ZipFile(again[name])
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
        assert path.read_bytes() == again[name].read_bytes()
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == sorted(f"{n}.fmu" for n in FMU_MODULES)


@pytest.mark.parametrize("name", list(FMU_MODULES))
def test_archive_layout_is_deterministic_and_complete(fmu_paths, name):
    zf = zipfile.ZipFile(fmu_paths[name])
    names = zf.namelist()
    assert names == sorted(names)
    assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    module = FMU_MODULES[name]
    for required in ("modelDescription.xml", f"binaries/linux64/{name}.so", "resources/slavemodule.txt",
                     f"resources/{module}.py", "resources/tfcosim_fmu_base.py", "resources/tfcosim_fmu_vars.py",
                     "resources/tfcosim_fmu_share.py", "resources/tfcosim_fmu_access.py",
                     "resources/tfcosim_components/__init__.py", "resources/tfcosim_components/vehicle/model.py",
                     "resources/tfcosim_components/seabed/__init__.py",      # sub-packages are bundled
                     "resources/tfcosim_components/seabed/grid.py",
                     "resources/pythonfmu/fmi2slave.py"):
        assert required in names
    assert zf.read("resources/slavemodule.txt").decode() == module
    assert zf.read(f"resources/{module}.py") == (REPO / "fmus" / f"{module}.py").read_bytes()
    assert zf.read("resources/tfcosim_fmu_base.py") == (REPO / "fmus" / "_base.py").read_bytes()
    assert zf.read("resources/tfcosim_fmu_vars.py") == (REPO / "fmus" / "_vars.py").read_bytes()
    assert zf.read("resources/tfcosim_fmu_share.py") == (REPO / "fmus" / "_share.py").read_bytes()
    assert zf.read("resources/tfcosim_fmu_access.py") == (REPO / "fmus" / "_access.py").read_bytes()


def test_guid_is_derived_from_the_content(fmu_paths):
    guids = {}
    for name, path in fmu_paths.items():
        md = read_model_description(str(path))
        files = guid_members(archive_files(name))
        assert md.guid == fmu_guid(wrapper_class(name), files)
        changed = dict(files)
        changed["resources/tfcosim_components/vehicle/model.py"] = files["resources/tfcosim_components/vehicle/model.py"] + b"\n"
        assert fmu_guid(wrapper_class(name), changed) != md.guid
        guids[name] = md.guid
    assert len(set(guids.values())) == len(guids)


def test_no_temporary_files_are_left(fmu_paths):
    folder = next(iter(fmu_paths.values())).parent
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []


def test_unknown_fmu_is_a_build_error(tmp_path):
    with pytest.raises(BuildError):
        build_fmu("Submarine", tmp_path)
    with pytest.raises(BuildError):
        build_fmu("AuvDynamics", tmp_path, terrain_files=[tmp_path / "x.asc"])


def test_terrain_file_shipped_in_resources_is_found(tmp_path):
    grid = tmp_path / "src" / "ramp.asc"
    grid.parent.mkdir()
    rows = "\n".join(" ".join(str(-(40 + c)) for c in range(5)) for _ in range(5))
    grid.write_text(f"ncols 5\nnrows 5\nxllcorner 0\nyllcorner 0\ncellsize 10\n{rows}\n")
    want = load_seabed(str(grid)).depth(20.0, 20.0)
    path = build_fmu("SounderArray", tmp_path / "out", terrain_files=[grid])
    assert "resources/ramp.asc" in zipfile.ZipFile(path).namelist()
    grid.unlink()                                    # only the shipped copy exists now
    d = extract(str(path), unzipdir=str(tmp_path / "x"))
    f = Fmu(d, read_model_description(d), "ramp")
    try:
        f.set(terrain="ramp.asc", x=20.0, y=20.0, z=30.0)
        f.init()
        assert f.get("seabed_depth") == want
        assert f.get("valid2")
    finally:
        f.close()


def test_docs_variable_tables_are_generated_from_the_model_descriptions(fmu_paths):
    """docs/fmus.md holds the generated tables; regenerate with
    ``python -m tfcosim.build.fmudoc``."""
    doc = (REPO / "docs" / "fmus.md").read_text()
    assert update_fmus_doc(doc, fmu_paths) == doc
    table = variables_markdown(fmu_paths["AuvDynamics"])
    assert "| 0 | `delta_s` | input | Real | continuous | 0.0 | rad |" in table
    assert "| `x` | output | Real | continuous | (calculated) | m | none |" in table
