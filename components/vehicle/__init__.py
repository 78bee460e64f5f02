"""The AUV: its parameters and 5-DOF equations of motion with the RK4 step (eom, compiled).

The package exports the names of :mod:`.model`."""
from .model import (HULL_RADIUS_M, VehicleParams, VehicleInitial, VehicleOutputs, STATE_NAMES, make_derivatives, derivatives, rk4_step,
                    AuvDynamics, DEG)  # noqa: F401

__all__ = ['HULL_RADIUS_M', 'VehicleParams', 'VehicleInitial', 'VehicleOutputs', 'STATE_NAMES', 'make_derivatives', 'derivatives',
           'rk4_step', 'AuvDynamics', 'DEG']
