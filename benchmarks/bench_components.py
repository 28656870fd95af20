"""Benchmark: bare step cost of the four paper components, today's against a base commit, in one run.

    git -C /work/main worktree add /tmp/base12 464965c    # the base tree (once)
    python benchmarks/bench_components.py [--base /tmp/base12] [--rounds 7] [--steps 2000]

Each component of the paper's system (examples/paper/paper.toml: thermal every
10 ms in paper lighting, structure, attitude and sliding-mode controller every
1 ms) is built alone, initialised, and stepped ``--steps`` times with seeded
inputs of the paper run's magnitudes, set between steps as a master does
(the temperatures change every 10 structure steps, as they do when the thermal
runs at a tenth of the rate). After 20 untimed steps (one-off work), only
``step()`` is timed (the ``set`` calls are not), each step alone; a process's
figure is the median step (robust to the process being descheduled on a shared
machine; the median of 100-step block means, which is not, is in the JSON).
Rounds alternate between the base tree and this one, each in a fresh process
(``PYTHONPATH`` = the tree), and the figures are the medians over the rounds.
Per macro step the thermal counts a tenth of its step.

Prints the table and the ratios, writes ``benchmarks/results/bench_components.json``
and the "Components: bare step cost" section of benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import machine, update_section  # noqa: E402

RESULTS = HERE / "results" / "bench_components.json"
#: component -> steps per macro step (the thermal runs every 10 macro steps)
RATE = {"thermal": 0.1, "structure": 1.0, "attitude": 1.0, "controller": 1.0}


def measure(steps: int, block: int = 100, seed: int = 12, warmup: int = 20) -> dict[str, float]:
    """Median per-step cost (s) of ``step()`` for each component, in this process's tree.

    ``warmup`` steps first, untimed (the one-off work: ZOH matrices, caches). The
    median over single steps is the cost; ``<name>_block_mean``, the median of the
    means of blocks of ``block`` steps, also counts the time the process spent
    descheduled (several times the cost on a machine loaded beyond its cores).
    """
    import numpy as np

    from components.attitude import Attitude
    from components.controller import SlidingModeController
    from components.structure.component import StructureModal
    from components.thermal import Thermal

    rng = np.random.default_rng(seed)
    nb = 64

    def structure_inputs(k: int) -> dict:
        d = {"w": 1e-3 * rng.standard_normal(3), "w_dot": 1e-4 * rng.standard_normal(3)}
        if k % 10 == 0:
            d.update(T_mean=330.0 + 30.0 * rng.random(nb), T_y=rng.random(nb), T_z=rng.random(nb))
        return d

    cases = {
        "thermal": (lambda: Thermal(mode="paper", beta0_deg=60.0, T0=330.0, t_eclipse_exit=0.0), 1e-2,
                    lambda k: {"sun_dir": rng.standard_normal(3)}),
        "structure": (lambda: StructureModal(), 1e-3, structure_inputs),
        "attitude": (lambda: Attitude(), 1e-3,
                     lambda k: {"Tc": 0.03 * rng.standard_normal(3), "D": 1e-4 * rng.standard_normal(3),
                                "eta_dot": 1e-4 * rng.standard_normal(3),
                                "theta_res": 1e-7 * rng.standard_normal(3)}),
        "controller": (lambda: SlidingModeController(sample_time=1e-3), 1e-3,
                       lambda k: {"euler": 0.01 * rng.standard_normal(3), "w": 1e-3 * rng.standard_normal(3),
                                  "euler_cmd": np.array([0.02, -0.01, 0.03])}),
    }
    out = {}
    clock = time.perf_counter
    for name, (make, h, inputs) in cases.items():
        c = make()
        c.initialize(0.0)
        for k in range(warmup):  # one-off work (ZOH matrices, caches) is not the step cost
            for port, v in inputs(k).items():
                c.set(port, v)
            c.step(k * h, h)
        times = []
        for k in range(warmup, warmup + steps):
            for port, v in inputs(k).items():
                c.set(port, v)
            t0 = clock()
            c.step(k * h, h)
            times.append(clock() - t0)
        out[name] = statistics.median(times)
        # block means include the time the process was descheduled (a loaded machine)
        out[name + "_block_mean"] = statistics.median(
            statistics.fmean(times[i:i + block]) for i in range(0, steps - block + 1, block))
    return out


def paper_run(stop_time: float) -> float:
    """Wall time (s) of the paper's controlled run in process (examples/paper/paper.toml), run() alone."""
    from cosim.system.system import System

    s = System.from_toml(Path.cwd() / "examples" / "paper" / "paper.toml")
    s.stop_time = stop_time
    ex = s.build("inprocess")
    ex.start()
    t0 = time.perf_counter()
    ex.run()
    wall = time.perf_counter() - t0
    ex.terminate()
    return wall


def run_tree(tree: Path, steps: int, paper_stop: float = 0.0) -> dict[str, float]:
    """:func:`measure` (and :func:`paper_run`) in a fresh process importing the code of ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    p = subprocess.run([sys.executable, "-c",
                        "import json, sys; sys.path.insert(0, sys.argv[1]); import bench_components as b; "
                        "r = b.measure(int(sys.argv[2])); s = float(sys.argv[3]); "
                        "r.update({'paper_run_s': b.paper_run(s)} if s > 0 else {}); print(json.dumps(r))",
                        str(HERE), str(steps), str(paper_stop)],
                       capture_output=True, text=True, env=env, cwd=tree, timeout=900)
    if p.returncode != 0:
        raise SystemExit(f"bench_components: the run in {tree} failed: "
                         f"{(p.stderr.strip().splitlines() or ['?'])[-1]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=Path("/tmp/base12"),
                    help="work tree of the base commit (default /tmp/base12, 464965c)")
    ap.add_argument("--base-label", default="", help="the base tree's commit, when it is not a git checkout")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--paper-stop", type=float, default=2.0,
                    help="also time the paper's controlled run in process up to this time (s); 0: skip")
    args = ap.parse_args()
    if not (args.base / "components" / "base.py").is_file():
        print(f"bench_components: no base tree at {args.base}; create it with "
              f"`git worktree add {args.base} 464965c`", file=sys.stderr)
        raise SystemExit(2)
    base_commit = args.base_label or subprocess.run(["git", "-C", str(args.base), "rev-parse", "--short", "HEAD"],
                                                    capture_output=True, text=True).stdout.strip() or "?"
    this_commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                                 capture_output=True, text=True).stdout.strip() or "?"
    runs: dict[str, list[dict[str, float]]] = {"base": [], "this": []}
    for _ in range(args.rounds):  # interleaved: the machine's load hits both alike
        runs["base"].append(run_tree(args.base, args.steps, args.paper_stop))
        runs["this"].append(run_tree(ROOT, args.steps, args.paper_stop))
    med = {k: {c: statistics.median(r[c] for r in v) for c in RATE} for k, v in runs.items()}
    per_macro = {k: {c: med[k][c] * RATE[c] for c in RATE} for k in med}
    total = {k: sum(per_macro[k].values()) for k in per_macro}
    wall = {k: sum(statistics.median(r[c + "_block_mean"] for r in v) * RATE[c] for c in RATE)
            for k, v in runs.items()}
    rows = ["| component | base per step (us) | this per step (us) | base per macro step (us) | "
            "this per macro step (us) | base / this |", "|---|---|---|---|---|---|"]
    for c in RATE:
        rows.append(f"| {c}{' (every 10 ms)' if RATE[c] < 1 else ''} | {med['base'][c] * 1e6:.1f} | "
                    f"{med['this'][c] * 1e6:.1f} | {per_macro['base'][c] * 1e6:.1f} | "
                    f"{per_macro['this'][c] * 1e6:.1f} | {med['base'][c] / med['this'][c]:.1f}x |")
    rows.append(f"| **all four** | | | {total['base'] * 1e6:.1f} | {total['this'] * 1e6:.1f} | "
                f"**{total['base'] / total['this']:.1f}x** |")
    paper = []
    if args.paper_stop > 0:
        n = int(round(args.paper_stop / 1e-3))
        pr = {k: statistics.median(r["paper_run_s"] for r in v) for k, v in runs.items()}
        paper = [f"- the paper's controlled run in process (examples/paper/paper.toml, {args.paper_stop:g} s, "
                 f"{n} macro steps, `run()` alone; same rounds): base {pr['base'] / n * 1e6:.0f} us, this "
                 f"{pr['this'] / n * 1e6:.0f} us per macro step, this / base = {pr['this'] / pr['base']:.3f}; "
                 f"in-process run / bare components, both as wall time (block means, counting the time "
                 f"descheduled): base {pr['base'] / n / wall['base']:.2f}, this {pr['this'] / n / wall['this']:.2f}"]
    body = "\n".join([
        f"The four paper components alone (no master), paper parameters, seeded inputs set between steps; "
        f"after 20 untimed steps only `step()` timed, each step alone; medians over the steps of a process, "
        f"then over {args.rounds} interleaved rounds of fresh processes of {args.steps} steps. "
        f"Base {base_commit}, "
        f"this {this_commit}.",
        f"Measured on {machine()} with `python benchmarks/bench_components.py --rounds {args.rounds} "
        f"--steps {args.steps} --paper-stop {args.paper_stop:g}` (base tree: "
        f"`git worktree add /tmp/base12 464965c`).",
        "",
        *rows,
        "",
        f"- bare step cost of the four per macro step: this / base = **{total['this'] / total['base']:.3f}** "
        f"(target at most 0.2)",
        *paper,
        "",
        "An earlier measurement of 464965c on a quiet machine gave about 300 us per macro step of the "
        "four components' own work in the paper's 10 s run (thermal 24 us per 10 ms step, structure 52, "
        "attitude 88, controller 61); the table above measures that commit and this one "
        "in the same run.",
    ])
    print(body)
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps({
        "machine": machine(), "base": base_commit, "this": this_commit, "rounds": args.rounds,
        "steps": args.steps, "per_step_s": med, "per_macro_step_s": per_macro, "total_per_macro_step_s": total,
        "ratio_this_over_base": total["this"] / total["base"], "block_mean_total_per_macro_step_s": wall,
        "runs": runs,
    }, indent=1) + "\n")
    update_section("Components: bare step cost", body)


if __name__ == "__main__":
    main()
