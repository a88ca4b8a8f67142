"""The solution of an mpQP (Eq. 25-30): its critical regions, each with its affine laws, and their search."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry import mul
from .problem import MPQP

# what a region's row comes from: an inactive constraint, a multiplier's sign, the parameter box
ROW_INACTIVE, ROW_MULTIPLIER, ROW_BOX = 0, 1, 2


@dataclass
class Region:
    """A critical region {theta : G theta <= g} with the affine laws z = z_F theta + z_g, lambda likewise."""

    active: tuple
    G: np.ndarray
    g: np.ndarray
    origin: np.ndarray  # (k, 2): row kind (ROW_*) and constraint index
    z_F: np.ndarray
    z_g: np.ndarray
    lam_F: np.ndarray
    lam_g: np.ndarray
    center: np.ndarray
    radius: float
    vertices: np.ndarray
    neighbors: list = field(default_factory=list)  # per row: list of region indices, -1 = outside feasible set

    def contains(self, theta, tol: float) -> bool:
        return bool(np.all(mul(self.G, theta) <= self.g + tol))


@dataclass
class Partition:
    """The solution of an mpQP: its regions, the problem and build statistics."""

    problem: MPQP
    regions: list
    solve_s: float
    stats: dict

    def locate(self, theta, tol: float = 1e-9) -> int:
        """Sequential search: index of the first region containing theta, or -1."""
        for i, r in enumerate(self.regions):
            if r.contains(theta, tol):
                return i
        return -1

    def evaluate(self, theta, tol: float = 1e-9):
        """(z, region index) by sequential search; (None, -1) outside the feasible set."""
        i = self.locate(np.asarray(theta, dtype=float), tol)
        if i < 0:
            return None, -1
        r = self.regions[i]
        return mul(r.z_F, theta) + r.z_g, i


def stacked_rows(regions):
    """(G, g, first row of each region) of ``regions``' rows stacked, for a max per region by reduceat."""
    G = np.concatenate([r.G for r in regions])
    g = np.concatenate([r.g for r in regions])
    starts = np.cumsum([0] + [len(r.g) for r in regions[:-1]])
    return G, g, starts
