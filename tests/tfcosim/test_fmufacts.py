"""An FMU's model description and member names read once
(tfcosim/cosim/fmufacts.py): the same description as fmpy parses from the
file, kept beside the FMU's unpacked copy and read back from there, a
damaged copy ignored, nothing kept for an FMU without an unpacked copy."""
from __future__ import annotations

import zipfile

import pytest

from tfcosim.cosim import fmufacts
from tfcosim.util.cache import unpacked_fmu


def _variables(md):
    return [(v.name, v.causality, v.type, v.valueReference, v.start) for v in md.modelVariables]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TFCOSIM_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_the_facts_are_fmpys_and_are_kept_beside_the_unpacked_copy(built, cache):
    from fmpy import read_model_description
    fmu = built / "fmus" / "AuvDynamics.fmu"
    first = fmufacts.read_fmu(fmu)                      # no unpacked copy yet: parsed, nothing kept
    expected = read_model_description(str(fmu), validate=False)
    assert _variables(first.md) == _variables(expected) and first.md.guid == expected.guid
    with zipfile.ZipFile(fmu) as z:
        assert first.names == frozenset(z.namelist())
        assert first.slavemodule == z.read(fmufacts.SLAVE_MODULE).decode()
    assert not list(cache.rglob("facts-*.pickle"))
    d = unpacked_fmu(fmu)
    fmufacts.read_fmu(fmu)                              # now kept beside the unpacked copy
    kept = fmufacts.facts_path(fmu, d.name.rsplit("-", 1)[1])
    assert kept.parent == d and kept.is_file()
    again = fmufacts.read_fmu(fmu)                      # read back from the pickle
    assert _variables(again.md) == _variables(expected) and again.names == first.names
    kept.write_bytes(b"not a pickle")                   # a damaged copy: parsed again and replaced
    assert _variables(fmufacts.read_fmu(fmu).md) == _variables(expected)
    assert kept.read_bytes() != b"not a pickle"


def test_an_archive_that_is_not_an_fmu_raises(tmp_path, cache):
    bad = tmp_path / "x.fmu"
    bad.write_bytes(b"junk")
    with pytest.raises(zipfile.BadZipFile):
        fmufacts.read_fmu(bad)
