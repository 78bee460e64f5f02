"""The SSP sources of the mission's system: the SystemStructureDescription,
the parameter sets, and ``generate.py`` that writes them (installed as
``tfcosim_ssp_sources``; ``tfcosim build`` packs them)."""
