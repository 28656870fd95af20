"""Run the crash-isolation, parallel, signal and interrupt tests repeatedly on a loaded machine.

Starts one CPU burner per core (``--burners``; busy loops in child processes it owns and
stops at the end, whatever happens), then runs the test files ``--reps`` times with pytest,
one fresh interpreter per repetition. Prints one line per repetition and a summary, and saves
the summary as JSON (``--out``): repetitions, passes, failures, the failed test ids, wall time
of each repetition and the machine's load.

    python tools/stress.py                       # 20 repetitions, tools/results/stress.json
    python tools/stress.py --reps 5 --budget 1500 # stop starting new repetitions after 25 min
    python tools/stress.py --files tests/test_parallel.py --reps 50
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

__all__ = ["FILES", "start_burners", "stop_burners", "run_once", "main"]

ROOT = Path(__file__).resolve().parent.parent
#: the test files whose timing depends most on the machine's load
FILES = ("tests/test_isolation.py", "tests/test_parallel.py", "tests/test_signals.py",
         "tests/test_interrupts.py")
_BURN = "while True:\n    pass\n"


def start_burners(n: int) -> list[subprocess.Popen]:
    """Start ``n`` busy-loop processes (each keeps one core busy)."""
    return [subprocess.Popen([sys.executable, "-c", _BURN], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(n)]


def stop_burners(procs: list[subprocess.Popen]) -> None:
    """Stop the burners this script started (by their process ids) and reap them."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _junit(path: Path) -> dict[str, Any]:
    """Counts and failed test ids from a pytest JUnit XML report."""
    out: dict[str, Any] = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0, "failed": []}
    if not path.exists():
        return out
    root = ET.parse(path).getroot()
    for suite in root.iter("testsuite"):
        for k in ("tests", "failures", "errors", "skipped"):
            out[k] += int(suite.get(k, 0))
    for case in root.iter("testcase"):
        bad = case.find("failure")
        if bad is None:
            bad = case.find("error")
        if bad is not None:
            msg = (bad.get("message") or "").splitlines()[0:1]
            out["failed"].append(f"{case.get('classname')}::{case.get('name')}: {msg[0] if msg else ''}"[:300])
    return out


def run_once(files: list[str], extra: list[str]) -> dict[str, Any]:
    """One pytest run of ``files``: its exit status, wall time and JUnit counts."""
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "junit.xml"
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               f"--junitxml={xml}", *extra, *files], cwd=ROOT,
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
        res = _junit(xml)
    res.update(rc=proc.returncode, wall_s=round(wall, 1), load=os.getloadavg()[0])
    if proc.returncode != 0 and not res["failed"]:
        res["failed"].append(proc.stdout.strip().splitlines()[-1:][0] if proc.stdout.strip() else proc.stderr[-300:])
    return res


def main(argv: list[str] | None = None) -> int:
    """Command line entry (see the module docstring); 0 when every repetition passed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20, help="repetitions (default 20)")
    ap.add_argument("--burners", type=int, default=os.cpu_count() or 2,
                    help="CPU burner processes (default: one per core)")
    ap.add_argument("--files", nargs="+", default=list(FILES), help="test files")
    ap.add_argument("--budget", type=float, default=None,
                    help="seconds after which no new repetition is started")
    ap.add_argument("--out", type=Path, default=ROOT / "tools" / "results" / "stress.json")
    ap.add_argument("pytest_args", nargs="*", help="extra pytest arguments (after --)")
    a = ap.parse_args(argv)
    burners = start_burners(a.burners)
    runs: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    try:
        for i in range(a.reps):
            if a.budget is not None and runs and time.perf_counter() - t0 > a.budget:
                break
            r = run_once(a.files, a.pytest_args)
            runs.append(r)
            state = "ok" if r["rc"] == 0 else "FAILED"
            print(f"rep {i + 1}/{a.reps}: {state} tests={r['tests']} failures={r['failures']} "
                  f"errors={r['errors']} wall={r['wall_s']} s load={r['load']:.2f}", flush=True)
            for f in r["failed"]:
                print(f"    {f}", flush=True)
    finally:
        stop_burners(burners)
    failed = [r for r in runs if r["rc"] != 0]
    summary = {
        "files": a.files, "burners": a.burners, "cores": os.cpu_count(),
        "python": platform.python_version(), "reps_asked": a.reps, "reps_run": len(runs),
        "reps_passed": len(runs) - len(failed), "reps_failed": len(failed),
        "tests_per_rep": runs[0]["tests"] if runs else 0,
        "wall_s_total": round(time.perf_counter() - t0, 1),
        "failures": [f for r in runs for f in r["failed"]],
        "runs": runs,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{len(runs)} repetitions of {summary['tests_per_rep']} tests with {a.burners} burners on "
          f"{os.cpu_count()} cores: {summary['reps_passed']} passed, {summary['reps_failed']} failed "
          f"({summary['wall_s_total']} s); saved {a.out}")
    return 0 if not failed and runs else 1


if __name__ == "__main__":
    sys.exit(main())
