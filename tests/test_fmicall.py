"""The raw FMI calls as C builtins (cosim.slaves.fmicall) against ctypes' function pointers.

* on a C library compiled here, each builtin returns what the ctypes prototype it replaces
  returns and leaves the same values in the buffer (property-based: value references,
  lengths, times and flags drawn by hypothesis);
* bad arguments are a clear error and no call;
* ``COSIM_FMI_CALLS=ctypes`` keeps ctypes' function pointers, and an FMU run through either
  gives the same results bit for bit (verification: the same FMUs, two call paths);
* our FMUs' binary keeps the array over the host's buffer only while the host passes the same
  buffer: a get or set through another buffer for the same value references moves the values
  through that buffer.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from ctypes import CFUNCTYPE, PYFUNCTYPE, c_double, c_int, c_size_t, c_void_p
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.slaves import fmicall
from cosim.slaves.fastfmi import Channel
from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent

# fmi2GetReal-like: buf[i] = vr[i] * 1.5 + component; status n % 4.  fmi2DoStep-like: status from t, h, flag
_C = r"""
#include <stddef.h>
#include <stdint.h>
int get(void *c, const unsigned *vr, size_t n, double *buf) {
    for (size_t i = 0; i < n; i++) buf[i] = vr[i] * 1.5 + (double)(uintptr_t)c;
    return (int)(n % 4);
}
int set(void *c, const unsigned *vr, size_t n, const double *buf) {
    double s = 0;
    for (size_t i = 0; i < n; i++) s += buf[i] * vr[i];
    return s > 0 ? 1 : 0;
}
int step(void *c, double t, double h, int flag) {
    return (t + h > 1.0 ? 2 : 0) + (flag ? 1 : 0) + (int)((uintptr_t)c & 1);
}
"""


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    cc = shutil.which("cc")
    if cc is None or fmicall.module() is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("fmicall")
    (d / "lib.c").write_text(_C)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", str(d / "lib.c"), "-o", str(d / "lib.so")], check=True)
    return ctypes.CDLL(str(d / "lib.so"))


def _address(lib, name: str) -> int:
    return ctypes.cast(getattr(lib, name), c_void_p).value


_GETSET = (PYFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p), CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t,
                                                                                  c_void_p))
_DOSTEP = (PYFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int), CFUNCTYPE(c_int, c_void_p, c_double, c_double,
                                                                               c_int))


@settings(max_examples=60, deadline=None)
@given(vrs=st.lists(st.integers(0, 2**32 - 1), min_size=0, max_size=40), component=st.integers(0, 2**40),
       hold=st.booleans())
def test_a_get_or_set_builtin_does_what_the_ctypes_pointer_does(lib, vrs, component, hold):
    n = len(vrs)
    for name in ("get", "set"):
        proto = _GETSET[0 if hold else 1](_address(lib, name))
        fast = fmicall.binder("getset", hold)(_address(lib, name))
        a, b = Channel("Real", vrs), Channel("Real", vrs)
        a.values[:] = b.values[:] = np.arange(n) - 3.0
        want = proto(component, a.vr_address, n, a.buffer_address)
        got = fast(component, b.vr_address, n, b.buffer_address)
        assert type(got) is int and got == want
        np.testing.assert_array_equal(a.values, b.values)


@settings(max_examples=60, deadline=None)
@given(t=st.floats(-1e300, 1e300), h=st.floats(0, 1e300), flag=st.sampled_from([0, 1]), hold=st.booleans())
def test_a_do_step_builtin_does_what_the_ctypes_pointer_does(lib, t, h, flag, hold):
    proto = _DOSTEP[0 if hold else 1](_address(lib, "step"))
    fast = fmicall.binder("dostep", hold)(_address(lib, "step"))
    assert fast(12345, t, h, flag) == proto(12345, t, h, flag)


def test_bad_arguments_are_a_clear_error(lib):
    get = fmicall.binder("getset", True)(_address(lib, "get"))
    step = fmicall.binder("dostep", False)(_address(lib, "step"))
    ch = Channel("Real", [1, 2])
    with pytest.raises(TypeError, match="takes 4 arguments"):
        get(0, ch.vr_address, 2)
    with pytest.raises(OverflowError):
        get(0, ch.vr_address, -1, ch.buffer_address)
    with pytest.raises(TypeError):
        get(0, "vr", 2, ch.buffer_address)
    with pytest.raises(TypeError, match="takes 4 arguments"):
        step(0, 0.0, 1e-3)
    with pytest.raises(TypeError):
        step(0, "t", 1e-3, 1)
    with pytest.raises(ValueError, match="NULL function address"):
        fmicall.module().bind(0, 0)
    with pytest.raises(ValueError, match="0..3"):
        fmicall.module().bind(_address(lib, "get"), 7)
    np.testing.assert_array_equal(ch.values, 0.0)  # no call was made


def _oscillator(master_calls: str, monkeypatch) -> tuple[np.ndarray, list]:
    """The oscillator's FMU run with the raw calls of ``master_calls`` (``fast`` or ``ctypes``)."""
    monkeypatch.setattr(fmicall, "_LOADED", [])
    if master_calls == "ctypes":
        monkeypatch.setenv("COSIM_FMI_CALLS", "ctypes")
    else:
        monkeypatch.delenv("COSIM_FMI_CALLS", raising=False)
    s = System.from_toml(ROOT / "examples" / "oscillator.toml")
    s.stop_time = 0.5
    ex = s.build("fmu")
    try:
        ex.start()
        raws = [ex.slaves[n]._raw for n in ex.slaves]
        kinds = [isinstance(f, ctypes._CFuncPtr) for raw in raws for f in (raw.doStep, *raw.get.values())]
        r = ex.run()
    finally:
        ex.terminate()
    return np.asarray(r.values), kinds


def test_an_fmu_run_is_the_same_bit_for_bit_with_ctypes_calls(monkeypatch):
    fast, through_ctypes = _oscillator("fast", monkeypatch)
    if fmicall.module() is not None:
        assert not any(through_ctypes)
    slow, through_ctypes = _oscillator("ctypes", monkeypatch)
    assert all(through_ctypes) and fmicall.binder("getset", True) is None
    assert fast.shape == slow.shape and fast.size > 0
    np.testing.assert_array_equal(fast, slow)


def test_our_binary_moves_values_through_whichever_buffer_the_host_passes():
    s = System.from_toml(ROOT / "examples" / "oscillator.toml")
    s.stop_time = 0.01
    ex = s.build("fmu")
    try:
        ex.start()
        sl = ex.slaves["mass1"]
        raw = sl._raw
        reals = [v for v in sl.variables.values() if v.type == "Real"]
        outs = [v.vr for v in reals if v.causality == "output"]
        ins = [v.vr for v in reals if v.causality == "input"]
        a, b = Channel("Real", outs), Channel("Real", outs)
        assert raw.get["Real"](raw.component, a.vr_address, a.n, a.buffer_address) == 0
        assert raw.get["Real"](raw.component, b.vr_address, b.n, b.buffer_address) == 0
        np.testing.assert_array_equal(a.values, b.values)
        first = a.values.copy()
        # set the inputs through one buffer, then other values through another: the last one counts
        u, w = Channel("Real", ins), Channel("Real", ins)
        u.values[:] = 0.25
        w.values[:] = -0.75
        assert raw.set["Real"](raw.component, u.vr_address, u.n, u.buffer_address) == 0
        assert raw.set["Real"](raw.component, w.vr_address, w.n, w.buffer_address) == 0
        back = Channel("Real", ins)
        assert raw.get["Real"](raw.component, back.vr_address, back.n, back.buffer_address) == 0
        np.testing.assert_array_equal(back.values, -0.75)
        u.values[:] = 0.5  # the first buffer again, with new values
        assert raw.set["Real"](raw.component, u.vr_address, u.n, u.buffer_address) == 0
        assert raw.get["Real"](raw.component, back.vr_address, back.n, back.buffer_address) == 0
        np.testing.assert_array_equal(back.values, 0.5)
        assert raw.doStep(raw.component, 0.0, 1e-3, 1) == 0
        a.values[:] = np.nan
        assert raw.get["Real"](raw.component, a.vr_address, a.n, a.buffer_address) == 0
        assert np.all(np.isfinite(a.values)) and not np.array_equal(a.values, first)
    finally:
        ex.terminate()
