"""Multi-parametric QP (Eq. 23-30): problem format, exact solver, explicit law with point location, C export."""

from .law import ExplicitLaw, evaluate_law, evaluate_many, law_from_partition, locate_sequential
from .partition import Partition, Region
from .problem import MPQP, QPSolver
from .solver import solve_mpqp

__all__ = ["MPQP", "QPSolver", "Partition", "Region", "solve_mpqp", "ExplicitLaw", "evaluate_law",
           "evaluate_many", "law_from_partition", "locate_sequential"]
