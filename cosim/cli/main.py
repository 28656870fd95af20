"""The ``cosim`` command line (also ``python -m cosim``).

Generic sub-commands: ``build``, ``run``, ``export-ssp``, ``ports``, ``inspect``, ``plot``,
``sweep``; installed applications add theirs through :mod:`cosim.registry` (the spacecraft
application adds ``modal`` and ``reproduce``). A user
mistake gets one line on stderr (``cosim: error: ...``) and exit status 2 (bad
input) or 1 (the run failed); never a traceback. Ctrl-C exits with 130 after
the results computed so far are saved.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from components.errors import CosimError
from cosim.errors import one_line

__all__ = ["main", "console_main", "build_parser"]


def _cmd_build(args: argparse.Namespace) -> int:
    from fmus.adapter import build_fmu

    from cosim.registry import registry

    if args.fmi3_arrays and args.fmi != 3:
        raise CosimError(f"--fmi3-arrays is for FMI 3 FMUs (--fmi 3); FMI {args.fmi} FMUs always have scalars")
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
        p = build_fmu(entry.load(), args.out, model_name=entry.name, fmi=args.fmi, arrays=args.fmi3_arrays)
        print(f"wrote {p}")
    return 0


def _positive_float(text: str, largest: float = 1e15) -> float:
    """argparse type: a finite number > 0 and at most ``largest``."""
    import math

    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and 0 < v <= largest):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0 and at most {largest:g}, got {text!r}")
    return v


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.abspath(a) == os.path.abspath(b) or a.resolve() == b.resolve()


def _check_output(flag: str, path: str) -> Path:
    """A CSV or recording path checked before anything runs: not empty, not a folder, under a folder,
    in a writable place. One-line :class:`CosimError` naming the flag and the path otherwise."""
    if not path.strip():
        raise CosimError(f"{flag}: empty path; give a file name")
    p = Path(path)
    if p.is_dir():
        raise CosimError(f"{flag} {path}: is a directory; give a file name")
    if p.is_fifo() or p.is_socket():  # opening a FIFO without a reader would hang
        raise CosimError(f"{flag} {path}: is a FIFO or socket; give a file name")
    anc = p.absolute().parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise CosimError(f"{flag} {path}: {anc} is a file, not a folder")
    if not os.access(anc, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise CosimError(f"{flag} {path}: cannot write there (permission denied or read-only file system)")
    return p


def _check_viewer(address: str, timeout: float = 3.0) -> None:
    """A ``--connect`` address is a Rerun gRPC URL of a viewer that accepts connections (bounded wait)."""
    import socket
    from urllib.parse import urlsplit

    schemes = {"rerun": 9876, "rerun+http": 9876, "rerun+https": 443}
    try:
        u = urlsplit(address)
        port = u.port
    except ValueError as exc:
        raise CosimError(f"--connect {address!r}: not a URL ({exc}); e.g. rerun+http://127.0.0.1:9876/proxy") from None
    if u.scheme not in schemes or not u.hostname:
        raise CosimError(f"--connect {address!r}: expected rerun+http://HOST:PORT/proxy (schemes "
                         f"{', '.join(s + '://' for s in schemes)})")
    port = port or schemes[u.scheme]
    try:
        socket.create_connection((u.hostname, port), timeout=timeout).close()
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise CosimError(f"--connect {address}: no Rerun viewer there ({u.hostname}:{port}: {why}); "
                         "start one with `rerun` or write a file with --rrd") from None


def _input_files(system_path: str, system, ex) -> list[tuple[str, Path]]:
    """``(what, path)`` of every file the run reads: the system file (TOML or any other format the
    command reads), FMUs, path parameters (a table's CSV)."""
    from cosim.registry import registry

    out: list[tuple[str, Path]] = [("the system file", Path(system_path))]
    slaves = dict(ex.slaves)
    from cosim.slaves.isolation import IsolatedSlave

    for name, slave in ex.slaves.items():  # a model-exchange group: its members' FMUs
        inner = slave.inner if isinstance(slave, IsolatedSlave) else slave
        if getattr(inner, "kind", "") == "model-exchange group":
            slaves.pop(name)
            slaves.update(inner.members)
    for name, slave in slaves.items():
        if getattr(slave, "kind", "") == "fmu" and getattr(slave, "path", None) is not None:  # FMI 2 or 3
            out.append((f"the FMU of {name}", Path(slave.path)))
    for spec in system.components.values():
        if spec.model is None or not registry.has_model(spec.model):
            continue
        try:
            cls = registry.model(spec.model).load()
        except CosimError:
            continue
        for k in getattr(cls, "path_parameters", ()):
            v = spec.parameters.get(k)
            if isinstance(v, str) and v:
                q = Path(v)
                out.append((f"{spec.name}.{k}", q if q.is_absolute() else Path(spec.base_dir or ".") / q))
    return out


def _cmd_run(args: argparse.Namespace) -> int:
    from cosim.cli.terminal import announce_builds
    from cosim.observers.base import CSVWriter, ProgressBar
    from cosim.observers.rerun import rerun_enabled
    from cosim.system.system import System

    if args.rrd is not None and args.connect is not None:
        raise CosimError("--rrd and --connect: give one of them (a recording file or a viewer)")
    outputs = {}
    for flag, value in (("--csv", args.csv), ("--rrd", args.rrd)):
        if value is not None:
            outputs[flag] = _check_output(flag, value)
    if len(outputs) == 2 and _same_file(outputs["--csv"], outputs["--rrd"]):
        raise CosimError(f"--csv and --rrd name the same file {args.csv}; give two files")
    if args.max_steps is not None and args.max_steps < 1:
        raise CosimError(f"--max-steps must be >= 1, got {args.max_steps}")
    if Path(args.system).suffix.lower() == ".ssp":  # an SSP 1.0 archive (cosim.system.ssp)
        from cosim.system.ssp import read_ssp, ssd_text

        system, system_text = read_ssp(args.system), ssd_text(args.system)
    elif Path(args.system).suffix.lower() == ".fmu":  # one FMU alone, its DefaultExperiment's times
        system = System.single_fmu(args.system)
        system_text = f"# one FMU: {args.system}\n"
    else:
        system = System.from_toml(args.system)
        system_text = system.source_text or ""
    overrides = _parse_sets(args.set or [], system)
    for comp, key, value in overrides:
        if comp in system.components:
            system.components[comp].parameters[key] = value
        elif comp == "algorithm":
            system.algorithm_options[key] = value
        elif comp == "initialization":
            system.initialization = {**(system.initialization or {}), key: value}
        else:  # step_control
            system.step_control = {**(system.step_control or {}), key: value}
            if args.algorithm is None and system.algorithm != "step-control":
                system.algorithm = "step-control"
    if overrides:
        system_text += "\n# command-line overrides (--set)\n" + "".join(
            f"# {c if c in _OPTION_TABLES else 'components.' + c + '.parameters'}.{k} = {v!r}\n"
            for c, k, v in overrides)
    if args.record:
        system.record = [r.strip() for item in args.record for r in item.split(",") if r.strip()]
    if args.macro_step is not None:
        system.macro_step = args.macro_step
    if args.stop_time is not None:
        system.stop_time = args.stop_time
    if args.tolerance is not None:
        system.tolerance = args.tolerance
    if args.algorithm is not None:
        system.algorithm = args.algorithm
    if args.parallel:
        system.parallel = True
    if args.max_steps is not None:
        system.max_steps = args.max_steps
    recording = args.rrd is not None or args.connect is not None
    if recording and not rerun_enabled():
        # RERUN=off wins: say so, and keep the results somewhere
        print(f"cosim: RERUN={os.environ.get('RERUN')} in the environment: no recording "
              + (f"written to {args.rrd}" if args.rrd is not None else f"sent to {args.connect}"), file=sys.stderr)
        recording = False
        args.rrd = args.connect = None
    elif args.connect is not None:
        _check_viewer(args.connect)
    if recording:
        # rerun's own log lines (a sink that failed, retried connections) would break the one-line
        # promise: our error names the sink and what it holds. RUST_LOG set by the user wins.
        os.environ.setdefault("RUST_LOG", "off")
    default_csv = None
    if args.csv is None and not recording:
        # results always go somewhere: <system name>.csv in the current folder, said at the end
        name = f"{system.name}.csv" if isinstance(system.name, str) else ""
        if not system.name or Path(name).name != name or name.startswith("."):
            raise CosimError(f"the system name {system.name!r} cannot name the default CSV file; give --csv FILE")
        default_csv = args.csv = name
        outputs["--csv"] = _check_output("--csv (default)", name)
    observers: list = []
    files: list = []
    if args.csv is not None:
        files.append(CSVWriter(args.csv))
    if recording:
        from cosim.registry import registry
        from cosim.observers.rerun import RerunRecorder

        extras = registry.extras_for(system, deformation_scale=args.deformation_scale)
        files.append(RerunRecorder(path=args.rrd, address=args.connect, extras=extras,
                                   recording_name=system.name, system_text=system_text,
                                   system_label=str(args.system)))
    observers += files
    if not args.quiet:
        observers.append(ProgressBar())
        announce_builds()
    ex = system.build(master=args.master, fmu_dir=args.fmu_dir, observers=observers,
                      isolate=True if args.isolate else False if args.no_isolate else None)
    from cosim.core.signals import deferral

    try:
        reads = _input_files(args.system, system, ex)
        if args.fmu_dir:
            reads += [("an FMU of --fmu-dir", q) for q in Path(args.fmu_dir).glob("*.fmu")]
        for flag, out in outputs.items():
            for what, q in reads:
                if _same_file(out, q):
                    raise CosimError(f"{flag} {out}: is {what}, an input of this run; give another file")
        if system.times_note and not args.quiet:
            print(f"cosim: {system.times_note}", file=sys.stderr)
        # a signal during start-up was only noted (cosim.core.signals): stop here, nothing written yet
        deferral.check("before the run started; nothing was written")
        ex.start()  # bad parameter values surface here: exit 2, before any output is written
        result = ex.run(raise_errors=False, table=False)
    finally:
        ex.terminate()
    return _report_run(args, system, ex, result, files, default_csv)


def _report_run(args: argparse.Namespace, system, ex, result, files: list, default_csv: str | None) -> int:
    """The run's last words: one line for a failure (naming what each output holds), a summary otherwise."""
    from cosim.errors import OutputError
    from cosim.core.signals import deferral, stopped_words

    started = ex.started_observers  # only files the run opened are named (a signal at start-up: none)
    ok = [f for f in files if f.failed is None and f.path is not None and f in started]  # files, not a viewer
    good = [f.target for f in ok]
    if result.error is not None:
        t = ex.grid.time_of(result.steps)
        tail = ""
        def shown(until: float | None) -> str | None:  # files are grouped by the time as printed
            return None if until is None else f"{until:.9g}"

        for until in dict.fromkeys(shown(f.saved_until) for f in ok):  # each file says up to when it holds rows
            names = ", ".join(f.target for f in ok if shown(f.saved_until) == until)
            tail += (f"; results up to t={until} s saved in {names}" if until is not None
                     else f"; {names} hold{'s' if ',' not in names else ''} no rows (the run stopped before its first)")
        for f in files:  # a second output that failed too: what it holds
            if f.failed is not None and not (isinstance(result.error, OutputError) and f.target in str(result.error)):
                tail += f"; {f.target} failed too: {f.held()}"
        if not tail:
            tail = "; nothing was written"
        if isinstance(result.error, KeyboardInterrupt):
            signum = getattr(result.error, "signum", 2)
            deferral.take()
            where = f"at t={t:.9g} s" if started else "before the first step"
            print(f"cosim: {stopped_words(signum)} {where}{tail}", file=sys.stderr)
            return 128 + signum
        if isinstance(result.error, CosimError):
            print(f"cosim: error: {one_line(result.error)}{tail}", file=sys.stderr)
            # an output in a place that cannot take it is the user's to fix; a full disk is a fault
            user = isinstance(result.error, OutputError) and result.error.errno not in _FAULTS
            return 2 if user else 1
        if os.environ.get("COSIM_DEBUG"):
            raise result.error
        print(f"cosim: error: internal error at t={t:.9g} s: {type(result.error).__name__}: "
              f"{one_line(result.error)}{tail} (COSIM_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
    if result.terminated is not None:
        print(f"cosim: {result.terminated}; the run ended there normally"
              + (f", results up to then saved in {', '.join(good)}" if good else ""), file=sys.stderr)
    if not args.quiet:
        calls = ", ".join(f"{k} {v}" for k, v in result.calls.items())
        t_end = result.terminated.time if result.terminated is not None else ex.grid.time_of(result.steps)
        simulated = t_end - ex.grid.time_of(0)
        pace = (f" ({simulated / result.wall_s:.3g}x real time)" if result.wall_s > 0 and simulated > 0 else "")
        print(f"{system.name}: {result.steps} macro steps of {system.macro_step:g} s to t={t_end:g} s "
              f"({args.master} master, {system.algorithm}) in {result.wall_s:.2f} s{pace}; steps per slave: {calls}")
        for p in good:
            print(f"wrote {p}" + (" (the default; choose with --csv FILE or --rrd FILE)"
                                  if p == default_csv else ""))
        if args.connect is not None:
            print(f"sent the recording to the viewer at {args.connect}")
    late = deferral.take()
    if late is not None:  # arrived while the slaves were terminated: the results are complete
        print(f"cosim: {stopped_words(late)} after the run had finished; results complete"
              + (f" in {', '.join(good)}" if good else ""), file=sys.stderr)
        return 128 + late
    return 0


#: errno values of a failed write that are faults of the machine, not of the path given (exit 1, not 2)
_FAULTS = (None, errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG)


#: the option tables ``--set TABLE.OPTION=VALUE`` reaches besides the components' parameters
_OPTION_TABLES = ("algorithm", "step_control", "initialization")


def _parse_sets(items: Sequence[str], system) -> list[tuple[str, str, object]]:
    """``--set comp.param=value`` items as ``(comp, param, value)``; the value is a TOML scalar or array.

    A bare word that is not TOML (``mode=geometric``) is taken as a string.
    """
    import re
    import tomllib

    out = []
    for item in items:
        ref, eq, text = item.partition("=")
        comp, dot, key = ref.strip().partition(".")
        if not eq or not dot or not comp or not key or not text.strip():
            raise CosimError(f"--set {item!r}: expected COMPONENT.PARAMETER=VALUE, e.g. thermal.T0=300")
        if comp not in system.components and comp not in _OPTION_TABLES:
            raise CosimError(f"--set {item!r}: no component {comp!r}; components are: {', '.join(system.components)} "
                             "(or algorithm.OPTION, step_control.OPTION, initialization.OPTION)")
        text = text.strip()
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", text):
                value = text
            else:
                raise CosimError(f"--set {item!r}: value {text!r} is not a TOML number, boolean, string or array")
        if isinstance(value, dict):
            raise CosimError(f"--set {item!r}: value must be a number, boolean, string or array, not a table")
        out.append((comp, key.strip(), value))
    return out


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from cosim.system.ssp import write_ssp
    from cosim.system.system import System

    system = System.from_toml(args.system)
    out = Path(args.out) if args.out else Path(f"{system.name}.ssp")
    n = write_ssp(system, out, fmu_dir=args.fmu_dir, version=f"{args.ssp}.0")
    print(f"wrote {out} ({n['components']} components, {n['fmus']} FMUs, {n['connections']} connections, "
          f"{n['parameters']} parameters)")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from cosim.cli.plot import plot_csv

    print(f"wrote {plot_csv(args.csv, args.columns, args.out, system=args.system, fmu_dir=args.fmu_dir)}")
    return 0


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("hooptruss-cosim")
    except Exception:  # not installed: the source tree
        return "unknown"


def _cmd_inspect(args: argparse.Namespace) -> int:
    from cosim.cli.describe import describe_fmu, describe_system
    from cosim.cli.portdoc import ports_markdown
    from cosim.registry import registry

    what = args.what
    if what.endswith(".toml"):
        print(describe_system(what, fmu_dir=args.fmu_dir))
    elif what.endswith(".fmu") or Path(what).is_file():
        print(describe_fmu(what))
    elif registry.has_model(what):
        print(ports_markdown([what]))
    else:
        raise CosimError(f"inspect {what!r}: not an FMU file, a system file (.toml) nor a model; models are: "
                         f"{', '.join(registry.model_names())}")
    return 0


def _cmd_ports(args: argparse.Namespace) -> int:
    from cosim.cli.portdoc import PORTS_DOC, ports_markdown, sync_port_tables

    if args.update_docs:
        current = sync_port_tables(PORTS_DOC)
        print(f"{PORTS_DOC.parent.name}/{PORTS_DOC.name} port tables " + ("were current" if current else "updated"))
        return 0
    print(ports_markdown(args.model or None))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from cosim.cli.terminal import announce_builds
    from cosim.study import Study, StudyError, connect, dashboard_link, plot_results

    study = Study.from_toml(args.study, system=args.system)
    if args.master:
        study.master = args.master
    if args.workers is not None and args.workers < 1:
        raise StudyError(f"--workers must be >= 1, got {args.workers}")
    if args.plot:  # fail before the runs if the plots cannot be made
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise StudyError("--plot needs matplotlib (pip install matplotlib)") from None

    def show(client) -> None:
        link = dashboard_link(client)
        n = len(client.nthreads())
        print(f"{study.name}: {len(study.points())} runs on {n} worker(s) at {client.scheduler.address}"
              + (f"; dashboard {link}" if link else ""), file=sys.stderr)

    if not args.quiet:
        announce_builds()
    client = connect(args.scheduler, args.connect_timeout) if args.scheduler else None
    try:
        df = study.run(client=client, workers=args.workers, out=args.out, csv=args.csv, resume=args.resume,
                       progress=None if not args.quiet else False, on_client=show)
    except KeyboardInterrupt:
        s = study.summary
        print(f"cosim: study interrupted; {s.get('skipped', 0) + s.get('ok', 0) + s.get('failed', 0)} of "
              f"{s.get('total', '?')} runs saved in {args.out}; rerun with --resume to finish", file=sys.stderr)
        return 130
    finally:
        if client is not None:
            client.close()
    s = study.summary
    if args.plot:
        written = plot_results(df, study, args.plot)
        print(f"wrote {len(written)} plots in {args.plot}")
    print(f"{study.name}: {s['todo']} runs ({s['ok']} ok, {s['failed']} failed, {s['lost']} lost) in "
          f"{s['wall_s']:.1f} s on {s['workers']} worker(s), {s['skipped']} already done; wrote "
          + ", ".join(str(p) for p in (args.out, args.csv) if p))
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``cosim: error: ...``, exit 2), as every other user mistake."""

    def error(self, message: str) -> "NoReturn":  # type: ignore[override]
        self.exit(2, f"cosim: error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cosim``."""
    from cosim.registry import registry

    try:
        registry.load_plugins()
        commands = list(registry.commands.values())
    except CosimError as exc:  # a broken plugin: the generic commands still work
        print(f"cosim: warning: {exc}", file=sys.stderr)
        commands = []
    p = _Parser(prog="cosim", description=(
        "FMI co-simulation master: build FMUs of registered components, run systems of FMUs and "
        "components, inspect ports. Installed applications add their own commands."))
    p.add_argument("--version", action="version", version=f"cosim {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    b = sub.add_parser("build", help="write one FMU per registered model")
    b.add_argument("--out", default="fmus", help="folder for the .fmu files (default: ./fmus)")
    b.add_argument("--model", action="append", help="build only this model (repeatable)")
    b.add_argument("--fmi", type=int, choices=[2, 3], default=2,
                   help="FMI version: 2 (pythonfmu) or 3 (pythonfmu3); vector ports as x[1]..x[n] scalars "
                        "(default: 2)")
    b.add_argument("--fmi3-arrays", action="store_true",
                   help="with --fmi 3: vector ports as FMI 3 arrays x with <Dimension> (few hosts read them)")
    b.set_defaults(func=_cmd_build)

    r = sub.add_parser("run", help="run a system file")
    r.add_argument("system", help="system TOML file or SSP archive (.ssp)")
    r.add_argument("--master", choices=["fmu", "inprocess"], default="fmu",
                   help="fmu: every registered model runs as an FMI 2.0 FMU (built into a cache on first "
                        "use); inprocess: the components are called directly, the reference master "
                        "(default: fmu)")
    r.add_argument("--macro-step", type=float, help="base macro step (s); overrides the system file")
    r.add_argument("--stop-time", type=float, help="stop time (s); overrides the system file")
    r.add_argument("--tolerance", type=float,
                   help="relative tolerance given to every FMU at set-up (fmi2SetupExperiment, "
                        "fmi3EnterInitializationMode), for FMUs with their own variable-step solver; "
                        "overrides the system file (default: none defined)")
    r.add_argument("--algorithm", choices=sorted(registry.algorithms),
                   help="co-simulation algorithm: jacobi (all slaves from the same inputs), "
                        "gauss-seidel (in order, each from the newest outputs), implicit (each step "
                        "repeated from saved states until the coupled inputs converge) or step-control "
                        "(gauss-seidel with an adaptive macro step); overrides the system file; "
                        "docs/cosim.md")
    r.add_argument("--set", action="append", metavar="COMP.PARAM=VALUE",
                   help="set a parameter (repeatable); VALUE is a TOML number, boolean, string or array, "
                        "e.g. --set thermal.T0=300 --set structure.n_modes=6; algorithm.OPTION=VALUE, "
                        "step_control.OPTION=VALUE and initialization.OPTION=VALUE set the options of "
                        "[algorithm], [step_control], [initialization] (initialization.cycles=sweep)")
    r.add_argument("--record", action="append", metavar="COMP.VAR,...",
                   help="record only these ports or scalars (comma-separated, repeatable), "
                        "e.g. --record attitude.euler,controller.Tc")
    r.add_argument("--csv", help="write the results table here (with neither --csv nor --rrd/--connect: "
                                 "NAME.csv in the current folder, NAME the system's name)")
    r.add_argument("--rrd", help="write a Rerun recording here")
    r.add_argument("--connect", help="stream to a Rerun viewer at this gRPC address instead")
    r.add_argument("--deformation-scale", type=_positive_float, metavar="FACTOR",
                   help="magnification of the 3D view's deformation (default: automatic, the largest "
                        "displacement drawn at a tenth of the structure's span)")
    r.add_argument("--fmu-dir", help="use prebuilt FMUs from this folder (default: build into the cache)")
    r.add_argument("--max-steps", type=int, metavar="N",
                   help="refuse runs of more than N base macro steps (default: max_steps in [system], else 1e8)")
    iso = r.add_mutually_exclusive_group()
    iso.add_argument("--isolate", action="store_true",
                     help="run each FMU in its own worker process: an FMU that crashes, aborts or exits "
                          "ends the run with a message naming it, results up to then saved (the default "
                          "for FMUs not built by this project; also `isolate = true` in [system] or a "
                          "component's table)")
    iso.add_argument("--no-isolate", action="store_true",
                     help="run every FMU in this process, other tools' FMUs too (faster per step; their crash "
                          "ends cosim run; also `isolate = false`)")
    r.add_argument("--parallel", action="store_true",
                   help="jacobi only: each FMU in its own worker process (as --isolate), their steps "
                        "overlapping; the same values as the serial run (also `parallel = true` in [system])")
    r.add_argument("--quiet", action="store_true", help="no progress bar, FMU build lines or summary")
    r.set_defaults(func=_cmd_run)

    x = sub.add_parser("export-ssp", help="write a system file as an SSP 1.0 (or 2.0) archive with its FMUs")
    x.add_argument("--ssp", type=int, choices=(1, 2), default=1, help="SSP version of the archive (default: 1)")
    x.add_argument("system", help="system TOML file")
    x.add_argument("-o", "--out", help="the .ssp file (default: NAME.ssp, NAME the system's name)")
    x.add_argument("--fmu-dir", help="use prebuilt FMUs from this folder (default: build into the cache)")
    x.set_defaults(func=_cmd_export_ssp)

    po = sub.add_parser("ports", help="print the port table of the components (markdown)")
    po.add_argument("--model", action="append", help="only this model (repeatable)")
    po.add_argument("--update-docs", "--update-readme", dest="update_docs", action="store_true",
                    help="regenerate the tables in docs/components.md")
    po.set_defaults(func=_cmd_ports)

    pl = sub.add_parser("plot", help="plot columns of a results CSV into a PNG (matplotlib)")
    pl.add_argument("csv", metavar="RESULTS.csv", help="a results table written by cosim run --csv")
    pl.add_argument("columns", nargs="+", metavar="COMP.VAR",
                    help="columns to plot: a scalar (attitude.euler[2]) or a whole port (attitude.euler)")
    pl.add_argument("--out", help="PNG file to write (default: the CSV's name with .png)")
    pl.add_argument("--system", help="the system file that wrote the table: units from its members' ports "
                                     "(default: from the registered models)")
    pl.add_argument("--fmu-dir", help="with --system: prebuilt FMUs, as for cosim run")
    pl.set_defaults(func=_cmd_plot)

    ins = sub.add_parser("inspect", help="describe an FMU file (FMI 2.0/3.0), a system file or a registered model")
    ins.add_argument("what", help="an .fmu file, a system .toml file or a model name")
    ins.add_argument("--fmu-dir", help="for a system: prebuilt FMUs from this folder, as for cosim run")
    ins.set_defaults(func=_cmd_inspect)

    for cmd in commands:
        if cmd.name in sub.choices:
            continue
        cp = sub.add_parser(cmd.name, help=cmd.help)
        cmd.add_arguments(cp)
        cp.set_defaults(func=lambda a, run=cmd.run: int(run(a) or 0))

    sw = sub.add_parser("sweep", help="run a parameter study or Monte Carlo study of a system on Dask")
    sw.add_argument("system", help="system TOML file")
    sw.add_argument("--study", required=True, help="study TOML file (docs/studies.md)")
    sw.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sw.add_argument("--out", required=True, help="results table (Parquet), written as runs complete")
    sw.add_argument("--csv", help="also write the results table as CSV")
    sw.add_argument("--resume", action="store_true", help="keep the finished rows of --out, run the others")
    sw.add_argument("--plot", metavar="DIR", help="write PNG plots of each metric here (needs matplotlib)")
    sw.add_argument("--master", choices=["fmu", "inprocess"], help="override the study's master")
    sw.add_argument("--connect-timeout", type=float, default=10.0, help="seconds to reach --scheduler")
    sw.add_argument("--quiet", action="store_true", help="no progress line or FMU build lines")
    sw.set_defaults(func=_cmd_sweep)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``cosim``; returns the exit status."""
    from cosim.core.signals import deferral, stopped_words

    # from the first line, SIGINT/SIGTERM/SIGHUP are only noted, never raised inside an import
    # or an FMU (cosim.core.signals); `run` acts on them between steps, other commands get
    # Python's default behaviour back once parsed
    held_before = deferral.held  # console_main (and python -m cosim) hold it until the process leaves
    deferral.hold()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if deferral.pending is None and getattr(args, "func", None) is not _cmd_run:
            deferral.release()
        if deferral.pending is not None:
            signum = deferral.take()
            print(f"cosim: {stopped_words(signum)} before the run started; nothing was written", file=sys.stderr)
            return 128 + signum
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        try:
            return args.func(args)
        except KeyboardInterrupt as exc:
            signum = getattr(exc, "signum", 2)
            print(f"cosim: {exc}" if str(exc) else "cosim: interrupted", file=sys.stderr)
            return 128 + signum
        except BrokenPipeError:  # `cosim ports | head`: the reader left; not an error of ours
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        except CosimError as exc:
            print(f"cosim: error: {one_line(exc)}", file=sys.stderr)
            return 2
        except OSError as exc:  # a path the user gave (a folder to write into, a file to read): one line
            where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
            print(f"cosim: error:{where}: {exc.strerror or exc}", file=sys.stderr)
            return 2 if isinstance(exc, (FileNotFoundError, IsADirectoryError, NotADirectoryError,
                                         PermissionError, FileExistsError)) else 1
        except Exception as exc:  # a fault of ours: one line, the traceback on request
            if os.environ.get("COSIM_DEBUG"):
                raise
            print(f"cosim: error: internal error: {type(exc).__name__}: {one_line(exc)} "
                  "(COSIM_DEBUG=1 shows the traceback)", file=sys.stderr)
            return 1
    finally:
        if not held_before or not deferral.held:
            deferral.release(deliver=False)


def console_main() -> None:
    """The ``cosim`` console script and ``python -m cosim``: :func:`main`, then exit.

    The process then exits normally, through the interpreter's teardown, except after FMUs
    with pythonfmu's binary were loaded (its exit code has a use-after-free that can abort:
    :func:`cosim.slaves.fmu.exit_without_teardown`) and after a recording sink failed (see
    :func:`cosim.observers.rerun.abandoned_sinks`). Everything is saved by then, so the
    signals the command handles are ignored from here on: a late Ctrl-C must not end a
    finished run by the default handler that finalisation would put back (it leaves an
    ignored signal ignored).
    """
    from cosim.core.signals import deferral

    deferral.hold()  # until the process leaves: a late signal must not raise in the clean-up
    code = main()
    from cosim.observers.rerun import abandoned_sinks
    from cosim.slaves.fmu import exit_without_teardown

    if deferral.held:
        deferral.ignore_from_now()
    exit_without_teardown(code)
    if abandoned_sinks():  # a recording sink failed: rerun's exit hook could wait for it for ever
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:
                pass
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    console_main()
