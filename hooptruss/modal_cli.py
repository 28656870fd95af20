"""``cosim modal``: modal analysis of a hoop truss from the command line.

    cosim modal [--bays N] [--bay-width M] [--height M] [--modes N]
                [--elements-per-beam N] [--json]

Prints the natural frequencies, the mode labels and the mass; with the paper's
geometry (16 bays, 2 m, 2 m) the table sits beside Table 2. ``--json`` prints
a JSON object instead, with ``frequencies_hz`` (ascending) and ``mass_kg``.
"""

from __future__ import annotations

import argparse
import json
import math

from components.errors import ParameterError

__all__ = ["add_arguments", "main", "analyse"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``cosim modal`` options to ``parser``."""
    parser.add_argument("--bays", type=int, default=16, metavar="N", help="number of bays (>= 3; default 16)")
    parser.add_argument("--bay-width", type=float, default=2.0, metavar="M",
                        help="chord length between ring nodes, m (default 2)")
    parser.add_argument("--height", type=float, default=2.0, metavar="M", help="ring separation, m (default 2)")
    parser.add_argument("--modes", type=int, default=6, metavar="N", help="number of modes (default 6)")
    parser.add_argument("--elements-per-beam", type=int, default=1, metavar="N",
                        help="frame elements per beam (default 1)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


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

    if bays is None or bays < 3:
        raise ParameterError(f"--bays = {bays}: expected an integer >= 3")
    for name, v in (("--bay-width", bay_width), ("--height", height)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} = {v}: expected a length > 0 (m)")
    if elements_per_beam < 1:
        raise ParameterError(f"--elements-per-beam = {elements_per_beam}: expected an integer >= 1")
    n_free = 6 * (2 * bays + 4 * bays * (elements_per_beam - 1)) - 12
    if not 1 <= modes <= n_free:
        raise ParameterError(
            f"--modes = {modes}: expected an integer in 1..{n_free} (the free DOFs of this truss)"
        )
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


def main(args: argparse.Namespace) -> int:
    """Run ``cosim modal``; prints a table or JSON. Returns the exit status (0)."""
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
