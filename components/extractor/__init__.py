"""The terrain-feature extractor and the seabed estimator.

``model``      the TerrainExtractor component: the paper's slope method (eq 6-9) and the
               estimator behind one interface, the depth command z_d
``paper``      the paper's eq (6)-(9) on one ping: hit points, altitude, slopes, command
``robust``     shared robust statistics and constants
``gate``       the outlier gate and the stuck-beam check of the paper method
``memory``     the paper method's hit memory (ring buffer, Theil-Sen line; compiled)
``estimator``  the seabed estimator's method and its named constants
``fit``        the estimator's per-ping work: memory, gate, fit, envelope (compiled)
``guidance``   the estimator's pitch-over envelope over the free water the beams prove (E5)

The package exports the names of :mod:`.model`."""
from .model import (ExtractorParams, ExtractorOutput, TerrainExtractor, select_slope, track_hits, altitude, slopes,
                    depth_command, MODE_THREE_SOUNDERS, MODE_ALTIMETER, METHOD_PAPER, METHOD_ESTIMATOR)  # noqa: F401

__all__ = ['ExtractorParams', 'ExtractorOutput', 'TerrainExtractor', 'select_slope', 'track_hits', 'altitude',
           'slopes', 'depth_command', 'MODE_THREE_SOUNDERS', 'MODE_ALTIMETER', 'METHOD_PAPER', 'METHOD_ESTIMATOR']
