"""Golden trajectories of the Table 3 mission (2 m/s, default schedule).

``tests/golden/table3_<set>.csv`` hold the vehicle's depth ``z`` (m), pitch
``theta`` (rad), the stern plane ``delta_s`` (rad) and the true altitude
(m) once per second, from the in-process reference loop (the components
only, so any change to the physics, the estimator or the control law
shows here; the FMU master equals the reference loop to 1e-9, tested in
``test_master_equivalence.py``). Two sets: the mission default (the seabed
estimator) and ``paper`` (the paper's literal method and gains).

The numbers are deterministic (no noise); the tolerance 1e-6 allows for
last-bit differences of the maths library between machines. A change that
is meant to change the trajectory regenerates the files with
``python tests/tfcosim/test_golden.py`` and says why in its commit.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
if __name__ == "__main__":      # run as a script: the shared test helpers' folder
    sys.path.insert(0, str(REPO / "tests"))

from helpers import pack_sources  # noqa: E402
from tfcosim import ssp  # noqa: E402
from tfcosim.engines.reference_loop import params_from_description, run_reference  # noqa: E402

GOLDEN = REPO / "tests" / "golden"
SETS = {"default": None, "paper": ["paper"]}
STOP_TIME = 566.0
EVERY = 50          # base steps (0.02 s) between rows: 1 Hz
COLUMNS = ("vehicle.z", "vehicle.theta", "controller.delta_s", "altitude_true")
TOLERANCE = 1e-6


def trajectory(name: str, tmp: Path) -> np.ndarray:
    """``(rows, 1 + len(COLUMNS))``: time and COLUMNS at 1 Hz."""
    desc = ssp.read_ssp(pack_sources(tmp), parameter_set=SETS[name], extract_dir=tmp / f"x_{name}")
    t, data, _ = run_reference(params_from_description(desc), STOP_TIME)
    return np.column_stack([t[::EVERY]] + [data[c][::EVERY] for c in COLUMNS])


def _read(name: str) -> np.ndarray:
    return np.loadtxt(GOLDEN / f"table3_{name}.csv", delimiter=",", skiprows=1)


@pytest.mark.parametrize("name", list(SETS))
def test_table3_trajectory_matches_the_golden_file(name, tmp_path):
    got = trajectory(name, tmp_path)
    want = _read(name)
    assert got.shape == want.shape
    assert np.array_equal(got[:, 0], want[:, 0])
    for j, col in enumerate(COLUMNS, start=1):
        diff = np.abs(got[:, j] - want[:, j])
        k = int(np.argmax(diff))
        assert diff[k] <= TOLERANCE, f"{col} differs by {diff[k]:.3g} at t = {want[k, 0]:g} s"


def test_golden_files_are_what_they_say():
    """The files themselves: the default set follows the seabed (10 m +- 0.5 m
    after the descent), the paper set porpoises with the stern plane at its limit."""
    d, p = _read("default"), _read("paper")
    settled = d[:, 0] >= 60.0
    assert np.max(np.abs(d[settled, 4] - 10.0)) < 0.75
    lim = np.radians(25.0)
    assert np.mean(np.abs(p[:, 3]) >= lim * (1 - 1e-9)) > 0.5
    assert np.mean(np.abs(d[settled, 3]) >= lim * (1 - 1e-9)) < 0.05


if __name__ == "__main__":   # regenerate the golden files
    import tempfile
    GOLDEN.mkdir(exist_ok=True)
    for name in SETS:
        with tempfile.TemporaryDirectory() as tmp:
            arr = trajectory(name, Path(tmp))
        path = GOLDEN / f"table3_{name}.csv"
        np.savetxt(path, arr, delimiter=",", fmt="%.17g", header="time," + ",".join(COLUMNS), comments="")
        print(path, arr.shape)
