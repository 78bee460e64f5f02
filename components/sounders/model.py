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

A beam may be a cone of full angle ``beam_width_deg`` (per beam
``beam_width_deg_1..3``): its first return is then the shortest range to the
seabed inside the cone (:mod:`components.sounders.cone`). With
``latency_s > 0`` the reading is delivered late: the reading output at a
communication point is the ping made ``latency_s`` plus the two-way travel
time of the longest return earlier, from the pose interpolated at that time
(:mod:`components._posehistory`); the output ``age`` says how much earlier.
Ranges are the travel time converted with an assumed sound speed,
``sound_speed_scale`` times the true one.

Measurement model, per ping and in this order for each beam: geometric hit
(scaled by ``sound_speed_scale``) → validity window ``[range_min, range_max]`` → dropout → Gaussian noise →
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
from .._posehistory import PoseHistory
from ..seabed import Seabed, SeabedNoData
from .cone import ConeBeam

__all__ = ["SounderParams", "SounderReading", "SounderArray", "beam_direction",
           "VERTICAL_SNAP", "LATENCY_MAX", "PING_TIME_TOLERANCE"]

#: |cos(α − θ)| below which a beam is treated as exactly vertical (the
#: horizontal offset is then < 1e-10 m over 100 m).
VERTICAL_SNAP = 1e-12
_FMI_INT_MAX = 2 ** 31 - 1
#: Longest processing latency accepted (s): the pose history covers 16 samples,
#: 8 s at the 2 Hz ping rate.
LATENCY_MAX = 2.0
#: The ping time of a late reading is iterated until the two-way travel time
#: it implies changes by less than this (s; 0.2 mm of travel at 2 m/s).
PING_TIME_TOLERANCE = 1e-4
_WIDTH_NAMES = ("beam_width_deg_1", "beam_width_deg_2", "beam_width_deg_3")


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
    beam_width_deg: float = param(0.0, "deg", "full cone angle of every beam (0 = a ray); the "
                                  "return is the shortest range inside the cone",
                                  "single-beam echo sounders: 5-20 deg (Lurton 2010, 8.2); "
                                  "project default: ideal ray (0)")
    beam_width_deg_1: float = param(-1.0, "deg", "full cone angle of the forward beam "
                                    "(negative = beam_width_deg)", "as beam_width_deg")
    beam_width_deg_2: float = param(-1.0, "deg", "full cone angle of the middle beam "
                                    "(negative = beam_width_deg)", "as beam_width_deg")
    beam_width_deg_3: float = param(-1.0, "deg", "full cone angle of the backward beam "
                                    "(negative = beam_width_deg)", "as beam_width_deg")
    latency_s: float = param(0.0, "s", "processing delay from the echo to the delivered "
                             "reading; > 0 also adds the two-way travel time (0 = an "
                             "instantaneous reading)", "altimeters: 0.05-0.3 s; project "
                             "default: ideal sensor (0)")
    sound_speed: float = param(1500.0, "m/s", "true speed of sound, for the two-way travel "
                               "time", "sea water, 1450-1550 m/s (Medwin & Clay 1998)")
    sound_speed_scale: float = param(1.0, "1", "assumed / true speed of sound: reported "
                                     "ranges are the true ones times this",
                                     "project default: the sound speed is known (1)")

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
        check_range("beam_width_deg", self.beam_width_deg, 0.0, 90.0, False, True)
        for name in _WIDTH_NAMES:
            value = getattr(self, name)
            check_finite(name, value)
            if value >= 90.0:
                raise ParameterError(name, value, "must be < 90 (negative = beam_width_deg)")
        check_range("latency_s", self.latency_s, 0.0, LATENCY_MAX, False, False)
        check_range("sound_speed", self.sound_speed, 0.0, math.inf)
        check_range("sound_speed_scale", self.sound_speed_scale, 0.0, math.inf)

    @property
    def beam_widths_rad(self) -> tuple[float, float, float]:
        """Each beam's full cone angle (rad); 0 for a ray."""
        return tuple(math.radians(self.beam_width_deg if w < 0 else w)
                     for w in (getattr(self, n) for n in _WIDTH_NAMES))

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
    age: float = 0.0     #: time from the ping to this reading (s): latency + two-way travel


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
        self._cones = tuple(ConeBeam(w) if w > 0.0 else None for w in params.beam_widths_rad)
        self._delayed = params.latency_s > 0.0
        self._scale = params.sound_speed_scale
        self._poses = PoseHistory()
        self.reset()

    def reset(self) -> None:
        """Restore the generator to its seed, forget a stuck reading and the
        pose history of the latency model."""
        self._rng = np.random.Generator(np.random.PCG64(self.params.seed))
        self._stuck_value: float | None = None
        self._poses.clear()
        self._clock = 0.0
        self._travel = 0.0     # two-way travel time of the last ping's longest return (s)

    def _first_return(self, i: int, x, y, z, theta, psi, r_max, origin):
        """Beam ``i``'s first return (m, true range): the ray's or the cone's."""
        ex, ey, ez = beam_direction(self._alphas[i], theta, psi)
        cone = self._cones[i]
        try:
            if cone is None:
                return self.seabed.ray_intersect(x, y, z, ex, ey, ez, r_max, origin)
            return cone.first_return(self.seabed, x, y, z, (ex, ey, ez), psi, r_max, origin)
        except SeabedNoData as e:     # a hole in a survey: no reading is better than a made-up one
            raise SeabedNoData(f"beam {i + 1} ({math.degrees(self._alphas[i]):g}°) from the vehicle at "
                               f"(x={x:.2f}, y={y:.2f}) m reaches {e}") from None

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
        out = [self._first_return(i, x, y, z, theta, psi, r_max, origin) for i in range(3)]
        return out[0], out[1], out[2]

    def measure(self, x: float, y: float, z: float, theta: float, psi: float,
                dt: float = 0.0) -> SounderReading:
        """One ping of the three sounders.

        Parameters
        ----------
        x, y, z : float
            Vehicle position (m, NED): north, east, depth.
        theta, psi : float
            Pitch and heading (rad).
        dt : float
            Time since the previous call (s; 0 on the first): the clock of
            the pose history that a late reading (``latency_s > 0``) is
            measured from.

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
        age = 0.0
        if self._delayed:
            self._clock += dt
            self._poses.add(self._clock, (x, y, z, theta, psi))
            d, v, age = self._late_ranges(r_min, r_max)
        else:
            d = [0.0, 0.0, 0.0]
            v = [False, False, False]
            if h_true > 0.0:
                self._ranges(d, v, x, y, z, theta, psi, origin)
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
                              v[0], v[1], v[2], float(h_true), float(seabed_depth), age)

    def _ranges(self, d, v, x, y, z, theta, psi, origin) -> float:
        """The geometric readings of one pose into ``d``, ``v`` (reported
        ranges: true ones times ``sound_speed_scale``, inside the window);
        returns the longest true range with a return (m, 0 without)."""
        p = self.params
        scale = self._scale
        r_min, r_max = p.range_min, p.range_max
        longest = 0.0
        for i in range(3):
            s = self._first_return(i, x, y, z, theta, psi, r_max / scale, origin)
            if s is not None:
                s_rep = s * scale
                if r_min <= s_rep <= r_max:
                    d[i] = s_rep
                    v[i] = True
                    if s > longest:
                        longest = s
        return longest

    def _late_ranges(self, r_min: float, r_max: float):
        """The reading delivered now: the ping made ``latency_s`` plus the
        two-way travel time of its longest return before the current time,
        at the pose of that time. The travel time depends on the ranges, so
        the ping time is iterated from the last ping's travel time until it
        changes by less than :data:`PING_TIME_TOLERANCE`."""
        p = self.params
        travel = self._travel
        for _ in range(4):
            t_ping = self._clock - p.latency_s - travel
            xp, yp, zp, thp, psp = self._poses.at(t_ping)
            d = [0.0, 0.0, 0.0]
            v = [False, False, False]
            origin = self.seabed.depth_and_gradient(xp, yp)
            longest = 0.0
            if origin[0] - zp > 0.0:
                longest = self._ranges(d, v, xp, yp, zp, thp, psp, origin)
            new = 2.0 * longest / p.sound_speed
            if abs(new - travel) <= PING_TIME_TOLERANCE:
                break
            travel = new
        self._travel = travel
        return d, v, self._clock - t_ping
