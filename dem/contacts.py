"""Contacts between elements that were never bonded: a broad phase and the contacts' constants
(``dem.contacts = "all"``, fracture scenes).

Bonded pairs (linked or broken) keep their own laws in the bond pass (:mod:`dem.fracture`). Elements
that were never bonded - fragments meeting, a grain rolling onto another, a projectile reaching a
plate - touch through the contact list built here:

* **Broad phase.** A cell list (cells of the largest element size plus the skin) finds every pair
  ``i < j``, not a bond, with ``|x_j - x_i| < q_i + q_j + skin`` (``skin = dem.skin`` times the
  smallest element size). The list is rebuilt only when the largest travel of an element since the
  last build could exceed half the skin: the kernels sum each step's largest displacement increment
  (``max |dux| + |duy|``, an upper bound of every element's travel) into ``State.cacc[CA_TRAVEL]``
  and stop the call there (:data:`dem.kernels.REBUILD`); :meth:`ContactList.rebuild` then builds
  the list again and the call goes on. No pair can come into contact unseen: two elements out of
  the list were farther apart than ``q_i + q_j + skin`` and each moved less than half the skin.
* **Geometry of a new pair** (the paper defines S_ij and q_ij for bonded pairs only): the elements
  are discs of radius ``q_i = min(d_i, r_i) / 2``, r_i the distance to the element's nearest
  neighbour in the packing at rest (bonded or not) (so that no two elements overlap at the start: on hex and square
  lattices q_i = d/2, on random packings less); they touch where ``r < q_i + q_j``; the contact face
  is the hex-lattice face of the smaller disc, ``S_ij = 2 t min(q_i, q_j) / sqrt(3)`` (t the
  thickness), normal to the line of centres. The normal stress is the pair law's ``sigma = a (r - q_i - q_j)``
  (compression only) with the bond's stiffness ``a = 1 / (q_i hG_i + q_j hG_j)`` (stress per
  metre), without the volumetric term; the tangential stress is the pair law's spring
  ``shear_scale * a`` per metre of relative tangential motion (rotations included), capped by the
  friction of the two materials (``scene.pair_friction``; none given: frictionless), Coulomb or
  rate-and-state, as in :func:`dem.kernels._contact`, and the normal motion is damped where
  ``dem.contact_damping`` asks. Contact forces, their moments and their share ``q n (x) f`` of the
  average stress (5) enter the element pass.
* **Square cells** (``dem.contact_shape = "cells"``, square packings): a disc slid over a row of
  discs rises and falls by 0.134 d every d, so a flat interface of discs is rough at the packing's
  spacing and its friction is not the law's (the friction pair, ``benchmarks/friction_pair.py``:
  mu = 0.3 gave a mean of 0.21 with swings from -0.36 to 1.29). With cells the elements touch as
  their square cells of side ``2 q`` (axes x and y: the cells do not turn): the overlaps
  ``p_x = q_i + q_j - |dx|`` and ``p_y = q_i + q_j - |dy|`` must both be positive; the normal is
  the axis of the smaller one, the gap minus that overlap, and the stress acts on the part of the
  face the two cells share, ``St = t w phi`` with ``phi = min(p_other / w, 1)``, ``w = 2 min(q_i,
  q_j)``. A cell slid along a flat row then shares ``w - s`` of its face with one neighbour and
  ``s`` with the next: the normal stiffness of the row does not change as it slides. The unlinked
  pairs of the bond list get the same finite face (``State.brk[:, BR_WINV]``, :func:`dem.kernels._pair`):
  their faces overlap over ``1 - |offset along the face| / S``. The broad phase then searches
  ``CELL_REACH q`` (the cells' corners). What it leaves out, of order the overlap over the face
  width (1e-4 here): the tangential force of the shrinking overlap (the law is not exactly
  conservative), the moment of a normal force off the face's centre.
* **Broken bonds that came apart** (``SEPARATED``): at each rebuild their contact face is turned to
  the current line of centres and their normal history set to the gap along it (the bond's stiffness
  times ``r - r0``, r0 the bond's length at rest), so that a pair that was bonded and meets again
  after its elements rolled or turned touches where the two discs do, not across a face that no
  longer faces the other element (not with cells: those keep their faces).

Pairs keep their tangential state, their last stresses and their rate-and-state friction state
(``CS_THETA``, from the friction's theta0 when a pair enters the list; it is lost when the pair
leaves the list, and starts again from theta0 if it comes back) across rebuilds (matched by (i,
j)); dissipation and slip are summed over all contacts in ``State.cacc``.

Example (a column of grains collapsing under gravity: ``tests/test_contacts.py``)::

    sim = Simulation(scene)          # dem.contacts = "all", physics.fracture = true
    sim.state.status[:] = SEPARATED  # every bond broken: a granular packing
    sim.run()
"""
from __future__ import annotations

import math
import time
from collections import namedtuple

import numpy as np

from .jit import njit
from .model import BC_A
from .state import (
    BF_NX,
    BF_NY,
    BR_NX,
    BR_NY,
    BR_WINV,
    BS_SIG,
    CA_TRAVEL,
    CF_A,
    CF_B,
    CF_CELL,
    CF_COLS,
    CF_DAMP,
    CF_DC,
    CF_IDT,
    CF_LAW,
    CF_MU0,
    CF_TH0,
    CF_V0,
    CS_CODE,
    CS_COLS,
    CS_PHI,
    CS_THETA,
    CT_APART,
    SEPARATED,
)

#: the contact bundle of the kernels: pairs (C, 2) i < j, each pair's row of ``ctab``, its constants
#: ``con`` (columns ``CC_*``), its state ``cst`` (``dem.state.CS_*``), the friction rows ``ctab``
#: (``dem.state.CF_*``: mu_s, mu_k, contact damping / dt, the friction law and its rate-and-state
#: parameters), the per-element sums ``fc`` (N, 6) [fx, fy, moment,
#: q n (x) f: xx, yy, xy] the contact pass writes, the accumulators ``acc`` (``dem.state.CA_*``)
#: and ``lim``, half the skin (m). Without a broad phase: empty arrays and ``fc`` of no rows.
Contacts = namedtuple("Contacts", ["pair", "row", "con", "cst", "ctab", "fc", "acc", "lim"])
# con[c]: the pair's stiffness a (Pa/m), its touching distance q_i + q_j (m), face S t (m^2), q_i, q_j,
# the critical-damping factor 2 sqrt(a S m*) / S (kg/(s m^2)), 1 / the smaller face's width 2 min(q_i, q_j)
# (1/m; the cells' overlap, dem.contact_shape = "cells")
CC_A, CC_R0, CC_ST, CC_QI, CC_QJ, CC_DAMP, CC_WINV = range(7)
CC_COLS = 7
#: the broad phase's search radius of square cells over their half-width q (corners: sqrt 2, with a margin)
CELL_REACH = 1.5


def empty(n=0):
    """The bundle of a scene without a broad phase."""
    return Contacts(np.zeros((0, 2), np.int64), np.zeros(0, np.int32), np.zeros((0, CC_COLS)), np.zeros((0, CS_COLS)),
                    np.zeros((1, CF_COLS)), np.zeros((n, 6)), np.zeros(4), 0.0)


@njit(cache=True)
def _cell_pairs(x, rad, skin, h, nx, ny, x0, y0):
    """Pairs (i < j) with |x_j - x_i| < rad_i + rad_j + skin, from a cell list of cell size h
    (>= 2 max rad + skin) on an nx x ny grid from (x0, y0); sorted by (i, j)."""
    n = x.shape[0]
    cell = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(int((x[i, 0] - x0) / h), 0), nx - 1)
        cy = min(max(int((x[i, 1] - y0) / h), 0), ny - 1)
        cell[i] = cx * ny + cy
    order = np.argsort(cell, kind="mergesort")
    start = np.full(nx * ny + 1, -1, np.int64)
    start[nx * ny] = n
    for k in range(n - 1, -1, -1):
        start[cell[order[k]]] = k
    for c in range(nx * ny - 1, -1, -1):  # (empty cells start where the next one does)
        if start[c] < 0:
            start[c] = start[c + 1]
    cap = 8 * n + 16
    out = np.empty((cap, 2), np.int64)
    m = 0
    for i in range(n):
        cx = cell[i] // ny
        cy = cell[i] % ny
        for ax in range(max(cx - 1, 0), min(cx + 2, nx)):
            for ay in range(max(cy - 1, 0), min(cy + 2, ny)):
                c = ax * ny + ay
                for k in range(start[c], start[c + 1]):
                    j = order[k]
                    if j <= i:
                        continue
                    dx = x[j, 0] - x[i, 0]
                    dy = x[j, 1] - x[i, 1]
                    lim = rad[i] + rad[j] + skin
                    if dx * dx + dy * dy < lim * lim:
                        if m == cap:
                            bigger = np.empty((2 * cap, 2), np.int64)
                            bigger[:m] = out[:m]
                            out = bigger
                            cap *= 2
                        out[m, 0] = i
                        out[m, 1] = j
                        m += 1
    out = out[:m]
    key = out[:, 0] * n + out[:, 1]
    return out[np.argsort(key, kind="mergesort")]


def near_pairs(x, rad, skin):
    """Every pair (i < j) of discs (centres ``x``, radii ``rad``) closer than ``rad_i + rad_j +
    skin``, sorted by (i, j): a cell list of cells ``2 max rad + skin`` (enlarged where the bounding
    box would need more than 4 cells per element)."""
    x = np.ascontiguousarray(x, float)
    n = len(x)
    if n < 2:
        return np.zeros((0, 2), np.int64)
    h = 2.0 * float(rad.max()) + skin
    lo, hi = x.min(axis=0), x.max(axis=0)
    span = np.maximum(hi - lo, h)
    while (span[0] / h + 1) * (span[1] / h + 1) > 4 * n + 16:
        h *= 1.5
    nx, ny = int(span[0] // h) + 1, int(span[1] // h) + 1
    return _cell_pairs(x, np.ascontiguousarray(rad, float), float(skin), h, nx, ny, float(lo[0]), float(lo[1]))


def friction_table(scene):
    """(nm * nm, CF_COLS) rows [mu_s, mu_k, contact damping / dt (0 here), the friction law (0
    Coulomb) and its rate-and-state a, b, Dc, V0, mu0, 1 / dt (0 here), theta0] of each ordered
    pair of materials (row ``m_i * nm + m_j``; columns ``dem.state.CF_*``), from
    ``scene.pair_friction`` (none: frictionless)."""
    nm = len(scene.materials)
    tab = np.zeros((nm * nm, CF_COLS))
    for a in range(nm):
        for b in range(nm):
            fc = scene.pair_friction(min(a, b), max(a, b))
            if fc is not None:
                r = tab[a * nm + b]
                r[:2] = fc.mu_static, fc.mu_kinetic
                if fc.law == "rate-state":
                    r[CF_LAW], r[CF_A], r[CF_B], r[CF_DC], r[CF_V0] = fc.code, fc.a, fc.b, fc.Dc, fc.V0
                    r[CF_MU0], r[CF_TH0] = fc.mu0, fc.theta0
    tab[:, CF_CELL] = 1.0 if scene.dem.contact_shape == "cells" else 0.0
    return tab


class ContactList:
    """The broad phase of one simulation: builds and rebuilds the contact bundle from its state.

    ``sim``: a :class:`dem.simulation.Simulation` of a scene with ``dem.contacts = "all"``; the
    contact state lives in ``sim.state`` (``cpair``, ``cst``, ``cacc``), the constants here."""

    def __init__(self, sim):
        m, p = sim.model, sim.packing
        self.sim = sim
        self.skin = float(sim.scene.dem.skin) * float(p.d.min())
        near = p.d.astype(float).copy()  # (the distance to the nearest neighbour at rest)
        r0 = np.linalg.norm(p.bond_vectors(), axis=1)
        np.minimum.at(near, p.bi, r0)
        np.minimum.at(near, p.bj, r0)
        pairs = near_pairs(p.x, 0.5 * p.d, 0.0)  # (pairs never bonded closer than their sizes)
        if len(pairs):
            r = np.linalg.norm(p.x[pairs[:, 1]] - p.x[pairs[:, 0]], axis=1)
            np.minimum.at(near, pairs[:, 0], r)
            np.minimum.at(near, pairs[:, 1], r)
        self.rad = 0.5 * near
        self.n_mat = len(sim.scene.materials)
        self.ctab = friction_table(sim.scene)
        self.cells = sim.scene.dem.contact_shape == "cells"
        self.reach = self.rad * (CELL_REACH if self.cells else 1.0)  # (the broad phase's radii)
        self.bond_key = p.bi.astype(np.int64) * p.n + p.bj  # (sorted: bonds are sorted by (i, j))
        self.fc = np.zeros((p.n, 6))
        self.hG = m.hG
        self.mass = 1.0 / m.inv_m
        self.r0_bond = r0
        self.builds = 0         # lists built so far
        self.build_seconds = 0.0  # wall time spent building them (benchmarks/dem_speed.py --granular)
        self.bundle = None
        if len(sim.state.cpair) == 0:
            self.rebuild()
        else:  # (a restored state: its list)
            self.refresh()

    def refresh(self):
        """The bundle of the pairs in ``sim.state`` (after a build, or a checkpoint's restore): the
        pairs' constants are computed again only when the pair list is another array than last time
        (every ``advance`` calls this)."""
        s, m = self.sim.state, self.sim.model
        if self.bundle is None or self.bundle.pair is not s.cpair:
            i, j = s.cpair[:, 0], s.cpair[:, 1]
            qi, qj = self.rad[i], self.rad[j]
            w = 2.0 * np.minimum(qi, qj)  # (the smaller face's width: the square cell's side)
            St = m.thickness * w * (1.0 if self.cells else 1.0 / math.sqrt(3.0))
            a = 1.0 / (qi * self.hG[i] + qj * self.hG[j])
            ms = self.mass[i] * self.mass[j] / (self.mass[i] + self.mass[j])
            con = np.ascontiguousarray(np.column_stack([a, qi + qj, St, qi, qj, 2.0 * np.sqrt(a * St * ms) / St,
                                                        1.0 / w]))
            row = (m.mat_id[i].astype(np.int64) * self.n_mat + m.mat_id[j]).astype(np.int32)
        else:
            con, row = self.bundle.con, self.bundle.row
        self.ctab[:, CF_DAMP] = self.sim.scene.dem.contact_damping / self.sim.dt
        self.ctab[:, CF_IDT] = 1.0 / self.sim.dt
        self.bundle = Contacts(s.cpair, row, con, s.cst, self.ctab, self.fc, s.cacc, 0.5 * self.skin)
        return self.bundle

    def rebuild(self):
        """Find the pairs again (carrying over the state of those still listed), reset the broken
        bonds that came apart to the line of centres, zero the travel."""
        t0 = time.perf_counter()
        s, p = self.sim.state, self.sim.packing
        x = s.kin[:, :2]
        new = near_pairs(x, self.reach, self.skin)
        key = new[:, 0] * p.n + new[:, 1]
        if len(self.bond_key):
            k = np.minimum(np.searchsorted(self.bond_key, key), len(self.bond_key) - 1)
            new, key = new[self.bond_key[k] != key], key[self.bond_key[k] != key]
        cst = np.zeros((len(new), CS_COLS))
        cst[:, CS_CODE] = CT_APART
        mid = self.sim.model.mat_id
        cst[:, CS_THETA] = self.ctab[mid[new[:, 0]].astype(np.int64) * self.n_mat + mid[new[:, 1]], CF_TH0]
        if len(s.cpair):
            old = s.cpair[:, 0] * p.n + s.cpair[:, 1]
            k = np.minimum(np.searchsorted(old, key), len(old) - 1)
            kept = old[k] == key
            cst[kept] = s.cst[k[kept]]
        s.cpair, s.cst = np.ascontiguousarray(new), cst
        s.cacc[CA_TRAVEL] = 0.0
        self._reset_apart_bonds()
        self.builds += 1
        out = self.refresh()
        self.build_seconds += time.perf_counter() - t0
        return out

    def _reset_apart_bonds(self):
        s, m, p = self.sim.state, self.sim.model, self.sim.packing
        b = np.flatnonzero((s.status == SEPARATED) & (s.brk[:, BR_WINV] == 0.0))  # (cells keep their faces)
        if len(b) == 0:
            return
        d = s.kin[p.bj[b], :2] - s.kin[p.bi[b], :2]
        r = np.linalg.norm(d, axis=1)
        n = d / r[:, None]
        s.brk[b, BR_NX], s.brk[b, BR_NY] = n[:, 0], n[:, 1]
        s.bf[b, BF_NX], s.bf[b, BF_NY] = n[:, 0], n[:, 1]
        s.bst[b, BS_SIG] = m.bcon[b, BC_A].astype(float) * (r - self.r0_bond[b])

    def energy(self):
        """Elastic energy stored in the contacts now (J): ``S (sigma^2 / a + tau^2 / (k a)) / 2``."""
        s, b = self.sim.state, self.bundle
        if len(s.cst) == 0:
            return 0.0
        a, St = b.con[:, CC_A], b.con[:, CC_ST] * s.cst[:, CS_PHI]
        ss = self.sim.model.shear_scale
        return float(0.5 * np.sum(St * (s.cst[:, 0] ** 2 / a + s.cst[:, 1] ** 2 / (ss * a))))

