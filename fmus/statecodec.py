"""A binary layout for FMU states that cannot execute code (no pickle).

Our FMUs serialise a component's whole state (``fmi2SerializeFMUstate``) with
:func:`encode` and read it back (``fmi2DeSerializeFMUstate``) with
:func:`decode`. The host hands those bytes back to the FMU, so they are
untrusted input: decoding only ever builds values of a closed set of types
and never imports, calls or looks up anything named in the data, except
dataclasses the caller allows by name (``resolve``), whose fields are set
without running their ``__init__``. Pure standard library plus numpy: every
FMU carries a private copy of this module.

Layout (all integers little-endian)::

    magic      8 bytes   b"COSIMST\\x00"
    version    u16       FORMAT_VERSION (1)
    key_len    u16       length of the model key
    key        bytes     ASCII model key: which model and build the state belongs to
    body       value     one encoded value (below)
    digest     32 bytes  SHA-256 of everything before it

A value is one tag byte then its payload:

    ``N`` None            ``T`` / ``F`` True / False
    ``i`` int: i64        ``I`` int beyond 64 bits: u32 length, signed big-endian bytes
    ``f`` float: f64      ``s`` str: u32 length, UTF-8     ``b`` bytes: u32 length, raw
    ``g`` numpy scalar: dtype, then its bytes
    ``a`` numpy array (bool / int / uint / float / complex): dtype, ndim u8, shape u64 x ndim, C-order data
    ``o`` numpy object array: ndim u8, shape u64 x ndim, then each element as a value (C order)
    ``l`` list / ``t`` tuple: u32 count, values
    ``d`` dict: u32 count, (key value, value) pairs
    ``D`` dataclass: name as a str value, then a dict value of its fields

where a dtype is u8 length then its ASCII ``numpy.dtype.str`` (``<f8``...).
Nesting is limited to :data:`MAX_DEPTH`; every length is checked against
the bytes left before anything is allocated.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
import struct
from typing import Any, Callable

import numpy as np

__all__ = ["MAGIC", "FORMAT_VERSION", "MAX_DEPTH", "StateFormatError", "encode", "decode", "read_key",
           "private_type_name", "private_type", "port_values_problem"]

MAGIC = b"COSIMST\x00"
FORMAT_VERSION = 1
#: Deepest nesting of lists, tuples, dicts, object arrays and dataclasses accepted.
MAX_DEPTH = 64
_DIGEST = 32
_NUMERIC_KINDS = "biufc"  # bool, signed, unsigned, float, complex


class StateFormatError(ValueError):
    """The bytes are not a state of this layout, of this model, or are damaged."""


# ----------------------------------------------------------------------------- encode
def encode(value: Any, key: str, name_of: Callable[[type], str] | None = None) -> bytes:
    """Serialise ``value`` (see the module docstring for the types allowed).

    Parameters
    ----------
    value : object
        The state: None, bool, int, float, str, bytes, numpy scalars and arrays,
        lists, tuples, dicts and dataclass instances of those.
    key : str
        ASCII model key written into the header (checked by :func:`decode`).
    name_of : callable, optional
        Name under which a dataclass type is written (default
        ``module:qualname``); :func:`decode` gets it back through ``resolve``.

    Raises
    ------
    StateFormatError
        A value of another type, or a key that is not ASCII or too long.
    """
    kb = key.encode("ascii")
    if len(kb) > 0xFFFF:
        raise StateFormatError("model key too long")
    out = bytearray(MAGIC)
    out += struct.pack("<HH", FORMAT_VERSION, len(kb))
    out += kb
    _enc(value, out, name_of or (lambda t: f"{t.__module__}:{t.__qualname__}"), 0)
    out += hashlib.sha256(out).digest()
    return bytes(out)


def _dtype_bytes(dt: np.dtype) -> bytes:
    s = dt.str.encode("ascii")
    return struct.pack("<B", len(s)) + s


def _enc(v: Any, out: bytearray, name_of: Callable[[type], str], depth: int) -> None:
    if depth > MAX_DEPTH:
        raise StateFormatError(f"state nested deeper than {MAX_DEPTH} levels")
    if v is None:
        out += b"N"
    elif v is True or v is False:
        out += b"T" if v else b"F"
    elif type(v) is int:
        if -2**63 <= v < 2**63:
            out += b"i" + struct.pack("<q", v)
        else:
            raw = v.to_bytes((v.bit_length() + 8) // 8, "big", signed=True)
            out += b"I" + struct.pack("<I", len(raw)) + raw
    elif type(v) is float:
        out += b"f" + struct.pack("<d", v)
    elif type(v) is str:
        raw = v.encode("utf-8", "surrogatepass")
        out += b"s" + struct.pack("<I", len(raw)) + raw
    elif type(v) is bytes:
        out += b"b" + struct.pack("<I", len(v)) + v
    elif isinstance(v, np.generic) and v.dtype.kind in _NUMERIC_KINDS:
        out += b"g" + _dtype_bytes(v.dtype) + v.tobytes()
    elif type(v) is np.ndarray:
        if v.ndim > 32:
            raise StateFormatError("array of more than 32 dimensions")
        shape = struct.pack("<B", v.ndim) + struct.pack(f"<{v.ndim}Q", *v.shape)
        if v.dtype.kind in _NUMERIC_KINDS:
            out += b"a" + _dtype_bytes(v.dtype) + shape + np.ascontiguousarray(v).tobytes()
        elif v.dtype == object:
            out += b"o" + shape
            for x in v.ravel(order="C"):
                _enc(x, out, name_of, depth + 1)
        else:
            raise StateFormatError(f"arrays of dtype {v.dtype} are not part of the state format")
    elif type(v) in (list, tuple):
        out += (b"l" if type(v) is list else b"t") + struct.pack("<I", len(v))
        for x in v:
            _enc(x, out, name_of, depth + 1)
    elif type(v) is dict:
        out += b"d" + struct.pack("<I", len(v))
        for k, x in v.items():
            _enc(k, out, name_of, depth + 1)
            _enc(x, out, name_of, depth + 1)
    elif dataclasses.is_dataclass(v) and not isinstance(v, type):
        out += b"D"
        _enc(name_of(type(v)), out, name_of, depth + 1)
        _enc({f.name: getattr(v, f.name) for f in dataclasses.fields(v)}, out, name_of, depth + 1)
    else:
        raise StateFormatError(f"a {type(v).__name__} is not part of the state format")


# ----------------------------------------------------------------------------- decode
def read_key(data: bytes) -> str:
    """The model key in the header of ``data`` (after checking magic, version and digest)."""
    return _open(data)[0]


def _open(data: bytes) -> tuple[str, memoryview, int]:
    mv = memoryview(bytes(data))
    head = len(MAGIC) + 4
    if len(mv) < head + _DIGEST:
        raise StateFormatError(f"too short ({len(mv)} bytes) to be an FMU state of this format")
    if bytes(mv[:len(MAGIC)]) != MAGIC:
        raise StateFormatError("not an FMU state of this format (bad magic: a pickle or another tool's state?)")
    version, klen = struct.unpack_from("<HH", mv, len(MAGIC))
    if version != FORMAT_VERSION:
        raise StateFormatError(f"state format version {version}, this FMU reads version {FORMAT_VERSION}")
    if hashlib.sha256(mv[:-_DIGEST]).digest() != bytes(mv[-_DIGEST:]):
        raise StateFormatError("checksum mismatch: the state bytes are truncated or damaged")
    if head + klen > len(mv) - _DIGEST:
        raise StateFormatError("model key runs past the end of the state")
    try:
        key = bytes(mv[head:head + klen]).decode("ascii")
    except UnicodeDecodeError:
        raise StateFormatError("model key is not ASCII") from None
    return key, mv[:-_DIGEST], head + klen


def decode(data: bytes, key: str, resolve: Callable[[str], type | None] | None = None) -> Any:
    """Read a state written by :func:`encode` for the model ``key``.

    Parameters
    ----------
    data : bytes
        Untrusted bytes.
    key : str
        The model key the state must carry.
    resolve : callable, optional
        ``name -> dataclass type`` (or None to refuse the name) for ``D`` values;
        without it dataclasses are refused.

    Raises
    ------
    StateFormatError
        Anything that is not exactly a state of this model in this layout.
    """
    got, body, pos = _open(data)
    if got != key:
        raise StateFormatError(f"the state belongs to another model or build ({got!r}, this FMU is {key!r})")
    r = _Reader(body, pos, resolve)
    value = r.value(0)
    if r.pos != len(body):
        raise StateFormatError(f"{len(body) - r.pos} unexpected bytes after the state")
    return value


class _Reader:
    def __init__(self, mv: memoryview, pos: int, resolve: Callable[[str], type | None] | None) -> None:
        self.mv, self.pos, self.resolve = mv, pos, resolve

    def take(self, n: int) -> memoryview:
        if n < 0 or self.pos + n > len(self.mv):
            raise StateFormatError("truncated state (a length runs past the end)")
        out = self.mv[self.pos:self.pos + n]
        self.pos += n
        return out

    def unpack(self, fmt: str) -> tuple:
        return struct.unpack(fmt, self.take(struct.calcsize(fmt)))

    def dtype(self) -> np.dtype:
        (n,) = self.unpack("<B")
        text = bytes(self.take(n)).decode("ascii", "replace")
        try:
            dt = np.dtype(text)
        except TypeError:
            raise StateFormatError(f"unknown dtype {text!r}") from None
        if dt.kind not in _NUMERIC_KINDS or dt.str != text:
            raise StateFormatError(f"dtype {text!r} is not part of the state format")
        return dt

    def shape(self) -> tuple[int, ...]:
        (nd,) = self.unpack("<B")
        if nd > 32:
            raise StateFormatError("array of more than 32 dimensions")
        return self.unpack(f"<{nd}Q")

    def count(self, per_item: int) -> int:
        (n,) = self.unpack("<I")
        if n * per_item > len(self.mv) - self.pos:
            raise StateFormatError("truncated state (a count runs past the end)")
        return n

    def value(self, depth: int) -> Any:
        if depth > MAX_DEPTH:
            raise StateFormatError(f"state nested deeper than {MAX_DEPTH} levels")
        tag = bytes(self.take(1))
        if tag == b"N":
            return None
        if tag in (b"T", b"F"):
            return tag == b"T"
        if tag == b"i":
            return self.unpack("<q")[0]
        if tag == b"I":
            n = self.count(1)
            return int.from_bytes(self.take(n), "big", signed=True)
        if tag == b"f":
            return self.unpack("<d")[0]
        if tag == b"s":
            n = self.count(1)
            try:
                return str(self.take(n), "utf-8", "surrogatepass")
            except UnicodeDecodeError:
                raise StateFormatError("a string is not UTF-8") from None
        if tag == b"b":
            return bytes(self.take(self.count(1)))
        if tag == b"g":
            dt = self.dtype()
            return np.frombuffer(self.take(dt.itemsize), dtype=dt)[0].copy()
        if tag == b"a":
            dt = self.dtype()
            shape = self.shape()
            n = int(np.prod(shape, dtype=object)) * dt.itemsize
            raw = self.take(n)  # checks the length before allocating anything
            return np.frombuffer(raw, dtype=dt).reshape(shape).copy()
        if tag == b"o":
            shape = self.shape()
            n = int(np.prod(shape, dtype=object))
            if n > len(self.mv) - self.pos:  # every element takes at least one byte
                raise StateFormatError("truncated state (an object array runs past the end)")
            out = np.empty(n, dtype=object)
            for i in range(n):
                out[i] = self.value(depth + 1)
            return out.reshape(shape)
        if tag in (b"l", b"t"):
            n = self.count(1)
            items = [self.value(depth + 1) for _ in range(n)]
            return items if tag == b"l" else tuple(items)
        if tag == b"d":
            n = self.count(2)
            out: dict = {}
            for _ in range(n):
                k = self.value(depth + 1)
                try:
                    hash(k)
                except TypeError:
                    raise StateFormatError(f"a dict key of type {type(k).__name__}") from None
                out[k] = self.value(depth + 1)
            return out
        if tag == b"D":
            name = self.value(depth + 1)
            fields = self.value(depth + 1)
            if not isinstance(name, str) or not isinstance(fields, dict):
                raise StateFormatError("a malformed dataclass record")
            cls = self.resolve(name) if self.resolve is not None else None
            if cls is None or not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
                raise StateFormatError(f"dataclass {name!r} is not one of this model's")
            want = {f.name for f in dataclasses.fields(cls)}
            if set(fields) != want:
                raise StateFormatError(f"dataclass {name!r}: fields {sorted(map(str, fields))}, "
                                       f"expected {sorted(want)}")
            obj = object.__new__(cls)  # no __init__ / __post_init__: nothing of the data runs
            for k, x in fields.items():
                object.__setattr__(obj, k, x)
            return obj
        raise StateFormatError(f"unknown value tag {tag!r} at byte {self.pos - 1}")


# -- helpers of the FMU templates (fmus/slave_template.py, slave_template3.py) -------------------
def private_type_name(t: type, private: dict[str, str]) -> str:
    """``package.module:Qualname`` of a dataclass of an FMU, its private package name undone.

    ``private`` maps the FMU's private package names to the packages they copy, so
    a state names the same class whichever build of the FMU wrote it.
    """
    mod = t.__module__
    for priv, top in private.items():
        if mod == priv or mod.startswith(priv + "."):
            return top + mod[len(priv):] + ":" + t.__qualname__
    # a class of a module shared with another FMU of identical code (fmus/shared_code.py)
    head, dot, rest = mod.partition(".")
    for top in private.values():
        if re.fullmatch(rf"fmu_{re.escape(top)}_[0-9a-f]{{12}}", head):
            return top + dot + rest + ":" + t.__qualname__
    raise TypeError(f"{mod}.{t.__qualname__} is not a class of this FMU")


def private_type(name: str, private: dict[str, str]) -> type | None:
    """The dataclass ``name`` written by :func:`private_type_name`, if the FMU has loaded it.

    Looked up among already-imported modules only (never imports anything).
    """
    import sys

    mod, _, qual = name.partition(":")
    top, dot, rest = mod.partition(".")
    priv = next((p for p, t in private.items() if t == top), None)
    module = sys.modules.get(priv + dot + rest) if priv else None
    obj: Any = module
    for part in qual.split(".") if module is not None else ():
        if not part.isidentifier() or part.startswith("__"):
            return None
        obj = getattr(obj, part, None)
    return obj if isinstance(obj, type) else None


def port_values_problem(state: Any, now: dict[str, Any]) -> str | None:
    """Why a decoded FMU ``state`` does not fit a component whose port values are ``now``, or None.

    The state is a dict with the component's snapshot under ``"component"`` (its
    ``"values"``: one entry per port, arrays of the same shape and dtype, scalars of
    the same type), or a ``"rejected"``/``"unsaved"`` reason from the codec.
    """
    import numpy as np

    if not isinstance(state, dict):
        return "not a state of this FMU"
    why = state.get("rejected") or state.get("unsaved")
    if why:
        return why
    snap = state.get("component")
    values = snap.get("values") if isinstance(snap, dict) else None
    if not isinstance(values, dict) or set(values) != set(now):
        return "its port values are not this model's ports"
    for name, cur in now.items():
        got = values[name]
        if isinstance(cur, np.ndarray):
            if not (isinstance(got, np.ndarray) and got.shape == cur.shape and got.dtype == cur.dtype):
                return f"port {name}: expected an array {cur.dtype}{list(cur.shape)}"
        elif isinstance(got, np.ndarray) or type(got) is not type(cur):
            return f"port {name}: expected a {type(cur).__name__}"
    return None
