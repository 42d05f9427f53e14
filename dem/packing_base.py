"""The :class:`Packing` data structure and its assembly (Morton order, sorted bonds).

Kept apart from the builders so that :mod:`dem.packing` (lattices, :func:`~dem.packing.make_packing`)
and :mod:`dem.packing_random` both import it and neither imports the other's internals.
"""
from __future__ import annotations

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
    kind: str = "hex"                # "hex" | "square" | "random"
    # random packings only (None for lattices), see dem.packing_random:
    clipped: np.ndarray | None = None      # (N,) bool: cell clipped by the domain boundary (the surface)
    face_offset: np.ndarray | None = None  # (B, 2) face midpoint minus x[bi], m
    source_d: np.ndarray | None = None     # (N,) diameter of the RSA disc each element grew from, m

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
        for name, shape, dt in (("clipped", (n,), bool), ("face_offset", (b, 2), np.float64),
                                ("source_d", (n,), np.float64)):
            if getattr(self, name) is not None:
                setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=dt))
                if getattr(self, name).shape != shape:
                    raise ValueError(f"Packing.{name} must have shape {shape}")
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
            return self.clipped.copy() if self.clipped is not None else np.zeros(self.n, bool)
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


def assemble_packing(x, d, area, pairs, S, q, kind, cell=None, shift=None, order_h=None) -> Packing:
    """Morton-order the elements, orient every bond i < j and sort the bonds by (i, j), build the
    :class:`Packing`. ``pairs`` (B, 2), ``q`` (2, B) the centre-to-face distances of each pair."""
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


def combine(*parts) -> Packing:
    """One packing of several bodies that share no bond: ``parts`` are (packing, (dx, dy)) pairs,
    each packing moved by its offset (m). The bodies touch only through the broad phase
    (``dem.contacts = "all"``); a disc dropped on a block, a projectile and a plate. Lattice
    packings only (random packings' face data are not carried over); the first one's kind.

    >>> import numpy as np
    >>> from dem.packing import lattice_packing
    >>> from scene.geometry import Rectangle
    >>> a = lattice_packing(Rectangle(0, 0, 0.01, 0.01), "hex", 0.002)
    >>> ab = combine((a, (0.0, 0.0)), (a, (0.0, 0.02)))
    >>> (ab.n, ab.n_bonds) == (2 * a.n, 2 * a.n_bonds)
    True
    """
    xs, ds, areas, pairs, S, qa, qb = [], [], [], [], [], [], []
    n0 = 0
    for p, off in parts:
        if p.cell is not None or p.face_offset is not None:
            raise ValueError("combine takes non-periodic lattice packings")
        xs.append(p.x + np.asarray(off, float))
        ds.append(p.d)
        areas.append(p.area)
        pairs.append(np.column_stack([p.bi, p.bj]).astype(np.int64) + n0)
        S.append(p.S)
        qa.append(p.qi)
        qb.append(p.qj)
        n0 += p.n
    d = np.concatenate(ds)
    return assemble_packing(np.concatenate(xs), d, np.concatenate(areas), np.concatenate(pairs), np.concatenate(S),
                            np.array([np.concatenate(qa), np.concatenate(qb)]), parts[0][0].kind,
                            order_h=float(d.min()))
