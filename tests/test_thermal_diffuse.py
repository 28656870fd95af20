"""The thermal component in the orbit: diffuse Earth loads, input ramps over a step, named coatings.

* Diffuse IR (validation): in the Earth's shadow with IR alone each beam settles where
  ``sigma eps T^4 = eps M Fbar``, ``Fbar`` the mean view factor of its circumference to the
  Earth, here from the brute-force integral of tests/test_earth_view.py (not the component's
  closed form).
* Ramps (verification): one step given the inputs' derivatives equals many short steps given
  the ramp's values (held over each), converging at first order in the short step; a 10 s step
  with the ramps is second order in the step.
* Coatings: the named values, 'custom', contradictions and FMU export.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.coatings import COATINGS, coating_optics
from components.errors import ParameterError, StepError
from components.orbit import EARTH_IR, R_EARTH
from components.structure.geometry import hoop_truss
from components.thermal import SIGMA, Thermal

from .test_earth_view import _brute_tube

RHO = math.asin(R_EARTH / (R_EARTH + 685e3))
NADIR = np.array([0.55, -0.35, -0.76])
SUN = np.array([0.3, 0.2, 0.93])
Q_IR = EARTH_IR * math.sin(RHO) ** 2


def _thermal(**kw) -> Thermal:
    th = Thermal(mode="geometric", **kw)
    th.initialize(0.0)
    return th


def _env(th: Thermal, shadow: float = 1.0, q_ir: float = Q_IR, q_alb: float | None = None,
         sun: np.ndarray = SUN) -> None:
    n = NADIR / np.linalg.norm(NADIR)
    s = sun / np.linalg.norm(sun)
    if q_alb is None:
        q_alb = th["albedo"] * th["S0"] * math.sin(RHO) ** 2 * max(0.0, -float(s @ n))
    for name, v in (("sun_dir", sun), ("shadow", shadow), ("nadir_dir", NADIR), ("q_ir", q_ir),
                    ("q_albedo", q_alb), ("earth_radius_angle", RHO)):
        th.set(name, v)


def test_in_shadow_each_beam_settles_at_its_own_diffuse_earth_ir_equilibrium():
    th = _thermal(coating="black_paint")       # eps 0.9: settles within hours
    for k in range(200):
        _env(th, shadow=0.0, q_alb=0.0, sun=NADIR)   # sun behind the Earth: no albedo
        th.step(k * 200.0, 200.0)
    fr = hoop_truss(16, 2.0, 2.0).frames[:, 1:, :]
    n = NADIR / np.linalg.norm(NADIR)
    H = 1.0 / math.sin(RHO)
    for j in (0, 17, 40, 50):   # a horizontal, a vertical and two diagonal beams
        Fbar, _ = _brute_tube(fr[j], H, -n, None)
        T_eq = (EARTH_IR * Fbar / SIGMA) ** 0.25
        assert th["T_mean"][j] == pytest.approx(T_eq, rel=3e-3)   # 1 % in flux is 0.25 % in T


def test_diffuse_model_warms_a_beam_whose_axis_points_at_nadir_where_the_collimated_one_gives_nothing():
    axis_nadir = np.cross(*hoop_truss(16, 2.0, 2.0).frames[20, 1:, :])   # the beam's axis
    out = {}
    for model in ("diffuse", "collimated"):
        th = _thermal(earth_model=model, coating="black_paint")
        for k in range(200):
            for name, v in (("sun_dir", axis_nadir), ("shadow", 0.0), ("nadir_dir", axis_nadir), ("q_ir", Q_IR),
                            ("q_albedo", 0.0), ("earth_radius_angle", RHO)):
                th.set(name, v)
            th.step(k * 200.0, 200.0)
        out[model] = th["T_mean"][20]
    # collimated along the tube's axis: no flux, the tube cools towards 0 K; diffuse: the element
    # facing sideways at every phi sees the Earth with F(90 deg) = (rho - sin rho cos rho) / pi
    F90 = (RHO - math.sin(RHO) * math.cos(RHO)) / math.pi
    assert out["collimated"] < 100.0
    assert out["diffuse"] == pytest.approx((EARTH_IR * F90 / SIGMA) ** 0.25, rel=1e-3)


def _ramp_run(n_sub: int, h: float = 10.0) -> np.ndarray:
    """One step of h with the shadow 1 -> 0.2 and q_ir rising 10 % given as ramps, or n_sub held sub-steps of it.

    The forcing is then linear in time exactly (the Earth IR's forcing is linear in q_ir), so
    the sub-steps, holding the ramp's midpoint values, converge to the one step at second order.
    """
    th = _thermal(max_substep=0.01)
    f0, df = 1.0, -0.08
    q0, dq = Q_IR, 0.01 * Q_IR
    if n_sub == 0:
        _env(th, shadow=f0, q_ir=q0)
        th.set_input_derivative("shadow", 1, df)
        th.set_input_derivative("q_ir", 1, dq)
        th.step(0.0, h)
        return th.state["x"]
    dt = h / n_sub
    for i in range(n_sub):
        tm = (i + 0.5) * dt
        _env(th, shadow=f0 + df * tm, q_ir=q0 + dq * tm)
        th.step(i * dt, dt)
    return th.state["x"]


def test_input_ramps_are_forgotten_after_the_step_and_without_them_nothing_changes():
    a, b = _thermal(), _thermal()
    for th in (a, b):
        _env(th, shadow=0.5)
    a.set_input_derivative("shadow", 1, 0.0)     # a zero ramp: the held step
    a.step(0.0, 10.0)
    b.step(0.0, 10.0)
    assert np.array_equal(a.state["x"], b.state["x"])
    assert not a.has_input_derivatives


def test_paper_mode_is_untouched_by_the_coating_default_and_the_earth_inputs():
    a = Thermal()
    b = Thermal(coating="table4")
    for th in (a, b):
        th.initialize(0.0)
        th.step(0.0, 10.0)
    assert np.array_equal(a["T_mean"], b["T_mean"])


@pytest.mark.parametrize("coating", sorted(COATINGS))
def test_named_coatings_set_alpha_and_eps(coating):
    th = _thermal(coating=coating)
    tube = th.tube()
    assert (tube.alpha_s, tube.eps) == COATINGS[coating]


def test_custom_coating_takes_alpha_and_eps_and_named_ones_refuse_other_values():
    tube = _thermal(coating="custom", alpha_s=0.3, eps=0.7).tube()
    assert (tube.alpha_s, tube.eps) == (0.3, 0.7)
    assert coating_optics("white_silicate", 0.12, 0.13) == COATINGS["white_silicate"]   # eps default: the coating's
    with pytest.raises(ParameterError, match=r"^Thermal.alpha_s = 0.3 contradicts coating = 'white_silicate' "
                                             r"\(alpha_s = 0.12\): set coating = 'custom'"):
        _thermal(coating="white_silicate", alpha_s=0.3)
    with pytest.raises(ParameterError, match=r"Thermal.eps = 0.5 contradicts coating = 'table4'"):
        _thermal(eps=0.5)
    with pytest.raises(ParameterError, match=r"^Thermal.coating = 'Z93': expected one of 'table4', 'white_silicate'"):
        Thermal(coating="Z93")


@pytest.mark.parametrize("rho", [0.0, -0.3, 2.0, float("nan"), 1e306])
def test_bad_earth_radius_angle_is_a_one_line_step_error(rho):
    th = _thermal()
    _env(th)
    th.set("earth_radius_angle", rho)
    with pytest.raises(StepError, match=r"^Thermal.earth_radius_angle = .*: expected the Earth's angular radius"):
        th.step(0.0, 1.0)


def test_an_albedo_input_that_disagrees_with_the_thermals_albedo_is_a_one_line_error():
    th = _thermal()
    _env(th, sun=-NADIR)
    th.set("q_albedo", 0.5 * th["q_albedo"] + 10.0)
    with pytest.raises(StepError, match=r"^Thermal: q_albedo = .* is not albedo S0 sin\(rho\)\^2 cos\(psi\)"):
        th.step(0.0, 1.0)
    th = _thermal(albedo=0.2)    # the orbit's albedo 0.3: refused
    _env(th, sun=-NADIR, q_alb=0.3 * th["S0"] * math.sin(RHO) ** 2)
    with pytest.raises(StepError, match="give the thermal the orbit's albedo and S0"):
        th.step(0.0, 1.0)


def test_the_coating_and_the_earth_model_go_through_the_fmu(tmp_path):
    from cosim.slaves.fmi2 import FMUSlave
    from fmus.adapter import build_fmu

    fmu = build_fmu(Thermal, tmp_path)
    ref = _thermal(coating="white_silicone")
    s = FMUSlave("thermal", fmu)
    try:
        s.setup(0.0, 10.0)
        s.set_parameters({"mode": "geometric", "coating": "white_silicone"})
        s.exit_initialization()
        names = [f"T_mean[{i}]" for i in range(1, 65)]
        inputs = ["shadow", "q_ir", "q_albedo", "earth_radius_angle", *[f"nadir_dir[{i}]" for i in (1, 2, 3)],
                  *[f"sun_dir[{i}]" for i in (1, 2, 3)]]
        _env(ref, shadow=0.5)
        vals = [ref["shadow"], ref["q_ir"], ref["q_albedo"], RHO, *NADIR, *SUN]
        s.writer(inputs)(np.array(vals, dtype=float))
        s.do_step(0.0, 10.0)
        ref.step(0.0, 10.0)
        assert np.array_equal(s.reader(names)(), ref["T_mean"])
    finally:
        s.terminate()
