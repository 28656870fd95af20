"""``cosim modal``: modal analysis of a hoop truss from the command line.

    cosim modal [--bays N] [--bay-width M] [--height M] [--modes N]
                [--elements-per-beam N] [--spacecraft] [--json]

Prints the natural frequencies, the mode labels and the mass; with the paper's
geometry (16 bays, 2 m, 2 m) the table sits beside Table 2. ``--json`` prints
a JSON object instead, with ``frequencies_hz`` (ascending) and ``mass_kg``.

``--spacecraft``: the elastic modes of the free-flying spacecraft (hub + rigid
boom + truss, the default hub of :mod:`components.spacecraft`) instead of the
clamped antenna's: the coupled reduced model with hub recoil from the ``--modes``
retained clamped modes beside the full free-free FE
(:mod:`hooptruss.spacecraft_fe`), see :func:`analyse_spacecraft`. The geometry
options apply to both models.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math

from components.errors import ParameterError

__all__ = ["add_arguments", "main", "analyse", "analyse_spacecraft"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``cosim modal`` options to ``parser``."""
    parser.add_argument("--bays", type=int, default=16, metavar="N", help="number of bays (>= 3; default 16)")
    parser.add_argument("--bay-width", type=float, default=2.0, metavar="M",
                        help="chord length between ring nodes, m (default 2)")
    parser.add_argument("--height", type=float, default=2.0, metavar="M", help="ring separation, m (default 2)")
    parser.add_argument("--modes", type=int, default=6, metavar="N", help="number of modes (default 6)")
    parser.add_argument("--elements-per-beam", type=int, default=1, metavar="N",
                        help="frame elements per beam (default 1)")
    parser.add_argument("--rrd", metavar="FILE", help="also write a Rerun recording that animates each mode "
                                                      "shape of the clamped truss (one 3D view per mode)")
    parser.add_argument("--spacecraft", action="store_true",
                        help="free-flying spacecraft (hub + boom + truss): reduced model with recoil "
                             "beside the full FE, instead of the clamped antenna")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


#: Lengths ``cosim modal`` accepts (m): outside them the truss is degenerate against its
#: tubes (radius 9.7 mm; shorter beams are not slender, longer ones overflow the stiffness
#: ``E I / L^3`` scaling) and the stiffness matrix is singular to double precision.
MIN_LENGTH, MAX_LENGTH = 0.05, 1.0e4
#: Largest ratio of height to bay width (either way) accepted by ``cosim modal``.
MAX_ASPECT = 1.0e3


def _check(bays: int, bay_width: float, height: float, modes: int, elements_per_beam: int) -> None:
    from components.structure.geometry import MAX_BAYS, MAX_ELEMENTS_PER_BEAM, check_truss_size

    if bays is None or not 3 <= bays <= MAX_BAYS:
        raise ParameterError(f"--bays = {bays}: expected an integer >= 3 and <= {MAX_BAYS}")
    for name, v in (("--bay-width", bay_width), ("--height", height)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} = {v}: expected a length > 0 (m)")
        if not MIN_LENGTH <= v <= MAX_LENGTH:
            raise ParameterError(f"{name} = {v:g}: expected a length in [{MIN_LENGTH:g}, {MAX_LENGTH:g}] m "
                                 "(outside it the truss is degenerate for its 9.7 mm tubes)")
    if not 1 / MAX_ASPECT <= height / bay_width <= MAX_ASPECT:
        raise ParameterError(f"--height / --bay-width = {height / bay_width:g}: expected a ratio in "
                             f"[{1 / MAX_ASPECT:g}, {MAX_ASPECT:g}] (a flatter or taller truss is degenerate)")
    if not 1 <= elements_per_beam <= MAX_ELEMENTS_PER_BEAM:
        raise ParameterError(f"--elements-per-beam = {elements_per_beam}: expected an integer in "
                             f"[1, {MAX_ELEMENTS_PER_BEAM}]")
    try:
        check_truss_size(bays, elements_per_beam, "cosim modal")
    except ParameterError as exc:
        raise ParameterError(f"--bays {bays} --elements-per-beam {elements_per_beam}: {exc}") from None
    n_free = 6 * (2 * bays + 4 * bays * (elements_per_beam - 1)) - 12
    if not 1 <= modes <= n_free:
        raise ParameterError(
            f"--modes = {modes}: expected an integer in 1..{n_free} (the free DOFs of this truss)"
        )


def analyse(bays: int = 16, bay_width: float = 2.0, height: float = 2.0, modes: int = 6,
            elements_per_beam: int = 1) -> dict:
    """Modal analysis of a clamped hoop truss (nodes 1 and N+1 clamped).

    Returns
    -------
    dict
        ``n_bays``, ``bay_width_m``, ``height_m``, ``elements_per_beam``,
        ``n_modes``, ``frequencies_hz`` (ascending), ``labels``, ``mass_kg``,
        and, for the paper's geometry, ``paper_hz`` and ``relative_error``
        (for the modes Table 2 has).

    Raises
    ------
    ParameterError
        One line naming the option and what was expected.
    """
    from components.structure.coupling import modal_model
    from .reproduce.modal import PAPER_HZ, PAPER_LABELS

    _check(bays, bay_width, height, modes, elements_per_beam)
    with _numerics(bays, bay_width, height):
        mm = modal_model(n_bays=bays, bay_width=bay_width, height=height, n_modes=modes,
                         elements_per_beam=elements_per_beam)
    out = {
        "n_bays": bays, "bay_width_m": bay_width, "height_m": height,
        "elements_per_beam": elements_per_beam, "n_modes": modes,
        "frequencies_hz": [float(f) for f in mm.frequencies_hz],
        "labels": list(mm.labels),
        "mass_kg": float(mm.antenna_mass),
    }
    if (bays, bay_width, height) == (16, 2.0, 2.0):
        k = min(modes, len(PAPER_HZ))
        out["paper_hz"] = list(PAPER_HZ[:k])
        out["paper_labels"] = list(PAPER_LABELS[:k])
        out["relative_error"] = [f / p - 1.0 for f, p in zip(out["frequencies_hz"][:k], PAPER_HZ)]
    return out


def analyse_spacecraft(bays: int = 16, bay_width: float = 2.0, height: float = 2.0, modes: int = 6,
                       elements_per_beam: int = 1) -> dict:
    """Elastic modes of the free-flying spacecraft: reduced model with recoil beside the full FE.

    ``reduced_frequencies_hz``: the free-flying elastic frequencies of the coupled
    reduced model built on the ``modes`` retained clamped modes, with hub recoil
    (:func:`components.structure.reduction.free_flying_frequencies` with
    ``recoil=True``); ``full_frequencies_hz``: the same number of elastic modes of
    the full free-free FE of hub + rigid boom + truss
    (:func:`hooptruss.spacecraft_fe.free_free_modes`). A Ritz projection on the
    retained modes, the reduced frequencies lie above the full ones and converge
    to them as ``modes`` grows.

    Returns
    -------
    dict
        Exactly ``reduced_frequencies_hz``, ``full_frequencies_hz`` (ascending,
        ``n_modes`` each), ``n_modes``, ``mass_kg`` and ``inertia_kg_m2`` (3x3, about
        the system mass centre), mass properties from the full FE.

    Raises
    ------
    ParameterError
        One line naming the option and what was expected.
    """
    _check(bays, bay_width, height, modes, elements_per_beam)
    with _numerics(bays, bay_width, height):
        full, mm = _spacecraft_models(bays, bay_width, height, modes, elements_per_beam)
    from components.structure.reduction import free_flying_frequencies

    m, _, J = full[1].mass_properties()
    return {
        "reduced_frequencies_hz": [float(w / (2 * math.pi)) for w in free_flying_frequencies(mm, recoil=True)],
        "full_frequencies_hz": [float(f) for f in full[0].frequencies_hz],
        "n_modes": modes,
        "mass_kg": float(m),
        "inertia_kg_m2": [[float(v) for v in row] for row in J],
    }


@contextlib.contextmanager
def _numerics(bays: int, bay_width: float, height: float):
    """Turn a numerical failure of the FE solvers into one ParameterError line."""
    import numpy as np

    try:
        yield
    except (RuntimeError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"modal analysis of {bays} bays, bay width {bay_width:g} m, height {height:g} m "
                             f"failed ({type(exc).__name__}: {exc}): a degenerate geometry for the solver") from None


def _spacecraft_models(bays, bay_width, height, modes, elements_per_beam):
    from components.structure.coupling import modal_model
    from .spacecraft_fe import free_free_modes, spacecraft_model

    sc = spacecraft_model(n_bays=bays, bay_width=bay_width, height=height, elements_per_beam=elements_per_beam)
    mm = modal_model(n_bays=bays, bay_width=bay_width, height=height, n_modes=modes,
                     elements_per_beam=elements_per_beam)
    return (free_free_modes(modes, sc), sc), mm


def _main_spacecraft(args: argparse.Namespace) -> int:
    ebp = getattr(args, "elements_per_beam", 1)
    res = analyse_spacecraft(args.bays, args.bay_width, args.height, args.modes, ebp)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    from components.structure.coupling import modal_model
    from components.structure.reduction import free_flying_frequencies

    pinned = free_flying_frequencies(
        modal_model(n_bays=args.bays, bay_width=args.bay_width, height=args.height, n_modes=args.modes,
                    elements_per_beam=ebp), recoil=False) / (2 * math.pi)
    J = res["inertia_kg_m2"]
    print(f"Free-flying spacecraft: hub + rigid boom + {args.bays}-bay truss ({args.bay_width:g} m, "
          f"{args.height:g} m, {ebp} element(s) per beam); mass {res['mass_kg']:.3f} kg, inertia about the "
          f"mass centre diag({J[0][0]:.2f}, {J[1][1]:.2f}, {J[2][2]:.2f}) kg m^2")
    print(f"Reduced: {res['n_modes']} clamped modes coupled to the free hub, with recoil; full: free-free FE.")
    print(f"{'mode':>4}  {'reduced (Hz)':>12}  {'full FE (Hz)':>12}  {'error':>9}  "
          f"{'hub pinned, no recoil (Hz)':>26}  {'error':>9}")
    for i, (fr, ff, fp) in enumerate(zip(res["reduced_frequencies_hz"], res["full_frequencies_hz"], pinned)):
        print(f"{i + 1:>4}  {fr:>12.5f}  {ff:>12.5f}  {100 * (fr / ff - 1):>+8.3f}%  {fp:>26.5f}  "
              f"{100 * (fp / ff - 1):>+8.3f}%")
    print("Without recoil (hub pinned to the system mass centre, the paper's hybrid coordinates) the "
          "error does not vanish as modes are added; with recoil it does.")
    return 0


def main(args: argparse.Namespace) -> int:
    """Run ``cosim modal``; prints a table or JSON. Returns the exit status (0)."""
    if getattr(args, "spacecraft", False):
        if getattr(args, "rrd", None):
            raise ParameterError("--rrd animates the clamped truss's modes; it does not combine with --spacecraft")
        return _main_spacecraft(args)
    if getattr(args, "rrd", None):
        from pathlib import Path

        from .mode_view import log_modes

        path = Path(args.rrd)
        if path.is_dir():
            raise ParameterError(f"--rrd {path}: is a folder; expected a recording file name")
        res = analyse(args.bays, args.bay_width, args.height, args.modes, getattr(args, "elements_per_beam", 1))
        log_modes(path, args.modes, n_bays=args.bays, bay_width=args.bay_width, height=args.height,
                  elements_per_beam=getattr(args, "elements_per_beam", 1))
        if not args.json:
            print(f"wrote {path} ({args.modes} mode shapes)")
    res = analyse(args.bays, args.bay_width, args.height, args.modes,
                  getattr(args, "elements_per_beam", 1))
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    paper = res.get("paper_hz", [])
    print(f"Hoop truss: {res['n_bays']} bays, bay width {res['bay_width_m']:g} m, height "
          f"{res['height_m']:g} m, {res['elements_per_beam']} element(s) per beam, nodes 1 and "
          f"{res['n_bays'] + 1} clamped; mass {res['mass_kg']:.3f} kg")
    if paper:
        print(f"{'mode':>4}  {'f (Hz)':>10}  {'label':<12}  {'Table 2 (Hz)':>12}  {'error':>8}  paper label")
    else:
        print(f"{'mode':>4}  {'f (Hz)':>10}  label")
    for i, (f, lab) in enumerate(zip(res["frequencies_hz"], res["labels"])):
        if i < len(paper):
            print(f"{i + 1:>4}  {f:>10.4f}  {lab:<12}  {paper[i]:>12.4f}  "
                  f"{100 * res['relative_error'][i]:>+7.2f}%  {res['paper_labels'][i]}")
        else:
            print(f"{i + 1:>4}  {f:>10.4f}  {lab}")
    if paper:
        print("Paper antenna mass 12.3595 kg = 128 m of tube; ours uses 2*sqrt(2) m diagonals.")
    return 0
