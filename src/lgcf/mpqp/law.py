"""Explicit law: critical regions and affine first moves in flat arrays, a binary search tree over the
regions' hyperplanes (Tondel, Johansen and Bemporad 2003), compiled evaluation and the file format.

Array layout (what :func:`evaluate_law` and any other numba kernel take):

- ``node_normal`` (n_nodes, d), ``node_offset`` (n_nodes,): node test h'theta <= c -> child 0, else child 1;
- ``node_child`` (n_nodes, 2) int64: >= 0 another node, < 0 the leaf -(child + 1); node 0 is the root;
- ``leaf_start`` (n_leaves + 1,), ``leaf_regions``: the regions of leaf l are
  ``leaf_regions[leaf_start[l]:leaf_start[l + 1]]``, searched in order;
- ``region_start`` (n_regions + 1,), ``region_G`` (rows, d), ``region_g`` (rows,): region r is
  {theta : region_G[k] theta <= region_g[k] for k in region_start[r]..region_start[r+1]-1} (unit rows);
- ``law_F`` (n_regions, d), ``law_g`` (n_regions,): first move u0 = law_F[r] theta + law_g[r].

A law read from a file is checked before any kernel sees it (:func:`check_law_arrays`: every dtype, shape,
index and value, the tree's acyclicity) and its arrays must match the content digest written with them
(:func:`law_digest`), so a damaged or edited file is refused with one line instead of read out of bounds.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from dataclasses import dataclass

import numpy as np
from numba import types

from ..errors import LgcfError
from ..fileio import atomic_write, json_text
from ..jit import kernel, kernel_number
from .partition import Partition

FILE_VERSION = 2  # 2: the arrays' content digest in the meta
ARRAYS = ("node_normal", "node_offset", "node_child", "leaf_start", "leaf_regions", "region_start",
          "region_G", "region_g", "law_F", "law_g", "z_F", "z_g")
INT_ARRAYS = ("node_child", "leaf_start", "leaf_regions", "region_start")
ARRAY_NDIM = {"node_normal": 2, "node_child": 2, "region_G": 2, "law_F": 2, "z_F": 3, "z_g": 2}  # others 1
DEFAULT_TOL = 1e-9
_F1, _F2 = types.Array(types.float64, 1, "C"), types.Array(types.float64, 2, "C")
_I1, _I2 = types.Array(types.int64, 1, "C"), types.Array(types.int64, 2, "C")
LAW_ARRAYS_TYPE = types.Tuple((_F2, _F1, _I2, _I1, _I1, _I1, _F2, _F1, _F2, _F1))
"""numba type of :meth:`ExplicitLaw.kernel_args` (and of :func:`empty_law`)."""


@kernel
def evaluate_law(theta, node_normal, node_offset, node_child, leaf_start, leaf_regions, region_start,
                 region_G, region_g, law_F, law_g, tol):
    """(u0, region index) at theta by tree descent then a membership test; (nan, -1) outside every region,
    for a theta of the wrong length and for a non-finite entry (NaN passes every ``<=`` test as false)."""
    d = theta.shape[0]
    if d != node_normal.shape[1]:
        return np.nan, -1
    for j in range(d):
        if not np.isfinite(theta[j]):
            return np.nan, -1
    node = 0
    while True:
        s = -node_offset[node]
        for j in range(d):
            s += node_normal[node, j] * theta[j]
        nxt = node_child[node, 0] if s <= 0.0 else node_child[node, 1]
        if nxt < 0:
            leaf = -nxt - 1
            break
        node = nxt
    for k in range(leaf_start[leaf], leaf_start[leaf + 1]):
        r = leaf_regions[k]
        if _inside(theta, r, region_start, region_G, region_g, tol):
            u = law_g[r]
            for j in range(d):
                u += law_F[r, j] * theta[j]
            return u, r
    return np.nan, -1


@kernel
def evaluate_law_arrays(theta, law, tol):
    """:func:`evaluate_law` with the law's arrays as one tuple (:meth:`ExplicitLaw.kernel_args`)."""
    return evaluate_law(theta, law[0], law[1], law[2], law[3], law[4], law[5], law[6], law[7], law[8], law[9], tol)


def empty_law(n_theta: int = 1) -> tuple:
    """Law arrays of :data:`LAW_ARRAYS_TYPE` with no region (every theta outside): the law argument of a
    controller that has no explicit law."""
    f2, i1 = np.zeros((1, n_theta)), np.zeros(1, dtype=np.int64)
    return f2, np.zeros(1), -np.ones((1, 2), dtype=np.int64), i1, i1, i1, f2, np.zeros(1), f2, np.zeros(1)


@kernel
def _inside(theta, r, region_start, region_G, region_g, tol):
    d = theta.shape[0]
    for row in range(region_start[r], region_start[r + 1]):
        s = -region_g[row]
        for j in range(d):
            s += region_G[row, j] * theta[j]
        if s > tol:
            return False
    return True


@kernel
def locate_sequential(theta, region_start, region_G, region_g, tol):
    """Reference point location: the first region containing theta, or -1."""
    for r in range(region_start.shape[0] - 1):
        if _inside(theta, r, region_start, region_G, region_g, tol):
            return r
    return -1


@kernel
def evaluate_many(thetas, node_normal, node_offset, node_child, leaf_start, leaf_regions, region_start,
                  region_G, region_g, law_F, law_g, tol):
    """evaluate_law over the rows of thetas: (u0 array, region array)."""
    n = thetas.shape[0]
    u = np.empty(n)
    reg = np.empty(n, dtype=np.int64)
    for i in range(n):
        u[i], reg[i] = evaluate_law(thetas[i], node_normal, node_offset, node_child, leaf_start, leaf_regions,
                                    region_start, region_G, region_g, law_F, law_g, tol)
    return u, reg


@dataclass
class ExplicitLaw:
    """The explicit first-move law in the flat arrays of the module docstring, plus the full z law."""

    node_normal: np.ndarray
    node_offset: np.ndarray
    node_child: np.ndarray
    leaf_start: np.ndarray
    leaf_regions: np.ndarray
    region_start: np.ndarray
    region_G: np.ndarray
    region_g: np.ndarray
    law_F: np.ndarray
    law_g: np.ndarray
    z_F: np.ndarray  # (n_regions, nz, d): the whole optimiser per region
    z_g: np.ndarray  # (n_regions, nz)
    meta: dict

    @property
    def n_regions(self) -> int:
        return len(self.region_start) - 1

    @property
    def tree_depth(self) -> int:
        return tree_depth(self.node_child)

    def kernel_args(self) -> tuple:
        """Arrays in the order evaluate_law takes them after theta (tol not included)."""
        return tuple(getattr(self, k) for k in ARRAYS[:10])

    @property
    def n_theta(self) -> int:
        return self.node_normal.shape[1]

    def evaluate(self, theta, tol: float = DEFAULT_TOL):
        """(u0, region) at one theta; (nan, -1) outside the feasible set or with a non-finite entry. A theta of
        another shape or a ``tol`` that is not a finite number >= 0 is refused (LgcfError, a ValueError)."""
        theta = self._checked(np.ascontiguousarray(theta, dtype=float), 1)
        u, r = evaluate_law_arrays(theta, self.kernel_args(), kernel_number("tol", tol, 0.0))
        return float(u), int(r)

    def evaluate_many(self, thetas, tol: float = DEFAULT_TOL):
        """(u0 array, region array) over the rows of ``thetas`` (none: empty arrays), as :meth:`evaluate`."""
        thetas = self._checked(np.ascontiguousarray(thetas, dtype=float), 2)
        return evaluate_many(thetas, *self.kernel_args(), kernel_number("tol", tol, 0.0))

    def _checked(self, theta: np.ndarray, ndim: int) -> np.ndarray:
        if theta.ndim != ndim or theta.shape[-1] != self.n_theta:
            raise LgcfError(f"theta has shape {theta.shape}: the law takes {self.n_theta} entries per parameter")
        return theta

    def save(self, path) -> None:
        """npz with the arrays and ``meta`` as JSON (with the arrays' :func:`law_digest`), written atomically
        (:func:`lgcf.fileio.atomic_write`)."""
        arrays = {k: getattr(self, k) for k in ARRAYS}
        meta = np.array(json_text({"file_version": FILE_VERSION, **self.meta, "digest": law_digest(arrays)},
                                  indent=None))

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez(fh, meta=meta, **arrays)

        atomic_write(path, write)

    @classmethod
    def load(cls, path) -> ExplicitLaw:
        """The law of an npz written by :meth:`save`, checked (:func:`check_law_arrays`, then the digest); any
        other content is one LgcfError line naming the file and what is wrong."""
        try:
            with np.load(path) as data:
                meta = json.loads(str(data["meta"]))
                found = meta.get("file_version") if isinstance(meta, dict) else None
                if found != FILE_VERSION:
                    raise LgcfError(f"{path}: file_version {found}, must be {FILE_VERSION}")
                arrays = {k: np.ascontiguousarray(data[k]) for k in ARRAYS}
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile, zlib.error) as exc:
            if isinstance(exc, LgcfError):
                raise
            raise LgcfError(f"{path}: not an explicit-law file ({exc})") from None
        try:
            check_law_arrays(arrays)
        except LgcfError as exc:
            raise LgcfError(f"{path}: {exc}") from None
        if meta.get("digest") != law_digest(arrays):
            raise LgcfError(f"{path}: the arrays differ from the content digest written with them "
                            "(the file was changed after it was written)")
        return cls(**arrays, meta=meta)


def law_digest(arrays: dict) -> str:
    """SHA-256 (hex) of a law's arrays (:data:`ARRAYS`): each one's name, dtype, shape and bytes in order."""
    h = hashlib.sha256()
    for k in ARRAYS:
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k} {a.dtype.str} {a.shape}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _need(ok, name: str, what: str) -> None:
    if not ok:
        raise LgcfError(f"{name}: {what}")


def check_law_arrays(arrays: dict) -> None:
    """Refuse (one LgcfError line naming the array) law arrays that a kernel could not descend safely or
    that do not form a law: a dtype other than float64 (int64 for indices), a shape that does not fit the
    others (module docstring), an empty tree, leaf list or region list, a non-finite number, an index out of
    range, bounds that do not ascend from 0 to their array's end, a search tree that is not a tree (a node
    reached twice: a cycle or a shared subtree) or first moves that are not the optimisers' first entries."""
    for k in ARRAYS:
        want = np.int64 if k in INT_ARRAYS else np.float64
        x = arrays[k]
        _need(isinstance(x, np.ndarray) and x.dtype == want, k,
              f"dtype {getattr(x, 'dtype', type(x).__name__)}, must be {np.dtype(want)}")
        _need(x.ndim == ARRAY_NDIM.get(k, 1), k, f"has {x.ndim} dimensions, must have {ARRAY_NDIM.get(k, 1)}")
        _need(k in INT_ARRAYS or np.isfinite(x).all(), k, "holds a number that is not finite")
    a = arrays
    n_nodes, d = a["node_normal"].shape
    n_leaves, n_regions, rows = len(a["leaf_start"]) - 1, len(a["region_start"]) - 1, len(a["region_g"])
    nz = a["z_g"].shape[1]
    _need(n_nodes >= 1 and d >= 1, "node_normal", f"shape {a['node_normal'].shape}: needs a node and a parameter")
    _need(n_leaves >= 1, "leaf_start", "holds no leaf")
    _need(n_regions >= 1, "region_start", "holds no region")
    _need(nz >= 1, "z_g", "holds no optimiser entry")
    shapes = {"node_offset": (n_nodes,), "node_child": (n_nodes, 2), "region_G": (rows, d),
              "law_F": (n_regions, d), "law_g": (n_regions,), "z_F": (n_regions, nz, d), "z_g": (n_regions, nz)}
    for k, shape in shapes.items():
        _need(a[k].shape == shape, k, f"shape {a[k].shape}, must be {shape}")
    for k, end in (("leaf_start", len(a["leaf_regions"])), ("region_start", rows)):
        _need(a[k][0] == 0 and a[k][-1] == end and (np.diff(a[k]) >= 0).all(), k, f"must ascend from 0 to {end}")
    r = a["leaf_regions"]
    _need(((r >= 0) & (r < n_regions)).all(), "leaf_regions", f"an index outside 0..{n_regions - 1}")
    c = a["node_child"]
    _need(((c >= -n_leaves) & (c < n_nodes)).all(), "node_child",
          f"an entry outside -{n_leaves}..{n_nodes - 1} (nodes 0..{n_nodes - 1}, leaves -1..-{n_leaves})")
    parents = np.bincount(c[c >= 0], minlength=n_nodes)
    _need(parents[0] == 0 and (parents <= 1).all(), "node_child",
          "not a tree: a node is reached twice (a cycle or a shared subtree)")
    _need(np.array_equal(a["law_F"], a["z_F"][:, 0, :]) and np.array_equal(a["law_g"], a["z_g"][:, 0]), "law_F",
          "the first moves differ from the optimisers' first entries (z_F, z_g)")


def tree_depth(node_child: np.ndarray) -> int:
    """Number of node tests on the longest root-to-leaf path."""
    depth, stack = 0, [(0, 1)]
    while stack:
        node, level = stack.pop()
        depth = max(depth, level)
        for child in node_child[node]:
            if child >= 0:
                stack.append((int(child), level + 1))
    return depth


def _hyperplanes(partition: Partition, tol: float):
    """Distinct facet hyperplanes (h, c) of all regions, oriented so the first nonzero entry of h is > 0."""
    rows = np.concatenate([np.c_[r.G, r.g] for r in partition.regions])
    lead = np.array([row[np.flatnonzero(np.abs(row[:-1]) > 1e-12)[0]] for row in rows])
    rows = rows * np.sign(lead)[:, None]
    _, first = np.unique(np.round(rows / tol) * tol, axis=0, return_index=True)
    rows = rows[np.sort(first)]
    return rows[:, :-1], rows[:, -1]


def build_tree(partition: Partition, tol: float = 1e-9):
    """Binary search tree (Tondel et al. 2003): at each node, the hyperplane that best halves the regions.

    A region is on a side of h'theta = c if all its vertices are; regions cut by it go to both children.
    Returns (node_normal, node_offset, node_child, leaf_start, leaf_regions).
    """
    regions = partition.regions
    d = partition.problem.n_theta
    hN, hc = _hyperplanes(partition, 1e-9)
    # the solver's length scale (the parameter box's side unless the feasible set is far smaller or finer),
    # along the parameter it scaled most (a strict solve's ``parameter_scales``)
    box = float(np.max(partition.problem.theta_max - partition.problem.theta_min))
    scale = partition.stats.get("length_scale", box) * min(partition.stats.get("parameter_scales", [1.0]))
    side = np.zeros((len(hc), len(regions)), dtype=np.int8)  # -1 left, +1 right, 0 both
    for i, r in enumerate(regions):
        s = r.vertices @ hN.T - hc
        left = np.all(s <= tol * scale, axis=0)
        right = np.all(s >= -tol * scale, axis=0)
        side[:, i] = np.where(left, -1, np.where(right, 1, 0))
    normals, offsets, children, leaves = [], [], [], []

    def leaf(idx):
        leaves.append(np.asarray(idx, dtype=np.int64))
        return -len(leaves)

    def node(idx):
        if len(idx) <= 1:
            return leaf(idx)
        sub = side[:, idx]
        n_left = np.count_nonzero(sub != 1, axis=1)
        n_right = np.count_nonzero(sub != -1, axis=1)
        worst = np.maximum(n_left, n_right)
        best = int(np.argmin(worst * (len(idx) + 1) + np.minimum(n_left, n_right)))
        if worst[best] >= len(idx):
            return leaf(idx)
        k = len(normals)
        normals.append(hN[best])
        offsets.append(hc[best])
        children.append([0, 0])
        children[k][0] = node(idx[sub[best] != 1])
        children[k][1] = node(idx[sub[best] != -1])
        return k

    root = node(np.arange(len(regions)))
    if root < 0:  # a single leaf: one dummy node pointing to it from both sides
        normals, offsets, children = [np.zeros(d)], [0.0], [[root, root]]
    leaf_start = np.r_[0, np.cumsum([len(x) for x in leaves])].astype(np.int64)
    leaf_regions = np.concatenate(leaves).astype(np.int64) if leaves else np.zeros(0, dtype=np.int64)
    return (np.array(normals, dtype=float).reshape(-1, d), np.array(offsets, dtype=float),
            np.array(children, dtype=np.int64).reshape(-1, 2), leaf_start, leaf_regions)


def law_from_partition(partition: Partition, meta: dict | None = None) -> ExplicitLaw:
    """Flatten a partition into an :class:`ExplicitLaw` (tree included)."""
    regs = partition.regions
    d = partition.problem.n_theta
    if not regs:
        raise LgcfError("mpQP: the partition has no regions")
    tree = build_tree(partition)
    region_start = np.r_[0, np.cumsum([len(r.g) for r in regs])].astype(np.int64)
    region_G = np.ascontiguousarray(np.concatenate([r.G for r in regs]).reshape(-1, d))
    region_g = np.concatenate([r.g for r in regs])
    z_F = np.array([r.z_F for r in regs])
    z_g = np.array([r.z_g for r in regs])
    return ExplicitLaw(*tree, region_start, region_G, region_g, np.ascontiguousarray(z_F[:, 0, :]),
                       np.ascontiguousarray(z_g[:, 0]), z_F, z_g,
                       {"n_regions": len(regs), "solve_s": partition.solve_s, **partition.stats, **(meta or {})})
