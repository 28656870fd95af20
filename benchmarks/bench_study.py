"""The alpha_T study (examples/studies/alpha_t.toml, 8 runs of the paper's 10 s) on a LocalCluster
of 2 worker processes against the same runs one by one in this process.

    python benchmarks/bench_study.py [--master fmu|inprocess] [--workers 2] [--write-readme]

Reports the speed-up and the per-run overhead of the cluster (scheduling, shipping the system and
the FMUs, collecting rows): ``workers * T_cluster - sum(run wall times on the workers)`` per run, as a
share of a serial run. The cluster's start-up is reported apart. BLAS gets one thread in this
process, as Dask's nanny gives its workers (OMP/OPENBLAS/MKL_NUM_THREADS=1): a multi-threaded
BLAS rounds differently and the paper's metrics would differ in the last bits. Leaves with
``exit_without_teardown`` (FMUs were loaded in this process by the serial runs).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # before numpy loads
    os.environ.setdefault(_v, "1")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _util import machine, update_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--master", choices=["fmu", "inprocess"], default="fmu")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--write-readme", action="store_true")
    args = ap.parse_args()

    from distributed import Client

    from cosim.study import Study, local_cluster

    def study() -> Study:
        st = Study.from_toml(ROOT / "examples" / "studies" / "alpha_t.toml",
                             system=ROOT / "examples" / "paper" / "paper.toml")
        st.master = args.master
        st.system.stop_time = args.stop_time
        return st

    st = study()
    st.check()
    st._prepare_fmus(st.points())  # FMUs built into the cache before either timing

    t = time.perf_counter()
    serial = st.run_serial(progress=False)
    t_serial = time.perf_counter() - t

    t = time.perf_counter()
    with local_cluster(args.workers) as cluster, Client(cluster) as client:
        client.wait_for_workers(args.workers)
        t_start = time.perf_counter() - t
        st2 = study()
        t = time.perf_counter()
        par = st2.run(client=client, progress=False)
        t_par = time.perf_counter() - t
    n = len(par)
    assert (serial["status"] == "ok").all() and (par["status"] == "ok").all()
    same = all((serial[m.name].values == par[m.name].values).all() for m in st.metrics)
    run_s = serial["wall_s"].mean()
    overhead = (args.workers * t_par - par["wall_s"].sum()) / n
    speedup = t_serial / t_par
    lines = [
        f"examples/studies/alpha_t.toml on examples/paper/paper.toml: {n} runs of {args.stop_time:g} s, "
        f"{args.master} master.",
        f"Measured on {machine()} (a shared machine: other engineers' tests were running) with "
        f"`python benchmarks/bench_study.py --master {args.master} --workers {args.workers}`.",
        "",
        "| | wall (s) |",
        "|---|---|",
        f"| {n} runs one by one in process | {t_serial:.1f} |",
        f"| {n} runs on a LocalCluster of {args.workers} worker processes | {t_par:.1f} |",
        f"| cluster start-up ({args.workers} workers), not included above | {t_start:.1f} |",
        f"| mean serial run (build + run + metrics) | {run_s:.2f} |",
        f"| mean run on a worker | {par['wall_s'].mean():.2f} |",
        "",
        f"- speed-up on {args.workers} workers: **{speedup:.2f}x** ({t_serial / (t_par + t_start):.2f}x with the start-up)",
        f"- per-run overhead (scheduling, shipping, collecting, idle): {overhead:.2f} s = "
        f"**{100 * overhead / run_s:.0f}%** of a run",
        f"- metrics equal bit for bit between the two: {same}",
    ]
    text = "\n".join(lines)
    print(text)
    if args.write_readme:
        update_section("Studies: alpha_T sweep on Dask", text)
    from cosim.slaves.fmu import exit_without_teardown

    exit_without_teardown(0)


if __name__ == "__main__":
    main()
