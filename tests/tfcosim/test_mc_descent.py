"""The Monte Carlo study's closest run (plan seed 0, run ``ts-0145``:
2.65 m/s, the initial descent from 40 m onto a 22° rising flank) keeps the
study's clearance target of 9 m (h_d − 1 m).

During that descent, nose-down at 30 m altitude, only the middle beam's
hits 8–14 m behind the vehicle were in the fit window; their plane carried
to the vehicle lay more than 2 m beyond their depths and the fit's
plausibility check cleared the memory (lost lock, the command climbing and
diving again): 8.56 m. The check now allows for that extrapolation
(components/extractor/fit.py). One mission in this process (~1 s).
"""
from __future__ import annotations

from tfcosim.build.cache import default_ssp_path, ensure_built
from tfcosim.studies import mc_run
from tfcosim.studies.mc_plan import plan


def test_the_closest_run_of_the_200_seabed_study_keeps_9_m():
    (spec,) = [s for s in plan(200, seed=0) if s["run_id"] == "ts-0145"]
    row = mc_run.run_one({**spec, "engine": "reference"}, ssp_path=str(ensure_built(default_ssp_path())))
    assert row["status"] == "ok" and row["reached_goal"] and not row["collided"], row.get("reason")
    assert row["min_clearance_m"] >= 9.0, row["min_clearance_m"]
    assert row["max_error_below_m"] <= 1.0
