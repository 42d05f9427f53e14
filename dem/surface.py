"""Elements whose bonds do not close their cell: the surface layer (and, on random packings,
every cell: its face centroids are off the centre lines). ``dem.surface = "closed"`` turns this
on; ``"bonded"`` (the default) keeps the seed paper's formulas.

Formula (5) of the seed paper, ``V sigma = sum_j q n (x) f``, and the volumetric strain
``dtheta = (1/V) sum_j q S dr / r`` rest on the identity ``T_i = sum_j q S n (x) n = V_i I``, true
for the closed Voronoi cells of hex and square lattices. A surface element's bonds do not close
its cell: (5) then loses the traction of its open faces (a pressure, a support reaction), the
volumetric term misses their share of the strain, and its moment balance misses their moment.
On the bore of the Lame cylinder the surface elements carried sigma_rr = 0.47 of -p (layer-0
tensor error 46 %). Every element with ``|T_i / V_i - I| > CLOSED_RTOL`` gets, built once here:

* the **least-squares average stress** ``sym(T^-1 R)``, ``R = sum_j q n (x) f`` (with
  ``T = T_i``): the stress tensor that fits the tractions of its bonds in the q S-weighted
  least-squares sense; on a closed cell it is (5). Any homogeneous stress that its bonds carry
  is returned exactly, whatever the cell. The **external face**, the closure of the cell (area
  vector ``A_e = -sum_j S n``, force F_e: the applied traction or pressure force of the element
  and, on prescribed components, the support reaction), enters the fit with the lever
  ``QE_SCALE q_e`` (R gains ``q_e n_e (x) F_e``, T gains ``q_e |A_e| n_e (x) n_e``; q_e from the
  trace rule ``tr T = 2 V``). Measured, the face's exact but off-centre traction makes the fit
  worse (``QE_SCALE``), so it enters only cells whose bonds alone cannot fix the stress
  (smallest eigenvalue of ``T_i / V`` below ``SINGULAR``);
* the **least-squares volumetric strain**: the displacement gradient
  ``G = (sum_j (q S / r) du (x) n) T_i^-1`` is exact for every affine field, so
  ``dtheta = tr G = sum_j w_j . du_j`` with ``w_j = (q S / r) T_i^-1 n_j``, kept in double
  precision in the bond's frame (normal and tangential parts, ``Model.adj_t``);
* next to a **material interface** (a bond to an element of another material, ``mat_id``), the
  gradient is fitted to the bonds to its own material alone (T over those bonds, zero weight on
  the bonds across): the displacement has a kink there and a bond across spans both strains
  (inclusion at R/d = 10: first-layer error 12.4 / 11.3 % -> 4.5 / 6.6 % stiff, 6.6 / 14.1 % ->
  3.8 / 10.9 % soft, the rest at the cells where the interface meets a symmetry edge); cells with
  too few bonds to their own material (:data:`OWN_FIT_MIN`) keep all; the average stress uses
  every bond (the traction is continuous). Such cells are corrected even when their bonds close
  them (a straight interface on a fitted lattice): then a piecewise-affine field with continuous
  displacement and traction is exact (tests/test_dem_surface.py, bimaterial patch test);
* a **slaved rotation**: the element's rotation increment is the rotation of the same gradient,
  ``(G_yx - G_xy) / 2`` of the last step's increments, instead of the integral of its moment
  (whose balance misses the open faces: a surface element turned under a shear stress). A
  moment correction from the element's own stress, tried first, halved the stable time step
  (tests/test_dem_stability.py); the slaved rotation keeps it (see ``Model.critical_dt``).

So a homogeneous strain is an exact equilibrium of a finite body, surface elements included
(tests/test_dem_surface.py: every element, surface included, within 1e-6 of Hooke's law at a
strain of 3e-7 (at most 9.6e-7), hex, square and random packings, both plane states).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

#: the kernels' bundle: per element the row of its correction (-1: none), the corrected
#: elements, per corrected element the symmetric inverse [xx, yy, xy] of T (1/m^3) followed by
#: the moment-transfer matrix C [xx, yy, xy] (dimensionless, :func:`dem.gather.average_stress`) and the
#: external face's lever vector q_e n_e and 1/K_eff (the volumetric weights carry K_eff) (m)
Surface = namedtuple("Surface", ["cslot", "clist", "tinv", "qn", "kinv"])


def volumetric_amplification(surface, tg, V):
    """Per element ``V lambda_max(Tg^-1)`` (1 on closed cells; ``tg`` the inverses of the
    corrected elements, :func:`build_surface`): how much the least-squares volumetric weights
    amplify the element's response to its neighbours' motion (hex corner cells 6, edge cells 2).
    :meth:`dem.model.Model.critical_dt` uses it."""
    amp = np.ones(len(V))
    c = surface.clist
    if len(c):
        a, b, e = tg[:, 0], tg[:, 1], tg[:, 2]
        amp[c] = np.maximum(1.0, V[c] * (0.5 * (a + b) + np.sqrt(0.25 * (a - b) ** 2 + e * e)))
    return amp


#: relative size of T_i - V I above which an element is corrected: above the single-precision
#: rounding of q and S t that T is built from (measured up to 8e-9 on hex, 4.5e-8 on square
#: lattices), below every open cell (>= 0.17) and every random cell
CLOSED_RTOL = 1e-6
#: the external face's lever as a fraction of the closed-cell trace rule (see the module docstring).
#: Measured on the Lame cylinder (verify's quick scene, ``python -m benchmarks.surface_layers
#: --qe-scale Q``), layer-0 tensor error for Q = 0 / 0.5 / 1 / 2: random packing 7.6 / 10.4 / 13.6 /
#: 19.1 %, hex 22.6 / 24.3 / 26.5 / 30.1 %, but hex-fitted 1.95 / 1.40 / 1.20 / 1.12 % (whole body
#: 0.71 % at 0, 0.54 % at 1). The face's traction, known exactly but located on the boundary, pulls
#: the fit away from the centre of a clipped random cell or a staircase cell; a fitted row sits at a
#: fixed distance from its face and gains from it. 0 (the face only where the bonds alone cannot
#: fix the stress, SINGULAR) is the choice the suite's figures were measured with.
QE_SCALE = 0.0
#: move the moment that the slaved rotation leaves unbalanced onto the external face (on since
#: 2026-12-18): the average stress becomes ``T^-1 (R + n_e (x) g)`` with g the force of least norm
#: that makes it symmetric, instead of ``sym(T^-1 R)``, so ``T sigma = R + n_e (x) g`` and the rows
#: of R along the face (the lattice-row sums across the cuts that end in free open cells) are kept.
#: Measured (tests/test_surface_statics.py, clamped block, closed): interior-row identity 0.5-1.1 %
#: off -> <= 1.2e-7 (hex) and <= 5.7e-8 (square), rollers and columns unchanged (<= 6.5e-8). Only
#: free surface cells take it (see :func:`build_surface`), and the antisymmetric part is gated at
#: the round-off of the single-precision constants (:data:`dem.gather.ANTISYM_NOISE`), which keeps
#: the patch tests (tests/test_dem_surface.py) as they were (hex biaxial plane stress surface 8.1e-7;
#: 1.03e-6 ungated). The supported row's x share moves from 0.589 to 0.670 (hex) / 0.573 to 0.643
#: (square). docs/model.md has the cases' figures with it.
MOMENT_TO_FACE = True
#: smallest eigenvalue of T_i / V below which the volumetric gradient also uses the face
SINGULAR = 0.05
#: smallest eigenvalue of the closed cell's T_e / V below which the cell is degenerate (its bonds and
#: face span one direction: an element on an asperity's tip with one bond, its face opposite; seen on
#: the self-affine surfaces of benchmarks/friction_pair.py, where inverting T_e failed): SINGULAR V is
#: added to T_e on both axes, so that the cell's stress stays finite
DEGENERATE = 1e-6
#: smallest eigenvalue of T_i / V over the bonds to an element's own material for which an
#: element next to a material interface fits its gradient to those bonds alone (below it, a cell
#: with too few neighbours of its own material, all its bonds; see the module docstring)
OWN_FIT_MIN = 0.1


def _sym_inv(T):
    """Inverses [xx, yy, xy] of symmetric 2x2 matrices (k, 2, 2)."""
    det = T[:, 0, 0] * T[:, 1, 1] - T[:, 0, 1] * T[:, 1, 0]
    return np.column_stack([T[:, 1, 1] / det, T[:, 0, 0] / det, -0.5 * (T[:, 0, 1] + T[:, 1, 0]) / det])


def closure(packing, thickness, bonds=None):
    """Per element: ``T_i = sum_j q S n (x) n`` (N, 2, 2) and the area vector of the missing faces
    ``A_e = -sum_j S n`` (N, 2), thickness included; ``bonds`` (bool per bond): only those."""
    p = packing
    dx = p.bond_vectors()
    n_ = dx / np.linalg.norm(dx, axis=1)[:, None]
    # (q and S t rounded as the kernels hold them, single precision: T then matches their sums)
    St = (p.S * thickness).astype(np.float32).astype(np.float64)
    if bonds is not None:
        St = np.where(bonds, St, 0.0)
    qi = p.qi.astype(np.float32).astype(np.float64)
    qj = p.qj.astype(np.float32).astype(np.float64)
    T = np.zeros((p.n, 2, 2))
    A = np.zeros((p.n, 2))
    nn = n_[:, :, None] * n_[:, None, :]
    np.add.at(T, p.bi, (qi * St)[:, None, None] * nn)
    np.add.at(T, p.bj, (qj * St)[:, None, None] * nn)
    np.add.at(A, p.bi, -St[:, None] * n_)
    np.add.at(A, p.bj, St[:, None] * n_)
    return T, A


def build_surface(packing, thickness, V, Keff, enabled=True, mat_id=None, supported=None):
    """The :class:`Surface` bundle, the volumetric-weight matrices of the corrected elements and
    which of them fit their gradient to their own material only: ``(surface, Tg_inv, own)`` with
    ``Tg_inv`` (M, 3) [xx, yy, xy], row c the inverse the volumetric gradient of element
    ``clist[c]`` uses, and ``own`` (M,) bool: that inverse is of T over the element's bonds to
    elements of its own material (``mat_id``; see :data:`OWN_FIT_MIN`), whose weights are the only
    ones in its fit. ``enabled`` false (``dem.surface = "bonded"``, the paper's formulas): no
    element is corrected. ``supported`` (N,) bool: the elements on supported parts, whose cells keep
    ``sym(T^-1 R)`` under :data:`MOMENT_TO_FACE`."""
    n = packing.n
    if not enabled:
        z = np.zeros((0, 3))
        return (Surface(np.full(n, -1, np.int32), np.zeros(0, np.int32), z, np.zeros((0, 2)), np.zeros(0)),
                z.copy(), np.zeros(0, bool))
    T, A = closure(packing, thickness)
    Tn = T / V[:, None, None]
    dev = np.abs(Tn - np.eye(2)).max(axis=(1, 2))
    mixed = np.zeros(n, bool)
    same = np.ones(len(packing.bi), bool) if mat_id is None else mat_id[packing.bi] == mat_id[packing.bj]
    mixed[packing.bi[~same]] = mixed[packing.bj[~same]] = True
    # closed cells next to a material interface too (a straight one on a fitted lattice): their
    # own-material fit (below) is what makes a piecewise-affine field exact there
    corr = (dev > CLOSED_RTOL) | mixed
    clist = np.flatnonzero(corr).astype(np.int32)
    cslot = np.full(n, -1, np.int32)
    cslot[clist] = np.arange(len(clist), dtype=np.int32)
    Ae = A[clist]
    La = np.linalg.norm(Ae, axis=1)
    La[La <= 1e-8 * np.sqrt(V[clist] * thickness)] = 0.0  # a closed cell (periodic, random interior)
    ne = np.divide(Ae, La[:, None], out=np.zeros_like(Ae), where=La[:, None] > 0)
    Tc = T[clist]
    tr = Tc[:, 0, 0] + Tc[:, 1, 1]
    eig = np.linalg.eigvalsh(Tc / V[clist, None, None])[:, 0]
    weak = eig < SINGULAR
    # the face's lever: the trace rule, scaled by QE_SCALE except on nearly singular cells
    qe = np.divide(np.maximum(2.0 * V[clist] - tr, 0.0), La, out=np.zeros_like(La), where=La > 0)
    qe *= np.where(weak, 1.0, QE_SCALE)
    Te = Tc + (qe * La)[:, None, None] * ne[:, :, None] * ne[:, None, :]
    if len(clist):  # (a cell whose bonds and face span one direction only: an isotropic SINGULAR V added)
        deg = np.linalg.eigvalsh(Te / V[clist, None, None])[:, 0] < DEGENERATE
        Te[deg] += (SINGULAR * V[clist][deg])[:, None, None] * np.eye(2)
    tinv = _sym_inv(Te)
    # the moment the slaved rotation leaves unbalanced goes to the external face (see the module
    # docstring): C = sym(p (x) u), p = Te^-1 n_e, u = (p_y, -p_x) / |p|^2; 0 on closed cells
    pv = np.einsum("nij,nj->ni", np.linalg.inv(Te), ne) if len(clist) else np.zeros((0, 2))
    p2 = (pv ** 2).sum(axis=1)
    u = np.divide(np.column_stack([pv[:, 1], -pv[:, 0]]), p2[:, None], out=np.zeros_like(pv),
                  where=p2[:, None] > 0)
    C = np.column_stack([pv[:, 0] * u[:, 0], pv[:, 1] * u[:, 1], 0.5 * (pv[:, 0] * u[:, 1] + pv[:, 1] * u[:, 0])])
    # only a free surface cell takes the moment onto its face: an interior cell whose bonds do not
    # close (next to a fitted material interface) has no external face, and a supported cell's face
    # carries the support's reaction (moving it there too took the soft inclusion's first outer layer
    # from 4.73 % to 6.06 % off the FEM (interior cells), its surface layer from 1.85 % to 2.01 % and
    # Kirsch's from 2.86 % to 3.19 % (supported cells); measured 2026-12-18)
    C[~packing.surface()[clist]] = 0.0
    if supported is not None:
        C[supported[clist]] = 0.0
    tinv = np.column_stack([tinv, C if MOMENT_TO_FACE else np.zeros_like(C)])
    Tg = np.where(weak[:, None, None], Te, Tc)
    own = np.zeros(len(clist), bool)
    if len(clist) and not same.all():
        # elements next to a material interface: their gradient from the bonds to their own
        # material (the displacement kinks at the interface; a bond across it spans both strains)
        To = closure(packing, thickness, bonds=same)[0][clist]
        eo = np.linalg.eigvalsh(To / V[clist, None, None])[:, 0]
        own = mixed[clist] & ~weak & (eo >= OWN_FIT_MIN)
        Tg = np.where(own[:, None, None], To, Tg)
    tg = _sym_inv(Tg)
    surf = Surface(cslot, clist, np.ascontiguousarray(tinv), np.ascontiguousarray(qe[:, None] * ne),
                   np.ascontiguousarray(1.0 / Keff[clist]))
    return surf, tg, own
