"""Critical regions on a 2-D slice of the parameter space (the paper's Fig. 8), as a PNG."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from ..errors import LgcfError
from ..fileio import atomic_write
from .geometry import chebyshev, normalize
from .law import ExplicitLaw


def slice_polygons(law: ExplicitLaw, fixed: dict, lo: np.ndarray, hi: np.ndarray) -> list:
    """[(region index, polygon vertices (k, 2))] of the regions cut by theta[i] = v for i, v in ``fixed``,
    clipped to the window lo <= theta_free <= hi (two free coordinates)."""
    d = law.region_G.shape[1]
    free = [i for i in range(d) if i not in fixed]
    if len(free) != 2:
        raise LgcfError(f"slice: fix {d - 2} of the {d} parameters, got {len(fixed)}")
    out = []
    for r in range(law.n_regions):
        rows = slice(law.region_start[r], law.region_start[r + 1])
        G, g = law.region_G[rows], law.region_g[rows].copy()
        for i, v in fixed.items():
            g -= G[:, i] * v
        G = np.r_[G[:, free], np.eye(2), -np.eye(2)]
        g = np.r_[g, hi, -lo]
        norm = normalize(G, g, 1e-12)
        if norm is None:
            continue
        G, g, _ = norm
        center, radius = chebyshev(G, g, float(np.max(hi - lo)))
        if center is None or radius < 1e-9 * float(np.max(hi - lo)):
            continue
        try:
            pts = HalfspaceIntersection(np.c_[G, -g], center).intersections
            hull = ConvexHull(pts)
        except QhullError:
            continue
        out.append((r, pts[hull.vertices]))
    return out


def plot_slice(law: ExplicitLaw, path, fixed: dict, lo, hi, labels=("theta_0", "theta_1"), title="") -> int:
    """Draw the slice with one colour per region; write ``path`` (PNG) atomically. Returns the region count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    polys = slice_polygons(law, fixed, lo, hi)
    fig, ax = plt.subplots(figsize=(7, 5), dpi=120)
    cmap = plt.get_cmap("tab20")
    for k, (_, verts) in enumerate(polys):
        ax.add_patch(Polygon(verts, closed=True, facecolor=cmap(k % 20), edgecolor="k", linewidth=0.3))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title or f"{len(polys)} critical regions on the slice")
    fig.tight_layout()
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
    return len(polys)
