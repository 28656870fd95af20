"""Gravity-gradient-stable attitude: pitch libration at the expected frequency (Orbit + Attitude coupled).

Derivation (docs/orbit.md). Local-vertical local-horizontal frame: ``x`` along the velocity,
``z`` towards nadir, ``y = z x x`` along the negative orbit normal; it turns at the mean motion
``n`` about the orbit normal. A rigid body with principal axes along it, turned by a small pitch
``theta`` about ``y``, has its zenith direction ``rb = (sin theta, 0, -cos theta)`` (to first order
``(theta, 0, -1)``) in body axes, so the gravity-gradient torque ``3 n^2 rb x J rb`` about ``y`` is
``3 n^2 (J_z - J_x) theta`` (``mu / r^3 = n^2`` on a circular orbit). The orbit rate about ``y`` is
constant, so ``J_y theta'' = -3 n^2 (J_x - J_z) theta``: stable for ``J_x > J_z``, with

    omega_pitch = n sqrt(3 (J_x - J_z) / J_y).

Roll and yaw stay zero (the planar pitch motion is invariant); the inertias below are in the Lagrange
region ``J_y > J_x > J_z``, where roll and yaw are stable too. The amplitude (2 deg) shifts the
frequency by ``-(2 theta0)^2 / 16 = -3e-4`` (the nonlinear pendulum ``theta'' = -(omega^2 / 2) sin 2 theta``).
Measured: -3.1e-4 at h = 2 s (and 1 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from components.kinematics import quat_to_dcm
from components.orbit import MU_EARTH, R_EARTH
from cosim.system.system import System

JX, JY, JZ = 100.0, 120.0, 40.0


def _pitch_history(theta0_deg: float, h: float, periods: float):
    a = R_EARTH + 685e3
    n = math.sqrt(MU_EARTH / a ** 3)
    omega = n * math.sqrt(3.0 * (JX - JZ) / JY)
    stop = h * round(periods * 2.0 * math.pi / omega / h)
    # body axes at u = 0 in the 'beta' orbit frame: x along-track (0, 1, 0), y = -normal, z nadir (-1, 0, 0)
    R_lvlh = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    R0 = R_lvlh @ Rotation.from_euler("y", theta0_deg, degrees=True).as_matrix()
    x, y, z, w = Rotation.from_matrix(R0).as_quat()
    J = np.diag([JX, JY, JZ])
    s = System(stop_time=stop, macro_step=h, algorithm="gauss-seidel", order=["attitude", "orbit"])
    s.add("attitude", model="Attitude", parameters={
        "coupling": "hub_only", "hub_inertia": J.ravel().tolist(), "q0": [w, x, y, z], "w0": [0.0, -n, 0.0],
        "max_substep": h})
    s.add("orbit", model="Orbit", parameters={"J": J.ravel().tolist(), "q": [w, x, y, z], "beta_deg": 30.0})
    s.connect("attitude.q", "orbit.q")
    s.connect("orbit.T_gg", "attitude.T_ext")
    with s.build("inprocess") as ex:
        r = ex.run()
    q = np.column_stack([r.column(f"attitude.q[{i}]") for i in range(1, 5)])
    pos = np.column_stack([r.column(f"orbit.r_inertial[{i}]") for i in range(1, 4)])
    t = r.time
    pitch, off = [], []
    for k in range(len(t)):
        u = n * t[k]
        along = np.array([-math.sin(u), math.cos(u), 0.0])
        nadir = -pos[k] / np.linalg.norm(pos[k])
        L = np.column_stack([along, np.cross(nadir, along), nadir])   # LVLH axes in inertial
        Rrel = L.T @ quat_to_dcm(q[k])                                 # body relative to LVLH
        pitch.append(math.atan2(Rrel[0, 2], Rrel[0, 0]))
        off.append(abs(Rrel[1, 1] - 1.0))
    return t, np.array(pitch), np.array(off), omega


def _frequency(t: np.ndarray, x: np.ndarray) -> float:
    i = np.nonzero(np.sign(x[:-1]) * np.sign(x[1:]) < 0)[0]
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])   # linear interpolation of the crossings
    half = np.diff(tc)
    return math.pi / float(np.mean(half))


def test_pitch_librates_about_the_gravity_gradient_equilibrium_at_n_sqrt_3_dJ_over_Jy():
    t, pitch, off, omega = _pitch_history(2.0, 2.0, 3.0)
    assert np.max(off) < 1e-9                                     # roll and yaw stay at zero
    measured = _frequency(t, pitch)
    assert abs(measured / omega - 1.0) < 0.01                     # acceptance: within 1 %
    assert abs(measured / omega - 1.0 + 3e-4) < 1e-4              # what it gives: the amplitude shift -3e-4
    # the torque is held over each macro step (computed from the attitude at its start): a delay of
    # about h/2 that feeds energy in, an amplitude growth first order in h. Bounded here
    # (1.2 % over three periods at h = 2 s) and halving with h: a coupling error, not physics
    growth2 = np.max(np.abs(pitch)) / math.radians(2.0) - 1.0
    t4, pitch4, _, _ = _pitch_history(2.0, 4.0, 3.0)
    growth4 = np.max(np.abs(pitch4)) / math.radians(2.0) - 1.0
    assert 0.0 < growth2 < 0.02
    assert growth4 / growth2 == pytest.approx(2.0, rel=0.1)
