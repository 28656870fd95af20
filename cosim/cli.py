"""The ``cosim`` command line (also ``python -m cosim``).

Generic sub-commands: ``build``, ``run``, ``ports``, ``inspect``; installed
applications add theirs through :mod:`cosim.registry` (the spacecraft
application adds ``modal`` and ``reproduce``). A user
mistake gets one line on stderr (``cosim: error: ...``) and exit status 2 (bad
input) or 1 (the run failed); never a traceback. Ctrl-C exits with 130 after
the results computed so far are saved.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from components.errors import CosimError

__all__ = ["main", "console_main", "build_parser"]


def _cmd_build(args: argparse.Namespace) -> int:
    from fmus.adapter import build_fmu

    from .registry import registry

    names = registry.model_names(fmu=True)
    models = args.model or names
    unknown = [m for m in models if not registry.has_model(m)]
    if unknown:
        raise CosimError(f"unknown model(s) {unknown}; models are: {', '.join(names)}")
    inproc = [m for m in models if registry.model(m).inprocess_only]
    if inproc:
        raise CosimError(f"model(s) {inproc} run in process only (no FMU); models with FMUs are: {', '.join(names)}")
    for m in models:
        entry = registry.model(m)
        p = build_fmu(entry.load(), args.out, model_name=entry.name)
        print(f"wrote {p}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .observers import CSVWriter, ProgressBar
    from .system import System

    system = System.from_toml(args.system)
    if args.macro_step is not None:
        system.macro_step = args.macro_step
    if args.stop_time is not None:
        system.stop_time = args.stop_time
    if args.algorithm is not None:
        system.algorithm = args.algorithm
    observers: list = []
    if args.csv:
        observers.append(CSVWriter(args.csv))
    extras = []
    if args.rrd or args.connect:
        from .rerun_observer import RerunRecorder

        from .registry import registry

        extras = registry.extras_for(system)
        observers.append(RerunRecorder(path=args.rrd, address=args.connect, extras=extras,
                                       recording_name=system.name))
    if not args.quiet:
        observers.append(ProgressBar())
    ex = system.build(master=args.master, fmu_dir=args.fmu_dir, observers=observers)
    if system.times_note and not args.quiet:
        print(f"cosim: {system.times_note}", file=sys.stderr)
    ex.initialize()  # bad parameter values surface here: exit 2, before any output is written
    try:
        result = ex.run(raise_errors=False)
    finally:
        ex.terminate()
    saved = [str(p) for p in (args.csv, args.rrd) if p]
    if result.error is not None:
        t = ex.time_of(result.steps)
        tail = f"; results up to t={t:.9g} s saved in {', '.join(saved)}" if saved else ""
        if isinstance(result.error, KeyboardInterrupt):
            print(f"cosim: interrupted at t={t:.9g} s{tail}", file=sys.stderr)
            return 130
        if isinstance(result.error, CosimError):
            print(f"cosim: error: {result.error}{tail}", file=sys.stderr)
            return 1
        raise result.error
    if result.terminated is not None:
        print(f"cosim: {result.terminated}; the run ended there normally"
              + (f", results up to then saved in {', '.join(saved)}" if saved else ""), file=sys.stderr)
    if not args.quiet:
        calls = ", ".join(f"{k} {v}" for k, v in result.calls.items())
        t_end = result.terminated.time if result.terminated is not None else ex.time_of(result.steps)
        print(f"{system.name}: {result.steps} macro steps of {system.macro_step:g} s to t={t_end:g} s "
              f"({args.master} master, {system.algorithm}) in {result.wall_s:.2f} s; steps per slave: {calls}")
        for p in saved:
            print(f"wrote {p}")
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    from .portdoc import fmu_markdown, ports_markdown
    from .registry import registry

    what = args.what
    if what.endswith(".fmu") or Path(what).is_file():
        print(fmu_markdown(Path(what)))
    elif registry.has_model(what):
        print(ports_markdown([what]))
    else:
        raise CosimError(f"inspect {what!r}: not an FMU file nor a model; models are: "
                         f"{', '.join(registry.model_names())}")
    return 0


def _cmd_ports(args: argparse.Namespace) -> int:
    from .portdoc import ports_markdown, sync_readme

    if args.update_readme:
        current = sync_readme(Path(__file__).resolve().parent.parent / "README.md")
        print("README.md port tables " + ("were current" if current else "updated"))
        return 0
    print(ports_markdown(args.model or None))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cosim``."""
    from .registry import registry

    try:
        registry.load_plugins()
        commands = list(registry.commands.values())
    except CosimError as exc:  # a broken plugin: the generic commands still work
        print(f"cosim: warning: {exc}", file=sys.stderr)
        commands = []
    p = argparse.ArgumentParser(prog="cosim", description=(
        "FMI co-simulation master: build FMUs of registered components, run systems of FMUs and "
        "components, inspect ports. Installed applications add their own commands."))
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    b = sub.add_parser("build", help="write one FMU per registered model")
    b.add_argument("--out", default="fmus", help="folder for the .fmu files (default: ./fmus)")
    b.add_argument("--model", action="append", help="build only this model (repeatable)")
    b.set_defaults(func=_cmd_build)

    r = sub.add_parser("run", help="run a system file")
    r.add_argument("system", help="system TOML file")
    r.add_argument("--master", choices=["fmu", "inprocess"], default="fmu")
    r.add_argument("--macro-step", type=float, help="base macro step (s)")
    r.add_argument("--stop-time", type=float, help="stop time (s)")
    r.add_argument("--algorithm", choices=sorted(registry.algorithms))
    r.add_argument("--csv", help="write the results table here")
    r.add_argument("--rrd", help="write a Rerun recording here")
    r.add_argument("--connect", help="stream to a Rerun viewer at this gRPC address instead")
    r.add_argument("--fmu-dir", help="use prebuilt FMUs from this folder (default: build into the cache)")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    r.set_defaults(func=_cmd_run)

    po = sub.add_parser("ports", help="print the port table of the components (markdown)")
    po.add_argument("--model", action="append", help="only this model (repeatable)")
    po.add_argument("--update-readme", action="store_true", help="regenerate the tables in README.md")
    po.set_defaults(func=_cmd_ports)

    ins = sub.add_parser("inspect", help="print the ports of an FMU file or a registered model")
    ins.add_argument("what", help="an .fmu file or a model name")
    ins.set_defaults(func=_cmd_inspect)

    for cmd in commands:
        if cmd.name in sub.choices:
            continue
        cp = sub.add_parser(cmd.name, help=cmd.help)
        cmd.add_arguments(cp)
        cp.set_defaults(func=lambda a, run=cmd.run: int(run(a) or 0))
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``cosim``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `cosim ports | head`: the reader left; not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except CosimError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 2


def console_main() -> None:
    """The ``cosim`` console script and ``python -m cosim``: :func:`main`, then exit.

    After FMUs were loaded the process leaves without interpreter teardown
    (:func:`cosim.slaves.exit_without_teardown`); everything is saved by then.
    """
    code = main()
    from .slaves import exit_without_teardown

    exit_without_teardown(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    console_main()
