"""Co-simulation algorithms: how slaves are stepped and values moved."""

from cosim.algorithms.base import ALGORITHMS, Algorithm, GaussSeidel, Jacobi, graph_order, order_problems

__all__ = ["Algorithm", "Jacobi", "GaussSeidel", "graph_order", "order_problems", "ALGORITHMS"]
