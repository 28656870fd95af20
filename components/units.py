"""SI unit strings in FMI/Modelica notation, parsed into base-unit exponents.

Grammar (a practical subset of Modelica's unit syntax): factors joined by ``.``,
each a symbol with an optional integer exponent (``m2``, ``s-1``); one ``/``
divides by the rest, which may be parenthesised: ``W/(m.K)``, ``N.m``,
``rad/s2``, ``kg.m2``, ``1/K``. ``""`` and ``"1"`` are dimensionless.

Two units are *the same* only if base exponents, factor and offset all agree,
so ``K`` and ``degC`` are different units (same dimension, different offset).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .errors import PortError

__all__ = ["Unit", "parse_unit", "BASE_UNITS"]

#: FMI 2.0 BaseUnit exponent names, in the order the standard lists them.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _u(factor: float = 1.0, offset: float = 0.0, **exp: int) -> tuple:
    return tuple(exp.get(b, 0) for b in BASE_UNITS), factor, offset


_SYMBOLS: dict[str, tuple] = {
    "kg": _u(kg=1), "g": _u(1e-3, kg=1), "m": _u(m=1), "mm": _u(1e-3, m=1), "km": _u(1e3, m=1),
    "s": _u(s=1), "ms": _u(1e-3, s=1), "min": _u(60.0, s=1), "h": _u(3600.0, s=1),
    "A": _u(A=1), "K": _u(K=1), "degC": _u(1.0, 273.15, K=1), "mol": _u(mol=1), "cd": _u(cd=1),
    "rad": _u(rad=1), "deg": _u(3.141592653589793 / 180.0, rad=1), "sr": _u(),
    "N": _u(kg=1, m=1, s=-2), "J": _u(kg=1, m=2, s=-2), "W": _u(kg=1, m=2, s=-3),
    "Pa": _u(kg=1, m=-1, s=-2), "Hz": _u(s=-1), "1": _u(),
}

_FACTOR = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


@dataclass(frozen=True)
class Unit:
    """A parsed unit: base exponents, factor and offset (value_SI = factor*v + offset)."""

    name: str
    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0

    @property
    def dimensionless(self) -> bool:
        return not any(self.exponents) and self.factor == 1.0 and self.offset == 0.0

    def same_as(self, other: "Unit") -> bool:
        """True when values can be passed across unchanged."""
        return (self.exponents == other.exponents and abs(self.factor - other.factor) <= 1e-12 * abs(self.factor)
                and self.offset == other.offset)

    def base_unit_attrib(self) -> dict[str, str]:
        """Attributes of an FMI 2.0 ``<BaseUnit>`` element."""
        attrib = {b: str(e) for b, e in zip(BASE_UNITS, self.exponents) if e}
        if self.factor != 1.0:
            attrib["factor"] = repr(self.factor)
        if self.offset != 0.0:
            attrib["offset"] = repr(self.offset)
        return attrib


def _product(text: str, unit_name: str) -> tuple[list[int], float, float]:
    exps = [0] * len(BASE_UNITS)
    factor, offset = 1.0, 0.0
    text = text.strip()
    if text.startswith("(") and text.endswith(")"):
        text = text[1:-1]
    for f in text.split("."):
        m = _FACTOR.match(f.strip())
        if f.strip() == "1":
            continue
        if not m or m.group(1) not in _SYMBOLS:
            raise PortError(f"unit {unit_name!r}: unknown unit symbol {f!r}; known: {', '.join(_SYMBOLS)}")
        e = int(m.group(2) or 1)
        sym_exp, sym_factor, sym_offset = _SYMBOLS[m.group(1)]
        exps = [a + e * b for a, b in zip(exps, sym_exp)]
        factor *= sym_factor ** e
        offset = sym_offset  # only meaningful for a lone affine unit such as degC
    return exps, factor, offset


def parse_unit(name: str) -> Unit:
    """Parse a unit string (see module docstring).

    Raises
    ------
    PortError
        For an unknown symbol or a malformed string.
    """
    s = (name or "").strip()
    if s in ("", "1", "-"):
        return Unit(s, (0,) * len(BASE_UNITS))
    if s.count("/") > 1:
        raise PortError(f"unit {name!r}: at most one '/' is allowed")
    num, _, den = s.partition("/")
    e1, f1, o1 = _product(num, name)
    if den:
        e2, f2, _ = _product(den, name)
        return Unit(s, tuple(a - b for a, b in zip(e1, e2)), f1 / f2, 0.0)
    return Unit(s, tuple(e1), f1, o1)
