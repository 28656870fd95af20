"""Master overhead: the paper's system with no-op components, and the two-mass oscillator.

Prints and saves (benchmarks/README.md, section "Master: overhead"; JSON in
benchmarks/results/bench_master.json) the wall time per macro step of

* ``noop``: the paper's system (examples/paper/paper.toml: four slaves, the same
  ports, connections, multi-rate, Gauss-Seidel, 489 outputs recorded every 10
  steps) where every component is a no-op mirror of the real one (same port
  declarations, ``step`` does nothing): what is left is the master, the FMI
  calls and pythonfmu;
* ``oscillator``: examples/oscillator.py (two CoupledMass, 6 signals).

each with FMU and with in-process slaves. With ``--baseline TREE`` (a checkout
of another commit, e.g. ``git archive 464965c | tar -x -C /tmp/base``) every
figure is measured for both trees in the same run, interleaved (each
measurement in its own process, best of ``--repeat``), and the ratios
this tree / baseline are printed.

    python benchmarks/bench_master.py [--steps 10000] [--repeat 3] [--baseline /tmp/base]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import machine, save_json, update_section  # noqa: E402

PAPER = ROOT / "examples" / "paper" / "paper.toml"

#: the no-op mirror component: the ports of a real one (a JSON structural parameter), no physics
MIRROR = '''
"""A component with the ports of another and no physics (benchmarks/bench_master.py)."""
import json

from components.base import Port
from components.base import Component, parameter


class Mirror(Component):
    """The ports of ``spec`` (JSON ``[[name, causality, type, size], ...]``); step does nothing."""

    model_name = "NoOpMirror"
    structural_defaults = {"spec": "[]"}

    def declare_ports(self):
        ports = [parameter("spec", "[]", "", "the mirrored ports (JSON)", type="String", structural=True)]
        for name, causality, typ, size in json.loads(self.structural["spec"]):
            start = "" if typ == "String" else (False if typ == "Boolean" else 0)
            ports.append(Port(name, causality, typ, size, "", "", start))
        return ports

    def on_initialize(self, t0):
        pass

    def on_step(self, t, h):
        pass
'''


def write_mirror_site(site: Path) -> Path:
    """Write the package ``noopbench`` (the no-op mirror component) under ``site``; returns ``site``.

    A process that builds or runs the mirrors puts ``site`` on ``sys.path`` first.
    """
    (site / "noopbench").mkdir(parents=True, exist_ok=True)
    (site / "noopbench" / "__init__.py").write_text('"""No-op mirrors for the master benchmark."""\n')
    (site / "noopbench" / "mirror.py").write_text(textwrap.dedent(MIRROR))
    return site


def noop_system(stop: float):
    """The paper system with every component replaced by its no-op mirror."""
    from cosim.registry import registry
    from cosim.system.system import System

    registry.add_model("NoOpMirror", "noopbench.mirror:Mirror")
    s = System.from_toml(PAPER)
    s.stop_time = stop
    for spec in s.components.values():
        cls = registry.component_class(spec.model)
        structural, _ = cls.split_structural(spec.parameters)
        comp = cls(**structural)
        ports = [[p.name, p.causality, p.type, p.size] for p in comp.ports.values()
                 if p.name not in comp.structural]
        spec.model = "NoOpMirror"
        spec.parameters = {"spec": json.dumps(ports)}
    return s


def _oscillator_system(stop: float):
    sys.path.insert(0, str(ROOT / "examples"))
    import oscillator as osc

    return osc.make_system(macro_step=1e-3, stop_time=stop)


def child(case: str, master: str, steps: int, site: str) -> None:
    """One measurement in this process: print the wall time of the run (build and init excluded)."""
    sys.path.insert(0, site)
    from _util import run_wall

    s = (noop_system if case == "noop" else _oscillator_system)(steps * 1e-3)
    wall = run_wall(s, master)
    print(json.dumps({"wall": wall}), flush=True)
    os._exit(0)  # an FMU with pythonfmu's binary can abort at exit (a use-after-free in its exit code) (cosim.slaves.fmu.exit_without_teardown)


def _measure(tree: Path, case: str, master: str, steps: int, site: str, cache: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree), COSIM_FMU_CACHE=str(cache), OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", case, master,
                          "--steps", str(steps), "--site", site],
                         env=env, capture_output=True, text=True, timeout=1800, cwd=str(tree))
    if out.returncode != 0:
        raise SystemExit(f"bench_master: {case}/{master} in {tree} failed: {out.stderr.strip()[-600:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])["wall"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", type=Path, default=None, help="a checkout of the commit to compare with")
    ap.add_argument("--child", nargs=2, metavar=("CASE", "MASTER"), help=argparse.SUPPRESS)
    ap.add_argument("--site", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], args.child[1], args.steps, args.site)
        return
    trees = {"this": ROOT}
    if args.baseline is not None:
        trees["baseline"] = args.baseline.resolve()
    cases = [("noop", "fmu"), ("noop", "inprocess"), ("oscillator", "fmu"), ("oscillator", "inprocess")]
    with tempfile.TemporaryDirectory() as tmp:
        site = write_mirror_site(Path(tmp) / "site")
        caches = {k: Path(tmp) / f"cache_{k}" for k in trees}
        for k, tree in trees.items():  # FMUs into each tree's cache, not timed
            for case, master in cases:
                if master == "fmu":
                    _measure(tree, case, master, 10, str(site), caches[k])
        walls: dict[str, dict[str, list[float]]] = {k: {f"{c}/{m}": [] for c, m in cases} for k in trees}
        for _ in range(args.repeat):
            for case, master in cases:
                for k, tree in trees.items():  # interleaved: this, baseline, this, ...
                    walls[k][f"{case}/{master}"].append(_measure(tree, case, master, args.steps, str(site), caches[k]))
    n = args.steps
    per = {k: {c: min(v) / n * 1e6 for c, v in w.items()} for k, w in walls.items()}
    cmd = f"python benchmarks/bench_master.py --steps {n} --repeat {args.repeat}" + (
        f" --baseline {args.baseline}" if args.baseline else "")
    lines = [
        f"`noop`: examples/paper/paper.toml with every component a no-op mirror (same ports, connections, "
        f"multi-rate, Gauss-Seidel, 489 outputs recorded every 10 steps); `oscillator`: examples/oscillator.py. "
        f"{n} macro steps of 1 ms; best of {args.repeat}, each measurement in its own process, interleaved.",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| run | " + " | ".join(f"{k} (us per macro step)" for k in trees) + (" | this / baseline |" if len(trees) > 1 else ""),
        "|---|" + "---|" * len(trees) + ("---|" if len(trees) > 1 else ""),
    ]
    for c in per["this"]:
        row = f"| {c} | " + " | ".join(f"{per[k][c]:.1f}" for k in trees)
        if len(trees) > 1:
            row += f" | {per['this'][c] / per['baseline'][c]:.2f}"
        lines.append(row + " |")
    over = {k: per[k]["noop/fmu"] for k in trees}
    lines += ["", f"- FMU master overhead per macro step (no-op components): **{over['this']:.1f} us**"
              + (f" (baseline {over['baseline']:.1f} us: **{over['this'] / over['baseline']:.2f}x**, target <= 0.33)"
                 if "baseline" in over else ""),
              f"- same in process: {per['this']['noop/inprocess']:.1f} us; FMU / in-process on the oscillator: "
              f"{per['this']['oscillator/fmu'] / per['this']['oscillator/inprocess']:.2f}x"]
    body = "\n".join(lines)
    print(body)
    update_section("Master: overhead", body)
    save_json("bench_master", {"command": cmd, "machine": machine(), "steps": n, "repeat": args.repeat,
                               "per_step_us": per, "walls_s": walls,
                               "baseline": str(args.baseline) if args.baseline else None})


if __name__ == "__main__":
    main()
