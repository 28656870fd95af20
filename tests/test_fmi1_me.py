"""FMI 1.0 model-exchange FMUs as members (cosim.slaves.me.FMU1MESlave).

A bouncing ball in C, FMI 1.0 model exchange, compiled here (tests/data/cfmu1_me): its
bounce times against the closed form (state events located by the member's solver), a
time event (a kick at t_kick), the FMU's termination request, fmpy's own FMI 1.0
model-exchange run with CVode to 1e-4 of each column's scale, ``cosim run model.fmu``, and
the refusal of rollback (FMI 1.0 has no FMU state).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim import System
from cosim.slaves.me import FMU1MESlave, open_member
from tests.conftest import compile_c_fmu

DATA = Path(__file__).resolve().parent / "data" / "cfmu1_me"
G, E, H0 = 9.81, 0.7, 1.0


@pytest.fixture(scope="module")
def ball(tmp_path_factory) -> Path:
    return compile_c_fmu(DATA, tmp_path_factory.mktemp("cfmu1_me"), "ball1", "Ball1.fmu")


def _bounce_times(n: int) -> np.ndarray:
    """t_1 = sqrt(2 h0 / g), then each flight lasts 2 e^k v_1 / g (v_1 = sqrt(2 g h0))."""
    v1 = math.sqrt(2 * G * H0)
    t = [v1 / G]
    for k in range(1, n):
        t.append(t[-1] + 2 * E ** k * v1 / G)
    return np.array(t)


def _run(path: Path, params: dict | None = None, stop: float = 2.0, h: float = 0.01, **kw):
    s = System(stop_time=stop, macro_step=h, isolate=False, **kw)
    s.add("ball", fmu=path, parameters=params or {}, solver={"rtol": 1e-10})
    with s.build("fmu") as ex:
        r = ex.run()
    return r, ex


def test_an_fmi1_model_exchange_fmu_is_picked_as_model_exchange(ball):
    s = open_member("ball", ball)
    assert isinstance(s, FMU1MESlave) and s.nx == 2 and s.nz == 1
    assert s.can_get_set_state is False


def test_bounce_times_equal_the_closed_form(ball):
    s = System(stop_time=2.3, macro_step=0.05, isolate=False)
    s.add("ball", fmu=ball, solver={"rtol": 1e-10})
    with s.build("fmu") as ex:
        r = ex.run()
        times = np.array(ex.members["ball"].slave.event_times)
    expected = _bounce_times(6)
    np.testing.assert_allclose(times[:6], expected, atol=1e-6)
    assert r.column("ball.bounces")[-1] == 6
    # before the first bounce the height is the free fall
    t, h = r.time, r.column("ball.h")
    sel = t < expected[0]
    np.testing.assert_allclose(h[sel], H0 - 0.5 * G * t[sel] ** 2, atol=1e-8)


def test_a_time_event_kicks_the_ball_at_its_time(ball):
    r, _ = _run(ball, {"t_kick": 0.2, "kick": 1.0}, stop=0.4, h=0.05)
    t, v = r.time, r.column("ball.v")
    before = t < 0.2 - 1e-12          # the row at t_kick holds the values after the event
    np.testing.assert_allclose(v[before], -G * t[before], atol=1e-9)
    np.testing.assert_allclose(v[~before], 1.0 - G * t[~before], atol=1e-9)


def test_termination_request_ends_the_run_at_the_bounce(ball):
    r, _ = _run(ball, {"stop_after": 2}, stop=2.0, h=0.01)
    assert r.terminated is not None
    assert abs(r.terminated.time - _bounce_times(2)[1]) < 1e-6


def test_agrees_with_fmpys_fmi1_model_exchange_run(ball):
    import fmpy

    ref = fmpy.simulate_fmu(str(ball), fmi_type="ModelExchange", solver="CVode", stop_time=2.0,
                            output_interval=0.01, relative_tolerance=1e-10, output=["h", "v"])
    r, ex = _run(ball, stop=2.0, h=0.01)
    # fmpy records two rows at an event (before, after): compare on our grid away from the bounces
    bounces = ref["time"][1:][np.diff(ref["v"]) > 0.5]
    far = np.min(np.abs(r.time[:, None] - bounces[None, :]), axis=1) > 1e-6
    assert len(bounces) == 4 and far.sum() >= len(r.time) - 4
    for col in ("h", "v"):
        theirs = np.interp(r.time[far], ref["time"], ref[col])
        scale = np.abs(ref[col]).max()
        assert np.abs(r.column(f"ball.{col}")[far] - theirs).max() < 1e-4 * scale, col


def test_rollback_is_refused_in_one_line(ball):
    with pytest.raises(Exception) as e:
        _run(ball, stop=0.1, h=0.05, algorithm="implicit")
    msg = str(e.value)
    assert "\n" not in msg and "ball" in msg and "state" in msg, msg


def test_cosim_run_an_fmi1_model_exchange_fmu_alone(ball, tmp_path):
    csv = tmp_path / "out.csv"
    run = subprocess.run([sys.executable, "-m", "cosim", "run", str(ball), "--macro-step", "0.01",
                          "--stop-time", "0.4", "--csv", str(csv)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    data = np.genfromtxt(csv, delimiter=",", names=True)
    np.testing.assert_allclose(data["Ball1h"], H0 - 0.5 * G * data["time"] ** 2, atol=1e-6)
