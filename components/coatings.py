"""Named surface coatings of the truss tubes: solar absorptivity and infrared emissivity.

The thermal component's ``coating`` parameter picks one of :data:`COATINGS`
or ``'custom'``:

``'table4'`` (default)
    The paper's Table 4, ``alpha_s = 0.6``, ``eps = 0.13`` (``alpha_s / eps = 4.6``,
    a bare-metal-like surface); paper runs use it unchanged.
``'white_silicate'``, ``'white_silicone'``, ``'kapton_aluminized'``, ``'black_paint'``
    Beginning-of-life values of real thermal-control finishes, from P. Fortescue,
    G. Swinerd, J. Stark (eds.), *Spacecraft Systems Engineering*, 4th ed., Wiley 2011,
    Table 11.3 (after the NASA/GSFC data of D. G. Gilmore (ed.), *Spacecraft Thermal
    Control Handbook* vol. 1, 2nd ed., Appendix A): white paint, silicate binder (the
    zinc-oxide/potassium-silicate family of Z-93) 0.12 / 0.90; white paint, silicone
    binder (the family of S13G) 0.26 / 0.83; aluminized Kapton, Kapton outside (a
    multilayer-insulation outer wrap) 0.40 / 0.63; black paint, polyurethane
    0.95 / 0.90. Ultraviolet ageing raises the white paints' ``alpha_s`` (the table:
    0.14 and 0.29 after 1000 h), which is not modelled.
``'custom'``
    The ``alpha_s`` and ``eps`` parameters as given.

**Rule for ``alpha_s`` and ``eps``.** They are honoured only with
``coating = 'custom'``. With a named coating they must keep their defaults
(Table 4's values) or equal the coating's; any other value contradicts the
coating and is refused at initialisation with one line naming both
(:func:`coating_optics`). (A parameter is not known to be "set", only its value:
``alpha_s = 0.6`` given explicitly with a named coating is read as the default.)
"""

from __future__ import annotations

from .errors import ParameterError
from .spacecraft import SURFACE

__all__ = ["COATINGS", "COATING_CHOICES", "coating_optics"]

#: ``name: (alpha_s, eps)`` of the named coatings (module docstring for the sources).
COATINGS: dict[str, tuple[float, float]] = {
    "table4": (SURFACE.alpha_s, SURFACE.eps),
    "white_silicate": (0.12, 0.90),
    "white_silicone": (0.26, 0.83),
    "kapton_aluminized": (0.40, 0.63),
    "black_paint": (0.95, 0.90),
}
#: The values of the ``coating`` parameter.
COATING_CHOICES: tuple[str, ...] = (*COATINGS, "custom")


def coating_optics(coating: str, alpha_s: float, eps: float, name: str = "thermal") -> tuple[float, float]:
    """``(alpha_s, eps)`` of ``coating`` given the ``alpha_s``, ``eps`` parameters (module docstring's rule).

    Parameters
    ----------
    coating : str
        One of :data:`COATING_CHOICES`.
    alpha_s, eps : float
        The component's ``alpha_s`` and ``eps`` parameters.
    name : str
        Instance name for the message.

    Raises
    ------
    ParameterError
        Unknown coating, or ``alpha_s``/``eps`` contradicting a named coating.
    """
    if coating == "custom":
        return float(alpha_s), float(eps)
    if coating not in COATINGS:
        raise ParameterError(f"{name}.coating = {coating!r}: expected one of {', '.join(COATING_CHOICES)}")
    a, e = COATINGS[coating]
    for pname, v, default, own in (("alpha_s", alpha_s, SURFACE.alpha_s, a), ("eps", eps, SURFACE.eps, e)):
        if v != default and v != own:
            raise ParameterError(f"{name}.{pname} = {v!r} contradicts coating = {coating!r} ({pname} = {own:g}): "
                                 f"set coating = 'custom' to use alpha_s and eps as given")
    return a, e
