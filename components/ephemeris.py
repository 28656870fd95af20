"""Low-precision solar ephemeris: the sun's direction and distance from the Earth (Meeus ch. 25).

Model
-----
J. Meeus, *Astronomical Algorithms*, 2nd ed. (Willmann-Bell, 1998), chapter 25
"Solar coordinates", the low-accuracy method (stated accuracy 0.01 deg in
longitude), with ``T`` the Julian centuries of TT (Meeus's TD) from J2000.0,
``T = (JDE - 2451545.0) / 36525``:

* geometric mean longitude ``L0 = 280.46646 + 36000.76983 T + 0.0003032 T^2`` (25.2),
* mean anomaly ``M = 357.52911 + 35999.05029 T - 0.0001537 T^2`` (25.3),
* eccentricity of the Earth's orbit ``e = 0.016708634 - 0.000042037 T - 0.0000001267 T^2`` (25.4),
* equation of the centre
  ``C = (1.914602 - 0.004817 T - 0.000014 T^2) sin M + (0.019993 - 0.000101 T) sin 2M + 0.000289 sin 3M``,
* true longitude ``L0 + C`` (mean equinox of date), true anomaly ``nu = M + C``,
* radius vector ``R = 1.000001018 (1 - e^2) / (1 + e cos nu)`` AU (25.5),
* apparent longitude ``lambda = L0 + C - 0.00569 - 0.00478 sin Omega``,
  ``Omega = 125.04 - 1934.136 T`` (nutation and aberration),
* mean obliquity (22.2, the IAU formula)
  ``eps0 = 23 deg 26' 21.448" - 46.8150" T - 0.00059" T^2 + 0.001813" T^3``,
  and the apparent ``eps = eps0 + 0.00256 cos Omega`` (25.8).

**Frame of the direction** (:func:`sun_direction`). The true longitude is
referred to the standard equinox of J2000.0 by Meeus's correction
``lambda_2000 = (L0 + C) - 0.01397 deg (year - 2000)`` (ch. 25, the
general precession in longitude; ``year - 2000 = 100 T``) and turned into equatorial axes with the
J2000 obliquity ``eps_2000 = 23.4392911 deg`` (the latitude of the sun, below
1", is taken as zero): the unit vector is in the **mean equator and equinox of
J2000** (an Earth-centred inertial frame, GCRF to this accuracy), geometric
(no aberration: 20", below the model's accuracy). The time scale is TT; using
UTC instead (TT - UTC = 69 s) moves the sun by 0.0008 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

__all__ = ["J2000_JD", "DAY_S", "EPS_J2000_DEG", "SunPosition", "julian_date", "sun_position", "sun_direction"]

#: Julian date (TT) of the epoch J2000.0, 2000 January 1.5 TT.
J2000_JD = 2451545.0
#: Seconds per day.
DAY_S = 86400.0
#: Mean obliquity of the ecliptic at J2000.0 (deg), IAU 1976 (Meeus 22.2 at T = 0).
EPS_J2000_DEG = 23.4392911


@dataclass(frozen=True)
class SunPosition:
    """The sun's geocentric coordinates by Meeus ch. 25 (angles in degrees, in [0, 360) for longitudes).

    Attributes
    ----------
    true_longitude : float
        Geometric true longitude, mean equinox of date.
    apparent_longitude : float
        Corrected for nutation and aberration, true equinox of date.
    distance_au : float
        Radius vector ``R`` (AU).
    mean_obliquity, apparent_obliquity : float
        ``eps0`` and ``eps``.
    right_ascension, declination : float
        Apparent, true equator and equinox of date (eq. 25.6, 25.7).
    """

    true_longitude: float
    apparent_longitude: float
    distance_au: float
    mean_obliquity: float
    apparent_obliquity: float
    right_ascension: float
    declination: float


def _check_jd(jd: float, owner: str) -> float:
    try:
        v = float(jd)
    except (TypeError, ValueError):
        raise ParameterError(f"{owner} = {jd!r}: expected a finite Julian date (TT, days)") from None
    # 0.01 deg is stated for the years about 1900-2100; the polynomials stay sane for a few millennia
    if not (math.isfinite(v) and abs(v - J2000_JD) <= 36525.0 * 30):
        raise ParameterError(f"{owner} = {jd!r}: expected a finite Julian date (TT, days) within 3000 years "
                             f"of J2000.0 ({J2000_JD})")
    return v


def julian_date(year: int, month: int, day: float) -> float:
    """Julian date of a Gregorian calendar date, ``day`` with its fraction (Meeus eq. 7.1).

    Parameters
    ----------
    year, month : int
        Gregorian calendar (dates after 1582 October 15).
    day : float
        Day of the month with its fraction (``13.0`` is the 13th at 0 h).
    """
    y, m = int(year), int(month)
    if m <= 2:
        y, m = y - 1, m + 12
    a = y // 100
    b = 2 - a + a // 4
    return math.floor(365.25 * (y + 4716)) + math.floor(30.6001 * (m + 1)) + float(day) + b - 1524.5


def sun_position(jd_tt: float) -> SunPosition:
    """The sun's coordinates at the Julian date ``jd_tt`` (TT), Meeus ch. 25 low-accuracy method.

    Parameters
    ----------
    jd_tt : float
        Julian ephemeris date (TT).

    Returns
    -------
    SunPosition

    Raises
    ------
    ParameterError
        A non-finite date or one more than 3000 years from J2000.0.
    """
    jd = _check_jd(jd_tt, "sun_position.jd_tt")
    T = (jd - J2000_JD) / 36525.0
    L0 = 280.46646 + T * (36000.76983 + 0.0003032 * T)                       # (25.2)
    M = 357.52911 + T * (35999.05029 - 0.0001537 * T)                        # (25.3)
    e = 0.016708634 - T * (0.000042037 + 0.0000001267 * T)                   # (25.4)
    Mr = math.radians(M)
    C = ((1.914602 - T * (0.004817 + 0.000014 * T)) * math.sin(Mr)
         + (0.019993 - 0.000101 * T) * math.sin(2.0 * Mr) + 0.000289 * math.sin(3.0 * Mr))
    true_lon = L0 + C
    nu = math.radians(M + C)
    R = 1.000001018 * (1.0 - e * e) / (1.0 + e * math.cos(nu))              # (25.5)
    omega = math.radians(125.04 - 1934.136 * T)
    app_lon = true_lon - 0.00569 - 0.00478 * math.sin(omega)
    eps0 = 23.0 + 26.0 / 60.0 + (21.448 - T * (46.8150 + T * (0.00059 - 0.001813 * T))) / 3600.0  # (22.2)
    eps = eps0 + 0.00256 * math.cos(omega)                                   # (25.8)
    lam, er = math.radians(app_lon), math.radians(eps)
    ra = math.degrees(math.atan2(math.cos(er) * math.sin(lam), math.cos(lam))) % 360.0   # (25.6)
    dec = math.degrees(math.asin(math.sin(er) * math.sin(lam)))                         # (25.7)
    return SunPosition(true_lon % 360.0, app_lon % 360.0, R, eps0, eps, ra, dec)


def sun_direction(jd_tt: float) -> tuple[np.ndarray, float]:
    """Unit direction Earth -> sun in the mean equator and equinox of J2000, and the distance in AU.

    Parameters
    ----------
    jd_tt : float
        Julian ephemeris date (TT).

    Returns
    -------
    direction : ndarray (3,)
        ``(cos l, cos e sin l, sin e sin l)`` with ``l`` the true longitude
        referred to J2000.0 and ``e = EPS_J2000_DEG`` (module docstring).
    distance_au : float
    """
    p = sun_position(jd_tt)
    years = (float(jd_tt) - J2000_JD) / 365.25
    lam = math.radians(p.true_longitude - 0.01397 * years)
    er = math.radians(EPS_J2000_DEG)
    return np.array([math.cos(lam), math.cos(er) * math.sin(lam), math.sin(er) * math.sin(lam)]), p.distance_au
