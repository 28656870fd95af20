"""Property-based tests (hypothesis) of the pure helpers: names, port grouping, coercion, units,
Gauss-Seidel ordering, kinematics and angle wrapping.

Each property is checked on random inputs; the examples at the end of a section are the defects these
properties found (fixed), kept as regression tests.
"""

from __future__ import annotations

import math
import os
import random
import string

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from components.base import Port, element_name, split_element
from components.controller import wrap_angle
from components.errors import PortError
from components.kinematics import GIMBAL_LOCK_COS, quat_from_euler, quat_to_dcm, quat_to_euler
from components.units import BASE_UNITS, parse_unit
from cosim.algorithms import graph_order
from cosim.core.exchange import Link
from cosim.slaves.base import VarInfo, group_ports

# no .hypothesis/ in the tree; under CI the examples are derandomised (the same every run, so a
# landing never depends on the draw); locally each run explores new ones (HYPOTHESIS_RANDOM=1 too)
_CI = os.environ.get("CI") == "true" and not os.environ.get("HYPOTHESIS_RANDOM")
FAST = settings(max_examples=150, deadline=None, database=None, derandomize=_CI)

IDENT = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,10}", fullmatch=True)
INDEX = st.integers(min_value=1, max_value=10**6)


# --------------------------------------------------------------------------- element names
@FAST
@given(base=IDENT, i=INDEX)
def test_split_element_inverts_element_name(base, i):
    assert split_element(element_name(base, i)) == (base, i)


@FAST
@given(base=st.lists(IDENT, min_size=1, max_size=3).map(".".join), i=INDEX, j=INDEX)
def test_split_element_takes_only_the_trailing_index(base, i, j):
    """Dotted and already-indexed bases: ``a.b[2][3]`` -> ``('a.b[2]', 3)``."""
    assert split_element(element_name(base, i)) == (base, i)
    nested = element_name(element_name(base, j), i)
    assert split_element(nested) == (element_name(base, j), i)
    # an index that is not trailing makes a plain name
    assert split_element(element_name(base, i) + ".x") == (element_name(base, i) + ".x", None)


@FAST
@given(name=IDENT)
def test_plain_names_have_no_index(name):
    assert split_element(name) == (name, None)
    assert split_element(name + "[]") == (name + "[]", None)


# --------------------------------------------------------------------------- group_ports
ATTRS = st.tuples(st.sampled_from(["input", "output", "parameter"]),
                  st.sampled_from(["Real", "Integer", "Boolean"]), st.sampled_from(["", "m", "rad/s"]))


@st.composite
def variable_sets(draw):
    """Shuffled FMI variables: complete vectors, gappy vectors, mixed-attribute vectors, scalars."""
    names = draw(st.lists(IDENT, min_size=1, max_size=10, unique=True))
    kinds = draw(st.lists(st.sampled_from(["vector", "gappy", "mixed", "scalar"]),
                          min_size=len(names), max_size=len(names)))
    variables, expect = [], {}
    for name, kind in zip(names, kinds):
        causality, type_, unit = draw(ATTRS)
        if kind == "scalar":
            variables.append(VarInfo(name, causality, type_, unit))
            expect[name] = ("scalar", [name])
        elif kind == "vector":
            n = draw(st.integers(1, 6))
            els = [element_name(name, i) for i in range(1, n + 1)]
            variables += [VarInfo(e, causality, type_, unit) for e in els]
            expect[name] = ("vector", els)
        elif kind == "gappy":   # a non-empty index set that is not 1..n
            idx = draw(st.sets(st.integers(1, 8), min_size=1, max_size=6).filter(
                lambda s: sorted(s) != list(range(1, len(s) + 1))))
            els = [element_name(name, i) for i in sorted(idx)]
            variables += [VarInfo(e, causality, type_, unit) for e in els]
            expect[name] = ("split", els)
        else:                   # 1..n but one element with another causality
            n = draw(st.integers(2, 5))
            odd = draw(st.integers(1, n))
            els = [element_name(name, i) for i in range(1, n + 1)]
            for i, e in enumerate(els, 1):
                c = causality if i != odd else ("local" if causality != "local" else "input")
                variables.append(VarInfo(e, c, type_, unit))
            expect[name] = ("split", els)
    perm = draw(st.permutations(variables))
    return list(perm), expect


@FAST
@given(case=variable_sets())
def test_group_ports_partitions_the_variables(case):
    variables, expect = case
    ports = group_ports(variables)
    # every variable lands in exactly one port
    scalars = [s for p in ports.values() for s in p.scalars]
    assert sorted(scalars) == sorted(v.name for v in variables)
    assert len(scalars) == len(set(scalars))
    by_name = {v.name: v for v in variables}
    for key, p in ports.items():
        assert p.name == key
        first = by_name[p.scalars[0]]
        assert (p.causality, p.type, p.unit) == (first.causality, first.type, first.unit)
    for base, (kind, els) in expect.items():
        if kind == "scalar":
            assert ports[base].scalars == [base] and ports[base].size is None
        elif kind == "vector":     # index order, whatever order the variables came in
            assert ports[base].scalars == els and ports[base].size == len(els)
        else:                      # falls back to one scalar port per element
            assert base not in ports
            for e in els:
                assert ports[e].scalars == [e]


# --------------------------------------------------------------------------- Port.coerce
def _port(type_, size=None):
    return Port("p", "input", type_, size, "", "", None)


#: FMI 2.0's Integer is 32-bit: both masters refuse more (components.base.INT_MAX)
INT32 = 2**31 - 1
SCALARS = {
    "Real": st.one_of(st.floats(allow_nan=False), st.integers(-2**53, 2**53),
                      st.floats(allow_nan=False).map(lambda x: np.array([x]))),
    "Integer": st.one_of(st.integers(-INT32, INT32), st.integers(-INT32, INT32).map(float)),
    "Boolean": st.one_of(st.booleans(), st.integers(0, 1), st.sampled_from([np.True_, np.False_])),
    "String": st.one_of(st.text(max_size=20), st.text(max_size=5).map(lambda s: np.array([s]))),
}
PY = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
DTYPE_KIND = {"Real": "f", "Integer": "i", "Boolean": "b", "String": "O"}


def _plain(v):
    return v.item() if isinstance(v, np.ndarray) else v


@FAST
@given(data=st.data(), type_=st.sampled_from(list(SCALARS)))
def test_scalar_coerce_is_idempotent_and_typed(data, type_):
    v = data.draw(SCALARS[type_])
    p = _port(type_)
    c = p.coerce(v)
    assert type(c) is PY[type_]
    assert p.coerce(c) == c and type(p.coerce(c)) is type(c)
    if type_ != "String":
        assert c == _plain(v)          # a value-preserving conversion (integral floats included)


@FAST
@given(b=st.booleans(), type_=st.sampled_from(["Real", "Integer"]), n=st.sampled_from([None, 1, 3]))
def test_a_boolean_is_not_a_number(b, type_, n):
    """The one type rule of both masters (components.base.typed_scalar): True is not 1.0."""
    p = _port(type_, n)
    with pytest.raises(PortError, match=r"expected .*(Real|Integer)"):
        p.coerce(b if n is None else [b] * n)


@FAST
@given(data=st.data(), type_=st.sampled_from(list(SCALARS)), n=st.integers(1, 6))
def test_vector_coerce_is_idempotent_shaped_and_broadcasts(data, type_, n):
    elem = {"Real": st.floats(allow_nan=False), "Integer": st.integers(-INT32, INT32),
            "Boolean": st.booleans(), "String": st.text(max_size=8)}[type_]
    v = data.draw(st.lists(elem, min_size=n, max_size=n))
    p = _port(type_, n)
    c = p.coerce(v)
    assert isinstance(c, np.ndarray) and c.shape == (n,) and c.dtype.kind == DTYPE_KIND[type_]
    assert list(c) == v
    np.testing.assert_array_equal(p.coerce(c), c)
    np.testing.assert_array_equal(p.coerce(tuple(v)), c)
    x = data.draw(elem)
    b = p.coerce(x)                    # a scalar fills the vector
    assert b.shape == (n,) and all(e == x for e in b)


NOT_NUMBER = st.one_of(st.none(), st.text(alphabet=string.ascii_letters, min_size=1, max_size=6),
                       st.dictionaries(IDENT, st.integers(), max_size=2), st.just(object()),
                       st.just(1j))


@FAST
@given(data=st.data(), type_=st.sampled_from(["Real", "Integer", "Boolean"]))
def test_scalar_coerce_rejects_bad_input_with_port_error(data, type_):
    bad = data.draw(st.one_of(
        st.lists(st.integers(), min_size=2, max_size=4),          # a sequence for a scalar
        st.tuples(st.floats(), st.floats()),
        NOT_NUMBER.filter(lambda x: type_ != "Boolean"),        # bool(anything) is defined
    ))
    with pytest.raises(PortError):
        _port(type_).coerce(bad)


@FAST
@given(bad=st.one_of(st.integers(), st.floats(), st.none(), st.lists(st.text(), max_size=3)))
def test_string_scalar_rejects_non_strings(bad):
    with pytest.raises(PortError):
        _port("String").coerce(bad)


@FAST
@given(x=st.floats(allow_nan=False, allow_infinity=False).filter(lambda x: not float(x).is_integer()))
def test_integer_scalar_rejects_fractions(x):
    with pytest.raises(PortError):
        _port("Integer").coerce(x)


@FAST
@given(data=st.data(), type_=st.sampled_from(list(SCALARS)), n=st.integers(1, 5))
def test_vector_coerce_rejects_wrong_shapes_with_port_error(data, type_, n):
    m = data.draw(st.integers(0, 7).filter(lambda m: m != n and m != 1))
    elem = {"Real": st.floats(), "Integer": st.integers(-100, 100), "Boolean": st.booleans(),
            "String": st.text(max_size=3)}[type_]
    p = _port(type_, n)
    with pytest.raises(PortError):
        p.coerce(data.draw(st.lists(elem, min_size=m, max_size=m)))
    with pytest.raises(PortError):    # nested
        p.coerce([data.draw(st.lists(elem, min_size=n, max_size=n))] * 2)
    if type_ in ("Real", "Integer"):
        with pytest.raises(PortError):
            p.coerce(data.draw(st.lists(st.text(alphabet="xyz", min_size=1), min_size=n, max_size=n)))


def test_integer_vector_rejects_fractions():
    try:
        c = _port("Integer", 2).coerce([1.5, 2.0])
    except PortError:
        return
    raise AssertionError(f"coerce([1.5, 2.0]) returned {c!r}")


@pytest.mark.parametrize("type_, size, value", [("Integer", 2, [2**70, 1]), ("Real", None, 2**2000),
                                                 ("Real", 2, [2**2000, 1.0])])
def test_out_of_range_numbers_raise_port_error(type_, size, value):
    with pytest.raises(PortError):
        _port(type_, size).coerce(value)


def test_string_vector_rejects_non_strings():
    try:
        c = _port("String", 2).coerce([1, 2])
    except PortError:
        return
    raise AssertionError(f"coerce([1, 2]) returned {c!r}")


def test_boolean_does_not_read_the_string_false_as_true():
    try:
        c = _port("Boolean").coerce("False")
    except PortError:
        return
    assert c is False, f"coerce('False') returned {c!r}"


# --------------------------------------------------------------------------- units
BASE = list(BASE_UNITS)
FACTORS = st.lists(st.tuples(st.sampled_from(BASE), st.integers(-3, 3).filter(bool)), min_size=1, max_size=5)


def _text(factors):
    return ".".join(sym + ("" if e == 1 else str(e)) for sym, e in factors)


def _exponents(factors, sign=1):
    out = dict.fromkeys(BASE, 0)
    for sym, e in factors:
        out[sym] += sign * e
    return tuple(out[b] for b in BASE)


@FAST
@given(num=FACTORS, den=st.one_of(st.none(), FACTORS), paren=st.booleans())
def test_products_of_base_units_parse_to_their_exponents(num, den, paren):
    text = _text(num)
    want = _exponents(num)
    if den is not None:
        d = _text(den)
        text += "/" + (f"({d})" if paren else d)      # "m/s.K" and "m/(s.K)" are the same
        want = tuple(a + b for a, b in zip(want, _exponents(den, -1)))
    u = parse_unit(text)
    assert u.exponents == want
    assert u.factor == 1.0 and u.offset == 0.0
    assert u.same_as(u) and u.same_as(parse_unit(text))
    # the order of the factors does not matter
    shuffled = list(num)
    random.Random(len(text)).shuffle(shuffled)
    assert parse_unit(_text(shuffled) + text[len(_text(num)):]).same_as(u)


UNITS = ["", "1", "kg", "g", "m", "mm", "km", "s", "ms", "min", "h", "K", "degC", "rad", "deg", "N", "J",
         "W", "Pa", "Hz", "N.m", "kg.m2/s2", "1/s", "rad/s", "rad/s2", "W/(m.K)", "W/m2", "kg.m2", "1/K",
         "m/s", "km/h", "mm2", "N.m.s", "J/s", "s-1", "m.m", "m2"]


@FAST
@given(a=st.sampled_from(UNITS), b=st.sampled_from(UNITS))
def test_same_as_is_reflexive_and_symmetric(a, b):
    ua, ub = parse_unit(a), parse_unit(b)
    assert ua.same_as(ua)
    assert ua.same_as(ub) == ub.same_as(ua)
    if ua.same_as(ub):
        assert ua.exponents == ub.exponents and ua.offset == ub.offset


@pytest.mark.parametrize("a, b", [("N.m", "J"), ("kg.m2/s2", "J"), ("J/s", "W"), ("1/s", "Hz"),
                                  ("s-1", "Hz"), ("m.m", "m2"), ("", "1")])
def test_derived_units_agree(a, b):
    assert parse_unit(a).same_as(parse_unit(b))


@pytest.mark.parametrize("a, b, ratio", [("mm", "m", 1e-3), ("km", "m", 1e3), ("mm2", "m2", 1e-6),
                                         ("km/h", "m/s", 1 / 3.6), ("deg", "rad", math.pi / 180),
                                         ("h", "s", 3600.0)])
def test_scaled_units_differ_by_their_factor_only(a, b, ratio):
    ua, ub = parse_unit(a), parse_unit(b)
    assert ua.exponents == ub.exponents and not ua.same_as(ub)
    assert ua.factor / ub.factor == pytest.approx(ratio, rel=1e-14)


def test_kelvin_and_celsius_differ_by_offset_only():
    k, c = parse_unit("K"), parse_unit("degC")
    assert k.exponents == c.exponents and k.factor == c.factor
    assert c.offset - k.offset == 273.15
    assert not k.same_as(c) and not c.same_as(k)


@FAST
@given(sym=st.text(alphabet=string.ascii_letters, min_size=1, max_size=6).filter(
    lambda s: s not in {"kg", "g", "m", "mm", "km", "s", "ms", "min", "h", "A", "K", "degC", "mol", "cd",
                        "rad", "deg", "sr", "N", "J", "W", "Pa", "Hz"}))
def test_unknown_symbols_raise_port_error(sym):
    with pytest.raises(PortError):
        parse_unit(sym)
    with pytest.raises(PortError):
        parse_unit(f"m/{sym}")


# --------------------------------------------------------------------------- graph_order
NODES = st.lists(IDENT, min_size=1, max_size=9, unique=True)


@st.composite
def dags(draw):
    """Names in declaration order, and links that respect a hidden topological order."""
    names = draw(NODES)
    topo = draw(st.permutations(names))
    pairs = [(a, b) for i, a in enumerate(topo) for b in topo[i + 1:]]
    edges = draw(st.lists(st.sampled_from(pairs), unique=True)) if pairs else []
    return names, edges


def _links(edges):
    return [Link(a, (), b, ()) for a, b in edges]


@FAST
@given(case=dags())
def test_graph_order_respects_every_edge_of_a_dag(case):
    names, edges = case
    order = graph_order(names, _links(edges))
    assert sorted(order) == sorted(names) and len(order) == len(names)
    pos = {n: i for i, n in enumerate(order)}
    for a, b in edges:
        assert pos[a] < pos[b], (a, b, order)
    # links to unknown slaves and self-links are ignored
    extra = [Link("__nobody__", (), names[0], ()), Link(names[0], (), "__nobody__", ()),
             Link(names[-1], (), names[-1], ())]
    assert graph_order(names, _links(edges) + extra) == order
    # without any link the declaration order stands
    assert graph_order(names, []) == list(names)


@FAST
@given(names=NODES, data=st.data())
def test_graph_order_is_a_permutation_with_cycles(names, data):
    pairs = [(a, b) for a in names for b in names]
    edges = data.draw(st.lists(st.sampled_from(pairs), max_size=20))
    order = graph_order(names, _links(edges))
    assert sorted(order) == sorted(names) and len(set(order)) == len(names)
    # a slave with no sources among the others is never preceded by one that depends on it alone
    pos = {n: i for i, n in enumerate(order)}
    sources = {n: {a for a, b in edges if b == n and a != n} for n in names}
    for a, b in edges:
        if a != b and not sources[a]:           # a depends on nothing: it goes before b
            assert pos[a] < pos[b]


# --------------------------------------------------------------------------- kinematics
ANGLE = st.floats(min_value=-math.pi + 1e-6, max_value=math.pi, allow_nan=False)
PITCH = st.floats(min_value=-math.pi / 2 + 1e-3, max_value=math.pi / 2 - 1e-3)


def _dcm_321(roll, pitch, yaw):
    """R = Rz(yaw) Ry(pitch) Rx(roll), written out from elementary rotations."""
    cx, sx, cy, sy, cz, sz = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


@FAST
@given(roll=ANGLE, pitch=PITCH, yaw=ANGLE)
def test_euler_quaternion_euler_round_trip(roll, pitch, yaw):
    e = np.array([roll, pitch, yaw])
    q = quat_from_euler(e)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15 * 4
    e2, lock = quat_to_euler(q)
    assert not lock
    # same angles back (roll and yaw in (-pi, pi]: compare on the circle)
    d = (e2 - e + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(d).max() < 1e-9 / max(math.cos(pitch), 1e-3) ** 1
    q2 = quat_from_euler(e2)
    assert abs(abs(q2 @ q) - 1.0) < 1e-12         # same rotation, up to the quaternion's sign
    np.testing.assert_allclose(quat_to_dcm(q), _dcm_321(roll, pitch, yaw), rtol=0, atol=1e-14)


unit_quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: v / np.linalg.norm(v))


@FAST
@given(q=unit_quats)
def test_quaternion_euler_quaternion_round_trip(q):
    e, lock = quat_to_euler(q)
    assert np.all(np.isfinite(e))
    assert -math.pi < e[0] <= math.pi and -math.pi / 2 <= e[1] <= math.pi / 2 and -math.pi < e[2] <= math.pi
    R = quat_to_dcm(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_array_equal(quat_to_dcm(-q), R)
    # away from the singular pitch the rotation comes back (to a tolerance that grows as
    # 1/cos(pitch): near gimbal lock roll and yaw are ill-conditioned functions of q)
    c = math.cos(e[1])
    assume(c > 1e-4)
    q2 = quat_from_euler(e)
    assert abs(np.linalg.norm(q2) - 1.0) < 1e-15 * 4
    assert abs(abs(q2 @ q) - 1.0) < 1e-10
    np.testing.assert_allclose(quat_to_dcm(q2), R, atol=1e-12 / c)


def test_quat_to_euler_roll_is_never_minus_pi():
    e, _ = quat_to_euler(np.array([0.0, 0.0, 1.0, -1e-17]))   # roll = yaw = 180 deg
    assert -math.pi < e[0] <= math.pi and -math.pi < e[2] <= math.pi, e


@FAST
@given(roll=ANGLE, yaw=ANGLE, sign=st.sampled_from([-1.0, 1.0]))
def test_gimbal_lock_is_flagged_and_finite(roll, yaw, sign):
    q = quat_from_euler([roll, sign * math.pi / 2, yaw])
    e, lock = quat_to_euler(q)
    assert np.all(np.isfinite(e))
    if lock:
        assert e[0] == 0.0 and e[1] == sign * math.pi / 2
        # the rotation about the vertical is kept: same DCM
        np.testing.assert_allclose(quat_to_dcm(quat_from_euler(e)), quat_to_dcm(q), atol=1e-5)
    else:
        assert math.cos(e[1]) >= GIMBAL_LOCK_COS


# --------------------------------------------------------------------------- wrap_angle
@FAST
@given(a=st.floats(min_value=-1e4, max_value=1e4))
def test_wrap_angle_in_range_idempotent_and_congruent(a):
    w = float(wrap_angle(a))
    assert -math.pi < w <= math.pi
    assert float(wrap_angle(w)) == w
    k = (a - w) / (2 * math.pi)
    assert abs(k - round(k)) < 1e-9
    if -math.pi < a <= math.pi:
        assert w == a                   # exact inside the interval


@FAST
@given(a=st.lists(st.floats(-50, 50), min_size=1, max_size=8))
def test_wrap_angle_is_element_wise(a):
    w = wrap_angle(a)
    assert w.shape == (len(a),)
    for x, y in zip(a, w):
        assert y == wrap_angle(x)


def test_wrap_angle_just_above_pi():
    for a in (np.nextafter(math.pi, 4.0), 3 * math.pi):
        w = float(wrap_angle(a))
        assert -math.pi < w <= math.pi, (a, w)
        assert float(wrap_angle(w)) == w


def test_string_vector_filled_from_a_scalar_keeps_nul_characters():
    # found by test_vector_coerce_is_idempotent_shaped_and_broadcasts on another seed
    np.testing.assert_array_equal(_port("String", 2).coerce("a\x00"), np.array(["a\x00", "a\x00"], dtype=object))
    assert list(_port("String", 1).coerce("\x00")) == ["\x00"]
