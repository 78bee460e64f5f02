"""tfcosim: co-simulation of a terrain-following AUV with three single-beam
echo sounders (four FMI 2.0 FMUs, an SSP 1.0 system, a multirate master).

``__version__`` is the distribution's version (``pyproject.toml``), kept
here so that ``tfcosim --version`` needs no package-metadata lookup at start-up.
"""

__version__ = "0.1.0"
