"""FMU wrapper ``TerrainExtractor``: ``components.extractor`` (paper eq 6-9,
or the seabed estimator of ``components.extractor.estimator`` with ``method = 1``).

Every step (one sonar ping) and at initialisation the outputs are
``TerrainExtractor.update`` on the current inputs, with the step size as the
time since the previous ping (``dt``, used by the seabed preview; the ping at
initialisation is the first). The component keeps the last good depth
command for pings without bottom lock and, with ``preview = 1``, the hit
points seen so far.

Direct dependencies follow the code: the altitude ``h`` uses the ranges, the
validity flags and the pitch; the hit points (and so the slopes and
everything derived from them) also use the depth ``z``; ``delta_h = u T k``,
the command and its rate add the speed ``u`` (the preview envelope also
dead-reckons with ``u`` and ``theta``); ``bottom_lock`` depends on the
ranges and flags only.
"""
from __future__ import annotations

import os

if __package__:   # source tree: fmus.tfcosim_terrain_extractor
    from ._base import (BOOLEAN, INTEGER, REAL, TableSlave, dataclass_from, input_var,
                        outputs_from, parameters_from, variable_table)
else:             # inside the FMU: resources/ is on sys.path
    from tfcosim_fmu_base import (prefer_bundled_components, BOOLEAN, INTEGER, REAL, TableSlave,
                                  dataclass_from, input_var, outputs_from, parameters_from,
                                  variable_table)
    prefer_bundled_components(os.path.dirname(os.path.abspath(__file__)))

if __package__:
    from tfcosim_physics import extractor
else:             # bundled under a name no other FMU uses (tfcosim.build)
    from tfcosim_components import extractor

_BEAMS = ("d1", "d2", "d3", "valid1", "valid2", "valid3")
_H = _BEAMS + ("theta",)
_SLOPE = _H + ("z",)
#: the estimator (method 1) places hits in the world frame and fits around the
#: vehicle's position and heading: everything it derives depends on x, y, psi too
_FIT = _SLOPE + ("x", "y", "psi")
_CMD = _FIT + ("u",)

_OUTPUTS = {
    "h": (REAL, "m", "measured altitude: from the beam nearest vertical (eq 6, paper) or the seabed fit "
          "(estimator); 0 without bottom lock", _FIT),
    "k_ab": (REAL, "1", "seabed elevation slope between hit points A (forward) and B (middle), uphill positive",
             _FIT),
    "k_bc": (REAL, "1", "seabed elevation slope between hit points B (middle) and C (back), uphill positive",
             _FIT),
    "k_ac": (REAL, "1", "seabed elevation slope between hit points A (forward) and C (back), uphill positive",
             _FIT),
    "delta_h": (REAL, "m", "altitude correction u T k (eq 9)", _CMD),
    "feature_case": (INTEGER, "1", "terrain case 1-6 as numbered in the paper (eq 9); 0 with fewer than "
                     "three valid beams", _FIT),
    "h_e": (REAL, "m", "altitude error h_d + delta_h - h", _CMD),
    "z_d": (REAL, "m", "depth command z - h_e (positive down)", _CMD),
    "bottom_lock": (BOOLEAN, "", "an altitude could be formed from this ping", _FIT),
    "z_d_rate": (REAL, "m/s", "rate of the depth command: -u k (paper), the fitted seabed's or the climb "
                 "envelope's rate (estimator)", _CMD),
    "z_seabed": (REAL, "m", "seabed depth under the vehicle: z + h (paper), the seabed fit (estimator); "
                 "0 without bottom lock", _FIT),
    "seabed_slope": (REAL, "1", "seabed elevation slope along track used for the command, uphill positive", _CMD),
    "seabed_curvature": (REAL, "1/m", "seabed elevation curvature along track from the fit (0 in the paper's "
                         "method)", _FIT),
}


class TerrainExtractor(TableSlave):
    MODEL_IDENTIFIER = "TerrainExtractor"
    DESCRIPTION = ("Terrain-feature extraction from three single-beam sounders: the paper's slope "
                   "method (eq 6-9, method 0) or a seabed fit to remembered hits (method 1); "
                   "outputs the depth command")
    DEFAULT_STEP = 0.5
    CAN_GET_AND_SET_FMU_STATE = True
    OUTPUT_TYPE = extractor.ExtractorOutput
    VARIABLES = variable_table(
        inputs=(
            input_var("d1", "m", "slant range of the forward beam (0 when invalid)"),
            input_var("d2", "m", "slant range of the middle beam (0 when invalid)"),
            input_var("d3", "m", "slant range of the backward beam (0 when invalid)"),
            input_var("valid1", "", "forward beam has a return", type=BOOLEAN),
            input_var("valid2", "", "middle beam has a return", type=BOOLEAN),
            input_var("valid3", "", "backward beam has a return", type=BOOLEAN),
            input_var("z", "m", "vehicle depth (positive down)"),
            input_var("theta", "rad", "pitch angle, positive nose-up"),
            input_var("u", "m/s", "surge velocity"),
            input_var("x", "m", "vehicle north position (estimator: hits in the world frame)"),
            input_var("y", "m", "vehicle east position (estimator)"),
            input_var("psi", "rad", "heading, clockwise from north (estimator)"),
        ),
        outputs=outputs_from(extractor.ExtractorOutput, _OUTPUTS),
        parameters=parameters_from(extractor.ExtractorParams),
    )

    def _build(self, p):
        return extractor.TerrainExtractor(dataclass_from(extractor.ExtractorParams, p))

    def _initial_outputs(self, component, d1, d2, d3, valid1, valid2, valid3, z, theta, u, x, y, psi):
        return component.update(d1, d2, d3, valid1, valid2, valid3, z, theta, u, dt=0.0, x=x, y=y, psi=psi)

    def _step(self, component, t, h, d1, d2, d3, valid1, valid2, valid3, z, theta, u, x, y, psi):
        return component.update(d1, d2, d3, valid1, valid2, valid3, z, theta, u, dt=h, x=x, y=y, psi=psi)

    def _shared_state(self, component):
        return (component.params,)
