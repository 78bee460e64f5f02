"""FMU wrapper ``AuvDynamics``: the 5-DOF vehicle of ``components.vehicle``.

Inputs are the actuator commands, outputs the state (``u, v, w`` through the
water, ``x, y, z`` over the ground when a current is set) and the navigation
solution ``x_nav, y_nav, psi_nav`` (truth plus drift). The outputs do not
depend directly on the inputs (the inputs act through the integration), so
``ModelStructure/Outputs`` declares ``dependencies=""`` and the vehicle breaks
every algebraic loop of the coupled system. A communication step longer than
``dt_internal`` is integrated in equal RK4 sub-steps by the component.

The String parameter ``current_file`` names a gridded current field (NetCDF,
:mod:`components.vehicle.current_netcdf`; a relative name is looked up in the
working directory, then in the FMU's ``resources/``), ``current_origin``
("lat0,lon0" or "") the point a latitude/longitude grid is projected about
(the seabed grid's origin). A step that takes the vehicle out of the field
is refused with the place (fmi2Discard).
"""
from __future__ import annotations

import os

if __package__:   # source tree: fmus.tfcosim_auv_dynamics
    from ._base import (REAL, STRING, TableSlave, dataclass_from, input_var, outputs_from, parameter_var,
                        parameters_from, variable_table)
else:             # inside the FMU: resources/ is on sys.path
    from tfcosim_fmu_base import (prefer_bundled_components, REAL, STRING, TableSlave, dataclass_from,
                                  input_var, outputs_from, parameter_var, parameters_from, variable_table)
    prefer_bundled_components(os.path.dirname(os.path.abspath(__file__)))

if __package__:
    from tfcosim_physics import vehicle
    from tfcosim_physics._params import ParameterError
    from tfcosim_physics.vehicle.current_netcdf import load_current
else:             # bundled under a name no other FMU uses (tfcosim.build)
    from tfcosim_components import vehicle
    from tfcosim_components._params import ParameterError
    from tfcosim_components.vehicle.current_netcdf import load_current

_NONE = ()   # no direct feedthrough

_OUTPUTS = {
    "x": (REAL, "m", "north position (earth frame, NED)", _NONE, ("x0",)),
    "y": (REAL, "m", "east position (earth frame, NED)", _NONE, ("y0",)),
    "z": (REAL, "m", "depth below the surface (positive down)", _NONE, ("z0",)),
    "theta": (REAL, "rad", "pitch angle, positive nose-up", _NONE, ("theta0",)),
    "psi": (REAL, "rad", "yaw angle, positive clockwise from north", _NONE, ("psi0",)),
    "u": (REAL, "m/s", "surge velocity (body frame)", _NONE, ("u0",)),
    "v": (REAL, "m/s", "sway velocity (body frame)", _NONE, _NONE),
    "w": (REAL, "m/s", "heave velocity (body frame, positive down)", _NONE, _NONE),
    "q": (REAL, "rad/s", "pitch rate (body frame)", _NONE, _NONE),
    "r": (REAL, "rad/s", "yaw rate (body frame)", _NONE, _NONE),
    "x_nav": (REAL, "m", "navigation north position: x plus the dead-reckoning drift", _NONE, ("x0",)),
    "y_nav": (REAL, "m", "navigation east position: y plus the dead-reckoning drift", _NONE, ("y0",)),
    "psi_nav": (REAL, "rad", "navigation heading: psi plus the heading bias", _NONE,
                ("psi0", "nav_heading_bias_deg")),
    "chi_nav": (REAL, "rad", "navigation course over the ground (DVL ground velocity along the "
                "navigation heading)", _NONE, ("psi0", "theta0", "u0", "nav_heading_bias_deg", "nav_drift_fraction",
                                               "nav_seed", "current_speed", "current_dir_deg",
                                               "current_shear", "z0")),
}


class AuvDynamics(TableSlave):
    MODEL_IDENTIFIER = "AuvDynamics"
    DESCRIPTION = ("5-DOF AUV dynamics (paper eq 1-2, SNAME/NED), RK4 with internal steps "
                   "of at most dt_internal")
    DEFAULT_STEP = 0.02
    CAN_GET_AND_SET_FMU_STATE = True
    CAN_SERIALIZE_FMU_STATE = True    # ten floats and the navigation's error and generator (JSON)
    OUTPUT_TYPE = vehicle.VehicleOutputs
    VARIABLES = variable_table(
        inputs=(
            input_var("delta_s", "rad", "stern-plane deflection command (clipped to +-delta_s_max)"),
            input_var("delta_r", "rad", "rudder deflection command (clipped to +-delta_r_max)"),
            input_var("tau_u", "N", "surge thrust"),
        ),
        outputs=outputs_from(vehicle.VehicleOutputs, _OUTPUTS),
        parameters=parameters_from(vehicle.VehicleParams, vehicle.VehicleInitial,
                                   vehicle.CurrentParams, vehicle.NavigationParams) + (
            parameter_var("current_file", "", "", "gridded current field (NetCDF u, v; eq C3), instead of "
                          "current_speed/current_dir_deg/current_shear; '' none", type=STRING),
            parameter_var("current_origin", "", "", "'lat0,lon0' (deg) a latitude/longitude current grid is "
                          "projected about (the seabed grid's origin); '' its own centre", type=STRING),
        ),
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._fields = {}

    def _current(self, p):
        """The current: the grid of ``current_file`` (loaded once per instance), else eq (C2)'s."""
        uniform = dataclass_from(vehicle.CurrentParams, p)
        spec, origin = str(p["current_file"]).strip(), str(p["current_origin"])
        if not spec:
            return uniform
        if uniform.active:
            raise ParameterError("current_file", spec, "give either a current file or current_speed/"
                                 "current_shear, not both")
        if (spec, origin) not in self._fields:
            dirs = tuple(d for d in (self.resources,) if d and os.path.isdir(d))
            try:
                self._fields[(spec, origin)] = load_current(spec, origin, search_dirs=dirs)
            except (ValueError, OSError) as exc:
                raise ParameterError("current_file", spec, str(exc)) from exc
        return self._fields[(spec, origin)]

    def _build(self, p):
        return vehicle.AuvDynamics(dataclass_from(vehicle.VehicleParams, p),
                                   dataclass_from(vehicle.VehicleInitial, p),
                                   self._current(p),
                                   dataclass_from(vehicle.NavigationParams, p))

    def _initial_outputs(self, component, delta_s, delta_r, tau_u):
        return component.outputs()

    def _step(self, component, t, h, delta_s, delta_r, tau_u):
        return component.step(h, delta_s, delta_r, tau_u)

    def _component_state(self, component):
        return component.snapshot()

    def _restore_component_state(self, component, state):
        component.restore(state)
        return component
