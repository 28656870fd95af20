"""Send signals to ``cosim run`` at random (seeded) moments and check that every run ends cleanly.

Signal moments count from when cosim has caught SIGTERM (its first line, read from
/proc/PID/status on Linux): before that the interpreter's own start-up keeps Python's default.

Clean means: exit status 128 + signal number (130 SIGINT, 143 SIGTERM, 129 SIGHUP), or 0 if
the run had finished before the signal; exactly one line on stderr, no traceback; a CSV
whose every row is complete and whose last row is at the time the message names (or a
message that claims no file when none was written yet).

    python tools/signal_storm.py examples/oscillator.toml --runs 20 --seed 1
    python tools/signal_storm.py examples/paper/paper.toml --runs 10 --stop-time 3 --rrd
    python tools/signal_storm.py examples/oscillator.toml --signal TERM --repeat 3
"""

from __future__ import annotations

import argparse
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["check_run", "wait_until_caught", "main"]

_T = re.compile(r"at t=([-+0-9.eE]+) s")


def check_run(rc: int, stderr: str, csv: Path, signum: int) -> str | None:
    """``None`` if the run ended cleanly (see module docstring), else what was wrong."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if rc == 0:
        if lines:
            return f"exit 0 but stderr: {lines[:3]}"
        return _check_csv(csv, None)
    if rc != 128 + signum:
        return f"exit {rc} (want {128 + signum}); stderr: {' | '.join(lines[-4:])[:600]}"
    if len(lines) != 1 or "Traceback" in stderr:
        return f"{len(lines)} stderr lines: {' | '.join(lines[-6:])[:600]}"
    line = lines[0]
    if str(csv) in line:
        if not csv.exists():
            return f"claims {csv} that does not exist: {line}"
        m = _T.search(line)
        return _check_csv(csv, float(m.group(1)) if m else None)
    if csv.exists() and csv.stat().st_size > 0 and "saved" in line:
        return f"a CSV exists but the message does not name it: {line}"
    return None


def _check_csv(csv: Path, t_last: float | None) -> str | None:
    if not csv.exists():
        return f"no CSV {csv}"
    text = csv.read_text()
    rows = text.splitlines()
    if not rows or not rows[0].startswith("time,"):
        return f"CSV without header: {rows[:1]}"
    if not text.endswith("\n"):
        return "CSV ends in a partial line"
    n = rows[0].count(",")
    for i, r in enumerate(rows[1:], 2):
        if r.count(",") != n:
            return f"CSV line {i} has {r.count(',') + 1} fields, header {n + 1}"
        try:
            [float(x) for x in r.split(",")]
        except ValueError:
            return f"CSV line {i} is not numeric: {r[:80]}"
    if t_last is not None:
        if len(rows) < 2:
            return f"the message says t={t_last} but the CSV has no rows"
        last = float(rows[-1].split(",")[0])
        if abs(last - t_last) > 1e-9 * max(1.0, abs(t_last)):
            return f"the message says t={t_last}, the CSV's last row is t={last}"
    return None


def default_signals() -> None:
    """``preexec_fn`` of a signalled run: SIGINT, SIGTERM and SIGHUP at their defaults in the child.

    A background job (``cmd &`` in a script, a CI runner) starts with SIGINT ignored, and
    cosim, as any well-behaved program, then leaves it ignored (``nohup`` semantics); a
    user's terminal does not, and that is the case these runs check.
    """
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def wait_until_caught(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until ``proc`` catches SIGTERM (cosim's first line); elsewhere than Linux half a second."""
    status = Path(f"/proc/{proc.pid}/status")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            mask = next(int(ln.split()[1], 16) for ln in status.read_text().splitlines() if ln.startswith("SigCgt"))
        except (OSError, StopIteration):
            time.sleep(0.5)
            return
        if mask >> (signal.SIGTERM - 1) & 1:
            return
        time.sleep(0.002)


def main(argv: list[str] | None = None) -> int:
    """Run the storm; print one line per run and a summary; exit 1 if any run was not clean."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("system")
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--signal", default="INT", choices=["INT", "TERM", "HUP"])
    p.add_argument("--repeat", type=int, default=1, help="signals per run (0.02-0.3 s apart)")
    p.add_argument("--max-delay", type=float, default=None, help="latest signal (s after start)")
    p.add_argument("--stop-time", type=float, default=None)
    p.add_argument("--rrd", action="store_true", help="also record to an .rrd")
    p.add_argument("--isolate", action="store_true", help="pass --isolate")
    p.add_argument("--timeout", type=float, default=120.0)
    args = p.parse_args(argv)
    signum = getattr(signal, f"SIG{args.signal}")
    rng = random.Random(args.seed)
    cmd = [sys.executable, "-m", "cosim", "run", args.system, "--quiet"]
    if args.stop_time is not None:
        cmd += ["--stop-time", str(args.stop_time)]
    if args.isolate:
        cmd.append("--isolate")
    # a first, unsignalled run builds the FMUs and measures how long a run takes
    with tempfile.TemporaryDirectory() as d:
        t0 = time.monotonic()
        subprocess.run(cmd + ["--csv", f"{d}/warm.csv"], timeout=args.timeout, check=True,
                       capture_output=True)
        wall = time.monotonic() - t0
    max_delay = args.max_delay if args.max_delay is not None else 1.1 * wall
    bad = 0
    for i in range(args.runs):
        with tempfile.TemporaryDirectory() as d:
            csv = Path(d) / "out.csv"
            extra = ["--csv", str(csv)] + (["--rrd", str(Path(d) / "out.rrd")] if args.rrd else [])
            proc = subprocess.Popen(cmd + extra, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                    preexec_fn=default_signals)
            delay = rng.uniform(0.0, max_delay)
            wait_until_caught(proc)
            time.sleep(delay)
            for k in range(args.repeat):
                if proc.poll() is not None:
                    break
                os.kill(proc.pid, signum)
                if k + 1 < args.repeat:
                    time.sleep(rng.uniform(0.02, 0.3))
            try:
                _, err = proc.communicate(timeout=args.timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
                problem = "hung"
            else:
                problem = check_run(proc.returncode, err, csv, signum)
            bad += problem is not None
            print(f"run {i:3d} signal at {delay:6.3f} s: exit {proc.returncode:4d} "
                  + ("clean" if problem is None else f"NOT CLEAN: {problem}"), flush=True)
    print(f"{args.runs - bad}/{args.runs} clean ({args.system}, SIG{args.signal} x{args.repeat}, seed {args.seed})")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
