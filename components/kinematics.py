"""Attitude kinematics: quaternions, the 3-2-1 Euler sequence and its rate matrices.

Conventions (used by the attitude component, the controllers and the reference):

* Quaternion ``q = [q0, q1, q2, q3]``, **scalar first**, unit norm, rotating body
  vectors into the inertial frame: ``v_inertial = R(q) v_body``.
* Angular rate ``w`` is the body rate of the body frame relative to the inertial
  frame, in body axes; ``q' = 1/2 q (x) [0, w]`` (quaternion product).
* Euler angles ``[roll, pitch, yaw] = [phi, theta, psi]`` in the aerospace
  **3-2-1 (z-y'-x'') sequence**: ``R = Rz(psi) Ry(theta) Rx(phi)``.
  Roll and yaw lie in (-pi, pi], pitch in [-pi/2, pi/2].
* Euler rates (the paper's eq. 27, ``theta' = R(theta) w``, whose printed matrix
  is garbled; this is the standard 3-2-1 matrix)::

      phi'   = p + (q sin phi + r cos phi) tan theta
      theta' =      q cos phi - r sin phi
      psi'   =     (q sin phi + r cos phi) / cos theta

  singular at pitch = +-90 deg (gimbal lock). Its inverse
  :func:`euler_rate_inverse` (``w = E(theta) theta'``) is finite everywhere,
  which is what the controller needs (eq. 31 uses ``R^-1``).

At the singularity :func:`quat_to_euler` reports ``gimbal_lock = True`` and
returns finite angles: roll set to 0, the whole rotation about the vertical in
yaw (only ``yaw - roll`` or ``yaw + roll`` is defined there), pitch exactly
+-pi/2. Nothing here ever returns NaN for a finite unit quaternion.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "GIMBAL_LOCK_COS",
    "quat_multiply",
    "quat_normalize",
    "quat_from_rotation_vector",
    "quat_to_dcm",
    "quat_from_euler",
    "quat_to_euler",
    "quat_derivative",
    "quat_from_axis_angle",
    "euler_rate_matrix",
    "euler_rate_inverse",
    "euler_rate_inverse_dot",
    "skew",
]

#: Pitch is reported as singular (gimbal lock) when ``cos(pitch)`` is below this.
GIMBAL_LOCK_COS = 1e-6

# Plain Python floats inside every function here: numpy's per-call overhead on 3- and
# 4-vectors is 10-50 times the arithmetic. The formulas and their order are those of the
# numpy version; only ``math.atan2``/``math.hypot``/``math.tan`` and the plain-float norm may
# round differently from numpy's in the last bit.


def _floats(x) -> list:
    """The elements of a short vector as Python floats (fast for ndarrays)."""
    if type(x) is np.ndarray:
        if x.dtype == float and x.ndim == 1:
            return x.tolist()
        return x.astype(float).ravel().tolist()
    return [float(v) for v in x]


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[v]x`` with ``[v]x u = v x u``."""
    x, y, z = _floats(v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a (x) b`` of scalar-first quaternions."""
    a0, a1, a2, a3 = _floats(a)
    b0, b1, b2, b3 = _floats(b)
    return np.array([
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """``q / |q|`` (the sign is kept, so an integrated quaternion stays continuous)."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"quaternion {q!r} cannot be normalised")
    return q / n


def quat_derivative(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``q' = 1/2 q (x) [0, w]`` for body rate ``w`` (rad/s)."""
    q0, q1, q2, q3 = _floats(q)
    p, r_, s = _floats(w)
    return np.array([
        0.5 * (-q1 * p - q2 * r_ - q3 * s),
        0.5 * (q0 * p + q2 * s - q3 * r_),
        0.5 * (q0 * r_ + q3 * p - q1 * s),
        0.5 * (q0 * s + q1 * r_ - q2 * p),
    ])


def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R(q)`` taking body components to inertial components."""
    q0, q1, q2, q3 = _unit(q)
    return np.array([
        [1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)],
    ])


def _unit(q) -> tuple[float, float, float, float]:
    # q / |q| in plain floats
    q0, q1, q2, q3 = _floats(q)
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return q0 / n, q1 / n, q2 / n, q3 / n


def quat_from_axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Quaternion of a rotation by ``angle`` (rad) about the unit vector ``axis``."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * axis])


def quat_from_rotation_vector(theta: np.ndarray) -> np.ndarray:
    """Unit quaternion of the rotation by ``|theta|`` about ``theta`` (exact, also for tiny angles)."""
    t0, t1, t2 = _floats(theta)
    a = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    if a < 1e-6:  # series: the relative error of both terms is below 1e-26
        c, k = 1.0 - a * a / 8.0, 0.5 * (1.0 - a * a / 24.0)
    else:
        c, k = math.cos(0.5 * a), math.sin(0.5 * a) / a
    return np.array([c, k * t0, k * t1, k * t2])


def quat_from_euler(euler: np.ndarray) -> np.ndarray:
    """Quaternion of the 3-2-1 Euler angles ``[roll, pitch, yaw]`` (rad)."""
    phi, theta, psi = 0.5 * np.asarray(euler, dtype=float)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    q = np.array([
        cp * ct * cf + sp * st * sf,
        cp * ct * sf - sp * st * cf,
        cp * st * cf + sp * ct * sf,
        sp * ct * cf - cp * st * sf,
    ])
    return quat_normalize(q)


def quat_to_euler(q: np.ndarray) -> tuple[np.ndarray, bool]:
    """3-2-1 Euler angles of a quaternion, with the singular pitch flagged.

    Parameters
    ----------
    q : array (4,)
        Scalar-first quaternion (normalised here).

    Returns
    -------
    euler : ndarray (3,)
        ``[roll, pitch, yaw]`` (rad), always finite.
    gimbal_lock : bool
        True when ``cos(pitch) < GIMBAL_LOCK_COS``; roll is then set to 0 and
        yaw carries the rotation about the vertical.
    """
    q0, q1, q2, q3 = _unit(q)
    s = 2.0 * (q0 * q2 - q1 * q3)  # sin(pitch)
    s = min(1.0, max(-1.0, s))
    c = math.hypot(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))  # |cos(pitch)|
    pitch = math.atan2(s, c)
    pi = math.pi
    if c < GIMBAL_LOCK_COS:
        # R = Rz(psi) Ry(+-pi/2) Rx(phi) depends on psi -+ phi only; report phi = 0
        yaw = math.atan2(-2.0 * (q1 * q2 - q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3))
        return np.array([0.0, math.copysign(0.5 * pi, s), pi if yaw == -pi else yaw]), True
    roll = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    yaw = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    # atan2(-0.0, x < 0) is -pi: report the documented (-pi, pi]
    return np.array([pi if roll == -pi else roll, pitch, pi if yaw == -pi else yaw]), False


def euler_rate_matrix(euler: np.ndarray) -> np.ndarray:
    """``R(theta)`` of eq. (27), ``theta' = R w``, 3-2-1 sequence (singular at pitch +-90 deg).

    Raises
    ------
    ValueError
        At the singular pitch (``cos(pitch) < GIMBAL_LOCK_COS``).
    """
    phi, theta, _ = _floats(euler)
    ct = math.cos(theta)
    if abs(ct) < GIMBAL_LOCK_COS:
        raise ValueError(f"Euler rate matrix is singular at pitch = {math.degrees(theta):.6g} deg")
    sf, cf, tt = math.sin(phi), math.cos(phi), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def euler_rate_inverse(euler: np.ndarray) -> np.ndarray:
    """``E(theta) = R(theta)^-1``: ``w = E theta'`` (finite at every attitude)."""
    phi, theta, _ = _floats(euler)
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def euler_rate_inverse_dot(euler: np.ndarray, euler_dot: np.ndarray) -> np.ndarray:
    """Time derivative of :func:`euler_rate_inverse` along ``theta'``."""
    phi, theta, _ = _floats(euler)
    dphi, dtheta, _ = _floats(euler_dot)
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([
        [0.0, 0.0, -ct * dtheta],
        [0.0, -sf * dphi, cf * ct * dphi - sf * st * dtheta],
        [0.0, -cf * dphi, -sf * ct * dphi - cf * st * dtheta],
    ])
