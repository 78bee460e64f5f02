"""An FMU's model description and member names read once
(tfcosim/cosim/fmufacts.py): the same description as fmpy parses from the
file, kept in a new unpacked copy of the FMU and read back from there, a
damaged pickle ignored, an existing copy never changed."""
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


def test_the_facts_are_fmpys_and_are_kept_in_a_new_unpacked_copy(built, cache):
    from fmpy import read_model_description
    fmu = built / "fmus" / "AuvDynamics.fmu"
    first = fmufacts.read_fmu(fmu)                      # no unpacked copy yet: parsed, nothing kept
    expected = read_model_description(str(fmu), validate=False)
    assert _variables(first.md) == _variables(expected) and first.md.guid == expected.guid
    with zipfile.ZipFile(fmu) as z:
        assert first.names == frozenset(z.namelist())
        assert first.slavemodule == z.read(fmufacts.SLAVE_MODULE).decode()
    assert not list(cache.rglob("facts-*.pickle"))
    d = unpacked_fmu(fmu, lambda folder: fmufacts.keep_in(folder, first))   # a new copy: the facts go in
    kept = fmufacts.facts_path(fmu, d.name.rsplit("-", 1)[1])
    assert kept.parent == d and kept.is_file()
    files = sorted(p.name for p in d.iterdir())
    again = fmufacts.read_fmu(fmu)                      # read back from the pickle
    assert _variables(again.md) == _variables(expected) and again.names == first.names
    assert sorted(p.name for p in d.iterdir()) == files  # reading never changes the copy
    kept.write_bytes(b"not a pickle")                   # a damaged copy: parsed again
    assert _variables(fmufacts.read_fmu(fmu).md) == _variables(expected)


def test_an_existing_copy_gets_nothing_added(built, cache):
    fmu = built / "fmus" / "SounderArray.fmu"
    d = unpacked_fmu(fmu)                               # made without the facts
    before = sorted(p.name for p in d.rglob("*"))
    facts = fmufacts.read_fmu(fmu)
    assert unpacked_fmu(fmu, lambda folder: fmufacts.keep_in(folder, facts)) == d
    assert sorted(p.name for p in d.rglob("*")) == before


def test_an_archive_that_is_not_an_fmu_raises(tmp_path, cache):
    bad = tmp_path / "x.fmu"
    bad.write_bytes(b"junk")
    with pytest.raises(zipfile.BadZipFile):
        fmufacts.read_fmu(bad)
