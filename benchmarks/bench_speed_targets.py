"""The speed targets in one run: every speed figure and its target, against a base tree (464965c).

Runs, one after the other on the same machine, with the same baseline tree (a
checkout of the base commit, 464965c, made with ``git archive`` when
``--base`` does not exist):

* ``bench_components.py``: the four components' bare step cost, base and this;
* ``bench_master.py``: the FMU master's overhead with no-op components, base and this;
* ``bench_paper.py``: the paper's 10 s controlled run, FMU / in process / bare
  (inputs held and the run's inputs replayed), base and this;
* ``bench_libcosim.py``: the same FMUs under libcosimpy (skipped without it);
* the numbers check: the paper's 1 s run written as CSV by the base tree and by
  this one, both masters, one OpenBLAS thread each (see :func:`_csv_run`),
  compared column by column (largest difference relative to the column's
  largest magnitude), and this tree's FMU CSV against its in-process CSV (bit
  for bit).

Each script prints and saves its own section of benchmarks/README.md; this one
then prints the targets with the figures and whether each is met, and saves
them (section "Speed targets"; JSON in
benchmarks/results/bench_speed_targets.json). About 20 minutes on 2 cores;
``--quick`` shortens every run (figures then noisier).

    python benchmarks/bench_speed_targets.py [--base /tmp/base464965c] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import machine, save_json, update_section  # noqa: E402

BASE_COMMIT = "464965c"
RESULTS = HERE / "results"


def _base_tree(path: Path) -> Path:
    """``path`` holding the base commit's files (made with ``git archive`` when missing)."""
    if (path / "cosim").is_dir():
        return path
    path.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", BASE_COMMIT], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(path)], input=archive.stdout, check=True)
    return path


def _script(name: str, *args: str) -> None:
    cmd = [sys.executable, str(HERE / name), *args]
    print(f"\n$ python benchmarks/{name} {' '.join(args)}", flush=True)
    subprocess.run(cmd, check=True, cwd=str(ROOT), timeout=7200)


def _csv_run(tree: Path, master: str, out: Path, cache: Path) -> None:
    """The paper's 1 s run as CSV, with the code of ``tree``.

    Both trees run with one OpenBLAS thread: the base commit has no BLAS thread
    limit, and its modal eigensolve on two threads differs from the one-thread
    solve in the last bits of the mode shapes, which the near-zero signals of
    the first second (the yaw rate, 7e-11 rad/s) show as 7e-9 relative
    differences; the comparison is of our changes, not of OpenBLAS's threading.
    """
    env = dict(os.environ, PYTHONPATH=str(tree), COSIM_FMU_CACHE=str(cache), OPENBLAS_NUM_THREADS="1")
    code = ("import sys; from cosim.system.system import System; from cosim.observers.base import CSVWriter\n"
            "s = System.from_toml(sys.argv[1]); s.stop_time = 1.0\n"
            "ex = s.build(sys.argv[2], observers=[CSVWriter(sys.argv[3])]); ex.run(); ex.terminate()\n"
            "import os; os._exit(0)\n")
    subprocess.run([sys.executable, "-c", code, str(tree / "examples" / "paper" / "paper.toml"), master, str(out)],
                   env=env, check=True, cwd=str(tree), timeout=1800, capture_output=True)


def _read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def _largest_relative(a: Path, b: Path) -> tuple[float, bool]:
    """Largest difference of any column relative to that column's largest magnitude; bit-equal?"""
    ha, ra = _read_csv(a)
    hb, rb = _read_csv(b)
    if ha != hb or len(ra) != len(rb):
        return float("inf"), False
    worst, same = 0.0, True
    for j in range(len(ha)):
        xa = [r[j] for r in ra]
        xb = [r[j] for r in rb]
        scale = max(max(abs(x) for x in xa), 1e-300)
        d = max(abs(x - y) for x, y in zip(xa, xb))
        same = same and xa == xb
        worst = max(worst, d / scale)
    return worst, same


def numbers_check(base: Path) -> dict:
    """Base vs this on the paper's 1 s CSVs (both masters), and this tree's FMU vs in process."""
    out = Path(tempfile.mkdtemp(prefix="speed_targets_csv_"))
    cache = out / "fmus"
    got = {}
    for tag, tree in (("base", base), ("this", ROOT)):
        for master in ("inprocess", "fmu"):
            _csv_run(tree, master, out / f"{tag}_{master}.csv", cache / tag)
    for master in ("inprocess", "fmu"):
        rel, same = _largest_relative(out / f"base_{master}.csv", out / f"this_{master}.csv")
        got[f"base_vs_this_{master}"] = {"largest_relative": rel, "bit_equal": same}
    rel, same = _largest_relative(out / "this_fmu.csv", out / "this_inprocess.csv")
    got["fmu_vs_inprocess"] = {"largest_relative": rel, "bit_equal": same}
    return got


def _load(name: str) -> dict:
    p = RESULTS / f"{name}.json"
    return json.loads(p.read_text()) if p.exists() else {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=Path(tempfile.gettempdir()) / f"base{BASE_COMMIT}",
                    help=f"a checkout of {BASE_COMMIT} (made when missing)")
    ap.add_argument("--quick", action="store_true", help="shorter runs (noisier figures)")
    args = ap.parse_args()
    base = _base_tree(args.base.resolve())
    q = args.quick
    _script("bench_components.py", "--base", str(base), "--base-label", BASE_COMMIT, "--rounds", "3" if q else "7",
            "--steps", "1000" if q else "2000", "--paper-stop", "1" if q else "2")
    _script("bench_master.py", "--steps", "1000" if q else "3000", "--repeat", "3" if q else "5",
            "--baseline", str(base))
    _script("bench_paper.py", "--stop-time", "3" if q else "10", "--repeat", "2" if q else "3",
            "--baseline", str(base), "--no-reference")
    try:
        import libcosimpy  # noqa: F401
        _script("bench_libcosim.py", "--part", "both", "--stop-time", "2" if q else "10", "--repeat", "1" if q else "2",
                "--noop-steps", "2000" if q else "10000", "--noop-repeat", "2" if q else "3")
        have_libcosim = True
    except ImportError:
        have_libcosim = False
    nums = numbers_check(base)

    comp, master, paper, lib = _load("bench_components"), _load("bench_master"), _load("bench_paper"), \
        _load("bench_libcosim")
    lib_noop = _load("bench_libcosim_noop")
    r = paper.get("ratios", {})
    over = master.get("per_step_us", {})
    rows = []

    def row(what: str, target: str, figure: str, met: bool | None) -> None:
        rows.append((what, target, figure, "yes" if met else ("-" if met is None else "**no**")))

    cr = comp.get("ratio_this_over_base")
    row("components' bare step cost, this / base", "<= 0.2", f"{cr:.3f}" if cr else "-", cr is not None and cr <= 0.2)
    if over:
        o = over["this"]["noop/fmu"] / over["baseline"]["noop/fmu"]
        row("FMU master overhead per macro step (no-op components), this / base", "<= 1/3",
            f"{over['this']['noop/fmu']:.1f} / {over['baseline']['noop/fmu']:.1f} us = {o:.2f}", o <= 1 / 3)
    if r:
        row("FMU / in-process, paper run (wall)", "<= 1.25", f"{r['fmu_over_inprocess']:.2f}",
            r["fmu_over_inprocess"] <= 1.25)
        row("FMU / in-process, paper run (CPU of the stepping thread)", "<= 1.25",
            f"{r['cpu_fmu_over_inprocess']:.2f}", r["cpu_fmu_over_inprocess"] <= 1.25)
        if "inprocess_over_replay" in r:
            row("in-process / bare, the run's inputs replayed (wall)", "<= 1.15",
                f"{r['inprocess_over_replay']:.2f}", r["inprocess_over_replay"] <= 1.15)
            row("in-process / bare, the run's inputs replayed (CPU)", "<= 1.15",
                f"{r['cpu_inprocess_over_replay']:.2f}", r["cpu_inprocess_over_replay"] <= 1.15)
        row("in-process / bare, inputs held (wall)", "<= 1.15", f"{r['inprocess_over_bare']:.2f}",
            r["inprocess_over_bare"] <= 1.15)
        if "fmu_speedup" in r:
            row("paper's 10 s run with FMUs, base / this (wall)", ">= 4", f"{r['fmu_speedup']:.2f}",
                r["fmu_speedup"] >= 4)
        row("paper's 10 s run with FMUs against real time", ">= 2x faster", f"{r['fmu_realtime_factor']:.2f}x",
            r["fmu_realtime_factor"] >= 2)
    if have_libcosim and lib:
        lr = lib.get("libcosim_over_ours")
        row("libcosim / ours, the paper's FMUs, Jacobi, every slave every 1 ms", ">= 2 (report)",
            f"{lr:.2f}" if lr else "-", lr is not None and lr >= 2)
        for key, what in (("libcosim_over_ours_none", "nothing recorded"),
                          ("libcosim_over_ours_recording", "the 489 outputs recorded every step")):
            v = lib_noop.get(key)
            if v is not None:
                row(f"libcosim / ours, no-op FMUs (the masters alone), {what}", ">= 2 (report)", f"{v:.2f}", v >= 2)
    for master_ in ("inprocess", "fmu"):
        n = nums[f"base_vs_this_{master_}"]
        row(f"paper's 1 s CSV, base vs this, {master_} master: largest relative difference per column",
            "<= 1e-12", f"{n['largest_relative']:.1e}" + (" (bit for bit)" if n["bit_equal"] else ""),
            n["largest_relative"] <= 1e-12)
    n = nums["fmu_vs_inprocess"]
    row("paper's 1 s CSV, FMU vs in process (this)", "bit for bit",
        "bit for bit" if n["bit_equal"] else f"{n['largest_relative']:.1e}", n["bit_equal"])
    cmd = "python benchmarks/bench_speed_targets.py" + (" --quick" if q else "")
    lines = [f"Measured on {machine()} with `{cmd}` (base: {BASE_COMMIT}). "
             "Each figure comes from the script's own section above, measured in this one run.", "",
             "| target | wanted | measured | met |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    body = "\n".join(lines)
    print("\n" + body)
    update_section("Speed targets", body)
    save_json("bench_speed_targets", {"command": cmd, "machine": machine(), "base": BASE_COMMIT,
                                      "targets": [dict(zip(("target", "wanted", "measured", "met"), x)) for x in rows],
                                      "numbers": nums})


if __name__ == "__main__":
    main()
