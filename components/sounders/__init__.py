"""The three single-beam echo sounders: beam geometry, ray cast against the seabed, noise, dropout and the fault model.

The package exports the names of :mod:`.model`."""
from .model import (SounderParams, SounderReading, SounderArray, beam_direction, VERTICAL_SNAP)  # noqa: F401

__all__ = ['SounderParams', 'SounderReading', 'SounderArray', 'beam_direction', 'VERTICAL_SNAP']
