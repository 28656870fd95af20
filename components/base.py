"""Typed-port component models: the bottom layer of the toolkit.

A :class:`Component` declares its ports (parameters, inputs, outputs) as
:class:`Port` objects and advances itself with :meth:`Component.step`. It knows
nothing of FMI, files or logging, so its physics can be unit-tested directly.

Life cycle, mirrored by every master and by the FMU adapter::

    c = Thermal(n_bays=16)            # structural parameters fix the port shapes
    c.set("alpha_s", 0.6)             # tunable-before-init parameters, validated
    c.initialize(t0)                  # derived data, initial outputs
    c.set("sun_dir", [0, 0, 1])       # inputs, held over the step
    c.step(t, h)                      # advance t -> t + h, outputs updated
    s = c.get_state(); c.set_state(s) # complete internal state

All port values live in one dictionary of numpy arrays (vectors) and Python
scalars, readable as :attr:`Component.values` (the FMU adapter and the in-process
master move values through it without a copy); the mutable internal state a
component needs beyond its ports lives in ``self.state`` (a dict of
arrays/scalars) so that :meth:`get_state` can capture everything with a deep copy.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterable, Mapping

import numpy as np

from .errors import ComponentError, CosimError, ParameterError, PortError, StepError

__all__ = [
    "Port",
    "Range",
    "Choice",
    "Predicate",
    "Component",
    "state_copy",
    "parameter",
    "input_port",
    "output_port",
    "CAUSALITIES",
    "TYPES",
    "element_name",
    "split_element",
    "STEP_RTOL",
    "same_step",
    "typed_scalar",
    "substep_count",
    "MAX_SUBSTEPS",
    "TypeRule",
    "short_repr",
    "INT_MAX",
]

CAUSALITIES = ("parameter", "input", "output")
_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<i>[0-9]+)\]$")


def element_name(base: str, index: int) -> str:
    """FMI structured name of element ``index`` (1-based) of vector ``base``: ``base[index]``."""
    return f"{base}[{index}]"


def split_element(name: str) -> tuple[str, int | None]:
    """Inverse of :func:`element_name`: ``"x[3]"`` -> ``("x", 3)``; a plain name -> ``(name, None)``.

    Only a trailing ``[digits]`` is an index (``a[1].b`` and ``x[]`` are plain names).
    """
    m = _ELEMENT.match(name)
    if m is None:
        return name, None
    return m.group("base"), int(m.group("i"))

#: Relative tolerance within which two communication step sizes are the same step.
#: Masters such as fmpy and libcosim pass ``t(n+1) - t(n)``, which differs from the
#: nominal step in its last digits (about ``eps * t / h`` relative); a cache keyed
#: on the exact step would recompute at every such change.
STEP_RTOL = 1e-9


def same_step(a: float, b: float, rtol: float = STEP_RTOL) -> bool:
    """Whether step sizes ``a`` and ``b`` agree to ``rtol`` (relative): reuse a per-step cache."""
    return abs(a - b) <= rtol * max(abs(a), abs(b))


TYPES = ("Real", "Integer", "Boolean", "String")
_FLOAT = np.dtype(float)
#: numpy dtype kinds whose arrays need no element-wise type check for a vector port of each type
_NATIVE = {"Real": "fiu", "Integer": "iu", "Boolean": "b"}
_PY_TYPES: dict[str, type] = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


#: The largest magnitude of an Integer port: FMI's Integer is a 32-bit int (both masters refuse more).
INT_MAX = 2**31 - 1


class TypeRule(ValueError):
    """A value that breaks :func:`typed_scalar`'s type rule: ``expected`` and what was ``got``."""

    def __init__(self, expected: str, got: str) -> None:
        super().__init__(f"{expected}, got {got}")
        self.expected = expected
        self.got = got


def typed_scalar(type_name: str, x: Any, int_max: int | None = INT_MAX) -> Any:
    """``x`` as a scalar of FMI type ``type_name``: the one type rule of both masters.

    The in-process master (:meth:`Port.coerce`) and the FMU master
    (:func:`cosim.slaves.fmu.start_value`) both go through it, so a value is
    refused by both or by neither:

    * ``Real``: a Python or numpy number, not a Boolean and not a text
      (``True`` is not 1.0, ``"1.0"`` is not parsed);
    * ``Integer`` (and FMI ``Enumeration``): an integer, or an integral finite
      float, within the 32-bit range of FMI's Integer;
    * ``Boolean``: ``True``/``False`` or the integers 0 and 1 (FMI's fmi2Boolean);
    * ``String``: a ``str``.

    Parameters
    ----------
    type_name : {'Real', 'Integer', 'Enumeration', 'Boolean', 'String'}
    x : Any
        The value given.
    int_max : int, optional
        The largest magnitude of an Integer (default: FMI 2.0's 32-bit Integer; ``None``: no
        bound, for FMI 3.0's sized integers, which the FMU checks itself).

    Returns
    -------
    float, int, bool or str
        The value in storage form.

    Raises
    ------
    TypeRule
        A ``ValueError`` whose text is ``"expected a Real, got the Boolean True"``; its
        ``expected`` and ``got`` attributes hold the two halves.
    """
    if type_name == "String":
        if isinstance(x, str):
            return x
        raise TypeRule("expected a String", f"{type(x).__name__}")
    art = "an" if type_name[0] in "IE" else "a"
    if isinstance(x, (str, bytes)):
        raise TypeRule(f"expected {art} {type_name}", f"the text {_short(x)}")
    if type_name == "Boolean":
        if isinstance(x, (bool, np.bool_)):
            return bool(x)
        if isinstance(x, (int, np.integer)) and x in (0, 1):
            return bool(x)
        raise TypeRule("expected a Boolean (true or false)", f"{_short(x)}")
    if isinstance(x, (bool, np.bool_)):
        raise TypeRule(f"expected {art} {type_name}", f"the Boolean {x!r} (a Boolean is not a number)")
    if not isinstance(x, (int, float, np.integer, np.floating)):
        raise TypeRule(f"expected {art} {type_name}", f"{_short(x)}")
    if type_name == "Real":
        try:
            return float(x)
        except OverflowError:  # an int beyond the float range
            raise TypeRule("expected a Real", f"{_short(int(x))} (beyond the float range)") from None
    if isinstance(x, (float, np.floating)) and not (math.isfinite(x) and float(x).is_integer()):
        raise TypeRule(f"expected {art} {type_name}", f"{_short(x)}")
    if int_max is not None and abs(int(x)) > int_max:
        raise TypeRule(f"expected {art} {type_name} of at most {int_max} in magnitude", f"{_short(x)}")
    return int(x)


# --------------------------------------------------------------------------- sub-steps
#: The most internal sub-steps a component takes in one step. A parameter out of scale (a
#: conductivity of 1e306, a max_substep of 1e-300) would otherwise make one step run for ever.
MAX_SUBSTEPS = 10**6


def substep_count(span: float, dt_max: float, owner: str, hint: str) -> int:
    """``max(1, ceil(span / dt_max - 1e-9))`` equal sub-steps for a step of ``span`` seconds.

    Parameters
    ----------
    span, dt_max : float
        The step (s) and the largest sub-step (s).
    owner : str
        The component, named in the message.
    hint : str
        Which parameters set ``dt_max`` (the message's advice).

    Raises
    ------
    StepError
        More than :data:`MAX_SUBSTEPS` sub-steps (or a non-finite count): one line naming the
        component, the counts and ``hint``.
    """
    n = span / dt_max - 1e-9
    if not n <= MAX_SUBSTEPS:  # also NaN
        raise StepError(f"{owner}: a step of {span:.9g} s would take {n:.3g} internal sub-steps of at most "
                        f"{dt_max:.3g} s (more than {MAX_SUBSTEPS}); {hint}")
    return max(1, math.ceil(n))


# --------------------------------------------------------------------------- floating point
# A step and an initialisation run with numpy's floating-point errors raised (overflow, invalid
# operation, division by zero; underflow stays silent): a diverging run ends in the one-line
# StepError naming the component and the time, not in RuntimeWarning lines on stderr. numpy keeps
# its error state in a context variable; setting it directly costs a fraction of np.errstate's
# few microseconds, which would be paid on every step.
try:
    from numpy._core._ufunc_config import _extobj_contextvar as _FP_VAR

    with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
        _FP_RAISE = _FP_VAR.get()
except (ImportError, AttributeError):  # another numpy: the public, slower way
    _FP_VAR = None


def _fp_raise() -> Any:
    """Make numpy raise FloatingPointError in this context; returns what :func:`_fp_restore` takes."""
    if _FP_VAR is not None:
        return _FP_VAR.set(_FP_RAISE)
    return np.seterr(over="raise", invalid="raise", divide="raise", under="ignore")


def _numerical(exc: BaseException) -> str:
    """A numerical exception's text on one line (``math.exp``'s OverflowError says ``(34, '...')``)."""
    if isinstance(exc, OverflowError) and len(exc.args) == 2:
        return f"overflow ({exc.args[1]})"
    text = " ".join(str(exc).split())
    return text if isinstance(exc, FloatingPointError) else f"{type(exc).__name__}: {text}"


def _fp_restore(token: Any) -> None:
    """Undo :func:`_fp_raise`."""
    if _FP_VAR is not None:
        _FP_VAR.reset(token)
    else:
        np.seterr(**token)


# --------------------------------------------------------------------------- validators
@dataclass(frozen=True)
class Range:
    """Allowed interval for a numeric parameter (applies element-wise to vectors).

    Parameters
    ----------
    lo, hi : float, optional
        Bounds; ``None`` means unbounded.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def ok(self, value: Any) -> bool:
        """Whether ``value`` (scalar or array, element-wise) lies in the interval."""
        a = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(a)):
            return False
        if self.lo is not None:
            if np.any(a <= self.lo) if self.lo_open else np.any(a < self.lo):
                return False
        if self.hi is not None:
            if np.any(a >= self.hi) if self.hi_open else np.any(a > self.hi):
                return False
        return True

    def describe(self) -> str:
        """What is expected, for error messages."""
        left = "(" if (self.lo_open or self.lo is None) else "["
        right = ")" if (self.hi_open or self.hi is None) else "]"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"a finite number in {left}{lo}, {hi}{right}"


@dataclass(frozen=True)
class Choice:
    """Allowed set of values (typically strings)."""

    options: tuple

    def ok(self, value: Any) -> bool:
        """Whether ``value`` is one of the options."""
        return value in self.options

    def describe(self) -> str:
        """What is expected, for error messages."""
        return "one of " + ", ".join(repr(o) for o in self.options)


@dataclass(frozen=True)
class Predicate:
    """Arbitrary check with a human-readable statement of what is expected."""

    fn: Callable[[Any], bool]
    text: str

    def ok(self, value: Any) -> bool:
        """Whether the predicate holds for ``value`` (False if it cannot be evaluated, or overflows)."""
        token = _fp_raise()  # a norm of 1e306 overflows: not valid, and no RuntimeWarning
        try:
            return bool(self.fn(value))
        except Exception:  # a predicate that cannot evaluate means "not valid"
            return False
        finally:
            _fp_restore(token)

    def describe(self) -> str:
        """What is expected, for error messages."""
        return self.text


Validator = Range | Choice | Predicate


# --------------------------------------------------------------------------- ports
@dataclass(frozen=True)
class Port:
    """One typed port of a component.

    Parameters
    ----------
    name : str
        Identifier (``[A-Za-z_][A-Za-z0-9_]*``). Vector elements become FMI
        scalar variables ``name[1]`` .. ``name[n]``.
    causality : {'parameter', 'input', 'output'}
    type : {'Real', 'Integer', 'Boolean', 'String'}
    size : int or None
        ``None`` for a scalar, ``n >= 1`` for a fixed-length vector.
    unit : str
        SI unit in FMI/Modelica notation (``"K"``, ``"rad/s"``, ``"N.m"``,
        ``"kg.m2"``); ``""`` for dimensionless or non-numeric.
    description : str
    start : scalar or sequence
        Start value (a scalar is broadcast over a vector port).
    check : Range, Choice or Predicate, optional
        Validator applied whenever a parameter is set.
    structural : bool
        A structural parameter fixes port sizes or model topology; it can only
        be given to the constructor (for an FMU: at build time).
    """

    name: str
    causality: str
    type: str = "Real"
    size: int | None = None
    unit: str = ""
    description: str = ""
    start: Any = 0.0
    check: Validator | None = None
    structural: bool = False

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"port name {self.name!r} is not an identifier")
        if self.causality not in CAUSALITIES:
            raise ValueError(f"port {self.name!r}: causality must be one of {CAUSALITIES}")
        if self.type not in TYPES:
            raise ValueError(f"port {self.name!r}: type must be one of {TYPES}")
        if self.size is not None and (not isinstance(self.size, int) or self.size < 1):
            raise ValueError(f"port {self.name!r}: size must be None or a positive int")
        if self.structural and self.causality != "parameter":
            raise ValueError(f"port {self.name!r}: only parameters can be structural")

    @property
    def n(self) -> int:
        """Number of scalar elements (1 for a scalar)."""
        return 1 if self.size is None else self.size

    def scalar_names(self) -> list[str]:
        """FMI scalar variable names in structured naming convention."""
        if self.size is None:
            return [self.name]
        return [element_name(self.name, i + 1) for i in range(self.size)]

    def coerce(self, value: Any, owner: str = "component") -> Any:
        """Convert ``value`` to this port's storage form or raise :class:`PortError`."""
        if self.size is None:
            if isinstance(value, np.ndarray) and value.size == 1:
                value = value.reshape(()).item()
            if isinstance(value, (list, tuple, np.ndarray)):
                if self.type == "String":
                    raise PortError(f"{owner}.{self.name}: expected a String, got {type(value).__name__}")
                raise PortError(f"{owner}.{self.name}: expected a scalar {self.type}, got a sequence")
            try:
                return typed_scalar(self.type, value)
            except ValueError as exc:
                raise PortError(f"{owner}.{self.name}: {exc}") from None
        dtype = {"Real": float, "Integer": np.int64, "Boolean": bool, "String": object}[self.type]
        bad = PortError(f"{owner}.{self.name}: expected {self.size} values of type {self.type}")
        try:
            if self.type == "Integer":
                f = np.array(value, dtype=float)  # fractions must not be truncated
                if not np.all(np.isfinite(f)) or np.any(f != np.round(f)) or np.any(np.abs(f) > INT_MAX):
                    raise bad
                a = np.array(value, dtype=dtype)
            else:
                a = np.array(value, dtype=dtype)
        except (TypeError, ValueError, OverflowError):
            raise bad from None
        if self.type == "String" and not all(isinstance(x, str) for x in a.ravel()):
            raise bad  # an object array takes anything
        if self.type != "String" and not (isinstance(value, np.ndarray) and value.dtype.kind in _NATIVE[self.type]):
            # one rule with the scalars (typed_scalar): a Boolean is no number, a text no Boolean
            # (np.array("False", dtype=bool) is True), a Boolean element takes only 0 and 1 besides
            try:
                elements = np.ravel(np.array(value, dtype=object))
                for x in elements:
                    typed_scalar(self.type, x)
            except ValueError as exc:
                raise PortError(f"{owner}.{self.name}: expected {self.size} values of type {self.type} ({exc})") \
                    from None
        if a.ndim == 0:
            # a list, not np.full: np.full goes through numpy's string type for a str, which drops
            # trailing NUL characters ('\x00' became '')
            a = np.array([a.item()] * self.size, dtype=dtype)
        if a.shape != (self.size,):
            raise PortError(
                f"{owner}.{self.name}: expected a vector of length {self.size}, got shape {a.shape}"
            )
        return a

    def start_value(self) -> Any:
        """The start value in storage form (vector ports: an array of ``size``)."""
        return self.coerce(self.start, "start")


def parameter(name: str, start: Any, unit: str = "", description: str = "", *,
              type: str = "Real", size: int | None = None, check: Validator | None = None,
              structural: bool = False) -> Port:
    """Shorthand for a parameter :class:`Port`."""
    return Port(name, "parameter", type, size, unit, description, start, check, structural)


def input_port(name: str, unit: str = "", description: str = "", *, start: Any = 0.0,
               type: str = "Real", size: int | None = None) -> Port:
    """Shorthand for an input :class:`Port`."""
    return Port(name, "input", type, size, unit, description, start)


def output_port(name: str, unit: str = "", description: str = "", *, start: Any = 0.0,
                type: str = "Real", size: int | None = None) -> Port:
    """Shorthand for an output :class:`Port`."""
    return Port(name, "output", type, size, unit, description, start)


# --------------------------------------------------------------------------- component

_IMMUTABLE = (int, float, complex, bool, str, bytes, type(None), np.generic)
_SCALARS = frozenset((int, float, bool, str, type(None), np.float64))


def state_copy(obj: Any, memo: dict[int, Any] | None = None) -> Any:
    """A deep copy of a component state, fast for what states hold.

    Dicts, lists and tuples are rebuilt, numpy arrays copied, immutable scalars
    shared; anything else goes to :func:`copy.deepcopy`. Objects reached twice
    stay shared in the copy, as with :func:`copy.deepcopy` (one memo for both).
    Saving and restoring states is on the path of every iterated step (implicit
    coupling, step rejection), where ``copy.deepcopy``'s generality cost a third
    of the run.
    """
    if isinstance(obj, _IMMUTABLE):
        return obj
    if memo is None:
        memo = {}
    key = id(obj)
    if key in memo:
        return memo[key]
    out: Any
    if type(obj) is np.ndarray:
        out = obj.copy() if obj.dtype != object else copy.deepcopy(obj, memo)
    elif type(obj) is dict:
        out = {}
        memo[key] = out
        for k, v in obj.items():
            tv = type(v)
            if tv in _SCALARS:
                out[k] = v
            elif tv is np.ndarray and v.dtype != object and id(v) not in memo:
                out[k] = memo[id(v)] = v.copy()
            else:
                out[k] = state_copy(v, memo)
        return out
    elif type(obj) is list:
        if all(type(v) in _SCALARS for v in obj):
            out = obj.copy()
        else:
            out = []
            memo[key] = out
            out.extend(state_copy(v, memo) for v in obj)
            return out
    elif type(obj) is tuple:
        out = obj if all(type(v) in _SCALARS for v in obj) else tuple(state_copy(v, memo) for v in obj)
    else:
        out = copy.deepcopy(obj, memo)
    memo[key] = out
    return out

class Component:
    """Base class of every component model.

    Subclasses set the class attributes :attr:`model_name` and
    :attr:`model_description`, implement :meth:`declare_ports` (which may use
    the structural parameters in ``self.structural``), and override
    :meth:`on_initialize` and :meth:`on_step`. Inside those, read values with
    ``self[name]`` and write outputs with ``self[name] = value``; keep every
    other mutable quantity in ``self.state``.

    Parameters
    ----------
    instance_name : str, optional
        Name used in error messages (defaults to the model name).
    **params
        Parameter values (structural ones included); unknown names are an
        error listing the valid ones.

    Attributes
    ----------
    values : Mapping[str, Any]
        The current value of every port by name: the component's own storage,
        not a copy. A vector port's value is a 1-D numpy array of the port's
        size (float64 for Real, int64 for Integer, bool for Boolean, object for
        String), a scalar port's a Python ``float``, ``int``, ``bool`` or
        ``str``. It is for code that moves values every step without
        allocating (the FMU adapter, the in-process master); everything else
        uses :meth:`get` and :meth:`set`. The rules:

        * read-only as a mapping: store a new value with :meth:`put` (storage
          form, unchecked) or :meth:`set` (validated), never by assigning an
          entry;
        * a vector port's array may be written in place (``values[name][i] =
          x``, ``values[name][:] = a``) for an input: no coercion, no
          validation, no :meth:`on_parameter` hook, so the writer supplies
          values the array's dtype holds and sets parameters with :meth:`set`;
        * entries and the mapping are replaced, not updated: :meth:`put`,
          :meth:`set` and ``self[name] = value`` store a new array, and
          :meth:`set_state` a new mapping. Read ``component.values[name]`` at
          each use; a mapping or an array kept from an earlier call may no
          longer be the component's. An array read is the live one: copy it
          to keep it.

        A plain attribute (the same dict as the private ``_values``, rebound
        with it), not a property: the FMU adapter reads it on every FMI get and
        set call, and a property costs a Python call per read (about 50 ns on
        CPython 3.11) where an attribute costs nothing more than ``_values``.
    """

    #: The current port values by name (see the class docstring for its aliasing rules).
    values: Mapping[str, Any]

    model_name: ClassVar[str] = "Component"
    model_description: ClassVar[str] = ""
    #: Default experiment written into the FMU: (start, stop, step).
    default_experiment: ClassVar[tuple[float, float, float]] = (0.0, 1.0, 1e-2)
    #: Structural parameters with their defaults (they fix port shapes).
    structural_defaults: ClassVar[Mapping[str, Any]] = {}
    #: True when :meth:`on_step` uses the time derivatives of its Real inputs
    #: (:meth:`set_input_derivative`, :meth:`input_derivative`): over a step from ``t`` it then
    #: integrates the inputs ``u(s) = u + u' (s - t) + u'' (s - t)^2 / 2 ...`` instead of holding
    #: ``u`` (FMI 2.0 ``canInterpolateInputs``).
    interpolates_inputs: ClassVar[bool] = False
    #: The highest input derivative order :meth:`on_step` uses (with :attr:`interpolates_inputs`).
    input_derivative_order: ClassVar[int] = 1
    #: Outputs that hold their value over a step by construction (the command of a sampled-data
    #: law, a mean over the step, a value a neighbour consumes with its mean rate): FMI
    #: variability ``discrete``, never extrapolated by a master.
    held_outputs: ClassVar[frozenset[str]] = frozenset()
    #: The inputs each output's value in Initialization Mode depends on: output -> input names,
    #: what :meth:`on_initialize` reads (whatever the parameters; a vector port stands for all its
    #: elements); an output left out depends on no input. None: every output on every input. An
    #: FMU writes it into its ``<InitialUnknowns>`` (fmus/model_structure.py). After
    #: initialisation no output depends on an input directly: outputs change in steps only.
    initial_dependencies: ClassVar[Mapping[str, tuple[str, ...]] | None] = None

    @classmethod
    def split_structural(cls, params: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        """Split parameter values into ``(structural, the rest)``.

        Structural values are given to the constructor (or baked into an FMU);
        the rest are set before initialisation. Element names (``x[2]``) of a
        structural parameter count as structural.
        """
        structural, rest = {}, {}
        for k, v in params.items():
            (structural if split_element(k)[0] in cls.structural_defaults else rest)[k] = v
        return structural, rest

    @classmethod
    def canonical_structural(cls, values: Mapping[str, Any], owner: str | None = None) -> dict[str, Any]:
        """Structural values with the defaults filled in, each converted to its default's type.

        Structural parameters fix port sizes and name FMU builds, so they are
        strict: an Integer one takes a Python or numpy integer only (not
        ``16.0``, ``"16"`` or ``True``), a Boolean one a bool, a String one a
        str, a Real one a finite number. Equal values give equal results (the
        FMU cache keys on them).

        Raises
        ------
        ParameterError
            One line naming each bad parameter and what was expected.
        ComponentError
            A name that is not a structural parameter (element names included).
        """
        owner = owner or cls.model_name
        unknown = [k for k in values if k not in cls.structural_defaults]
        if unknown:
            raise ComponentError(
                f"{owner}: {', '.join(map(repr, unknown))} {'is not a structural parameter' if len(unknown) == 1 else 'are not structural parameters'}"
                f"; structural parameters are: {', '.join(cls.structural_defaults) or '(none)'}"
                + (" (a structural parameter is set whole, not by element)"
                   if any(split_element(str(k))[1] is not None for k in unknown) else ""))
        out, problems = {}, []
        for k, default in cls.structural_defaults.items():
            try:
                out[k] = _structural_value(values.get(k, default), default, f"{owner}.{k}")
            except ParameterError as exc:
                problems.append(str(exc))
        if problems:
            raise ParameterError("; ".join(problems))
        return out

    def __init__(self, instance_name: str | None = None, **params: Any) -> None:
        self.instance_name = instance_name or self.model_name
        struct_given = {k: v for k, v in params.items() if k in self.structural_defaults}
        self.structural: dict[str, Any] = self.canonical_structural(struct_given, self.instance_name)
        self.check_structural()  # bounds, before declare_ports sizes anything by them
        ports = list(self.declare_ports())
        names = [p.name for p in ports]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ComponentError(f"{self.instance_name}: duplicate port names {sorted(dup)}")
        self._ports: dict[str, Port] = {p.name: p for p in ports}
        stray = sorted(n for n in self.held_outputs if n not in self._ports or self._ports[n].causality != "output")
        if stray:
            raise ComponentError(f"{self.instance_name}: held_outputs {', '.join(map(repr, stray))} "
                                 f"{'is not an output port' if len(stray) == 1 else 'are not output ports'}")
        for k in self.structural:
            if k not in self._ports:
                raise ComponentError(
                    f"{self.instance_name}: structural parameter {k!r} must also be declared as a port"
                )
        self._values: dict[str, Any] = {}
        self.values = self._values  # the public name of the same dict (rebound together)
        #: (input, order) -> its time derivative for the next step (see set_input_derivative)
        self._input_derivatives: dict[tuple[str, int], Any] = {}
        self.state: dict[str, Any] = {}
        self.initialized = False
        problems = []
        for p in ports:
            if p.causality == "parameter" and p.name in self.structural:
                val = self.structural[p.name]
            else:
                val = p.start
            try:
                self._values[p.name] = p.coerce(val, self.instance_name)
                if p.causality == "parameter":
                    self._check_parameter(p, self._values[p.name])
            except (PortError, ParameterError) as exc:
                problems.append(str(exc))
        for k, v in params.items():
            if k in self.structural:
                continue
            try:
                self.set(k, v)
            except (PortError, ParameterError, ComponentError) as exc:
                problems.append(str(exc))
        if problems:
            raise ParameterError("; ".join(problems))
        for k in self.structural:
            self.structural[k] = self._values[k]

    # ---------------------------------------------------------------- to override
    def check_structural(self) -> None:
        """Raise :class:`ParameterError` if ``self.structural`` is out of range (default: nothing).

        Called before :meth:`declare_ports`, with values already of the right
        type (:meth:`canonical_structural`): the place for upper bounds that keep
        port sizes and memory finite.
        """

    def declare_ports(self) -> Iterable[Port]:
        """Return every port; may depend on ``self.structural``."""
        return ()

    @classmethod
    def unused_inputs(cls, parameters: Mapping[str, Any]) -> dict[str, str]:
        """Inputs that the model does not use with these parameter values, each with the reason.

        A system refuses, at build, a connection into one of them (one line naming the input
        and the reason): a value the model would silently not apply, or apply against its own
        assumptions, is a configuration mistake. Default: none.

        Parameters
        ----------
        parameters : Mapping[str, Any]
            The parameter values the system gives the member (absent ones take their start).
        """
        return {}

    def on_initialize(self, t0: float) -> None:
        """Compute derived data from parameters, set state and initial outputs.

        A function of the parameters, the inputs and ``t0`` alone: a master may
        initialise again in Initialization Mode after setting other inputs (to
        read the initial outputs they give), and the result must then be what
        one call with those inputs gives.
        """

    def on_step(self, t: float, h: float) -> None:
        """Advance internal state from ``t`` to ``t + h`` with inputs held (or, for a component that
        :attr:`interpolates_inputs`, following their derivatives: :meth:`input_derivative`)."""
        raise NotImplementedError

    def on_parameter(self, name: str, value: Any) -> None:
        """Hook called after a parameter changes (default: nothing)."""

    # ---------------------------------------------------------------- ports
    @property
    def ports(self) -> dict[str, Port]:
        """Ports by name, in declaration order."""
        return self._ports

    def ports_of(self, causality: str) -> list[Port]:
        """Ports of one causality, in declaration order."""
        return [p for p in self._ports.values() if p.causality == causality]

    def port(self, name: str) -> Port:
        """The port ``name``; unknown names raise a :class:`PortError` listing the valid ones."""
        try:
            return self._ports[name]
        except KeyError:
            raise PortError(
                f"{self.instance_name}: no port {name!r}; ports are: {', '.join(self._ports)}"
            ) from None

    def __getitem__(self, name: str) -> Any:
        try:
            return self._values[name]
        except KeyError:
            self.port(name)
            raise

    def __setitem__(self, name: str, value: Any) -> None:
        # internal write (outputs from on_step / on_initialize), no causality check. A float64
        # array of the port's shape or a float for a scalar Real is already in storage form: a
        # copy, not a coercion (Port.coerce costs a few microseconds per call)
        p = self._ports.get(name)
        if p is None:
            self._values[name] = value
        elif type(value) is np.ndarray and p.type == "Real" and value.dtype == _FLOAT \
                and value.shape == (p.size,):
            self._values[name] = value.copy()
        elif type(value) is float and p.type == "Real" and p.size is None:
            self._values[name] = value
        else:
            self._values[name] = p.coerce(value, self.instance_name)

    def put(self, name: str, value: Any) -> None:
        """Store a port value already in storage form: no coercion, no copy, no check.

        For the hot paths: an output computed in ``on_step``, or an input the FMU
        adapter or a master has already converted (a scalar input; vector inputs are
        written in place into :attr:`values`). ``value`` must be what
        :meth:`Port.coerce` would return (a fresh float64 array of the port's shape for
        a vector Real port, a ``float``/``int``/``bool``/``str`` for a scalar) and must
        not be modified afterwards (it is stored as it is, and replaces the entry of
        :attr:`values`). Parameters and values not known to be valid go through
        :meth:`set`; ``self[name] = value`` coerces (and copies) anything else.
        """
        self._values[name] = value

    def get(self, name: str) -> Any:
        """Value of a port (a copy for vectors)."""
        self.port(name)
        v = self._values[name]
        return v.copy() if isinstance(v, np.ndarray) else v

    def set(self, name: str, value: Any) -> None:
        """Set a parameter or input from outside, with validation.

        Raises
        ------
        PortError
            Unknown port, output port, wrong type or shape.
        ParameterError
            Parameter value outside its allowed values, or a structural
            parameter changed after construction.
        """
        p = self.port(name)
        if p.causality == "output":
            raise PortError(f"{self.instance_name}.{name}: is an output and cannot be set")
        v = p.coerce(value, self.instance_name)
        if p.causality == "parameter":
            if p.structural and name in self.structural and not _equal(v, self.structural[name]):
                raise ParameterError(
                    f"{self.instance_name}.{name}: structural parameter, fixed at construction "
                    f"(value {self.structural[name]!r}); build a new component to change it"
                )
            self._check_parameter(p, v)
            self._values[name] = v
            self.on_parameter(name, v)
        else:
            self._values[name] = v
            if self._input_derivatives:
                self.clear_input_derivatives([name])

    def _check_parameter(self, p: Port, v: Any) -> None:
        if p.check is not None and not p.check.ok(v):
            raise ParameterError(
                f"{self.instance_name}.{p.name} = {_short(v)}: expected {p.check.describe()}"
            )

    # ---------------------------------------------------------------- input derivatives
    # FMI 2.0 fmi2SetRealInputDerivatives: the master gives, with an input's value at the start
    # of a step, its time derivatives there; a component that interpolates its inputs integrates
    # the polynomial they define over the step. They hold for the next step only (step() clears
    # them) and setting the input again (set, or the in-process slave's writers) clears them.
    def set_input_derivative(self, name: str, order: int, value: Any, index: Any = None) -> None:
        """Set the ``order``-th time derivative of Real input ``name`` at the start of the next step.

        Parameters
        ----------
        name : str
            A Real input port.
        order : int
            ``1 <= order <=`` :attr:`input_derivative_order`.
        value : float or array
            The derivative (units of the port per second^order): the whole port, or the
            elements ``index`` of a vector port.
        index : int, slice or array of int, optional
            Elements of a vector port (0-based); None: the whole port.

        Raises
        ------
        PortError
            The component takes no input derivatives, ``name`` is not a Real input, the order
            is out of range or the value does not fit the port.
        """
        p = self.port(name)
        if not self.interpolates_inputs:
            raise PortError(f"{self.instance_name}: takes no input derivatives (interpolates_inputs is False)")
        if p.causality != "input" or p.type != "Real":
            raise PortError(f"{self.instance_name}.{name}: input derivatives are for Real inputs ({name} is "
                            f"{'an' if p.causality[0] in 'aeiou' else 'a'} {p.causality} of type {p.type})")
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) \
                or not 1 <= order <= self.input_derivative_order:
            raise PortError(f"{self.instance_name}.{name}: derivative order {order!r} is out of range; expected "
                            f"1 .. {self.input_derivative_order}")
        key = (name, int(order))
        if p.size is None:
            try:
                self._input_derivatives[key] = float(np.asarray(value, dtype=float).reshape(()))
            except (TypeError, ValueError):
                raise PortError(f"{self.instance_name}.{name}: derivative must be one number, got "
                                f"{_short(value)}") from None
            return
        if index is None:
            self._input_derivatives[key] = p.coerce(value, self.instance_name).astype(float)
            return
        d = self._input_derivatives.get(key)
        if d is None:
            d = self._input_derivatives[key] = np.zeros(p.size)
        try:
            d[index] = value
        except (IndexError, ValueError, TypeError):
            raise PortError(f"{self.instance_name}.{name}: derivative elements {index!r} do not fit the port "
                            f"of {p.size} elements") from None

    def input_derivative(self, name: str, order: int = 1) -> Any:
        """The ``order``-th time derivative of input ``name`` at the start of the step (0 when not set).

        A new float (scalar port) or a new array (vector port): for :meth:`on_step`.
        """
        d = self._input_derivatives.get((name, order))
        if d is None:
            p = self.port(name)
            return 0.0 if p.size is None else np.zeros(p.size)
        return d.copy() if isinstance(d, np.ndarray) else d

    @property
    def has_input_derivatives(self) -> bool:
        """Whether any input derivative is set for the next step."""
        return bool(self._input_derivatives)

    def clear_input_derivatives(self, names: Iterable[str] | None = None) -> None:
        """Forget the input derivatives (of the inputs ``names`` only, when given)."""
        if names is None:
            self._input_derivatives.clear()
            return
        drop = set(names)
        for key in [k for k in self._input_derivatives if k[0] in drop]:
            del self._input_derivatives[key]

    # ---------------------------------------------------------------- scalar (FMI) view
    def scalar_variables(self) -> list[tuple[str, Port, int | None]]:
        """Flattened FMI view: ``(scalar_name, port, element_index_or_None)``."""
        out = []
        for p in self._ports.values():
            if p.size is None:
                out.append((p.name, p, None))
            else:
                out.extend((element_name(p.name, i + 1), p, i) for i in range(p.size))
        return out

    # ---------------------------------------------------------------- life cycle
    def initialize(self, t0: float = 0.0) -> None:
        """Validate the parameters as a whole and initialise state and outputs."""
        self.t = float(t0)
        token = _fp_raise()
        try:
            self.on_initialize(float(t0))
        except CosimError:
            raise
        except (FloatingPointError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError, ValueError) as exc:
            # derived data from parameters out of scale (an overflow in math, a factorisation or
            # an eigensolve that fails on infinities): one line naming the component
            raise ParameterError(f"{self.instance_name}: numerical failure in the initialisation: "
                                 f"{_numerical(exc)} (a parameter is out of scale)") from None
        finally:
            _fp_restore(token)
        self.initialized = True

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` with inputs held (zero-order hold), or following the input
        derivatives set for this step (a component that :attr:`interpolates_inputs`); the
        derivatives are forgotten afterwards, whatever happens."""
        if not self.initialized:
            raise ComponentError(f"{self.instance_name}: step() before initialize()")
        if not (h > 0.0) or not math.isfinite(h):
            raise ComponentError(f"{self.instance_name}: step size must be > 0, got {h!r}")
        token = _fp_raise()
        try:
            self.on_step(float(t), float(h))
        except (FloatingPointError, OverflowError) as exc:
            raise StepError(f"{self.instance_name}: numerical failure in the step from t={float(t):.9g} s "
                            f"(h={float(h):.9g} s): {_numerical(exc)} (the run diverged, or a value is out of "
                            "scale)") from None
        finally:
            _fp_restore(token)
            if self._input_derivatives:
                self._input_derivatives.clear()
        self.t = float(t) + float(h)

    def get_state(self) -> dict[str, Any]:
        """Complete internal state (deep copy): port values, ``self.state``, time."""
        return state_copy({
            "values": self._values,
            "state": self.state,
            "t": getattr(self, "t", 0.0),
            "initialized": self.initialized,
        })

    def set_state(self, snapshot: Mapping[str, Any]) -> None:
        """Restore a snapshot taken with :meth:`get_state` (input derivatives, which are not part of
        the state, are forgotten: set them again for the next step)."""
        self._input_derivatives.clear()
        snap = state_copy(dict(snapshot))
        self._values = self.values = snap["values"]
        self.state = snap["state"]
        self.t = snap["t"]
        self.initialized = snap["initialized"]

    def parameters(self) -> dict[str, Any]:
        """Current parameter values by name."""
        return {p.name: self.get(p.name) for p in self.ports_of("parameter")}

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.instance_name!r}: {len(self._ports)} ports>"


def _structural_value(v: Any, default: Any, label: str) -> Any:
    """``v`` as a structural value of the type of ``default`` (see :meth:`Component.canonical_structural`)."""
    if isinstance(v, np.ndarray) and v.ndim == 0:
        v = v.item()
    what = f"the text {v!r}" if isinstance(v, (str, bytes)) else f"{_short(v)} ({type(v).__name__})"
    if isinstance(default, (bool, np.bool_)):
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        raise ParameterError(f"{label} = {what}: expected a Boolean (true or false)")
    if isinstance(default, (int, np.integer)):
        if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
            return int(v)
        raise ParameterError(f"{label} = {what}: expected an integer (a structural parameter takes "
                             "no fraction, text or Boolean)")
    if isinstance(default, (float, np.floating)):
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) \
                and math.isfinite(v):
            return float(v)
        raise ParameterError(f"{label} = {what}: expected a finite number")
    if isinstance(default, str):
        if isinstance(v, str):
            return v
        raise ParameterError(f"{label} = {what}: expected a String")
    return v


def _equal(a: Any, b: Any) -> bool:
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))


def short_repr(v: Any, limit: int = 80) -> str:
    """``repr(v)`` for a message, cut to about ``limit`` characters (a huge text or number stays short)."""
    if isinstance(v, np.ndarray):  # on one line, whatever its length (numpy wraps at 75 characters)
        return " ".join(np.array2string(v, threshold=6, precision=4, max_line_width=10**6).split())
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 4 * limit:
        return f"an integer of about {int(v.bit_length() * 0.30103)} digits"
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


_short = short_repr
