"""Co-simulation algorithms: how slaves are stepped and values moved.

The contract for implementers is :mod:`cosim.algorithms.base`; the built-ins:

* :class:`Jacobi`: every due slave steps from the same inputs (values at
  ``t_n``); values move after all have stepped. ``Jacobi(parallel=True)``
  overlaps the steps of slaves in worker processes.
* :class:`GaussSeidel`: slaves step one after another in a fixed order; each
  takes its inputs just before stepping, so it sees the outputs at ``t_{n+1}``
  of those before it.
* :class:`Implicit`: every macro step repeated from a snapshot until the coupled
  values converge (implicit coupling with rollback), the iteration accelerated
  by Aitken relaxation or interface quasi-Newton
  (:mod:`cosim.algorithms.acceleration`).
* :class:`StepControl`: Gauss-Seidel steps of a varying whole number of base
  steps, each accepted or rolled back on a local error estimate.
"""

from cosim.algorithms.base import Algorithm, MacroStep
from cosim.algorithms.gauss_seidel import GaussSeidel
from cosim.algorithms.implicit import Implicit
from cosim.algorithms.jacobi import Jacobi
from cosim.algorithms.ordering import graph_order, order_problems
from cosim.algorithms.step_control import StepControl

__all__ = ["Algorithm", "MacroStep", "Jacobi", "GaussSeidel", "Implicit", "StepControl", "graph_order",
           "order_problems", "ALGORITHMS"]

#: The built-in algorithms by name (the registry starts with these).
ALGORITHMS: dict[str, type[Algorithm]] = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel, "implicit": Implicit,
                                          "step-control": StepControl}
