"""Reference solution of eq. (17) around the tube's circumference by finite volumes.

An independent check of the two-harmonic reduction in :mod:`components.thermal`:
the wall temperature ``T(phi, t)`` of a uniformly lit thin-walled tube is
solved on ``N`` equal cells around the circumference with

* the exact ``T^4`` radiation of every cell to 0 K,
* the exact lit/shaded switch: each cell absorbs
  ``alpha_s S f(t) (1/dphi) * integral over the cell of max(cos(phi), 0)``
  (``phi`` from the sun-facing direction), so the lit/shaded boundary falls
  inside cells where it must,
* second-order central differences for ``G d2T/dphi2`` (periodic),

integrated with SciPy's BDF method (analytic sparse Jacobian, tight
tolerances), piecewise between the eclipse exit and penumbra end. The mean
temperature is the average of the cells; the perturbation amplitude is the
first cosine Fourier coefficient of the cell averages divided by
``sinc(dphi/2)`` (the cell average of ``cos(phi)``), i.e. the continuous
field's ``cos(phi)`` amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import sparse
from scipy.integrate import solve_ivp

from components.errors import ParameterError
from components.spacecraft import T_INITIAL
from components.thermal import SIGMA, TubeThermal

__all__ = ["FDResult", "circumferential_fd", "lit_fraction_cells", "compare_with_harmonic"]


@dataclass(frozen=True)
class FDResult:
    """Finite-volume solution of eq. (17) for several beams.

    Attributes
    ----------
    t : ndarray (nt,)
        Output times (s).
    phi : ndarray (N,)
        Cell centres, from the sun-facing direction (rad).
    T : ndarray (n_beams, N, nt)
        Cell temperatures (K).
    mean : ndarray (n_beams, nt)
        Circumferential mean temperature (K).
    pert : ndarray (n_beams, nt)
        Amplitude of ``cos(phi)`` (towards the sun) of the field (K).
    pert_sin : ndarray (n_beams, nt)
        Amplitude of ``sin(phi)`` (zero by symmetry; a check).
    """

    t: np.ndarray
    phi: np.ndarray
    T: np.ndarray
    mean: np.ndarray
    pert: np.ndarray
    pert_sin: np.ndarray


def lit_fraction_cells(n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres and the exact cell average of ``max(cos(phi), 0)`` on ``n_points`` cells."""
    dphi = 2.0 * math.pi / n_points
    phi = dphi * np.arange(n_points)
    centre = (phi + math.pi) % (2.0 * math.pi) - math.pi   # in [-pi, pi)
    lo = np.clip(centre - 0.5 * dphi, -0.5 * math.pi, 0.5 * math.pi)
    hi = np.clip(centre + 0.5 * dphi, -0.5 * math.pi, 0.5 * math.pi)
    # a cell straddling phi = +-pi lies wholly in the shade: both ends clip to the same bound
    return phi, (np.sin(hi) - np.sin(lo)) / dphi


def circumferential_fd(t_eval: Any, S_normal: Any, tube: TubeThermal | None = None, *,
                       T0: float = T_INITIAL, n_points: int = 128, t_eclipse_exit: float = 0.0,
                       penumbra_s: float = 0.0, rtol: float = 1e-9,
                       atol: float = 1e-7) -> FDResult:
    """Solve eq. (17) around the circumference for one or more beams.

    Parameters
    ----------
    t_eval : array of float
        Increasing output times (s); the solution starts at ``t_eval[0]`` from
        a uniform ``T0``.
    S_normal : float or array
        Flux normal to each beam's axis at full sun, ``S0 |cos beta|`` (W/m2);
        ``tube.S0`` is not used.
    tube : TubeThermal, optional
        Material and section (Table 4 by default).
    T0 : float
        Initial uniform temperature (K).
    n_points : int
        Number of cells around the circumference (even, >= 8).
    t_eclipse_exit, penumbra_s : float
        Flux on at ``t_eclipse_exit``, linear ramp over ``penumbra_s``.
    rtol, atol : float
        BDF tolerances.

    Returns
    -------
    FDResult
    """
    tube = tube or TubeThermal()
    t_eval = np.asarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size < 1 or np.any(np.diff(t_eval) <= 0):
        raise ParameterError("circumferential_fd.t_eval: expected increasing times")
    S = np.atleast_1d(np.asarray(S_normal, dtype=float))
    if np.any(S < 0) or not np.all(np.isfinite(S)):
        raise ParameterError(f"circumferential_fd.S_normal = {S_normal!r}: expected values >= 0 (W/m2)")
    if not (isinstance(n_points, (int, np.integer)) and n_points >= 8 and n_points % 2 == 0):
        raise ParameterError(f"circumferential_fd.n_points = {n_points!r}: expected an even integer >= 8")
    if not T0 > 0:
        raise ParameterError(f"circumferential_fd.T0 = {T0!r}: expected a temperature > 0 (K)")
    nb, N = S.size, int(n_points)
    dphi = 2.0 * math.pi / N
    phi, q = lit_fraction_cells(N)
    C = tube.C
    kd = tube.G / (C * dphi * dphi)          # conduction between neighbouring cells (1/s)
    b = SIGMA * tube.eps / C
    src = (tube.alpha_s / C) * S[:, None] * q[None, :]      # (nb, N) absorbed flux / C at full sun

    lap1 = sparse.diags([np.ones(N - 1), -2.0 * np.ones(N), np.ones(N - 1)], [-1, 0, 1], format="lil")
    lap1[0, N - 1] = 1.0
    lap1[N - 1, 0] = 1.0
    lap = sparse.kron(sparse.identity(nb), lap1.tocsr(), format="csr") * kd

    pen = float(penumbra_s)
    cuts = [t_eval[0]]
    for tc in ((t_eclipse_exit, t_eclipse_exit + pen) if pen > 0 else (t_eclipse_exit,)):
        if t_eval[0] < tc < t_eval[-1]:
            cuts.append(tc)
    cuts.append(t_eval[-1])
    y = np.full(nb * N, float(T0))
    out = np.empty((nb * N, t_eval.size))
    out[:, 0] = y
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        mid = 0.5 * (lo + hi)
        # flux factor on this piece: f(t) = f0 + df (t - lo), eclipse / penumbra ramp / full sun
        if mid < t_eclipse_exit:
            f0, df = 0.0, 0.0
        elif pen > 0.0 and mid < t_eclipse_exit + pen:
            f0, df = (lo - t_eclipse_exit) / pen, 1.0 / pen
        else:
            f0, df = 1.0, 0.0
        s_flat = src.ravel()

        def rhs(t: float, y: np.ndarray, f0=f0, df=df) -> np.ndarray:
            return lap @ y - b * y ** 4 + (f0 + df * (t - lo)) * s_flat

        def jac(t: float, y: np.ndarray) -> sparse.spmatrix:
            return lap - sparse.diags(4.0 * b * y ** 3)

        sel = np.flatnonzero((t_eval > lo) & (t_eval <= hi))
        te = np.append(t_eval[sel], hi) if (sel.size == 0 or t_eval[sel[-1]] != hi) else t_eval[sel]
        sol = solve_ivp(rhs, (lo, hi), y, method="BDF", jac=jac, t_eval=te,
                        rtol=rtol, atol=atol, first_step=min(1e-3, hi - lo))
        if not sol.success:
            raise RuntimeError(f"circumferential_fd: BDF failed: {sol.message}")
        out[:, sel] = sol.y[:, :sel.size]
        y = sol.y[:, -1]
    T = out.reshape(nb, N, t_eval.size)
    sinc = math.sin(0.5 * dphi) / (0.5 * dphi)
    mean = T.mean(axis=1)
    pert = (2.0 / N) * np.einsum("bnt,n->bt", T, np.cos(phi)) / sinc
    pert_sin = (2.0 / N) * np.einsum("bnt,n->bt", T, np.sin(phi)) / sinc
    return FDResult(t_eval, phi, T, mean, pert, pert_sin)


def compare_with_harmonic(t_end: float = 3600.0, dt: float = 1.0, *, n_points: int = 128,
                          beta0_deg: float = 60.0, T0: float = T_INITIAL, t_eclipse_exit: float = 0.0,
                          penumbra_s: float = 0.0) -> dict[str, Any]:
    """Error of the two-harmonic :class:`~components.thermal.Thermal` model against eq. (17).

    Runs the component in paper mode (Table 4 data) and this finite-volume
    reference for the four beam classes on the same output grid.

    Returns
    -------
    dict
        ``t``, per-class arrays ``mean_h``, ``mean_fd``, ``pert_h``, ``pert_fd``
        (shape (4, nt)), and the error figures: ``err_mean_rel`` (largest
        ``|mean_h - mean_fd| / mean_fd`` over the run, per class),
        ``err_pert_over_final`` (largest ``|pert_h - pert_fd|`` over the run
        divided by the final FD amplitude), ``err_pert_rel_lit`` (largest
        pointwise ``|pert_h - pert_fd| / pert_fd`` once the flux is fully on
        and the FD amplitude exceeds 1 % of its final value).
    """
    from components.structure.geometry import BEAM_CLASSES
    from components.thermal import Thermal, paper_class_betas

    comp = Thermal(beta0_deg=beta0_deg, T0=T0, t_eclipse_exit=t_eclipse_exit, penumbra_s=penumbra_s)
    comp.initialize(0.0)
    tube = comp.tube()
    cls = comp.truss().beam_class
    first = np.array([int(np.flatnonzero(cls == k)[0]) for k in range(len(BEAM_CLASSES))])
    n = int(round(t_end / dt))
    t = dt * np.arange(n + 1)
    mean_h = np.empty((first.size, n + 1))
    pert_h = np.empty_like(mean_h)
    mean_h[:, 0], pert_h[:, 0] = comp["T_mean"][first], 0.0
    for i in range(n):
        comp.step(t[i], dt)
        mean_h[:, i + 1] = comp["T_mean"][first]
        pert_h[:, i + 1] = np.hypot(comp["T_y"], comp["T_z"])[first]
    betas = np.array(list(paper_class_betas(beta0_deg).values()))
    fd = circumferential_fd(t, tube.S0 * np.abs(np.cos(np.radians(betas))), tube, T0=T0,
                            n_points=n_points, t_eclipse_exit=t_eclipse_exit, penumbra_s=penumbra_s)
    err_pert = np.abs(pert_h - fd.pert)
    lit = (t >= t_eclipse_exit + penumbra_s)[None, :] & (fd.pert > 0.01 * fd.pert[:, -1:])
    rel_lit = np.where(lit, err_pert / np.where(lit, fd.pert, 1.0), 0.0)
    return {
        "t": t, "classes": list(BEAM_CLASSES), "beta_deg": betas,
        "mean_h": mean_h, "mean_fd": fd.mean, "pert_h": pert_h, "pert_fd": fd.pert,
        "err_mean_rel": np.max(np.abs(mean_h - fd.mean) / fd.mean, axis=1),
        "err_pert_over_final": np.max(err_pert, axis=1) / fd.pert[:, -1],
        "err_pert_rel_lit": np.max(rel_lit, axis=1),
    }


def main() -> None:
    """Print the error table of ``docs/thermal.md`` (``python -m hooptruss.thermal_fd``)."""
    cases = [("flux on at t = 0", {}),
             ("eclipse exit at 20 s, 30 s penumbra", {"t_eclipse_exit": 20.0, "penumbra_s": 30.0})]
    for label, kw in cases:
        for n_points in (64, 128, 256):
            r = compare_with_harmonic(3600.0, 1.0, n_points=n_points, **kw)
            print(f"{label}, N = {n_points}, 0..3600 s, dt = 1 s")
            print("  class             beta  max|dmean|/mean  max|dpert|/pert_final  max|dpert|/pert (lit)")
            for j, name in enumerate(r["classes"]):
                print(f"  {name:17s} {r['beta_deg'][j]:5.0f}  {100 * r['err_mean_rel'][j]:13.4f} %"
                      f"  {100 * r['err_pert_over_final'][j]:19.4f} %"
                      f"  {100 * r['err_pert_rel_lit'][j]:19.4f} %")


if __name__ == "__main__":
    main()
