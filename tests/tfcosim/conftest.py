"""Fixtures of tests/tfcosim: the Modelica Reference-FMUs (see sspkit.py)."""
from __future__ import annotations

import pytest

from tests.tfcosim.sspkit import build_reference_fmus, reference_fmus_unavailable


@pytest.fixture(scope="session")
def reference_fmus2(tmp_path_factory):
    reason = reference_fmus_unavailable()
    if reason:
        pytest.skip(reason)
    return build_reference_fmus(2, tmp_path_factory.mktemp("reference_fmus"))


@pytest.fixture(scope="session")
def reference_fmus3(tmp_path_factory):
    reason = reference_fmus_unavailable()
    if reason:
        pytest.skip(reason)
    return build_reference_fmus(3, tmp_path_factory.mktemp("reference_fmus"))


@pytest.fixture(scope="session")
def small_fmus(tmp_path_factory):
    """Lin, Ramp, Gain and LinEnum (sspkit.py), built once per session with pythonfmu."""
    from tests.tfcosim.sspkit import build_small_fmus
    return build_small_fmus(tmp_path_factory.mktemp("small_src"), tmp_path_factory.mktemp("small_fmus"))
