"""Three single-beam echo sounders looking at a seabed model (frames and signs of ``docs/conventions.md``).

Beam geometry: a transducer installed at angle α, measured in the
body x–z plane from body +x towards body +z (90° points straight down), has,
for pitch θ (nose up positive) and heading ψ, the earth-frame unit direction

    (c·cos ψ, c·sin ψ, s),   c = cos α cos θ + sin α sin θ = cos(α − θ),
                             s = sin α cos θ − cos α sin θ = sin(α − θ),

from the vehicle position (x, y, z) (NED, m). Roll is not modelled. The
reading of a beam is the slant range to the *first* intersection of that ray
with the seabed (:meth:`components.seabed.Seabed.ray_intersect`), so the
vertical altitude is ``h = d·sin(α − θ)`` over flat ground.

Measurement model, per ping and in this order for each beam: geometric hit
→ validity window ``[range_min, range_max]`` → dropout → Gaussian noise →
multipath spike → clipping into the window → stuck-beam override. All
random numbers come from one ``numpy.random.Generator(PCG64(seed))`` and
every ping draws the same numbers in the same order (see
:meth:`SounderArray.measure`), so a seed fixes the whole sequence whatever
the beams hit.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from typing import NamedTuple

import numpy as np

from .._params import ParameterError, check_finite, check_range, param
from ..seabed import Seabed

__all__ = ["SounderParams", "SounderReading", "SounderArray", "beam_direction",
           "VERTICAL_SNAP"]

#: |cos(α − θ)| below which a beam is treated as exactly vertical (the
#: horizontal offset is then < 1e-10 m over 100 m).
VERTICAL_SNAP = 1e-12
_FMI_INT_MAX = 2 ** 31 - 1


@dataclasses.dataclass(frozen=True)
class SounderParams:
    """Parameters of the three-sounder array (FMU ``SounderArray``)."""

    alpha1_deg: float = param(30.0, "deg", "installation angle of the forward beam "
                              "(from body +x towards body +z)", "paper §4.2")
    alpha2_deg: float = param(90.0, "deg", "installation angle of the middle beam "
                              "(90 = straight down)", "paper §2")
    alpha3_deg: float = param(150.0, "deg", "installation angle of the backward beam",
                              "paper §4.2")
    range_min: float = param(0.5, "m", "shortest slant range reported (blanking "
                             "distance); shorter hits are invalid",
                             "typical single-beam altimeter blanking distance")
    range_max: float = param(100.0, "m", "longest slant range reported; no hit "
                             "within it is invalid", "typical single-beam altimeter range")
    noise_std: float = param(0.0, "m", "standard deviation of Gaussian range noise "
                             "added to valid readings", "project default: ideal sensor (0)")
    dropout_prob: float = param(0.0, "1", "probability per ping that a beam returns "
                                "nothing", "project default: ideal sensor (0)")
    seed: int = param(0, "", "seed of the PCG64 generator for noise and faults",
                      "project default (any seed gives a reproducible run)")
    spike_prob: float = param(0.0, "1", "probability per ping and beam of a "
                              "multipath outlier", "fault model (0 = off)")
    spike_range: float = param(10.0, "m", "largest shift of a multipath outlier "
                               "(uniform in ±spike_range)",
                               "fault model; order of a water-column multipath")
    stuck_beam: int = param(0, "", "beam that freezes at its first valid reading "
                            "(0 = none, 1..3)", "fault model (0 = off)")

    def __post_init__(self):
        for name in ("alpha1_deg", "alpha2_deg", "alpha3_deg"):
            check_range(name, getattr(self, name), 0.0, 180.0)
        check_finite("range_min", self.range_min)
        if self.range_min < 0:
            raise ParameterError("range_min", self.range_min, "must be >= 0")
        check_finite("range_max", self.range_max)
        if not self.range_max > self.range_min:
            raise ParameterError("range_max", self.range_max,
                                 f"must be > range_min = {self.range_min!r}")
        check_finite("noise_std", self.noise_std)
        if self.noise_std < 0:
            raise ParameterError("noise_std", self.noise_std, "must be >= 0")
        check_range("dropout_prob", self.dropout_prob, 0.0, 1.0, False, False)
        _check_int("seed", self.seed, 0, _FMI_INT_MAX)
        check_range("spike_prob", self.spike_prob, 0.0, 1.0, False, False)
        check_finite("spike_range", self.spike_range)
        if self.spike_range < 0:
            raise ParameterError("spike_range", self.spike_range, "must be >= 0")
        _check_int("stuck_beam", self.stuck_beam, 0, 3)

    @property
    def alphas_rad(self) -> tuple[float, float, float]:
        """The three installation angles in radians."""
        return (math.radians(self.alpha1_deg), math.radians(self.alpha2_deg),
                math.radians(self.alpha3_deg))

    @property
    def stochastic(self) -> bool:
        """True when any noise or fault draws random numbers."""
        return self.noise_std > 0 or self.dropout_prob > 0 or self.spike_prob > 0


def _check_int(name: str, value, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(name, value, "must be an integer")
    if not lo <= value <= hi:
        raise ParameterError(name, value, f"must lie in [{lo}, {hi}]")


class SounderReading(NamedTuple):
    """Outputs of one ping (field names are the FMU output names)."""

    d1: float            #: slant range of beam 1 (m), 0.0 when invalid
    d2: float            #: slant range of beam 2 (m), 0.0 when invalid
    d3: float            #: slant range of beam 3 (m), 0.0 when invalid
    valid1: bool         #: beam 1 has a return inside the range window
    valid2: bool
    valid3: bool
    h_true: float        #: seabed depth under the vehicle minus z (m)
    seabed_depth: float  #: seabed depth under the vehicle (m, positive down)


def beam_direction(alpha: float, theta: float, psi: float) -> tuple[float, float, float]:
    """Earth-frame unit vector of a beam (NED, theta nose-up positive).

    Parameters
    ----------
    alpha : float
        Installation angle (rad) from body +x towards body +z.
    theta, psi : float
        Pitch (rad, nose up positive) and heading (rad, clockwise from north).

    Returns
    -------
    (ex, ey, ez) : tuple of float
        North, east and down components; ``(c cos ψ, c sin ψ, s)`` with
        ``c = cos(α − θ)``, ``s = sin(α − θ)``. A beam within
        :data:`VERTICAL_SNAP` of vertical is returned exactly vertical.
    """
    phi = alpha - theta
    c = math.cos(phi)
    s = math.sin(phi)
    if abs(c) < VERTICAL_SNAP:
        return 0.0, 0.0, math.copysign(1.0, s)
    return c * math.cos(psi), c * math.sin(psi), s


class SounderArray:
    """Three single-beam echo sounders on a vehicle over a seabed.

    Parameters
    ----------
    params : SounderParams
        Installation angles, range window, noise and fault settings.
    seabed : components.seabed.Seabed
        The terrain the beams see.

    Notes
    -----
    Stateful only through the random generator and the stuck-beam memory;
    :meth:`reset` restores both to their initial state.
    """

    def __init__(self, params: SounderParams, seabed: Seabed):
        if not isinstance(params, SounderParams):
            raise TypeError("params must be a SounderParams")
        if not isinstance(seabed, Seabed):
            raise TypeError("seabed must be a components.seabed.Seabed")
        self.params = params
        self.seabed = seabed
        self._alphas = params.alphas_rad
        self.reset()

    def reset(self) -> None:
        """Restore the generator to its seed and forget a stuck reading."""
        self._rng = np.random.Generator(np.random.PCG64(self.params.seed))
        self._stuck_value: float | None = None

    def true_ranges(self, x: float, y: float, z: float, theta: float, psi: float
                    ) -> tuple[float | None, float | None, float | None]:
        """Noise-free slant range (m) to the first seabed hit of each beam.

        ``None`` where a beam meets no seabed within ``range_max`` (or leaves
        a gridded seabed first); ``0.0`` for all beams when the vehicle is on
        or below the seabed. The ``range_min`` window is not applied.
        """
        sb = self.seabed
        origin = sb.depth_and_gradient(x, y)
        if origin[0] - z <= 0.0:
            return 0.0, 0.0, 0.0
        r_max = self.params.range_max
        out = []
        for alpha in self._alphas:
            ex, ey, ez = beam_direction(alpha, theta, psi)
            out.append(sb.ray_intersect(x, y, z, ex, ey, ez, r_max, origin))
        return out[0], out[1], out[2]

    def measure(self, x: float, y: float, z: float, theta: float, psi: float
                ) -> SounderReading:
        """One ping of the three sounders.

        Parameters
        ----------
        x, y, z : float
            Vehicle position (m, NED): north, east, depth.
        theta, psi : float
            Pitch and heading (rad).

        Returns
        -------
        SounderReading
            Slant ranges ``d1..d3`` (m, 0.0 when invalid), validity flags,
            the true altitude ``h_true = seabed_depth − z`` (m) and the
            seabed depth under the vehicle (m).

        Raises
        ------
        components.seabed.SeabedOutOfBounds
            The vehicle is outside a gridded seabed.

        Notes
        -----
        A beam is valid when its first hit lies in ``[range_min,
        range_max]``; none is valid when the vehicle is on or below the
        seabed. If any of ``noise_std``, ``dropout_prob``, ``spike_prob`` is
        non-zero, every ping draws ``u = rng.random(9)`` then
        ``n = rng.standard_normal(3)``: beam i drops out if ``u[i] <
        dropout_prob``, gets ``noise_std·n[i]`` added, and a spike of
        ``spike_range·(2u[6+i] − 1)`` if ``u[3+i] < spike_prob``; the result
        is clipped into ``[range_min, range_max]``. The stuck beam, once it
        has produced a valid reading, repeats that reading (valid) forever.
        """
        p = self.params
        sb = self.seabed
        origin = sb.depth_and_gradient(x, y)
        seabed_depth = origin[0]
        h_true = seabed_depth - z
        r_min = p.range_min
        r_max = p.range_max
        d = [0.0, 0.0, 0.0]
        v = [False, False, False]
        if h_true > 0.0:
            for i, alpha in enumerate(self._alphas):
                ex, ey, ez = beam_direction(alpha, theta, psi)
                s = sb.ray_intersect(x, y, z, ex, ey, ez, r_max, origin)
                if s is not None and r_min <= s <= r_max:
                    d[i] = s
                    v[i] = True
        if p.stochastic:
            u = self._rng.random(9)
            n = self._rng.standard_normal(3)
            for i in range(3):
                if not v[i]:
                    continue
                if u[i] < p.dropout_prob:
                    d[i] = 0.0
                    v[i] = False
                    continue
                r = d[i] + p.noise_std * float(n[i])
                if u[3 + i] < p.spike_prob:
                    r += p.spike_range * (2.0 * float(u[6 + i]) - 1.0)
                d[i] = min(max(r, r_min), r_max)
        k = p.stuck_beam - 1
        if k >= 0:
            if self._stuck_value is not None:
                d[k] = self._stuck_value
                v[k] = True
            elif v[k]:
                self._stuck_value = d[k]
        return SounderReading(float(d[0]), float(d[1]), float(d[2]),
                              v[0], v[1], v[2], float(h_true), float(seabed_depth))
