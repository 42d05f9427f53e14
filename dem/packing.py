"""Packings: element centres, sizes, cell areas and bonded pairs that fill a scene geometry.

A :class:`Packing` is plain data (structure of arrays) checked in its constructor. Elements are
in Morton (Z-curve) order and bonds are sorted by (i, j) with i < j, so that the kernels stream
through memory. For every bond the cell geometry gives the contact (face) length ``S`` (per unit
thickness) and the distances ``qi``/``qj`` from each centre to the face along the centre line
(``qi + qj = r``). Regular lattices use their Voronoi cells in closed form:

* hex, spacing d: 6 neighbours, ``q = d/2``, ``S = d/sqrt(3)``, cell area ``sqrt(3)/2 d^2``;
* square, spacing d: 4 neighbours, ``q = d/2``, ``S = d``, cell area ``d^2``.

Surface elements keep their full lattice cell (the missing neighbours are the free surface).
Random packings (Voronoi tessellation of a random sequential disc packing) are built in
:mod:`dem.packing_random`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scene import SceneError


@dataclass
class Packing:
    x: np.ndarray          # (N, 2) initial centres, m
    d: np.ndarray          # (N,) element size, m
    area: np.ndarray       # (N,) cell area (per unit thickness), m^2
    bi: np.ndarray         # (B,) int32 first element of each bond (bi < bj unless periodic image)
    bj: np.ndarray         # (B,) int32 second element
    S: np.ndarray          # (B,) face length (per unit thickness), m
    qi: np.ndarray         # (B,) centre-of-i to face distance, m
    qj: np.ndarray         # (B,) centre-of-j to face distance, m
    shift: np.ndarray      # (B, 2) int periodic image of j relative to i (zeros if not periodic)
    cell: np.ndarray | None = None   # (2,) periodic cell size, or None
    kind: str = "hex"

    def __post_init__(self):
        n, b = len(self.x), len(self.bi)
        self.x = np.ascontiguousarray(self.x, dtype=np.float64)
        for name in ("d", "area"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64))
            if getattr(self, name).shape != (n,):
                raise ValueError(f"Packing.{name} must have shape ({n},)")
        for name in ("S", "qi", "qj"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64))
            if getattr(self, name).shape != (b,):
                raise ValueError(f"Packing.{name} must have shape ({b},)")
        self.bi = np.ascontiguousarray(self.bi, dtype=np.int32)
        self.bj = np.ascontiguousarray(self.bj, dtype=np.int32)
        self.shift = np.ascontiguousarray(np.reshape(self.shift, (b, 2)), dtype=np.int8)
        if self.x.shape != (n, 2):
            raise ValueError("Packing.x must have shape (N, 2)")
        if n == 0:
            raise SceneError("the packing has no elements: the spacing is too large for the geometry",
                             "dem.spacing")
        if b and (self.bi.min() < 0 or max(self.bi.max(), self.bj.max()) >= n or np.any(self.bi == self.bj)):
            raise ValueError("Packing bonds reference missing elements or self-bonds")
        if np.any(self.area <= 0) or np.any(self.d <= 0) or np.any(self.S <= 0) or \
                np.any(self.qi <= 0) or np.any(self.qj <= 0):
            raise ValueError("Packing geometry must be positive (area, d, S, qi, qj)")

    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def n_bonds(self) -> int:
        return len(self.bi)

    def bond_vectors(self) -> np.ndarray:
        """Initial centre-to-centre vectors x_j - x_i (+ periodic image), shape (B, 2)."""
        dx = self.x[self.bj] - self.x[self.bi]
        if self.cell is not None:
            dx = dx + self.shift * self.cell
        return dx

    def coordination(self) -> np.ndarray:
        return np.bincount(self.bi, minlength=self.n) + np.bincount(self.bj, minlength=self.n)

    def surface(self) -> np.ndarray:
        """Elements with fewer bonds than the lattice's full coordination (free-surface layer)."""
        full = {"hex": 6, "square": 4}.get(self.kind)
        c = self.coordination()
        if full is None:  # random: elements whose cell was clipped by the boundary
            return self._clipped if hasattr(self, "_clipped") else np.zeros(self.n, bool)
        return c < full

    def geometric_identity_error(self) -> np.ndarray:
        """Per element, || (1/A) sum_j q S n (x) n - I ||: zero for Voronoi cells of regular lattices."""
        dx = self.bond_vectors()
        r = np.linalg.norm(dx, axis=1)
        nrm = dx / r[:, None]
        t = np.zeros((self.n, 2, 2))
        for q, idx in ((self.qi, self.bi), (self.qj, self.bj)):
            w = (q * self.S)[:, None, None] * nrm[:, :, None] * nrm[:, None, :]
            np.add.at(t, idx, w)
        t /= self.area[:, None, None]
        return np.linalg.norm(t - np.eye(2), axis=(1, 2))


def morton_order(x: np.ndarray, h: float) -> np.ndarray:
    """Permutation that sorts points along a Z-order curve of cell size ``h``."""
    ij = np.floor((x - x.min(axis=0)) / h).astype(np.int64)
    key = np.zeros(len(x), dtype=np.int64)
    for bit in range(21):
        key |= ((ij[:, 0] >> bit) & 1) << (2 * bit)
        key |= ((ij[:, 1] >> bit) & 1) << (2 * bit + 1)
    return np.argsort(key, kind="stable")


def _lattice_points(kind: str, bbox, d: float):
    x0, y0, x1, y1 = bbox
    if kind == "square":
        nx, ny = int(math.floor((x1 - x0) / d + 1e-9)), int(math.floor((y1 - y0) / d + 1e-9))
        ii, jj = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="xy")
        return np.column_stack([x0 + ii.ravel() * d, y0 + jj.ravel() * d]), ii.ravel(), jj.ravel()
    hy = d * math.sqrt(3) / 2
    nx, ny = int(math.floor((x1 - x0) / d + 1e-9)), int(math.floor((y1 - y0) / hy + 1e-9))
    ii, jj = np.meshgrid(np.arange(-1, nx + 1), np.arange(ny + 1), indexing="xy")
    ii, jj = ii.ravel(), jj.ravel()
    x = x0 + (ii + 0.5 * (jj % 2)) * d
    return np.column_stack([x, y0 + jj * hy]), ii, jj


def _lattice_bonds(kind: str, pts: np.ndarray, d: float):
    """Nearest-neighbour pairs (distance d) among ``pts`` via a KD-tree."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(pts).query_pairs(d * 1.01, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int32)
    r = np.linalg.norm(pts[pairs[:, 1]] - pts[pairs[:, 0]], axis=1)
    return pairs[r > 0.99 * d]


def _finish(x, d, area, pairs, S, q, kind, cell=None, shift=None, order_h=None):
    """Morton-order elements, sort bonds, build the Packing."""
    perm = morton_order(x, order_h or float(np.min(d)))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    x, d, area = x[perm], d[perm], area[perm]
    a, b = inv[pairs[:, 0]], inv[pairs[:, 1]]
    shift = np.zeros((len(a), 2), np.int8) if shift is None else np.asarray(shift, np.int8)
    swap = a > b
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    shift = np.where(swap[:, None], -shift, shift)
    qa, qb = np.where(swap, q[1], q[0]), np.where(swap, q[0], q[1])
    o = np.lexsort((b, a))
    return Packing(x, d, area, a[o], b[o], S[o], qa[o], qb[o], shift[o], cell, kind)


def lattice_packing(shape, kind: str, d: float) -> Packing:
    """Fill ``shape`` with a hex or square lattice of spacing ``d`` (centres inside the shape)."""
    if kind not in ("hex", "square"):
        raise SceneError(f"unknown lattice {kind!r}; allowed: ['hex', 'square']", "dem.packing")
    if not d > 0:
        raise SceneError(f"spacing must be > 0, got {d!r}", "dem.spacing")
    if shape.periodic:
        return periodic_lattice(kind, shape.width, shape.height, d)
    pts, _, _ = _lattice_points(kind, shape.bbox, d)
    keep = shape.contains(pts, tol=1e-9 * d)
    pts = pts[keep]
    if len(pts) == 0:
        raise SceneError(f"spacing {d:g} m is too large: no element fits in the geometry", "dem.spacing")
    pairs = _lattice_bonds(kind, pts, d)
    nb = len(pairs)
    S = np.full(nb, d / math.sqrt(3) if kind == "hex" else d)
    A = math.sqrt(3) / 2 * d * d if kind == "hex" else d * d
    q = np.full((2, nb), d / 2)
    return _finish(pts, np.full(len(pts), d), np.full(len(pts), A), pairs, S, q, kind)


def periodic_lattice(kind: str, width: float, height: float, d: float) -> Packing:
    """A periodic hex or square lattice. The cell is adjusted to a whole number of lattice
    periods (hex: an even number of rows), keeping ``d`` exact."""
    if kind == "square":
        nx, ny = max(2, round(width / d)), max(2, round(height / d))
        hy = d
    else:
        hy = d * math.sqrt(3) / 2
        nx, ny = max(2, round(width / d)), max(2, 2 * round(height / (2 * hy)))
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    ii, jj = ii.ravel(), jj.ravel()
    off = 0.5 * (jj % 2) if kind == "hex" else 0.0 * jj
    x = np.column_stack([(ii + off + 0.25) * d, (jj + 0.5) * hy])
    cell = np.array([nx * d, ny * hy])
    idx = lambda i, j: (j % ny) * nx + (i % nx)  # noqa: E731
    if kind == "square":
        nbrs = [(1, 0, lambda j: 0), (0, 1, lambda j: 0)]
    else:  # hex neighbours to the right, upper-right and upper-left (odd rows shifted right)
        nbrs = [(1, 0, lambda j: 0), (0, 1, lambda j: (j % 2)), (-1, 1, lambda j: (j % 2))]
    pa, pb, sh = [], [], []
    for di, dj, extra in nbrs:
        ex = extra(jj)
        i2, j2 = ii + di + ex, jj + dj
        pa.append(idx(ii, jj)), pb.append(idx(i2, j2))
        sh.append(np.column_stack([np.floor_divide(i2, nx), np.floor_divide(j2, ny)]))
    pairs = np.column_stack([np.concatenate(pa), np.concatenate(pb)])
    shift = np.vstack(sh)
    nb = len(pairs)
    S = np.full(nb, d / math.sqrt(3) if kind == "hex" else d)
    A = math.sqrt(3) / 2 * d * d if kind == "hex" else d * d
    q = np.full((2, nb), d / 2)
    p = _finish(x, np.full(len(x), d), np.full(len(x), A), pairs, S, q, kind, cell=cell, shift=shift)
    r = np.linalg.norm(p.bond_vectors(), axis=1)
    if not np.allclose(r, d, rtol=1e-9):
        raise AssertionError("periodic lattice construction produced a wrong bond length")
    return p


def make_packing(scene) -> Packing:
    """The packing the scene's ``[dem]`` settings ask for."""
    s = scene.dem
    d = scene.dem_spacing
    if s.packing == "random":
        from .packing_random import random_packing

        return random_packing(scene.geometry, d, s.dispersion, s.seed)
    return lattice_packing(scene.geometry, s.packing, d)
