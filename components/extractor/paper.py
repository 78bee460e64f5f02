"""The paper's slope extractor, eq (6)-(9): the hit points of one ping's
beams in the track's vertical plane, the altitude, the three slopes, the
selection of eq (9) and the depth command. Signs as in
``docs/conventions.md`` D3-D4; the component that uses them is
:class:`components.extractor.model.TerrainExtractor`."""
from __future__ import annotations

import math

__all__ = ["select_slope", "track_hits", "altitude", "slopes", "depth_command"]


def select_slope(k_ab: float, k_bc: float, k_ac: float):
    """Eq (9): the slope used for delta_h and the paper's case number.

    The conditions are tested in the order eq (9) writes them, with its
    boundaries (``>=``) exactly as printed; the first that holds wins. Eq (9)
    leaves ``k_ab == k_bc <= 0`` uncovered; there all slopes are equal and we
    return ``(k_ab, 6)`` (gentle downhill / flat).

    Returns
    -------
    (k, case) : (float, int)
    """
    if k_ab > k_bc >= 0.0:
        return k_ab, 1          # steep uphill
    if 0.0 >= k_ab > k_bc:
        return k_ab, 6          # gentle downhill
    if k_ab >= 0.0 > k_bc:
        return k_ac, 2          # small-scale sag
    if k_bc >= 0.0 > k_ab:
        return k_ac, 4          # small-scale uplift
    if 0.0 >= k_bc > k_ab:
        return k_bc, 3          # steep downhill
    if k_bc >= k_ab > 0.0:
        return k_bc, 5          # gentle uphill
    return k_ab, 6              # k_ab == k_bc <= 0, not covered by eq (9)


# ------------------------------------------------------------------ eq 6-9
def track_hits(d, idx, alpha, z: float, theta: float):
    """Eq (7): hit points of the beams ``idx`` in the track's vertical plane,
    ``s_i = d_i cos(alpha_i - theta)`` forward of the vehicle and
    ``z_i = z + d_i sin(alpha_i - theta)`` (m, down). The pitch enters with
    the sign of the kinematics, theta nose-up positive (D3: the paper prints
    ``alpha + theta``). Returns ``(s, z)``, lists of 3 (0 for other beams)."""
    s_hit = [0.0, 0.0, 0.0]
    z_hit = [0.0, 0.0, 0.0]
    for i in idx:
        s_hit[i] = d[i] * math.cos(alpha[i] - theta)
        z_hit[i] = z + d[i] * math.sin(alpha[i] - theta)
    return s_hit, z_hit


def altitude(d, idx, alpha, theta: float):
    """Eq (6): altitude ``h = d_i sin(alpha_i - theta)`` (m) from the beam of
    ``idx`` nearest vertical (smallest ``|alpha_i - theta - 90 deg|``).
    Returns ``(h, i)``."""
    ib = min(idx, key=lambda i: abs(alpha[i] - theta - 0.5 * math.pi))
    return d[ib] * math.sin(alpha[ib] - theta), ib


def slopes(idx, s_hit, z_hit, slope_max: float):
    """Eq (8) and the selection of eq (9) on the hit points of the beams
    ``idx`` (A forward, B middle, C back): ``(k_ab, k_bc, k_ac, k, case)``.

    Eq (8) re-signed (D4): slopes of seabed *elevation*, uphill positive,
    ``k_AB = (z_B - z_A) / (s_A - s_B)`` etc. (z is down), each clipped to
    ``+-slope_max``. With two beams the one slope is ``k`` (case 0), with one
    ``k = 0``."""
    def slope(i, j):  # hit i ahead of hit j
        ds = s_hit[i] - s_hit[j]
        if abs(ds) < 1e-9:
            return 0.0
        return _clip((z_hit[j] - z_hit[i]) / ds, slope_max)

    k_ab = k_bc = k_ac = 0.0
    case = 0
    if len(idx) == 3:
        k_ab, k_bc, k_ac = slope(0, 1), slope(1, 2), slope(0, 2)
        k, case = select_slope(k_ab, k_bc, k_ac)
    elif len(idx) == 2:
        i, j = idx
        k = slope(i, j)
        if (i, j) == (0, 1):
            k_ab = k
        elif (i, j) == (1, 2):
            k_bc = k
        else:
            k_ac = k
    else:
        k = 0.0
    return k_ab, k_bc, k_ac, k, case


def depth_command(h: float, k: float, u: float, z: float, h_d: float, T: float):
    """Eq (9) and the command: ``delta_h = u T k``, ``h_e = h_d + delta_h - h``,
    ``z_d = z - h_e`` (m) and its rate ``z_d_rate = -u k`` (m/s: uphill,
    k > 0, is shallower). Returns ``(delta_h, h_e, z_d, z_d_rate)``."""
    delta_h = u * T * k
    h_e = h_d + delta_h - h
    return delta_h, h_e, z - h_e, -u * k


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)
