"""Bytes that validated cleanly against the SSP schemas are not validated
again (tfcosim/ssp/memo.py); anything else still is."""
from __future__ import annotations

import pytest

from tfcosim.ssp import memo, schema
from tfcosim.ssp.model import SSD_NS, SspError

SSD = (b'<?xml version="1.0" encoding="UTF-8"?>\n'
       b'<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
       b'version="1.0" name="m"><ssd:System name="top"/></ssd:SystemStructureDescription>\n')
BAD = SSD.replace(b'<ssd:System name="top"/>', b'<ssd:Nonsense/>')
TAG = "SystemStructureDescription"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TFCOSIM_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _count_validations(monkeypatch):
    calls = []
    real = schema.schema_errors

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)
    monkeypatch.setattr(schema, "schema_errors", counting)
    return calls


def test_a_valid_document_is_validated_once(cache, monkeypatch):
    calls = _count_validations(monkeypatch)
    first = schema.load_checked(SSD, "m.ssd", SSD_NS, TAG)
    assert calls == [1] and memo.validated_before(SSD, SSD_NS, TAG)
    assert len(list((cache / memo.MEMO_DIR).iterdir())) == 1
    again = schema.load_checked(SSD, "m.ssd", SSD_NS, TAG)
    assert calls == [1]                                    # not validated again
    assert again.getroot().get("name") == first.getroot().get("name") == "m"


def test_an_invalid_document_is_never_remembered(cache, monkeypatch):
    calls = _count_validations(monkeypatch)
    for _ in range(2):
        with pytest.raises(SspError, match="does not validate"):
            schema.load_checked(BAD, "bad.ssd", SSD_NS, TAG)
    assert calls == [1, 1] and not memo.validated_before(BAD, SSD_NS, TAG)


def test_other_bytes_another_root_or_other_schemas_are_validated_again(cache, monkeypatch):
    schema.load_checked(SSD, "m.ssd", SSD_NS, TAG)
    assert not memo.validated_before(SSD + b" ", SSD_NS, TAG)
    assert not memo.validated_before(SSD, SSD_NS, "ParameterSet")
    monkeypatch.setattr(memo, "_schema_identity", lambda: b"another pyssp-standard")
    assert not memo.validated_before(SSD, SSD_NS, TAG)


def test_an_unwritable_cache_only_costs_the_validation(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("TFCOSIM_CACHE", str(blocker))
    calls = _count_validations(monkeypatch)
    for _ in range(2):
        schema.load_checked(SSD, "m.ssd", SSD_NS, TAG)
    assert calls == [1, 1]
