"""Algorithm options: the [algorithm] and [step_control] tables, --set algorithm.KEY=VALUE, the Python API.

Every option reaches the algorithm's constructor as a keyword argument; an option it does not
take, or a value it refuses, is one line naming the algorithm and listing what it takes.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cosim.algorithms import Algorithm, GaussSeidel, Jacobi
from cosim.errors import ConfigurationError
from cosim.registry import algorithm_options, registry
from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent

TWO_MASSES = """
[system]
stop_time = 0.01
macro_step = 0.001
{system}
{tables}
[components.a]
model = "CoupledMass"
parameters = {{ x0 = 0.1 }}
[components.b]
model = "CoupledMass"
[[connections]]
from = "a.x"
to = "b.x_other"
[[connections]]
from = "b.x"
to = "a.x_other"
"""


def _file(tmp_path: Path, system: str = "", tables: str = "") -> Path:
    p = tmp_path / "two.toml"
    p.write_text(TWO_MASSES.format(system=system, tables=tables))
    return p


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)


def test_the_registry_lists_and_passes_the_constructor_options():
    assert algorithm_options(Jacobi) == ["parallel", "extrapolation", "input_derivatives", "hold"]
    assert algorithm_options(GaussSeidel) == ["extrapolation", "input_derivatives", "hold"]
    alg = registry.algorithm("jacobi", order=None, parallel=True)
    assert isinstance(alg, Jacobi) and alg.parallel is True


def test_the_algorithm_table_names_the_algorithm_and_gives_its_options(tmp_path):
    s = System.from_toml(_file(tmp_path, tables='[algorithm]\nname = "jacobi"\nparallel = false'))
    assert s.algorithm == "jacobi" and s.algorithm_options == {"parallel": False}
    with s.build("inprocess") as ex:
        assert isinstance(ex.algorithm, Jacobi) and ex.algorithm.parallel is False
        assert ex.run().values.shape[0] == 11


@pytest.mark.parametrize("tables, system, needle", [
    ('[algorithm]\nname = "jacobi"\nparalel = true', "",
     "algorithm 'jacobi' has no option 'paralel'; its options are: extrapolation, hold, input_derivatives, parallel"),
    ('[algorithm]\nname = "jacobi"\nparallel = "yes"', "", "parallel must be true or false, got 'yes'"),
    ('[algorithm]\nname = "jacobi"', 'algorithm = "gauss-seidel"',
     "[algorithm] name = 'jacobi' but [system] algorithm = 'gauss-seidel'"),
    ('[step_control]\ntolerance = 1e-6', 'algorithm = "jacobi"',
     "[step_control] holds the options of algorithm 'step-control'; the algorithm is 'jacobi'"),
    ('[[algorithm]]\nname = "jacobi"', "", "'algorithm' must be a table [algorithm], got list"),
    ('[algorithm]\nname = "jacobi"\norder = ["b", "a"]', "",
     "algorithm option 'order': the stepping order is not an algorithm option; give it as [system] order"),
])
def test_bad_algorithm_tables_are_one_line_with_exit_2(tmp_path, tables, system, needle):
    proc = _cli("run", str(_file(tmp_path, system, tables)), "--master", "inprocess",
                "--csv", str(tmp_path / "out.csv"))
    err = [line for line in proc.stderr.splitlines() if line.strip() and "no start time" not in line]
    assert proc.returncode == 2 and len(err) == 1 and needle in err[0], proc.stderr


def test_set_algorithm_options_from_the_command_line(tmp_path):
    good = _cli("run", str(_file(tmp_path)), "--master", "inprocess", "--algorithm", "jacobi",
                "--set", "algorithm.parallel=false", "--csv", str(tmp_path / "a.csv"))
    assert good.returncode == 0, good.stderr
    bad = _cli("run", str(_file(tmp_path)), "--master", "inprocess", "--algorithm", "gauss-seidel",
               "--set", "algorithm.parallel=true", "--csv", str(tmp_path / "b.csv"))
    err = [line for line in bad.stderr.splitlines() if line.strip() and "no start time" not in line]
    assert bad.returncode == 2 and len(err) == 1 and "algorithm 'gauss-seidel' has no option 'parallel'" in err[0]
    assert not (tmp_path / "b.csv").exists()
    order = _cli("run", str(_file(tmp_path)), "--master", "inprocess", "--set", 'algorithm.order=["b", "a"]',
                 "--csv", str(tmp_path / "c.csv"))
    err = [line for line in order.stderr.splitlines() if line.strip() and "no start time" not in line]
    assert order.returncode == 2 and len(err) == 1 and "the stepping order is not an algorithm option" in err[0]


def test_an_algorithm_object_takes_its_options_itself():
    s = System(stop_time=0.01, macro_step=1e-3, algorithm=Jacobi(), algorithm_options={"parallel": True})
    s.add("a", model="CoupledMass")
    with pytest.raises(ConfigurationError, match="give the options to the algorithm object"):
        s.build("inprocess")


def test_a_plugin_algorithm_gets_its_options_by_keyword():
    class Damped(Algorithm):
        name = "damped-test"

        def __init__(self, order=None, factor: float = 1.0) -> None:
            super().__init__(order)
            if not 0 < factor <= 1:
                raise ValueError(f"factor must be in (0, 1], got {factor!r}")
            self.factor = factor

        def start(self, plan):
            return GaussSeidel().start(plan)

    registry.add_algorithm("damped-test", Damped)
    try:
        assert registry.algorithm("damped-test", factor=0.5).factor == 0.5
        s = System(stop_time=0.01, macro_step=1e-3, algorithm="damped-test", algorithm_options={"factor": 2.0})
        s.add("a", model="CoupledMass")
        with pytest.raises(ConfigurationError, match=r"algorithm 'damped-test': factor must be in \(0, 1\], got 2.0"):
            s.build("inprocess")
    finally:
        registry.algorithms.pop("damped-test")
