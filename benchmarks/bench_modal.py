"""Benchmark: hoop-truss FE assembly and sparse modal analysis, cost against model size.

    python benchmarks/bench_modal.py            # the target case and a size sweep
    python benchmarks/bench_modal.py --case 100 8 20
    python benchmarks/bench_modal.py --write-readme   # also rewrite the table in README.md
    python benchmarks/bench_modal.py --threads        # BLAS threads: 1 (default) against no limit

``--threads`` runs the cases of ``THREAD_CASES`` in fresh processes
with ``COSIM_BLAS_THREADS=1`` (the default limit inside the structural solves,
:mod:`components.blas_threads`) and ``COSIM_BLAS_THREADS=0`` (no limit:
OpenBLAS's own thread count), interleaved, and prints the medians and their
ratio; it needs ``threadpoolctl`` importable (else the limit is a no-op and the
comparison meaningless: exit 2). ``--busy N`` keeps N extra processes
spinning meanwhile (a loaded machine). Writes
``benchmarks/results/bench_modal_threads.json`` and, with ``--write-readme``,
the "Modal analysis: BLAS threads" section of README.md.

Target: 100 bays, every beam split into 8 elements (3000 nodes, 18 000
DOFs), the 20 lowest modes, under 3 s and 1 GiB. Each case runs in a fresh
subprocess so that its peak resident memory (``resource.getrusage`` maxrss,
which includes SuperLU's C allocations) is its own; ``tracemalloc`` gives the
peak of the Python/numpy allocations. Timed: mesh + sparse assembly, modal
analysis (shift-invert Lanczos at sigma = 0, Rayleigh-Ritz clean-up), and the
whole coupling data set (:func:`components.structure.coupling.modal_model`:
modes, labels, delta, inertias, thermal maps).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SWEEP = [(16, 1, 6), (16, 8, 20), (50, 8, 20), (100, 4, 20), (100, 8, 20), (200, 8, 20), (400, 8, 20)]
TARGET = (100, 8, 20)
TARGET_S = 3.0
TARGET_BYTES = 1 << 30
THREAD_CASES = [(16, 1, 6), (50, 8, 20), (100, 8, 20)]


def run_case(n_bays: int, epb: int, n_modes: int) -> dict:
    """Time and measure one case in this process (call in a fresh process)."""
    import resource
    import tracemalloc

    import numpy as np

    from components.structure.coupling import modal_model
    from components.structure.fem import build_model, modal_analysis
    from components.structure.geometry import hoop_truss

    tracemalloc.start()
    t0 = time.perf_counter()
    truss = hoop_truss(n_bays)
    model = build_model(truss, epb)
    t1 = time.perf_counter()
    res = modal_analysis(model, n_modes, method="sparse")
    t2 = time.perf_counter()
    _, peak_fe = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    t3 = time.perf_counter()
    mm = modal_model(n_bays=n_bays, n_modes=n_modes, elements_per_beam=epb)
    t4 = time.perf_counter()
    _, peak_mm = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    maxrss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    assert np.allclose(mm.omega, res.omega, rtol=1e-4)  # same solver; guards the bookkeeping
    return {
        "n_bays": n_bays, "elements_per_beam": epb, "n_modes": n_modes,
        "n_nodes": model.mesh.n_nodes, "n_dof": model.mesh.n_dof, "n_elements": model.mesh.n_elements,
        "nnz_K": int(model.K.nnz),
        "t_assembly_s": t1 - t0, "t_modes_s": t2 - t1, "t_fe_total_s": t2 - t0,
        "t_modal_model_s": t4 - t3,
        "peak_python_fe_MiB": peak_fe / 2**20, "peak_python_modal_model_MiB": peak_mm / 2**20,
        "maxrss_MiB": maxrss_kib / 1024.0,
        "f1_hz": float(res.frequencies_hz[0]), "f_last_hz": float(res.frequencies_hz[-1]),
    }


def run_once(case: tuple[int, int, int], env: dict | None = None) -> dict:
    """One fresh-process run of a case (``env``: extra environment variables)."""
    out = subprocess.run([sys.executable, __file__, "--case", *map(str, case), "--raw"],
                         capture_output=True, text=True, check=True, cwd=HERE.parent,
                         env={**os.environ, **(env or {})}, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def thread_comparison(rounds: int, busy: int, write: bool) -> int:
    """Modal analysis with the BLAS thread limit (1) against no limit, interleaved (``--threads``)."""
    import statistics

    try:
        import threadpoolctl  # noqa: F401
    except ImportError:
        print("bench_modal --threads: threadpoolctl is not importable, so COSIM_BLAS_THREADS has no "
              "effect; install it (pip install threadpoolctl) and rerun", file=sys.stderr)
        return 2
    spin = [subprocess.Popen([sys.executable, "-c", "import time\nt = time.time() + 900\nwhile time.time() < t: pass"])
            for _ in range(busy)]
    try:
        runs = {c: {"1": [], "0": []} for c in THREAD_CASES}
        for _ in range(rounds):
            for c in THREAD_CASES:
                for lim in ("1", "0"):
                    runs[c][lim].append(run_once(c, {"COSIM_BLAS_THREADS": lim}))
    finally:
        for p in spin:
            p.kill()
            p.wait()
    lines = ["| bays | el./beam | modes | DOFs | modes, 1 thread (s) | modes, no limit (s) | ratio | "
             "modal_model, 1 thread (s) | modal_model, no limit (s) | ratio |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    out = []
    for c in THREAD_CASES:
        med = {lim: {k: statistics.median(r[k] for r in runs[c][lim]) for k in ("t_modes_s", "t_modal_model_s")}
               for lim in ("1", "0")}
        r0 = runs[c]["1"][0]
        lines.append(f"| {c[0]} | {c[1]} | {c[2]} | {r0['n_dof']} | {med['1']['t_modes_s']:.3f} | "
                     f"{med['0']['t_modes_s']:.3f} | {med['0']['t_modes_s'] / med['1']['t_modes_s']:.2f}x | "
                     f"{med['1']['t_modal_model_s']:.3f} | {med['0']['t_modal_model_s']:.3f} | "
                     f"{med['0']['t_modal_model_s'] / med['1']['t_modal_model_s']:.2f}x |")
        out.append({"case": c, "median": med, "runs": runs[c]})
    body = "\n".join([
        f"`python benchmarks/bench_modal.py --threads --rounds {rounds} --busy {busy}`: the modal analysis "
        f"(sparse, as above) and `modal_model` with `COSIM_BLAS_THREADS=1` (the default limit, through "
        f"threadpoolctl) against `COSIM_BLAS_THREADS=0` (OpenBLAS's own thread count), medians of {rounds} "
        f"interleaved fresh processes, {busy} extra busy process(es) running. Ratio = no limit / 1 thread.",
        f"Machine: {machine()}, {__import__('datetime').date.today().isoformat()}.",
        "",
        *lines,
    ])
    print(body)
    res = HERE / "results" / "bench_modal_threads.json"
    res.parent.mkdir(exist_ok=True)
    res.write_text(json.dumps({"machine": machine(), "rounds": rounds, "busy": busy, "cases": out}, indent=1) + "\n")
    if write:
        from _util import update_section

        update_section("Modal analysis: BLAS threads", body)
    return 0


def run_subprocess(case: tuple[int, int, int], repeat: int = 1) -> dict:
    """Run a case ``repeat`` times in fresh processes: best times, worst memory."""
    rows = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, __file__, "--case", *map(str, case), "--raw"],
                             capture_output=True, text=True, check=True, cwd=HERE.parent)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    best = dict(min(rows, key=lambda r: r["t_fe_total_s"]))
    for k in ("t_assembly_s", "t_modes_s", "t_modal_model_s"):
        best[k + "_worst"] = max(r[k] for r in rows)
    best["t_fe_total_s_worst"] = max(r["t_fe_total_s"] for r in rows)
    best["t_modal_model_s"] = min(r["t_modal_model_s"] for r in rows)
    for k in ("maxrss_MiB", "peak_python_fe_MiB", "peak_python_modal_model_MiB"):
        best[k] = max(r[k] for r in rows)
    best["repeat"] = repeat
    return best


def table(rows: list[dict]) -> list[str]:
    lines = [
        "| bays | el./beam | modes | DOFs | assembly (s) | modes (s) | FE total (s) | FE total, worst (s) "
        "| modal_model (s) | peak Python (MiB) | peak RSS (MiB) | f1 (Hz) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n_bays']} | {r['elements_per_beam']} | {r['n_modes']} | {r['n_dof']} | "
            f"{r['t_assembly_s']:.3f} | {r['t_modes_s']:.3f} | {r['t_fe_total_s']:.3f} | "
            f"{r.get('t_fe_total_s_worst', r['t_fe_total_s']):.3f} | "
            f"{r['t_modal_model_s']:.3f} | "
            f"{max(r['peak_python_fe_MiB'], r['peak_python_modal_model_MiB']):.0f} | "
            f"{r['maxrss_MiB']:.0f} | {r['f1_hz']:.5f} |")
    return lines


def machine() -> str:
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def write_readme(rows: list[dict], target: dict) -> None:
    path = HERE / "README.md"
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    body = [
        "## Modal analysis",
        "",
        "`python benchmarks/bench_modal.py` (add `--write-readme` to refresh this section). Hoop truss",
        "with nodes 1 and N+1 clamped, every beam split into equal 12-DOF frame elements, sparse",
        "assembly and shift-invert Lanczos (`scipy.sparse.linalg.eigsh`, sigma = 0, SuperLU) on the",
        "free DOFs, then one inverse iteration and a Rayleigh-Ritz projection of the shift-inverted",
        "operator. Each row runs in a fresh process; peak",
        "Python is `tracemalloc` (numpy arrays included), peak RSS is `getrusage` maxrss of the",
        "process (interpreter, numpy/scipy and SuperLU's C allocations included).",
        "`modal_model` is the whole coupling data set (modes, labels, delta, inertias, thermal maps).",
        "Times are the best of the fresh-process runs (the worst is shown too: the machine is shared),",
        "memory the worst.",
        "",
        f"Machine: {machine()}.",
        "",
        f"Target (100 bays x 8 elements/beam, 20 modes): FE total {target['t_fe_total_s']:.2f} s, "
        f"modal_model {target['t_modal_model_s']:.2f} s, peak RSS {target['maxrss_MiB']:.0f} MiB "
        f"(targets {TARGET_S:g} s, 1024 MiB).",
        "",
        *table(rows),
        "",
        "Cost grows about linearly with the number of DOFs (banded-sparse factorisation of a ring:",
        "the fill is bounded by the ring's cross-section, not its length).",
        "",
    ]
    section = "\n".join(body)
    if "## Modal analysis" in text:
        text = re.sub(r"## Modal analysis\n.*?(?=\n## |\Z)", section.rstrip("\n") + "\n", text, flags=re.S)
    else:
        text = text.rstrip("\n") + "\n\n" + section
    path.write_text(text)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", nargs=3, type=int, metavar=("BAYS", "EL_PER_BEAM", "MODES"))
    p.add_argument("--raw", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--repeat", type=int, default=3, help="fresh-process runs per case (best time, worst memory)")
    p.add_argument("--write-readme", action="store_true", help="rewrite the section in benchmarks/README.md")
    p.add_argument("--threads", action="store_true", help="BLAS thread limit 1 against no limit")
    p.add_argument("--rounds", type=int, default=5, help="--threads: interleaved rounds")
    p.add_argument("--busy", type=int, default=0, help="--threads: extra spinning processes meanwhile")
    a = p.parse_args(argv)
    if a.threads:
        sys.path.insert(0, str(HERE))
        return thread_comparison(a.rounds, a.busy, a.write_readme)
    if a.case and a.raw:
        print(json.dumps(run_case(*a.case)))
        return 0
    cases = [tuple(a.case)] if a.case else SWEEP
    rows = [run_subprocess(c, a.repeat) for c in cases]
    for line in table(rows):
        print(line)
    target = next((r for r in rows if (r["n_bays"], r["elements_per_beam"], r["n_modes"]) == TARGET), None)
    if target is not None:
        ok = target.get("t_fe_total_s_worst", target["t_fe_total_s"]) < TARGET_S and target["maxrss_MiB"] * 2**20 < TARGET_BYTES
        print(f"target 100 bays x 8 el./beam, 20 modes: {target['t_fe_total_s']:.2f} s "
              f"(modal_model {target['t_modal_model_s']:.2f} s), peak RSS {target['maxrss_MiB']:.0f} MiB, "
              f"peak Python {target['peak_python_fe_MiB']:.0f} MiB: {'OK' if ok else 'OVER TARGET'}")
        if a.write_readme:
            write_readme(rows, target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
