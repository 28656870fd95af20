"""Every parameter of every catalogued model, set to its worst values, in process and as an FMU.

Each parameter port (structural ones too) gets NaN, +-inf, +-1e306, 0, -1, a Boolean where a
number is expected, a text, ``None``, a sequence for a scalar, a vector of the wrong size and
element indices 0 and n + 1 (1-based). Each value goes through a two-step run of a one-member
system, and the run either goes through or ends in a one-line :class:`CosimError` naming the
member (and the parameter, when the value itself is at fault); never a raw exception, a
traceback, a hang or a numpy warning. The in-process master and the FMU master share one type
rule (:func:`components.base.typed_scalar`) and the components' own checks, so they must agree
on every value: both accept it, or both refuse it naming the same member and parameter.

The in-process walk covers every model (seconds). The FMU walk builds each model once per
session (the session's FMU cache) and instantiates it per value: by default the oscillator's
mass and the slew command; every model with ``pytest -m slow``.
"""

from __future__ import annotations

import math
import re
import warnings
from typing import Any

import pytest

from components.base import Port
from cosim import System
from cosim.errors import CosimError
from cosim.registry import registry
from hooptruss.catalog import CATALOG

#: the models whose FMU walk runs by default (small builds); the rest with -m slow
FAST_FMU_MODELS = ("CoupledMass", "SlewCommand")


def hostile_values(p: Port) -> list[tuple[str, Any]]:
    """``(parameter key, value)`` pairs of the worst values for port ``p``."""
    if p.type == "Real":
        base: list[Any] = [math.nan, math.inf, -math.inf, 1e306, -1e306, 0.0, -1.0, True, "1.0", None]
    elif p.type == "Integer":
        base = [1.5, math.nan, 10**30, -1, 0, True, "3", None]
    elif p.type == "Boolean":
        base = [2, 0.5, "true", None]
    else:
        base = [1.0, True, None]
    out = [(p.name, v) for v in base]
    if p.size is None:
        out.append((p.name, [1.0, 2.0]))
    else:
        out += [(p.name, [1.0] * (p.size + 1)), (f"{p.name}[0]", 1.0), (f"{p.name}[{p.size + 1}]", 1.0)]
    return out


def cases(models) -> list[tuple[str, str, Any]]:
    """``(model, key, value)`` for every parameter port of ``models``."""
    out = []
    for model in models:
        comp = registry.model(model).load()()
        for p in comp.ports_of("parameter"):
            out += [(model, k, v) for k, v in hostile_values(p)]
    return out


def outcome(model: str, key: str, value: Any, master: str) -> str | None:
    """``None`` if a two-step run with ``key = value`` goes through, else its one-line error text."""
    s = System(start_time=0.0, stop_time=0.02, macro_step=0.01, name="walk")
    s.add("c", model=model, parameters={key: value})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            ex = s.build(master=master)
            try:
                ex.run()
            finally:
                ex.terminate()
            msg = None
        except CosimError as exc:
            msg = str(exc)
    noise = [str(w.message) for w in caught if issubclass(w.category, (RuntimeWarning, UserWarning))]
    assert not noise, f"{model}.{key} = {value!r} ({master}): warnings {noise[:3]}"
    if msg is not None:
        assert "\n" not in msg and "Traceback" not in msg, msg
        assert len(msg) < 2000, msg[:300]
        assert re.search(r"\bc\b", msg), f"the member is not named: {msg}"
    return msg


def _names_parameter(msg: str, key: str) -> bool:
    base = key.split("[")[0]
    return re.search(rf"\b{re.escape(base)}\b", msg) is not None


ALL = cases(CATALOG)


@pytest.mark.parametrize("model", list(CATALOG))
def test_every_parameter_of_every_model_in_process(model):
    refused = 0
    for m, key, value in (c for c in ALL if c[0] == model):
        msg = outcome(m, key, value, "inprocess")
        if msg is not None:
            refused += 1
            bad_type = isinstance(value, (bool, str, list)) or value is None
            if bad_type or "[" in key:
                assert _names_parameter(msg, key), f"{m}.{key} = {value!r}: {msg}"
    assert refused > 0


def test_every_physical_parameter_states_its_validity_check():
    """Every Real or Integer parameter has a Range or Predicate, every String one a Choice."""
    missing = []
    for model in CATALOG:
        comp = registry.model(model).load()()
        for p in comp.ports_of("parameter"):
            if p.type in ("Real", "Integer", "String") and p.check is None:
                missing.append(f"{model}.{p.name}")
    assert missing == []


def test_a_boolean_is_not_a_real_in_either_master():
    for master in ("inprocess", "fmu"):
        msg = outcome("CoupledMass", "m", True, master)
        assert msg is not None and re.search(r"\bm\b.*expected a Real", msg), (master, msg)


def _compare(model: str) -> None:
    for m, key, value in (c for c in ALL if c[0] == model):
        a = outcome(m, key, value, "inprocess")
        b = outcome(m, key, value, "fmu")
        assert (a is None) == (b is None), f"{m}.{key} = {value!r}: in process {a!r}, FMU {b!r}"
        if a is not None and _names_parameter(a, key):
            assert _names_parameter(b, key), f"{m}.{key} = {value!r}: in process {a!r}, FMU {b!r}"


@pytest.mark.parametrize("model", FAST_FMU_MODELS)
def test_the_fmu_master_agrees_with_the_in_process_master(model):
    _compare(model)


@pytest.mark.slow
@pytest.mark.parametrize("model", [m for m in CATALOG if m not in FAST_FMU_MODELS])
def test_the_fmu_master_agrees_with_the_in_process_master_on_every_model(model):
    _compare(model)
