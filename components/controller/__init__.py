"""The backstepping depth controller (eq 21), its pitch-command saturation, heading and speed loops; the law itself in law (compiled).

The package exports the names of :mod:`.model`."""
from .model import (ControllerParams, ControllerOutput, BacksteppingController, wrap_angle)  # noqa: F401

__all__ = ['ControllerParams', 'ControllerOutput', 'BacksteppingController', 'wrap_angle']
