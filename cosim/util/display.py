"""Readable axis scales: values shown in a prefixed unit (µm, mrad, nN.m) chosen from their size."""

from __future__ import annotations

import math

__all__ = ["display_scale", "PREFIXES", "PREFIXABLE"]

#: SI prefixes by power of ten, for values smaller than one unit.
PREFIXES = {0: "", -3: "m", -6: "µ", -9: "n", -12: "p"}
#: Units a prefix can go before (written as the ports write them); others get a power of ten.
PREFIXABLE = frozenset({"m", "rad", "s", "N", "N.m", "N.m.s", "K", "W", "J", "Pa", "m/s", "m/s2", "rad/s",
                        "rad/s2", "W/m2", "N/m", "deg", "deg/s", "N m", "N m s"})


def display_scale(largest: float, unit: str) -> tuple[float, str]:
    """The factor to multiply values by, and the unit they are then in, for a readable axis.

    Values whose largest magnitude is below one unit are shown in the prefixed unit
    that puts it in [1, 1000): 2.3e-7 rad in µrad (0.23), 9e-6 m in µm (9). Units
    that take no prefix (``1``, ``-``, ``kg.m2``, an unknown one) get the power of ten
    instead (``×1e-9 kg.m2``: the values shown are in 1e-9 kg.m2). Values of one unit or more, zero, and non-finite
    largest values are left as they are.

    Parameters
    ----------
    largest : float
        The largest absolute value on the axis.
    unit : str
        The values' unit as the ports declare it (``""``: none declared).

    Returns
    -------
    factor : float
        Multiply the values by this (``10**-e``, a power of ten).
    label : str
        The unit of the multiplied values (``""`` when none is known and no factor).
    """
    if not math.isfinite(largest) or largest <= 0 or largest >= 1:
        return 1.0, unit
    e = max(-12, 3 * math.floor(math.log10(largest) / 3))
    if e == 0:
        return 1.0, unit
    factor = 10.0 ** -e
    if unit in PREFIXABLE:
        return factor, PREFIXES[e] + unit
    return factor, f"×1e{e}" + (f" {unit}" if unit and unit != "-" else "")
