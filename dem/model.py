"""Per-element and per-bond constants of the many-body model, built from a scene and a packing.

Material constants enter the kernels through ``hG = 1/(2G)``, ``cG = c/(2G)`` with
``c = 1 - 2G/(3K) = 3 nu/(1 + nu)`` (K the *true* bulk modulus: the seed paper's K in (11)-(15) is
3K), the effective bulk modulus ``Keff`` that turns the in-plane volumetric strain increment into
the mean-stress increment (plane strain: K; plane stress: 2GK/(2G + lambda)) and the out-of-plane
factor ``nuzz`` of (15) (plane strain: nu; plane stress: 0).

The pair-wise baseline switches the volume term off (``cG = 0``) and uses a normal pair modulus
``E_n`` and a shear ratio ``alpha = ks/kn``. On a hexagonal lattice it gives
``lambda = E_n (1 - alpha)/4``, ``mu = E_n (1 + alpha)/4``, i.e. ``nu_2D = (1 - alpha)/(3 + alpha)``;
by default alpha and E_n are fitted to the material's in-plane constants where that is possible
(nu_2D <= 1/3).

The kernels read the model as three bundles built once here (numba-compatible named tuples of
the model's arrays): :class:`Topology` (bonds, their constants and the adjacency),
:class:`Elements` (per-element constants) and :class:`Material` (hardening and skip tables).
Columns of ``bcon`` and ``adj_f`` are addressed by the constants ``BC_*`` and ``AF_*``.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np

from scene import SceneError

from .boundary import build_boundary
from .fracture import bond_tables
from .packing import Packing
from .state import FT_COLS
from .surface import build_surface, volumetric_amplification

# bcon[b]: 1/(q_i hG_i + q_j hG_j), q_i cG_i, q_j cG_j, q_i, q_j, S_t
BC_A, BC_CI, BC_CJ, BC_QI, BC_QJ, BC_ST = 0, 1, 2, 3, 4, 5
# adj_f[k]: sign (+1: the element is the bond's i), the element's q, its volumetric weight
# Keff q S_t / (V r0), the neighbour's weight of the same bond
AF_SIGN, AF_Q, AF_W, AF_WNB = 0, 1, 2, 3

#: bonds, their constants and the element -> bond adjacency (see :class:`Model`), and the
#: fracture tables (:func:`dem.fracture.bond_tables`; empty without fracture): per bond its row of
#: ``ftab`` and its strength factor, and the rows [criterion code and parameters, mu_s, mu_k]
Topology = namedtuple("Topology", ["bi", "bj", "sh", "bcon", "adj_ptr", "adj_b", "adj_nb", "adj_f", "adj_o",
                                   "bond_ptr", "adj_mid", "adj_t", "fid", "fstr", "ftab"])
#: per-element constants, and the surface correction (:mod:`dem.surface`): per element the row of
#: its correction (-1: a closed cell), the corrected elements, their inverse [xx, yy, xy] of T and
#: the external face's lever vector q_e n_e, and 1 / K_eff of the corrected elements
Elements = namedtuple("Elements", ["Vinv", "inv_m", "inv_J", "nuzz", "cslot", "clist", "tinv", "qn", "kinv"])
#: material tables of the plasticity passes: per-element material, hardening codes and
#: parameters per material (:func:`dem.plastic.hardening_tables`), per-element 3G and
#: E / (3 (1 - nu)), and the trial-skipping constants (:func:`dem.plastic.skip_bounds`; empty
#: ``kskip``: the scene cannot skip)
Material = namedtuple("Material", ["mat_id", "hcode", "hpar", "G3", "Ey", "kskip", "kmax"])


def pairwise_constants(E2, nu2, alpha=None):
    """(E_n, alpha) of the hex pair-wise lattice closest to in-plane constants (E2, nu2)."""
    if alpha is None or alpha < 0:
        alpha = max(0.0, (1.0 - 3.0 * nu2) / (1.0 + nu2))
    E_n = E2 * (3.0 + alpha) / (2.0 * (1.0 + alpha))
    return E_n, alpha


def in_plane_constants(mat, plane):
    """In-plane (2D) Young's modulus and Poisson's ratio."""
    if plane == "stress":
        return mat.E, mat.nu
    return mat.E / (1.0 - mat.nu ** 2), mat.nu / (1.0 - mat.nu)


@dataclass
class Model:
    """Flat arrays the kernels read. Elements and bonds in the packing's (Morton) order; the
    adjacency (CSR, element -> its bonds) is stored branch-free: bond, neighbour, sign (+1 when the
    element is the bond's i), the element's q, the signed periodic image and the volumetric
    weight ``Keff q S / V``."""

    packing: Packing
    thickness: float
    plane: str
    many_body: bool
    lagged: bool
    mat_id: np.ndarray        # (N,) material index
    V: np.ndarray             # (N,) element volume (cell area x thickness), m^3
    Vinv: np.ndarray
    inv_m: np.ndarray
    inv_J: np.ndarray
    hG: np.ndarray            # (N,) 1/(2G) (pair-wise: 1/E_n), 1/Pa
    cG: np.ndarray            # (N,) c/(2G) (pair-wise: 0)
    Keff: np.ndarray          # (N,) Pa
    nuzz: np.ndarray          # (N,)
    shear_scale: float
    bcon: np.ndarray          # (B, 6) float32: 1/(q_i hG_i + q_j hG_j), q_i cG_i, q_j cG_j, q_i, q_j, S_t
                              # (constants in single precision halve the bytes the bond pass
                              # streams; state and arithmetic stay double)
    sh: np.ndarray            # (B, 2) periodic image of j (float, 0 if not periodic)
    adj_ptr: np.ndarray       # (N+1,)
    adj_b: np.ndarray         # (2B,) int32 bond
    adj_nb: np.ndarray        # (2B,) int32 neighbour
    bond_ptr: np.ndarray      # (N+1,) bonds of element e as their i: bond_ptr[e] .. bond_ptr[e+1]-1
    adj_mid: np.ndarray       # (N,) end of the element's entries as a bond's j (they come first:
                              #       their bonds, sorted by i < j, precede those it is the i of)
    adj_f: np.ndarray         # (2B, 4) float32: sign (+1: the element is the bond's i, -1: its j),
                              #         q of the element, Keff q S_t / (V r0) (volumetric weight, Pa/m^2),
                              #         the same weight of the neighbour (the bond seen from it)
    adj_o: np.ndarray         # (2B, 2) signed periodic image of the neighbour
    adj_t: np.ndarray         # (2B, 2) volumetric weights of the cells their bonds do not close
                              #       (dem.surface; zero on closed cells, whose weights are in adj_f):
                              #       dtheta gains adj_t[k] . (n . (du_nb - du), t . (du_nb - du)),
                              #       n the bond normal, t = (-ny, nx)
    surface: object           # dem.surface.Surface (the correction of cells that bonds do not close)
    vol_amp: np.ndarray       # (N,) dem.surface.volumetric_amplification (1: closed cells, "bonded")
    periodic: bool
    L0: np.ndarray            # (2, 2) periodic cell matrix (identity if not periodic)
    materials: tuple
    fid: np.ndarray = None    # (B,) int32 fracture and friction row of ``ftab`` (fracture only, else empty)
    fstr: np.ndarray = None   # (B, 3) float32 strength factor fs (Weibull scatter; 1 without), the pair's
                              # critical-damping factor 2 sqrt(k_n m* / S_t) (kg/(s m^2)) of its contact and
                              # the skip bound fs / L (dem.fracture.bound_factor; inf: never breaks)
    ftab: np.ndarray = None   # (F, 20) [criterion code (-1: never breaks), 4 kernel coefficients, mu_s, mu_k,
                              # contact damping / dt (set by the Simulation before each call), the friction
                              # law and its rate-and-state parameters: columns dem.state.FT_*]
    status0: np.ndarray = None  # (B,) int8 initial pair state (LINKED, or SEPARATED on unlinked interfaces)
    face_winv: np.ndarray = None  # (B,) 1 / the width of each bond's face (1/m; dem.contact_shape = "cells":
                                  # unlinked pairs touch over the overlap of their faces); None: "discs"
    topo: Topology = field(default=None, repr=False)     # the kernels' bundles (built in __post_init__)
    elem: Elements = field(default=None, repr=False)
    tables: Material = field(default=None, repr=False)   # (built by build_model: needs the scene)

    def __post_init__(self):
        p = self.packing
        if self.fid is None:  # (no fracture: empty tables)
            self.fid, self.fstr = np.zeros(0, np.int32), np.zeros((0, 3), np.float32)
            self.ftab, self.status0 = np.zeros((0, FT_COLS)), np.zeros(0, np.int8)
        self.topo = Topology(p.bi, p.bj, self.sh, self.bcon, self.adj_ptr, self.adj_b, self.adj_nb, self.adj_f,
                             self.adj_o, self.bond_ptr, self.adj_mid, self.adj_t, self.fid, self.fstr, self.ftab)
        sf = self.surface
        self.elem = Elements(self.Vinv, self.inv_m, self.inv_J, self.nuzz, sf.cslot, sf.clist, sf.tinv, sf.qn, sf.kinv)

    def material_tables(self, plastic: bool, skip: bool = True) -> Material:
        """The :class:`Material` bundle: hardening tables of the materials, per-element 3G and
        E / (3 (1 - nu)), and, where ``plastic`` and ``skip`` and the scheme allows it (stable
        mean-stress scheme, no periodic cell), the bound constants for skipping the trial where
        nothing can yield (:func:`dem.plastic.skip_bounds`)."""
        from .plastic import hardening_tables, skip_bounds

        hcode, hpar = hardening_tables(self.materials)
        can_skip = skip and plastic and self.many_body and not self.lagged and not self.periodic
        kskip, kmax = skip_bounds(self, self.shear_scale) if can_skip else (np.zeros((0, 5)), np.zeros(2))
        G3 = 3.0 * np.array([m.G for m in self.materials])[self.mat_id]
        Ey = np.array([m.E / (3.0 * (1.0 - m.nu)) for m in self.materials])[self.mat_id]
        return Material(self.mat_id, hcode, hpar, G3, Ey, kskip, kmax)

    @property
    def n(self):
        return self.packing.n

    def wave_speeds(self):
        """Per element (P-wave, shear-wave) speeds of its material, m/s (the pair-wise baseline
        uses its hex-lattice moduli lambda + 2 mu and mu)."""
        if self.many_body:
            cp = np.array([math.sqrt(m.p_wave_modulus(self.plane) / m.rho) for m in self.materials])
            cs = np.array([math.sqrt(m.G / m.rho) for m in self.materials])
            return cp[self.mat_id], cs[self.mat_id]
        rho = np.array([m.rho for m in self.materials])[self.mat_id]
        En = 1.0 / self.hG
        a = self.shear_scale
        return np.sqrt(En * (3 + a) / 4 / rho), np.sqrt(En * (1 + a) / 4 / rho)

    def _closed_cp(self, cp):
        """P-wave speeds with the volumetric part of the modulus scaled by sqrt(vol_amp): the
        least-squares volumetric weights of ``dem.surface = "closed"`` stiffen the cells their
        bonds do not close (measured, tests/test_dem_stability.py: hex, nu = 0.499, plane strain,
        0.673 of the step without them; random 0.914)."""
        rho = np.array([m.rho for m in self.materials])[self.mat_id]
        return np.sqrt(cp ** 2 + (np.sqrt(self.vol_amp) - 1.0) * self.Keff / rho)

    def critical_dt(self, damping_local: float = 0.0) -> float:
        """Critical time step estimate of the leapfrog integrator with element rotations
        (J = m d^2/8) and Cundall local damping ``damping_local`` (alpha in [0, 1]), for the
        many-body model with the stable mean-stress scheme:

        ``dt = min over bonds ((0.35 r/c_s)^-6 + (C_p r/c_p)^-6)^(-1/6) / sqrt(1 + alpha)``,

        r = sqrt(d_i d_j) the geometric mean of the two element sizes, c_s and c_p the larger
        speeds of the two elements, C_p = 1.5 on hex lattices and 1.25 on all other packings.
        Measured by bisection on blow-up (free 1 m squares, no loads, a seeded random velocity
        field; stable lower bounds, 1-2 % bisection width as in tests/test_dem_stability.py, 0.3 %
        where noted):

        * the top mode is rotational: 0.356 r/c_s on hex and square lattices at 8 elements
          across, 0.354-0.355 at 16 and 0.353-0.354 at 32 (0.3 %), i.e. 2/omega with
          omega^2 = 32 c_s^2/d^2 of an element turning against its neighbours; random packings
          (dispersion 0.2, seeds 0-3, 57-967 elements) 0.374-0.403 r/c_s; the periodic Voronoi
          packing of two square grids of size ratio 5 in tests/test_dem_extremes.py 0.352 r/c_s.
          The element sizes, not the bond length, set it: the same random packings measured
          0.47-0.57 of their shortest bond / c_s, too wide a spread for one constant.
        * in plane strain as nu -> 1/2 the P-wave mode takes over; at nu = 0.499: hex 1.56-1.58 r/c_p
          (8 across) and 1.61 (32, 0.3 %), square 1.43 and 1.41, random 1.42-1.45 (seeds 0-3,
          about 100 elements) and 1.30-1.50 (7 packings of 196-967 elements, 0.3 %). For
          nu = 0.46-0.49, where both modes are close, the step lies below the smaller of the two
          bounds (square, nu = 0.47, 32 across: 1.33 r/c_p against 1.48 and
          1.41), hence the 6-norm rather than the minimum.
        * local damping multiplies the restoring force of the alternating top mode by up to
          1 + alpha, so the step shrinks by 1/sqrt(1 + alpha): measured 0.767 of the undamped
          step at alpha = 0.7 on all three packings (1/sqrt(1.7) = 0.767); the estimate is
          0.91-0.98 of the measured step at alpha = 0.3 and 1.

        Over the test's 48 cases (hex, square, random; nu in {-0.99, 0, 0.3, 0.499}; plane strain
        and stress; alpha 0 and 0.7) the estimate is 0.866-0.982 of the measured stable step, in
        the larger runs 0.83-0.99. With ``dem.surface = "closed"`` and the fitted lattices as well
        (133 cases, hex-fitted added, both surface treatments) 0.757-0.991: the open cells' P-wave
        speed takes the volumetric modulus times sqrt(vol_amp) (:meth:`_closed_cp`), fitted
        lattices the P-wave constant 1.15, and a bond between two cells whose rotations are
        slaved 0.43 r/c_s (no rotational mode).

        The pair-wise baseline and the lagged (paper's) mean-stress scheme keep the former
        estimate ``min(0.35 r/c_s, 1.4 r/c_p) / (1 + alpha)`` with r the shortest of the bond
        length and both element sizes. Neither is covered by the test. The lagged scheme without
        damping measured far lower steps, below this estimate too (hex, 8 across: 0.115 r/c_s at
        nu = 0.3 in plane strain, 0.156 in plane stress, 0.046 at nu = 0.45; square 0.108 at
        nu = 0.3), but 0.356 at nu = -0.3, and with local damping 0.7 the stable scheme's 0.274
        (hex, nu = 0.3, both plane states)."""
        p = self.packing
        cp, cs = self.wave_speeds()
        if p.n_bonds == 0:  # (loose grains, dem.contacts: contacts have the bonds' stiffness, r = d)
            return float(np.min(((0.35 * p.d / cs) ** -6 + (1.25 * p.d / cp) ** -6) ** (-1.0 / 6.0))) / math.sqrt(
                1.0 + damping_local)
        cpb = np.maximum(cp[p.bi], cp[p.bj])
        csb = np.maximum(cs[p.bi], cs[p.bj])
        if self.many_body and not self.lagged:
            if np.any(self.vol_amp > 1.0):  # dem.surface = "closed": the amplified volumetric term
                cpb = np.maximum(*(self._closed_cp(cp)[idx] for idx in (p.bi, p.bj)))
            r = np.sqrt(p.d[p.bi] * p.d[p.bj])
            # the P-wave constant: hex lattices, fitted lattices (measured 1.018-1.046 of the step
            # with 1.25 at nu = 0.499, plane strain), all others
            c_p = {"hex": 1.5, "hex-fitted": 1.15, "square-fitted": 1.15}.get(p.kind, 1.25)
            # the rotational constant; a bond between two cells whose rotations dem.surface
            # slaves has no rotational mode (measured, random packings: 0.655-0.737 of the
            # step with 0.35)
            slaved = self.surface.cslot >= 0
            c_s = np.where(slaved[p.bi] & slaved[p.bj], 0.43, 0.35)
            dt = ((c_s * r / csb) ** -6 + (c_p * r / cpb) ** -6) ** (-1.0 / 6.0)
            return float(np.min(dt)) / math.sqrt(1.0 + damping_local)
        # the pair-wise baseline and the lagged scheme keep the former estimate (see above)
        r = np.linalg.norm(p.bond_vectors(), axis=1)
        r = np.minimum(r, np.minimum(p.d[p.bi], p.d[p.bj]))
        return float(np.min(np.minimum(0.35 * r / csb, 1.4 * r / cpb))) / (1.0 + damping_local)


def build_model(scene, packing: Packing, supported=None) -> Model:
    """The :class:`Model` of ``scene`` on ``packing``. ``supported`` (N,) bool: the elements with a
    prescribed component (``BoundaryData.fixmask != 0``, whose cells :data:`dem.surface.MOMENT_TO_FACE`
    leaves out; default: from :func:`dem.boundary.build_boundary`)."""
    phys, dem = scene.physics, scene.dem
    t = phys.thickness
    mats = scene.materials
    ids = scene.material_ids(packing.x)
    many_body = dem.model == "many-body"
    rho = np.array([m.rho for m in mats])[ids]
    V = packing.area * t
    mass = rho * V
    J = mass * packing.d ** 2 / 8.0
    G = np.array([m.G for m in mats])[ids]
    nu = np.array([m.nu for m in mats])[ids]
    K = np.array([m.K for m in mats])[ids]
    lam = K - 2.0 * G / 3.0
    if many_body:
        c = 3.0 * nu / (1.0 + nu)
        hG, cG = 1.0 / (2.0 * G), c / (2.0 * G)
        Keff = K if phys.plane == "strain" else 2.0 * G * K / (2.0 * G + lam)
        nuzz = nu if phys.plane == "strain" else np.zeros_like(nu)
        shear_scale = 1.0
    else:
        fits = [pairwise_constants(*in_plane_constants(m, phys.plane), dem.shear_ratio) for m in mats]
        En = np.array([f[0] for f in fits])[ids]
        shear_scale = fits[scene.domain_material][1]
        hG, cG = 1.0 / En, np.zeros_like(En)
        Keff, nuzz = np.zeros_like(En), np.zeros_like(En)
    bi, bj, qi, qj = packing.bi, packing.bj, packing.qi, packing.qj
    St = packing.S * t
    nb = packing.n_bonds
    ainv = 1.0 / (qi * hG[bi] + qj * hG[bj])
    sh = packing.shift.astype(float)
    # CSR adjacency, each element's entries sorted by bond index
    owner = np.concatenate([bi, bj])
    order = np.lexsort((np.concatenate([np.arange(nb), np.arange(nb)]), owner))
    adj_b = np.concatenate([np.arange(nb), np.arange(nb)])[order].astype(np.int32)
    adj_nb = np.concatenate([bj, bi])[order].astype(np.int32)
    adj_sg = np.concatenate([np.ones(nb), -np.ones(nb)])[order]
    adj_q = np.concatenate([qi, qj])[order]
    adj_o = np.concatenate([sh, -sh])[order]
    owner_s = owner[order]
    bvec = packing.bond_vectors()
    r0 = np.linalg.norm(bvec, axis=1)
    closed = dem.surface == "closed"
    if closed and (not many_body or dem.mean_stress == "lagged"):
        raise SceneError(f"dem.surface = 'closed' needs the many-body model with the stable mean-stress scheme, got "
                         f"model {dem.model!r}, mean_stress {dem.mean_stress!r}; use surface = 'bonded'",
                         "dem.surface")
    if closed and supported is None:
        supported = build_boundary(scene, packing).fixmask != 0
    surface, tg, own = build_surface(packing, t, V, Keff, enabled=closed, mat_id=ids, supported=supported)
    # volumetric weights: the paper's K_eff q S / (V r0) on closed cells; on the cells their bonds do
    # not close (dem.surface) none in adj_f, and in adj_t, in double precision (they can be large and
    # of both signs), the least-squares weight w = K_eff (q S / r0) T^-1 n_dir split into its part along
    # the bond normal n (from the bond's i to its j) and along t = (-ny, nx)
    open_ = surface.cslot[owner_s] >= 0
    adj_wk = np.where(open_, 0.0, Keff[owner_s] * adj_q * St[adj_b] / (V[owner_s] * r0[adj_b]))
    adj_t = np.zeros((2 * nb if closed else 0, 2))  # (read only for the corrected cells)
    if closed:
        k = np.flatnonzero(open_)
        nb_ = bvec[adj_b[k]] / r0[adj_b[k], None]
        ndir = adj_sg[k, None] * nb_
        tgo = tg[surface.cslot[owner_s[k]]]
        wv = (Keff[owner_s[k]] * adj_q[k] * St[adj_b[k]] / r0[adj_b[k]])[:, None] * np.column_stack(
            [tgo[:, 0] * ndir[:, 0] + tgo[:, 2] * ndir[:, 1], tgo[:, 2] * ndir[:, 0] + tgo[:, 1] * ndir[:, 1]])
        wv[own[surface.cslot[owner_s[k]]] & (ids[owner_s[k]] != ids[adj_nb[k]])] = 0.0
        adj_t[k, 0] = wv[:, 0] * nb_[:, 0] + wv[:, 1] * nb_[:, 1]
        adj_t[k, 1] = wv[:, 1] * nb_[:, 0] - wv[:, 0] * nb_[:, 1]
    slot = np.empty((nb, 2), dtype=np.int64)
    slot[adj_b, (adj_sg < 0).astype(np.int64)] = np.arange(2 * nb)
    rev = np.where(adj_sg > 0, slot[adj_b, 1], slot[adj_b, 0])
    adj_f = np.column_stack([adj_sg, adj_q, adj_wk, adj_wk[rev]]).astype(np.float32)
    bcon = np.column_stack([ainv, qi * cG[bi], qj * cG[bj], qi, qj, St]).astype(np.float32)
    adj_ptr = np.zeros(packing.n + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner, minlength=packing.n), out=adj_ptr[1:])
    adj_mid = adj_ptr[:-1] + np.bincount(bj, minlength=packing.n)
    bond_ptr = np.searchsorted(bi, np.arange(packing.n + 1))
    # the one-thread kernel needs bonds sorted by i with i < j (as Packing builds them): each
    # element's entries as a bond's j then come first
    first = np.arange(2 * nb) < np.repeat(adj_mid, np.diff(adj_ptr))
    if np.any(np.diff(bi) < 0) or np.any(bi >= bj) or not np.array_equal(first, adj_sg < 0):
        raise ValueError("Packing bonds must be sorted by (i, j) with i < j")
    periodic = packing.cell is not None
    L0 = np.diag(packing.cell).astype(float) if periodic else np.eye(2)
    c_ = np.ascontiguousarray
    model = Model(packing, t, phys.plane, many_body, dem.mean_stress == "lagged", ids.astype(np.int32),
                 V, 1.0 / V, 1.0 / mass, 1.0 / J, c_(hG), c_(cG), c_(Keff), c_(nuzz), float(shear_scale),
                 c_(bcon), c_(sh), adj_ptr, adj_b, adj_nb, bond_ptr, adj_mid, c_(adj_f),
                 c_(adj_o), c_(adj_t), surface, volumetric_amplification(surface, tg, V), periodic, L0, mats,
                 *(bond_tables(scene, packing, ids, mass, ainv, St) if phys.fracture else ()))
    model.tables = model.material_tables(scene.plastic)
    if phys.fracture and dem.contact_shape == "cells":
        S = packing.S.astype(float)
        model.face_winv = np.where(S > 0.0, 1.0 / np.where(S > 0.0, S, 1.0), 0.0)
    return model
