"""Accelerations of the fixed-point iteration of implicit coupling (pure functions of the iterates).

Implicit coupling repeats a time window (macro step) until the coupled values
``x`` the slaves were given equal what their step returned, ``x~ = H(x)``: a
fixed point of ``H``. The plain iteration ``x <- x~`` is the explicit scheme
repeated and diverges where that is unstable (strong coupling, added mass).
An *acceleration* proposes the next ``x`` from the iterates seen so far.

Every class here has the same small interface:

* ``start_window(weights=None)``: a new time window begins (the iterates of the
  last one are finished with); ``weights`` (one positive number per element of
  ``x``, optional) scale the elements in every inner product, so values of
  different units and sizes count alike (preCICE's *preconditioners*);
* ``next(x, x_tilde) -> x_new``: ``x`` is the input the step used, ``x_tilde``
  what it returned; the result is the input for the next iteration.

Objects keep the state of one run (the implicit algorithm makes them in its
``start()``; they are never shared between runs). Only numpy is used.

Sources
-------
* Constant under-relaxation ``x + omega (x~ - x)``: the classic remedy, stable
  for small enough ``omega`` when the iteration's Jacobian has its eigenvalues
  on one side of 1.
* :class:`Aitken`: dynamic under-relaxation, U. Küttler and W. A. Wall,
  "Fixed-point fluid-structure interaction solvers with dynamic relaxation",
  Comput. Mech. 43 (2008) 61-72, eq. (44): with residuals ``r = x~ - x``,
  ``omega_k = -omega_{k-1} r_{k-1}^T (r_k - r_{k-1}) / |r_k - r_{k-1}|^2``.
  As in preCICE (``AitkenAcceleration``), the first iteration of a window uses
  ``sign(omega) min(omega_0, |omega|)`` of the last factor.
* :class:`IQNILS`: the interface quasi-Newton method with an approximation of
  the inverse Jacobian from a least-squares model, J. Degroote, K.-J. Bathe and
  J. Vierendeels, "Performance of a new partitioned procedure versus a
  monolithic procedure in fluid-structure interaction", Comput. Struct. 87
  (2009) 793-801. Columns ``V = [dr_i]`` (differences of residuals) and ``W =
  [dx~_i]`` (differences of the returned values); ``alpha = argmin |V alpha +
  r_k|``, ``x_{k+1} = x~_k + W alpha``. For a linear ``H`` of dimension ``n`` it
  is exact once ``V`` spans the space, so it converges in at most ``n + 1``
  updates (it is then GMRES in disguise). Columns of past windows are kept
  (``reuse``, preCICE's ``time-windows-reused``), newest first, and a column
  whose part orthogonal to the newer ones is below ``filter_eps`` of its
  length is dropped (preCICE's QR2 filter: B. Haelterman, A. Bogaers, K.
  Scheufele, B. Uekermann, M. Mehl, "Improving the performance of the
  partitioned QN-ILS procedure for fluid-structure interaction problems:
  filtering", Comput. Struct. 171 (2016) 9-17), so the least-squares problem
  stays well conditioned when old columns repeat newer information.
"""

from __future__ import annotations

from collections import deque
from typing import Deque

import math

import numpy as np

__all__ = ["Acceleration", "Relaxation", "Aitken", "IQNILS", "ACCELERATIONS", "make_acceleration"]


def _omega(value: float, what: str) -> float:
    """A relaxation factor in (0, 1], or a one-line ValueError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or \
            not (0.0 < float(value) <= 1.0):
        raise ValueError(f"{what} must be a number in (0, 1], got {value!r}")
    return float(value)


class Acceleration:
    """Base of the accelerations: plain substitution ``x_new = x~`` with optional weights.

    Subclasses override :meth:`next` and, if they keep state across
    iterations, :meth:`start_window`.
    """

    def __init__(self) -> None:
        self._w: np.ndarray | None = None

    def start_window(self, weights: np.ndarray | None = None) -> None:
        """Begin a time window; ``weights`` scale the elements in inner products (None: all 1)."""
        self._w = None if weights is None else np.asarray(weights, dtype=float).copy()

    def _scaled(self, v: np.ndarray) -> np.ndarray:
        """``v`` with each element multiplied by its weight (along the first axis)."""
        if self._w is None:
            return v
        return v * (self._w if v.ndim == 1 else self._w[:, None])

    def next(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """The next input from the input ``x`` used and the value ``x_tilde`` returned."""
        return np.array(x_tilde, dtype=float)


class Relaxation(Acceleration):
    """Constant under-relaxation ``x_new = x + omega (x~ - x)`` (``omega = 1``: plain fixed point).

    Parameters
    ----------
    omega : float
        In (0, 1].
    """

    def __init__(self, omega: float = 1.0) -> None:
        super().__init__()
        self.omega = _omega(omega, "omega")

    def next(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """``x + omega (x~ - x)``."""
        x = np.asarray(x, dtype=float)
        return x + self.omega * (np.asarray(x_tilde, dtype=float) - x)


class Aitken(Acceleration):
    """Aitken's dynamic under-relaxation (Küttler & Wall 2008, eq. 44; see the module docstring).

    ``x_new = x + omega_k r_k`` with ``r_k = x~_k - x_k`` and
    ``omega_k = -omega_{k-1} <r_{k-1}, r_k - r_{k-1}> / <r_k - r_{k-1}, r_k - r_{k-1}>``
    (weighted inner products); the first iteration of a window uses
    ``sign(omega) min(initial_omega, |omega|)`` of the last factor, as preCICE
    does. For a scalar affine map ``x -> a x + b`` (``a != 1``) the second
    update is the fixed point exactly (the secant through two iterates), so it
    converges where the plain iteration diverges (``|a| > 1``).

    Parameters
    ----------
    initial_omega : float
        In (0, 1]: the factor of the first iteration.
    """

    def __init__(self, initial_omega: float = 0.5) -> None:
        super().__init__()
        self.initial_omega = _omega(initial_omega, "initial_omega")
        self.omega = self.initial_omega
        self._r_prev: np.ndarray | None = None

    def start_window(self, weights: np.ndarray | None = None) -> None:
        """Begin a window: forget the last residual; the next factor is the bounded last one."""
        super().start_window(weights)
        self._r_prev = None

    def next(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """``x + omega_k (x~ - x)`` with Aitken's factor."""
        x = np.asarray(x, dtype=float)
        r = np.asarray(x_tilde, dtype=float) - x
        if self._r_prev is None:
            self.omega = float(np.copysign(min(self.initial_omega, abs(self.omega)), self.omega))
        else:
            dr = self._scaled(r - self._r_prev)
            den = float(dr @ dr)
            if den > 0.0 and np.isfinite(den):
                self.omega = -self.omega * float(self._scaled(self._r_prev) @ dr) / den
        self._r_prev = r
        return x + self.omega * r


class IQNILS(Acceleration):
    """Interface quasi-Newton with inverse Jacobian from a least-squares model (Degroote et al. 2009).

    Within a window, iterate ``k`` adds the columns ``r_k - r_{k-1}`` to ``V`` and
    ``x~_k - x~_{k-1}`` to ``W``; ``alpha`` minimises ``|V alpha + r_k|`` (weighted)
    and ``x_{k+1} = x~_k + W alpha``. Without any column (first iteration of
    the first window, or no reuse) it under-relaxes with ``initial_omega``.

    Parameters
    ----------
    reuse : int
        Past windows whose columns are kept (0: each window starts afresh).
    filter_eps : float
        A column is dropped when its part orthogonal to the newer columns is
        below ``filter_eps`` times its length (QR2 filter; 0 keeps every
        column that is not exactly dependent). The default 1e-2 is the
        robust choice: on the free spacecraft, 1e-6 kept nearly dependent
        columns of past windows that sent the iteration astray where a
        reaction wheel reached its momentum capacity (a kink in the map).
    initial_omega : float
        In (0, 1]: the relaxation used when there is no column.
    max_columns : int, optional
        The most columns used, newest first (default: no limit besides the
        filter, which keeps at most the dimension of ``x``).
    """

    def __init__(self, reuse: int = 8, filter_eps: float = 1e-2, initial_omega: float = 0.5,
                 max_columns: int | None = None) -> None:
        super().__init__()
        if isinstance(reuse, bool) or not isinstance(reuse, (int, np.integer)) or reuse < 0:
            raise ValueError(f"reuse must be a whole number >= 0, got {reuse!r}")
        if isinstance(filter_eps, bool) or not isinstance(filter_eps, (int, float, np.floating)) or \
                not (0.0 <= float(filter_eps) < 1.0):
            raise ValueError(f"filter_eps must be a number in [0, 1), got {filter_eps!r}")
        if max_columns is not None and (isinstance(max_columns, bool) or not isinstance(max_columns, (int, np.integer))
                                        or max_columns < 1):
            raise ValueError(f"max_columns must be a whole number >= 1 or None, got {max_columns!r}")
        self.reuse = int(reuse)
        self.filter_eps = float(filter_eps)
        self.initial_omega = _omega(initial_omega, "initial_omega")
        self.max_columns = None if max_columns is None else int(max_columns)
        self._old: Deque[tuple[list[np.ndarray], list[np.ndarray]]] = deque(maxlen=self.reuse or 1)
        self._V: list[np.ndarray] = []  # this window's columns, newest first
        self._W: list[np.ndarray] = []
        self._r_prev: np.ndarray | None = None
        self._xt_prev: np.ndarray | None = None
        #: columns kept by the filter at the last :meth:`next` (for reports and tests)
        self.columns_used = 0
        #: columns the filter dropped at the last :meth:`next`
        self.columns_dropped = 0

    def start_window(self, weights: np.ndarray | None = None) -> None:
        """Begin a window: this window's columns join the reused ones (the oldest beyond ``reuse`` go)."""
        super().start_window(weights)
        if self.reuse and self._V:
            self._old.appendleft((self._V, self._W))
        self._V, self._W = [], []
        self._r_prev = self._xt_prev = None

    def columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Every stored column, newest first, before filtering: ``(V, W)`` as ``(n, k)`` arrays."""
        vs = list(self._V) + [v for old in self._old for v in old[0]]
        ws = list(self._W) + [w for old in self._old for w in old[1]]
        if not vs:
            return np.zeros((0, 0)), np.zeros((0, 0))
        return np.column_stack(vs), np.column_stack(ws)

    def next(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """``x~ + W alpha`` with ``alpha`` the least-squares coefficients (relaxation without columns)."""
        x = np.asarray(x, dtype=float)
        xt = np.asarray(x_tilde, dtype=float)
        r = xt - x
        if self._r_prev is not None:
            self._V.insert(0, r - self._r_prev)
            self._W.insert(0, xt - self._xt_prev)
        self._r_prev, self._xt_prev = r, xt.copy()
        V, W = self.columns()
        if V.shape[1] and self.max_columns is not None:
            V, W = V[:, :self.max_columns], W[:, :self.max_columns]
        keep, Q, R = qr_filter(self._scaled(V), self.filter_eps) if V.shape[1] else ([], None, None)
        self.columns_used, self.columns_dropped = len(keep), V.shape[1] - len(keep)
        if not keep:
            return x + self.initial_omega * r
        assert Q is not None and R is not None
        # alpha = argmin |Vs alpha + rs| = -R^-1 Q^T rs (Vs = Q R, weighted)
        alpha = _back_substitute(R, -(Q.T @ self._scaled(r)))
        return xt + W[:, keep] @ alpha


def qr_filter(V: np.ndarray, eps: float) -> tuple[list[int], np.ndarray | None, np.ndarray | None]:
    """Thin QR of the columns of ``V`` (in order), dropping each column nearly dependent on those before it.

    Classical Gram-Schmidt with one re-orthogonalisation (CGS2); column ``j`` is
    dropped when the norm of its part orthogonal to the kept columns is at most
    ``eps`` times its own norm (or zero): preCICE's QR2 filter.

    Parameters
    ----------
    V : ndarray (n, k)
    eps : float
        In [0, 1).

    Returns
    -------
    keep : list of int
        Indices of the kept columns, in order.
    Q : ndarray (n, len(keep)) or None
        Orthonormal columns (None when none is kept).
    R : ndarray (len(keep), len(keep)) or None
        Upper triangular, ``V[:, keep] = Q R``.
    """
    n, k = V.shape
    Q = np.zeros((n, k))
    R = np.zeros((k, k))
    keep: list[int] = []
    first = 0
    if 0 < k <= n and np.all(np.isfinite(V)):
        # the leading columns in one Householder QR: up to the first column that fails the
        # test below, |R_jj| is the norm of its part orthogonal to the (all kept) columns before it
        Qh, Rh = np.linalg.qr(V)
        d = np.abs(np.diag(Rh))
        norms = np.sqrt(np.einsum("ij,ij->j", V, V))
        bad = np.flatnonzero(~((d > eps * norms) & (d > 1e-14 * norms)))
        first = int(bad[0]) if len(bad) else k
        sign = np.where(np.diag(Rh)[:first] < 0.0, -1.0, 1.0)
        Q[:, :first] = Qh[:, :first] * sign
        R[:first, :first] = Rh[:first, :first] * sign[:, None]
        keep = list(range(first))
    for j in range(first, k):
        v = np.array(V[:, j], dtype=float)
        norm = math.sqrt(float(v @ v))
        if norm == 0.0 or not math.isfinite(norm):
            continue
        m = len(keep)
        coef = np.zeros(m)
        if m:
            Qm = Q[:, :m]
            for _ in range(2):  # classical Gram-Schmidt twice: "twice is enough" (Giraud et al. 2005)
                c = Qm.T @ v
                coef += c
                v -= Qm @ c
        rest = math.sqrt(float(v @ v))
        if rest <= eps * norm or rest <= 1e-14 * norm:
            continue
        Q[:, m] = v / rest
        R[:m, m] = coef
        R[m, m] = rest
        keep.append(j)
    if not keep:
        return [], None, None
    m = len(keep)
    return keep, Q[:, :m].copy(), R[:m, :m].copy()


def _back_substitute(R: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``R a = b`` for upper triangular ``R`` with a non-zero diagonal."""
    m = len(b)
    a = np.zeros(m)
    for i in range(m - 1, -1, -1):
        a[i] = (b[i] - R[i, i + 1:] @ a[i + 1:]) / R[i, i]
    return a


#: The names the implicit algorithm's ``acceleration`` option takes.
ACCELERATIONS = ("none", "constant", "aitken", "iqn-ils")


def make_acceleration(name: str, *, initial_omega: float = 0.5, reuse: int = 8,
                      filter_eps: float = 1e-2) -> Acceleration:
    """A new acceleration object of kind ``name`` (:data:`ACCELERATIONS`).

    ``"none"``: plain fixed point (``x_new = x~``); ``"constant"``:
    :class:`Relaxation` with ``omega = initial_omega``; ``"aitken"``:
    :class:`Aitken`; ``"iqn-ils"``: :class:`IQNILS`.
    """
    if name == "none":
        return Relaxation(1.0)
    if name == "constant":
        return Relaxation(initial_omega)
    if name == "aitken":
        return Aitken(initial_omega)
    if name == "iqn-ils":
        return IQNILS(reuse=reuse, filter_eps=filter_eps, initial_omega=initial_omega)
    raise ValueError(f"acceleration must be one of {', '.join(ACCELERATIONS)}, got {name!r}")
