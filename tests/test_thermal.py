"""Thermal component: closed-form steady states and transients, lighting modes, stepping, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.errors import ParameterError, PortError, StepError
from components.structure.geometry import BEAM_CLASSES, hoop_truss
from components.thermal import (
    SIGMA,
    Thermal,
    TubeThermal,
    bay_beams,
    flux_factor,
    geometric_lighting,
    paper_class_betas,
    paper_lighting,
    sun_for_bay_face,
)

TUBE = TubeThermal()
CLASS_BETAS = np.array([60.0, 30.0, 75.0, 15.0])  # BEAM_CLASSES order, beta0 = 60


def simulate(comp: Thermal, t_end: float, h: float, t0: float = 0.0, every: int = 1):
    """Step ``comp`` from t0 to t_end with macro step h; outputs every ``every`` steps."""
    comp.initialize(t0)
    n = int(round((t_end - t0) / h))
    ts, out = [t0], [(comp.get("T_mean"), comp.get("T_y"), comp.get("T_z"))]
    for i in range(n):
        comp.step(t0 + i * h, h)
        if (i + 1) % every == 0:
            ts.append(t0 + (i + 1) * h)
            out.append((comp.get("T_mean"), comp.get("T_y"), comp.get("T_z")))
    tm, ty, tz = (np.array(a) for a in zip(*out))
    return np.array(ts), tm, ty, tz


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


# --------------------------------------------------------------------------- closed forms
def test_closed_form_steady_states_match_hand_computation():
    C = 7860 * 502 * (9.733e-3 - 9.53e-3)
    G = 16.6 * (9.733e-3 - 9.53e-3) / 9.733e-3 ** 2
    for beta in CLASS_BETAS:
        cb = math.cos(math.radians(beta))
        tb = (0.6 * 1350 * cb / (math.pi * SIGMA * 0.13)) ** 0.25
        k = G + 4 * SIGMA * 0.13 * tb ** 3
        assert TUBE.steady_mean(beta) == pytest.approx(tb, rel=1e-14)
        assert TUBE.steady_pert(beta) == pytest.approx(0.6 * 1350 * cb / 2 / k, rel=1e-14)
        assert TUBE.tau_pert(beta) == pytest.approx(C / k, rel=1e-14)
        assert TUBE.tau_mean(beta) == pytest.approx(C / (4 * SIGMA * 0.13 * tb ** 3), rel=1e-14)
    # the closed-form table of docs/thermal.md (rounded there)
    np.testing.assert_allclose(TUBE.steady_mean([15, 30, 60, 75]), [428.7, 417.2, 363.7, 308.5], atol=0.06)
    np.testing.assert_allclose(TUBE.steady_pert([15, 30, 60, 75]), [10.3, 9.3, 5.5, 2.9], atol=0.06)
    np.testing.assert_allclose(TUBE.tau_mean([15, 30, 60, 75]), [345, 374, 565, 926], atol=0.6)
    np.testing.assert_allclose(TUBE.tau_pert([15, 30, 60, 75]), [21.1, 21.2, 21.7, 22.0], atol=0.06)


def test_steady_states_all_classes_within_0p01_percent():
    comp = Thermal()
    t, tm, ty, tz = simulate(comp, 15000.0, 10.0, every=1500)
    truss = comp.truss()
    beta = CLASS_BETAS[truss.beam_class]
    np.testing.assert_allclose(tm[-1], TUBE.steady_mean(beta), rtol=1e-4)   # acceptance: 1e-3
    np.testing.assert_allclose(np.hypot(ty[-1], tz[-1]), TUBE.steady_pert(beta), rtol=1e-4)  # 1e-2


def _t_of_T(T: np.ndarray, T0: float, Tss: float, b: float) -> np.ndarray:
    """Exact time for dT/dt = b (Tss^4 - T^4) to go from T0 to T."""
    def F(x):
        return np.log(np.abs((Tss + x) / (Tss - x))) + 2 * np.arctan(x / Tss)
    return (F(T) - F(T0)) / (4 * b * Tss ** 3)


def test_mean_transient_matches_exact_solution():
    comp = Thermal(T0=330.0)
    t, tm, _, _ = simulate(comp, 3000.0, 5.0, every=20)
    b = SIGMA * TUBE.eps / TUBE.C
    truss = comp.truss()
    for k in range(4):
        j = int(np.flatnonzero(truss.beam_class == k)[0])
        tss = float(TUBE.steady_mean(CLASS_BETAS[k]))
        texact = _t_of_T(tm[1:, j], 330.0, tss, b)
        # the time at which the exact solution reaches our temperature: within 1e-6 of t
        np.testing.assert_allclose(texact, t[1:], rtol=1e-6)


def test_perturbation_time_constant_exact_at_steady_mean():
    # started at the steady mean, the mean stays put and T_pert = Tss (1 - exp(-t / tau_pert))
    tss = float(TUBE.steady_mean(60.0))
    comp = Thermal(T0=tss)
    t, tm, ty, tz = simulate(comp, 100.0, 0.5, every=10)
    j = 0  # a horizontal beam
    tau = float(TUBE.tau_pert(60.0))
    expected = TUBE.steady_pert(60.0) * (1 - np.exp(-t / tau))
    np.testing.assert_allclose(np.hypot(ty[:, j], tz[:, j]), expected, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(tm[:, j], tss, rtol=1e-12)
    # the fitted time constant
    lin = np.log(1 - np.hypot(ty[1:, j], tz[1:, j]) / TUBE.steady_pert(60.0))
    assert -1 / np.polyfit(t[1:], lin, 1)[0] == pytest.approx(tau, rel=1e-6)


def test_mean_time_constant_small_perturbation():
    tss = float(TUBE.steady_mean(30.0))
    comp = Thermal(T0=tss + 0.2)
    t, tm, _, _ = simulate(comp, 800.0, 2.0, every=10)
    j = 2 * 16  # a vertical beam, beta = 30
    slope = np.polyfit(t, np.log(tm[:, j] - tss), 1)[0]
    assert -1 / slope == pytest.approx(float(TUBE.tau_mean(30.0)), rel=2e-3)


def test_eclipse_cooling_exact_then_flux_on():
    comp = Thermal(T0=330.0, t_eclipse_exit=50.0)
    t, tm, ty, tz = simulate(comp, 60.0, 10.0)
    b = SIGMA * TUBE.eps / TUBE.C
    exact = 330.0 * (1 + 3 * b * 330.0 ** 3 * 50.0) ** (-1 / 3)   # dT/dt = -b T^4 in the dark
    np.testing.assert_allclose(tm[5], exact, rtol=1e-10)
    assert np.all(ty[:6] == 0) and np.all(tz[:6] == 0)
    assert np.all(np.hypot(ty[6], tz[6])[:16] > 0.5)   # lit after 50 s


def test_penumbra_ramp_and_S_normal():
    comp = Thermal(t_eclipse_exit=10.0, penumbra_s=20.0)
    comp.initialize(0.0)
    truss = comp.truss()
    cosb = np.abs(np.cos(np.radians(CLASS_BETAS[truss.beam_class])))
    np.testing.assert_allclose(comp["S_normal"], 0.0)
    comp.step(0.0, 20.0)
    np.testing.assert_allclose(comp["S_normal"], 0.5 * 1350 * cosb, rtol=1e-12)
    comp.step(20.0, 20.0)
    np.testing.assert_allclose(comp["S_normal"], 1350 * cosb, rtol=1e-12)
    np.testing.assert_allclose(flux_factor([5, 10, 15, 30, 40], 10.0, 20.0), [0, 0, 0.25, 1, 1])


# --------------------------------------------------------------------------- step size
def test_macro_step_independence_0p01_vs_10s():
    kw = dict(t_eclipse_exit=3.7, penumbra_s=8.0)   # kinks inside the first 10 s macro step
    tf, tmf, tyf, tzf = simulate(Thermal(**kw), 200.0, 0.01, every=1000)
    tc, tmc, tyc, tzc = simulate(Thermal(**kw), 200.0, 10.0)
    np.testing.assert_allclose(tf, tc, atol=1e-9)
    rel_mean = np.max(np.abs(tmf - tmc) / tmc)
    amp = np.max(np.hypot(tyf, tzf))
    rel_pert = max(np.max(np.abs(tyf - tyc)), np.max(np.abs(tzf - tzc))) / amp
    assert rel_mean < 1e-6      # acceptance: 1e-3
    assert rel_pert < 1e-6


def test_macro_step_independence_geometric_mode_1ms_vs_1s():
    truss = hoop_truss()
    sun = sun_for_bay_face(truss, 3, 50.0) + np.array([0.1, -0.2, 0.05])
    res = []
    for h, every in ((1e-3, 1000), (1.0, 1)):
        comp = Thermal(mode="geometric")
        comp.initialize(0.0)
        comp.set("sun_dir", sun)
        vals = []
        n = int(round(20.0 / h))
        for i in range(n):
            comp.step(i * h, h)
            if (i + 1) % every == 0:
                vals.append(np.concatenate([comp["T_mean"], comp["T_y"], comp["T_z"]]))
        res.append(np.array(vals))
    np.testing.assert_allclose(res[0], res[1], rtol=0, atol=1e-6)


# --------------------------------------------------------------------------- lighting
def test_paper_class_betas():
    assert paper_class_betas(60.0) == dict(zip(BEAM_CLASSES, (60.0, 30.0, 75.0, 15.0)))


@pytest.mark.parametrize("beta0", [60.0, 50.0, 30.0, -20.0])
def test_bay_face_sun_gives_the_paper_classes(beta0):
    truss = hoop_truss()
    beta, g = paper_lighting(truss, beta0)
    np.testing.assert_allclose(np.hypot(g[:, 0], g[:, 1]), np.abs(np.cos(np.radians(beta))), atol=1e-14)
    for k in range(truss.n_bays):
        s = sun_for_bay_face(truss, k, beta0)
        assert np.linalg.norm(s) == pytest.approx(1.0)
        # the sun lies in the bay's face plane (normal: chord x z)
        chord = truss.nodes[(k + 1) % 16] - truss.nodes[k]
        assert abs(np.cross(chord, [0, 0, 1]) @ s) < 1e-14
        idx = bay_beams(truss, k)
        gg = geometric_lighting(truss, s)[idx]
        np.testing.assert_allclose(gg, g[idx], atol=1e-14)
        # incidence from geometry: 90 deg minus the angle between sun and axis
        ex = truss.frames[idx, 0]
        beta_geo = 90.0 - np.degrees(np.arccos(np.clip(np.abs(ex @ s), 0, 1)))
        np.testing.assert_allclose(np.abs(np.cos(np.radians(beta_geo))),
                                   np.abs(np.cos(np.radians(beta[idx]))), atol=1e-12)


def test_paper_mode_directions():
    truss = hoop_truss()
    _, g = paper_lighting(truss, 60.0)
    n = 16
    # chords and diagonals: the face sun's projection is along +-ez (T_y = 0)
    np.testing.assert_allclose(g[:2 * n, 0], 0.0, atol=1e-14)
    np.testing.assert_allclose(g[3 * n:, 0], 0.0, atol=1e-14)
    np.testing.assert_allclose(g[:2 * n, 1], 0.5)
    # vertical: along its bay's chord, cos(pi/N) ey - sin(pi/N) ez, times sin(beta0)
    expected = np.sin(np.radians(60)) * np.array([np.cos(np.pi / n), -np.sin(np.pi / n)])
    np.testing.assert_allclose(g[2 * n:3 * n], np.broadcast_to(expected, (n, 2)), atol=1e-14)


@pytest.mark.parametrize("bay", [0, 5, 10])
def test_geometric_mode_reproduces_paper_mode_on_the_bay(bay):
    paper = Thermal()
    _, tmp, typ, tzp = simulate(paper, 300.0, 2.0)
    geo = Thermal(mode="geometric")
    geo.initialize(0.0)
    geo.set("sun_dir", sun_for_bay_face(geo.truss(), bay, 60.0) * 2.5)   # any length
    for i in range(150):
        geo.step(2.0 * i, 2.0)
    idx = bay_beams(geo.truss(), bay)
    np.testing.assert_allclose(geo["T_mean"][idx], tmp[-1][idx], rtol=1e-12)
    np.testing.assert_allclose(geo["T_y"][idx], typ[-1][idx], atol=1e-10)
    np.testing.assert_allclose(geo["T_z"][idx], tzp[-1][idx], atol=1e-10)
    # other bays see a different sun in geometric mode
    assert not np.allclose(geo["T_mean"], tmp[-1], rtol=1e-4)


def test_default_sun_dir_reproduces_paper_mode_on_bay_0():
    geo = Thermal(mode="geometric")
    np.testing.assert_allclose(geo["sun_dir"], sun_for_bay_face(geo.truss(), 0, 60.0))


def _run_geo(sun, t_end=150.0, h=1.5):
    c = Thermal(mode="geometric")
    c.initialize(0.0)
    c.set("sun_dir", sun)
    for i in range(int(round(t_end / h))):
        c.step(i * h, h)
    return c


def test_rotating_sun_about_beam_axis_rotates_perturbation():
    truss = hoop_truss()
    s = sun_for_bay_face(truss, 3, 60.0)
    for j in (3, 16 + 3, 32 + 3, 48 + 3):   # each class of bay 3
        ex = truss.frames[j, 0]
        for ang in (0.4, 1.9, -2.5):
            base, rot = _run_geo(s), _run_geo(rodrigues(ex, ang) @ s)
            v0 = np.array([base["T_y"][j], base["T_z"][j]])
            v1 = np.array([rot["T_y"][j], rot["T_z"][j]])
            r2 = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
            np.testing.assert_allclose(v1, r2 @ v0, atol=1e-10)
            assert rot["T_mean"][j] == pytest.approx(base["T_mean"][j], rel=1e-13)
            assert np.linalg.norm(v0) > 1.0


def test_rotating_sun_about_ring_axis_shifts_the_bays():
    truss = hoop_truss()
    s = sun_for_bay_face(truss, 0, 60.0) + np.array([0.3, 0.1, -0.2])
    base = _run_geo(s, 60.0)
    rot = _run_geo(rodrigues(np.array([0, 0, 1.0]), 2 * 2 * np.pi / 16) @ s, 60.0)
    for k in range(16):   # two bays on: the diagonal pattern repeats
        a, b = bay_beams(truss, k), bay_beams(truss, (k + 2) % 16)
        for port in ("T_mean", "T_y", "T_z"):
            np.testing.assert_allclose(rot[port][b], base[port][a], atol=1e-10)


def test_beam_parallel_to_sun_gets_no_flux():
    c = _run_geo(np.array([0.0, 0.0, 1.0]), 30.0)
    verticals = slice(32, 48)
    np.testing.assert_allclose(c["S_normal"][verticals], 0.0, atol=1e-10)
    np.testing.assert_allclose(c["T_y"][verticals], 0.0, atol=1e-12)
    assert np.all(c["T_mean"][verticals] < 330.0)   # radiating, unlit
    np.testing.assert_allclose(c["S_normal"][:32], 1350.0, rtol=1e-12)   # chords broadside


# --------------------------------------------------------------------------- component contract
def test_ports_follow_n_bays():
    c = Thermal(n_bays=8)
    for p in ("T_mean", "T_y", "T_z", "S_normal"):
        assert c.port(p).size == 32
        assert c.port(p).unit == ("W/m2" if p == "S_normal" else "K")
    assert c.port("sun_dir").size == 3 and c.port("n_bays").structural
    t, tm, _, _ = simulate(c, 10.0, 1.0)
    assert tm.shape == (11, 32)


def test_state_round_trip_is_exact():
    c = Thermal(mode="geometric")
    c.initialize(0.0)
    c.set("sun_dir", [0.2, 0.5, 0.8])
    for i in range(20):
        c.step(0.5 * i, 0.5)
    snap = c.get_state()
    for i in range(20, 40):
        c.step(0.5 * i, 0.5)
    first = [c.get(p) for p in ("T_mean", "T_y", "T_z", "S_normal")]
    d = Thermal(mode="geometric")   # a fresh instance, never initialised
    d.set_state(snap)
    for i in range(20, 40):
        d.step(0.5 * i, 0.5)
    for a, p in zip(first, ("T_mean", "T_y", "T_z", "S_normal")):
        np.testing.assert_array_equal(a, d.get(p))


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("name, value, match", [
    ("alpha_s", 0.0, r"alpha_s = 0.0: expected a finite number in \(0, 1\]"),
    ("alpha_s", 1.2, r"alpha_s = 1.2: expected a finite number in \(0, 1\]"),
    ("eps", 0.0, r"eps = 0.0: expected a finite number in \(0, 1\]"),
    ("eps", 1.01, r"eps = 1.01: expected"),
    ("S0", -1.0, r"S0 = -1.0: expected a finite number in \[0, inf\)"),
    ("T0", 0.0, r"T0 = 0.0: expected a finite number in \(0, inf\)"),
    ("T0", -10.0, r"T0 = -10.0"),
    ("r_outer", 0.0, r"r_outer = 0.0"),
    ("mode", "orbit", r"mode = 'orbit': expected one of 'paper', 'geometric'"),
    ("n_bays", 2, r"n_bays = 2: expected an integer >= 3"),
    ("c", float("nan"), r"Thermal.c = nan"),
])
def test_bad_parameters_rejected(name, value, match):
    with pytest.raises(ParameterError, match=match):
        Thermal(**{name: value})


def test_bad_parameter_set_later_rejected_and_named():
    c = Thermal()
    with pytest.raises(ParameterError, match=r"Thermal.eps = 2.0: expected"):
        c.set("eps", 2.0)
    with pytest.raises(ParameterError, match=r"structural parameter"):
        c.set("n_bays", 8)
    with pytest.raises(PortError, match=r"no port 'emissivity'; ports are: n_bays, mode"):
        c.set("emissivity", 0.5)


@pytest.mark.parametrize("r_inner", [9.733e-3, 0.02])
def test_zero_or_negative_wall_thickness_rejected(r_inner):
    c = Thermal(r_inner=r_inner)
    with pytest.raises(ParameterError, match=r"wall thickness r_outer - r_inner > 0"):
        c.initialize(0.0)


@pytest.mark.parametrize("sun", [[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0]])
def test_zero_sun_vector_is_a_step_error(sun):
    c = Thermal(mode="geometric")
    c.initialize(0.0)
    c.set("sun_dir", sun)
    with pytest.raises(StepError, match=r"Thermal.sun_dir = .*expected a finite non-zero vector"):
        c.step(0.0, 0.1)


def test_sun_dir_ignored_in_paper_mode_and_wrong_shape_rejected():
    c = Thermal()
    c.initialize(0.0)
    c.set("sun_dir", [0.0, 0.0, 0.0])
    c.step(0.0, 1.0)   # paper mode: the input is not used
    with pytest.raises(PortError, match=r"sun_dir: expected a vector of length 3"):
        c.set("sun_dir", [1.0, 0.0])


def test_helper_errors():
    truss = hoop_truss()
    with pytest.raises(ParameterError, match=r"bay = 16: expected an integer in \[0, 15\]"):
        sun_for_bay_face(truss, 16, 60.0)
    with pytest.raises(ParameterError, match=r"expected a finite non-zero 3-vector"):
        geometric_lighting(truss, [0, 0, 0])


def test_hot_side_faces_the_sun_in_the_structures_frames():
    # T = Tbar + T_y cos(phi_y) + T_z cos(phi_z): the sun along a beam's +ey makes T_y > 0
    truss = hoop_truss()
    for j in (0, 20, 40, 60):
        ey, ez = truss.frames[j, 1], truss.frames[j, 2]
        c = _run_geo(ey, 60.0)
        assert c["T_y"][j] > 5.0 and abs(c["T_z"][j]) < 1e-12
        c = _run_geo(-ez, 60.0)
        assert c["T_z"][j] < -5.0 and abs(c["T_y"][j]) < 1e-12
