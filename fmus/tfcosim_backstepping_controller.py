"""FMU wrapper ``BacksteppingController``: ``components.controller``.

Every step, and at initialisation, the outputs are the law evaluated on the
current inputs; the step size is passed as ``dt`` (the only state is the age
of the held depth command, used with ``zd_extrapolate = 1``; it starts at 0
at initialisation; with ``tau_zd > 0`` also the depth-command prefilter,
which starts at the measured depth at initialisation). The declared direct
dependencies follow the code of
``BacksteppingController.update``, with ``z_cmd = z_d`` or, when
extrapolating, ``z_d + z_d_rate * age``:

* ``delta_s`` (``depth_law``): z_d, z, theta, q, u, w, z_d_rate;
* ``delta_r`` (line of sight + yaw-rate loop): x, y, psi, r, u;
* ``tau_u`` (speed loop): u, w, q;
* ``theta_d`` = sat(asin(-z_d_rate/u) - c1 (z_cmd - z)): z_d, z, u, z_d_rate;
* ``z_e`` = z_cmd - z: z_d, z, z_d_rate (z_d_rate only when extrapolating;
  a static declaration must hold for every parameter value). With the
  prefilter on, ``z_cmd`` is its output ``z_r``, which depends on z_d and
  z_d_rate only through earlier steps, so the declarations are a superset.

``tests/fmus/test_fmu_dependencies.py`` checks them numerically in both
directions.
"""
from __future__ import annotations

import os

if __package__:   # source tree: fmus.tfcosim_backstepping_controller
    from ._base import (REAL, TableSlave, dataclass_from, input_var, outputs_from, parameters_from,
                        variable_table)
else:             # inside the FMU: resources/ is on sys.path
    from tfcosim_fmu_base import (prefer_bundled_components, REAL, TableSlave, dataclass_from,
                                  input_var, outputs_from, parameters_from, variable_table)
    prefer_bundled_components(os.path.dirname(os.path.abspath(__file__)))

if __package__:
    from tfcosim_physics import controller, vehicle
else:             # bundled under a name no other FMU uses (tfcosim.build)
    from tfcosim_components import controller, vehicle

_DEPTH = ("z_d", "z", "theta", "q", "u", "w", "z_d_rate")

_OUTPUTS = {
    "delta_s": (REAL, "rad", "stern-plane command (eq 21) after saturation to +-delta_s_max", _DEPTH),
    "delta_r": (REAL, "rad", "rudder command (line-of-sight heading loop) after saturation",
                ("x", "y", "psi", "r", "u")),
    "tau_u": (REAL, "N", "surge thrust command (speed loop) after saturation", ("u", "w", "q")),
    "theta_d": (REAL, "rad", "virtual pitch command alpha_1 after saturation to +-theta_max",
                ("z_d", "z", "u", "z_d_rate")),
    "z_e": (REAL, "m", "depth error z_cmd - z (z_cmd = z_d, extrapolated when zd_extrapolate = 1, "
                   "prefiltered when tau_zd > 0)",
            ("z_d", "z", "z_d_rate")),
}


class BacksteppingController(TableSlave):
    MODEL_IDENTIFIER = "BacksteppingController"
    DESCRIPTION = ("Backstepping depth controller (paper eq 21) with pitch-command saturation, "
                   "line-of-sight heading and surge-speed loops")
    DEFAULT_STEP = 0.02
    CAN_GET_AND_SET_FMU_STATE = True
    OUTPUT_TYPE = controller.ControllerOutput
    VARIABLES = variable_table(
        inputs=(
            input_var("z_d", "m", "depth command (positive down)"),
            input_var("z", "m", "measured depth (positive down)"),
            input_var("theta", "rad", "pitch angle, positive nose-up"),
            input_var("q", "rad/s", "pitch rate"),
            input_var("u", "m/s", "surge velocity"),
            input_var("w", "m/s", "heave velocity"),
            input_var("x", "m", "north position"),
            input_var("y", "m", "east position"),
            input_var("psi", "rad", "yaw angle, clockwise from north"),
            input_var("r", "rad/s", "yaw rate"),
            input_var("z_d_rate", "m/s", "rate of the depth command (feed-forward; 0 if unconnected)"),
        ),
        outputs=outputs_from(controller.ControllerOutput, _OUTPUTS),
        parameters=parameters_from(controller.ControllerParams, vehicle.VehicleParams),
    )

    def _build(self, p):
        return controller.BacksteppingController(dataclass_from(controller.ControllerParams, p),
                                                 dataclass_from(vehicle.VehicleParams, p))

    def _initial_outputs(self, component, z_d, z, theta, q, u, w, x, y, psi, r, z_d_rate):
        return component.update(z_d, z, theta, q, u, w, x, y, psi, r, z_d_rate=z_d_rate, dt=0.0)

    def _step(self, component, t, h, z_d, z, theta, q, u, w, x, y, psi, r, z_d_rate):
        return component.update(z_d, z, theta, q, u, w, x, y, psi, r, z_d_rate=z_d_rate, dt=h)

    def _shared_state(self, component):
        return (component.params, component.vehicle)
