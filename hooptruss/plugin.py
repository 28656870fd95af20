"""Registration of the spacecraft application with the generic master.

``pyproject.toml`` names :func:`register` as the ``hooptruss`` entry point of
the ``cosim.plugins`` group, so an installed toolkit registers, on first use:

* the component models of :data:`hooptruss.catalog.CATALOG`;
* the ``cosim modal`` and ``cosim reproduce`` sub-commands;
* the Rerun 3D truss view and class temperatures for systems that contain the
  hoop-truss structure or thermal components.

A user's own application registers the same way (see :mod:`cosim.registry`).
"""

from __future__ import annotations

from typing import Any

__all__ = ["register"]


def register(registry: Any) -> None:
    """Register the spacecraft catalogue, sub-commands and recording extras with ``registry``."""
    from .catalog import ALIASES, CATALOG

    for name, target in CATALOG.items():
        registry.add_model(name, target, aliases=ALIASES.get(name, ()))
    registry.add_command("modal", "modal analysis of a hoop truss", _modal_arguments, _modal_run)
    registry.add_command("reproduce", "run the paper's analyses beside the paper's values",
                         _reproduce_arguments, _reproduce_run)
    registry.add_recording_extras(_extras)


def _modal_arguments(parser: Any) -> None:
    from . import modal_cli

    modal_cli.add_arguments(parser)


def _modal_run(args: Any) -> int:
    from . import modal_cli

    return int(modal_cli.main(args) or 0)


def _reproduce_arguments(parser: Any) -> None:
    from .reproduce import SECTIONS

    parser.add_argument("--only", nargs="+", metavar="SECTION",
                        help=f"sections to run: {', '.join(SECTIONS)} (default: all)")
    parser.add_argument("--json", help="write the results as JSON here")
    parser.add_argument("--report", help="write the markdown report here "
                                         "(default with no --only: docs/reproduction.md)")
    parser.add_argument("--figures", metavar="DIR",
                        help="write PNG equivalents of the paper's Figures 8-18 here and embed them in the "
                             "report beside each section (default: docs/figures when the default report "
                             "is regenerated)")


def _reproduce_run(args: Any) -> int:
    from .reproduce.driver import main

    return int(main(args) or 0)


def _extras(system: Any, deformation_scale: float | None = None) -> list:
    from .layouts import extras_for

    return extras_for(system, deformation_scale=deformation_scale)
