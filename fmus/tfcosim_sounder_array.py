"""FMU wrapper ``SounderArray``: three single-beam echo sounders over a seabed
(``components.sounders`` and ``components.seabed``).

Every step (one ping) and at initialisation the outputs are
``SounderArray.measure`` at the current pose. The String parameter
``terrain`` is a built-in seabed name or a terrain file; a relative file name
is looked up in the working directory first and then in the FMU's
``resources/`` folder, where ``tfcosim.build`` can ship terrain files. It
defaults to ``table3`` so the FMU works in hosts that never set Strings.

Direct dependencies: the ranges and flags depend on the whole pose; the true
vertical altitude ``h_true`` on x, y, z; ``seabed_depth`` on x, y only.
"""
from __future__ import annotations

import os

if __package__:   # source tree: fmus.tfcosim_sounder_array
    from ._base import (BOOLEAN, REAL, STRING, TableSlave, dataclass_from, input_var, outputs_from,
                        parameter_var, parameters_from, variable_table)
else:             # inside the FMU: resources/ is on sys.path
    from tfcosim_fmu_base import (prefer_bundled_components, BOOLEAN, REAL, STRING, TableSlave,
                                  dataclass_from, input_var, outputs_from, parameter_var,
                                  parameters_from, variable_table)
    prefer_bundled_components(os.path.dirname(os.path.abspath(__file__)))

if __package__:
    from tfcosim_physics import seabed, sounders
    from tfcosim_physics._params import ParameterError
else:             # bundled under a name no other FMU uses (tfcosim.build)
    from tfcosim_components import seabed, sounders
    from tfcosim_components._params import ParameterError

_POSE = ("x", "y", "z", "theta", "psi")

_OUTPUTS = {
    "d1": (REAL, "m", "slant range of the forward beam (0 when invalid)", _POSE),
    "d2": (REAL, "m", "slant range of the middle beam (0 when invalid)", _POSE),
    "d3": (REAL, "m", "slant range of the backward beam (0 when invalid)", _POSE),
    "valid1": (BOOLEAN, "", "forward beam has a return inside [range_min, range_max]", _POSE),
    "valid2": (BOOLEAN, "", "middle beam has a return inside [range_min, range_max]", _POSE),
    "valid3": (BOOLEAN, "", "backward beam has a return inside [range_min, range_max]", _POSE),
    "h_true": (REAL, "m", "true vertical altitude above the seabed (evaluation only)", ("x", "y", "z")),
    "seabed_depth": (REAL, "m", "seabed depth under the vehicle, positive down (evaluation only)",
                     ("x", "y")),
}

DEFAULT_TERRAIN = "table3"


class SounderArray(TableSlave):
    MODEL_IDENTIFIER = "SounderArray"
    DESCRIPTION = ("Three single-beam echo sounders: first intersection of each beam with the "
                   "seabed surface")
    DEFAULT_STEP = 0.5
    CAN_GET_AND_SET_FMU_STATE = True
    OUTPUT_TYPE = sounders.SounderReading
    VARIABLES = variable_table(
        inputs=(
            input_var("x", "m", "north position of the vehicle"),
            input_var("y", "m", "east position of the vehicle"),
            input_var("z", "m", "vehicle depth (positive down)"),
            input_var("theta", "rad", "pitch angle, positive nose-up"),
            input_var("psi", "rad", "yaw angle, clockwise from north"),
        ),
        outputs=outputs_from(sounders.SounderReading, _OUTPUTS),
        parameters=parameters_from(sounders.SounderParams) + (
            parameter_var("terrain", DEFAULT_TERRAIN, "",
                          "seabed: built-in name (table3, profile2d, flat, random<n>:<seed>) or terrain file path "
                          "(.asc, .nc), relative paths from the working directory, then the "
                          "FMU resources folder", type=STRING),
        ),
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._seabeds = {}

    def _seabed(self, spec: str):
        """Load (once per instance and spec) the seabed named by ``terrain``."""
        if spec not in self._seabeds:
            dirs = tuple(d for d in (self.resources,) if d and os.path.isdir(d))
            try:
                self._seabeds[spec] = seabed.load_seabed(spec, search_dirs=dirs)
            except (ValueError, OSError) as exc:   # SeabedError is a ValueError
                raise ParameterError("terrain", spec, str(exc)) from exc
        return self._seabeds[spec]

    def _build(self, p):
        return sounders.SounderArray(dataclass_from(sounders.SounderParams, p), self._seabed(p["terrain"]))

    def _initial_outputs(self, component, x, y, z, theta, psi):
        return component.measure(x, y, z, theta, psi)

    def _step(self, component, t, h, x, y, z, theta, psi):
        return component.measure(x, y, z, theta, psi)

    def _shared_state(self, component):
        return (component.params, component.seabed)   # immutable; a grid seabed can be large
