"""Fracture and contact of bonded pairs (seed paper section 4): the per-bond tables the kernels
read, the pair stress tensor (23) in numpy, and the record of broken bonds.

Each bond carries a pair state (``dem.state``: ``LINKED``, an unlinked pair in contact that
``STICK``\\ s or ``SLIP``\\ s, ``SEPARATED``). Every step the bond pass (:func:`dem.kernels._contact`)

* evaluates the fracture criterion of each linked pair on its pair stress tensor (23): in the
  pair's frame (y' along the bond) sigma_y'y' and sigma_x'y' are the pair's own central and
  tangential stresses, sigma_x'x' and sigma_z'z' the lever rule (23b) of the two elements' average
  stresses; the pair breaks when the criterion's ratio (:mod:`scene.fracture`) reaches the bond's
  strength factor (1, or a Weibull factor); the break is recorded (time, mode, ratio, released
  elastic energy);
* lets an unlinked pair carry only the compressive part ``min(sigma, 0)`` of the pair law's
  elastic history (the history keeps integrating, so a pair that opened touches again where the
  pair law says it is back in compression; no contact ever carries tension), and a tangential
  stress capped by Coulomb friction: ``mu_s |sigma|`` to start slipping, ``mu_k |sigma|`` while it
  slips, the tangential spring of the pair law in between; apart it carries nothing.

The elements' volumetric term (stable scheme) counts linked bonds only. The mode of a break, from
the pair's sigma and tau at breaking: ``tension`` when sigma >= |tau| (sigma > 0),
``compression-shear`` when sigma < 0, ``shear`` otherwise.

Energies (J, per bond in ``State.brk``): the elastic energy a break releases,
``S (sigma^2 / k_n + tau^2 / k_t) / 2`` before minus after (k_n = 1/(a_i + a_j) the pair's
stiffness, k_t = its tangential one), and the friction dissipation of each slipping step, the
carried tangential stress (trapezoid of last step's and this step's) times the step's slip
``(|tau_trial| - mu_k |sigma|) / k_t``, so that the bonds' internal work of the stresses they
carry equals their stored tangential energy plus the dissipation. (Until 2026-12-18 it was
``S (tau_trial^2 - tau^2) / (2 k_t)``, with the bond work of the trial: consistent with each other
but larger than the work of the forces applied by ``k_t Delta_slip^2 / 2`` per step, 3.4 x the
input on a sliding block that chatters.)
"""
from __future__ import annotations

import math

import numpy as np

from .state import (
    BR_BVAL,
    BR_DAMP,
    BR_E,
    BR_EB,
    BR_FRIC,
    BR_MODE,
    BR_NB,
    BR_NX,
    BR_NY,
    BR_SLIP,
    BR_T,
    BR_TB,
    BR_VAL,
    BR_WINV,
    CA_DAMP,
    CA_FRIC,
    CA_SLIP,
    CS_CODE,
    CS_PHI,
    CS_SIG,
    CS_TAU,
    FT_A,
    FT_B,
    FT_BMIN,
    FT_BOND,
    FT_BSTART,
    FT_BTH,
    FT_COLS,
    FT_DC,
    FT_LAW,
    FT_MU0,
    FT_TH0,
    FT_V0,
    LINKED,
    SEPARATED,
)

MODES = ("tension", "shear", "compression-shear")


def bond_tables(scene, packing, mat_id, mass, k_n, St):
    """(fid, fstr, ftab, status0) for ``dem.model.Model``: each bond's row of ``ftab`` (one row
    per pair of materials that occurs); per bond its strength factor fs (Weibull scatter of the
    pair's fracture data, else 1), the factor 2 sqrt(k_n m* / S_t) of its contact's critical
    damping (``k_n`` the pair's stiffness, Pa/m, m* the reduced mass, S_t the face area) and fs / L
    (:func:`bound_factor`; inf where the pair never breaks), all float32; the
    rows [criterion code (-1: the pair never breaks), its four parameters, mu_s, mu_k, contact
    damping / dt (0 here), the friction law and its rate-and-state parameters, the bonding
    criterion, its threshold, sigma_min and start (columns ``dem.state.FT_*``; 1 / dt 0 here)]
    and the initial pair states (``SEPARATED`` across an interface that starts unlinked: such
    pairs touch when the pair law puts them in compression)."""
    mi, mj = mat_id[packing.bi], mat_id[packing.bj]
    lo, hi = np.minimum(mi, mj), np.maximum(mi, mj)
    nm = len(scene.materials)
    key = lo.astype(np.int64) * nm + hi
    pairs, fid = np.unique(key, return_inverse=True)
    ftab = np.zeros((len(pairs), FT_COLS))
    fstr = np.ones((packing.n_bonds, 3), np.float32)
    mi_, mj_ = mass[packing.bi], mass[packing.bj]
    fstr[:, 1] = 2.0 * np.sqrt(k_n * (mi_ * mj_ / (mi_ + mj_)) / St)
    status0 = np.full(packing.n_bonds, LINKED, np.int8)
    for r, kk in enumerate(pairs):
        a, b = int(kk // nm), int(kk % nm)
        fr = scene.pair_fracture(a, b)
        fc = scene.pair_friction(a, b)
        ftab[r, 0] = -1.0 if fr is None else fr.criterion.code
        if fr is not None:
            ftab[r, 1:5] = fr.criterion.coefficients
        if fc is not None:
            ftab[r, 5:7] = fc.mu_static, fc.mu_kinetic
            if fc.law == "rate-state":
                ftab[r, FT_LAW] = fc.code
                ftab[r, FT_A], ftab[r, FT_B], ftab[r, FT_DC], ftab[r, FT_V0] = fc.a, fc.b, fc.Dc, fc.V0
                ftab[r, FT_MU0], ftab[r, FT_TH0] = fc.mu0, fc.theta0
        bd = scene.pair_bonding(a, b)
        if bd is not None:
            ftab[r, FT_BOND], ftab[r, FT_BTH], ftab[r, FT_BMIN] = bd.code, bd.threshold, bd.sigma_min
            ftab[r, FT_BSTART] = 1.0 if bd.start == "stress-free" else 0.0
        sel = fid == r
        if fr is not None and fr.weibull is not None:
            fstr[sel, 0] = fr.weibull.factors(int(sel.sum()))
        if fr is not None and fr.energy is not None:   # strength from G_c at each bond's length
            E_eff = min(_plane_modulus(scene.materials[m], scene.physics.plane) for m in (a, b))
            fstr[sel, 0] *= fr.energy_factors(E_eff, np.linalg.norm(packing.bond_vectors()[sel], axis=1))
        if scene.pair_state(a, b) == "unlinked":
            status0[sel] = SEPARATED
        # the bound below which the kernels skip the pair tensor: fs / L, rounded down
        if fr is None:
            fstr[sel, 2] = np.inf
        else:
            L = bound_factor(fr.criterion.code, fr.criterion.coefficients)
            fstr[sel, 2] = _below(fstr[sel, 0].astype(np.float64) / L)
    status0[crossing(packing, scene.cracks)] = SEPARATED
    if scene.dem.contacts == "granular":  # (a packing of loose grains: no bond holds)
        status0[:] = SEPARATED
    return np.ascontiguousarray(fid, np.int32), fstr, ftab, status0


def bound_factor(code, c) -> float:
    """L with criterion value <= L max(|sxx|, |syy|, |szz|, |sxy|) for every stress (the kernels'
    form, :func:`dem.kernels._criterion`, coefficients ``c``): a bond whose pair tensor has no
    component above fs / L cannot break. With every component at most m in magnitude, s_int <=
    sqrt(7) m (the deviatoric sum is largest at a corner such as (m, m, -m): 0.5 * 8 m^2, plus
    3 m^2 of shear) and |I1| <= 3 m (HMH, Drucker-Prager); the in-plane centre is at most m and
    the radius sqrt(2) m, so |s1|, |s3| <= (1 + sqrt(2)) m (Mohr-Coulomb, its cut-off c2 s1
    too). Made 1e-6 larger against round-off."""
    c0, c1, c2 = abs(float(c[0])), abs(float(c[1])), max(float(c[2]), 0.0)
    if code < 2:
        L = c0 * math.sqrt(7.0) + 3.0 * c1
    else:
        p = 1.0 + math.sqrt(2.0)
        L = max(2.0 * p * (c0 + c1), p * c2)
    return L * (1.0 + 1e-6)


def _below(x):
    """float32 values not above float64 ``x`` (rounded toward zero)."""
    y = np.asarray(x, np.float64).astype(np.float32)
    return np.where(y.astype(np.float64) > x, np.nextafter(y, np.float32(0)), y)


def _plane_modulus(mat, plane):
    """E' of a material: E in plane stress, E / (1 - nu^2) in plane strain."""
    return mat.E if plane == "stress" else mat.E / (1.0 - mat.nu ** 2)


def crossing(packing, cracks) -> np.ndarray:
    """The bonds whose centre-to-centre segment crosses one of the segments ``cracks``
    (((x0, y0), (x1, y1)), ...; ``scene.cracks``): they start apart (``SEPARATED``), an initial crack
    whose faces touch again when pressed. A bond that only touches a crack's end point counts."""
    x = packing.x
    pi, pj = x[packing.bi], x[packing.bi] + packing.bond_vectors()
    out = np.zeros(packing.n_bonds, bool)

    def side(o, a, b):   # the sign of the cross product (a - o) x (b - o)
        return np.sign((a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1])
                       - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0]))

    for a, b in cracks:
        a, b = np.asarray(a, float), np.asarray(b, float)
        out |= (side(a, b, pi) * side(a, b, pj) <= 0) & (side(pi, pj, a) * side(pi, pj, b) <= 0)
    return out


def pair_stress(sim, bonds=None):
    """The pair stress tensor (23) of bonds (default: all) from the state, in the pair's frame:
    (B, 4) [sigma_x'x', sigma_y'y', sigma_z'z', sigma_x'y'] with y' the bond normal n (from i to j),
    x' = t = (-ny, nx): sigma_y'y' and sigma_x'y' the pair's carried central and tangential
    stresses, the others the lever rule (23b) of the element stresses. The kernels evaluate the
    criterion on the same tensor (with the element stresses of the step before)."""
    s, p = sim.state, sim.packing
    b = np.arange(p.n_bonds) if bonds is None else np.asarray(bonds)
    n = s.bf[b, 0:2]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    qi, qj = p.qi[b], p.qj[b]
    w = 1.0 / (qi + qj)

    def tt(e):
        se = s.s[e]
        return se[:, 0] * t[:, 0] ** 2 + se[:, 1] * t[:, 1] ** 2 + 2 * se[:, 2] * t[:, 0] * t[:, 1]

    i, j = p.bi[b], p.bj[b]
    sig, tau = s.bst[b, 1].copy(), s.bst[b, 2].copy()
    if sim.contacts:
        unl = s.status[b] != LINKED
        sig[unl] = np.minimum(sig[unl], 0.0)
    return np.column_stack([(tt(i) * qj + tt(j) * qi) * w, sig, (s.s[i, 3] * qj + s.s[j, 3] * qi) * w, tau])


def to_global(ps, n):
    """Pair-frame tensors ``ps`` (B, 4) of :func:`pair_stress` in the x, y frame: (B, 4)
    [sxx, syy, szz, sxy]."""
    tx, ty = -n[:, 1], n[:, 0]
    a, c, z, d = ps.T  # x'x', y'y', zz, x'y'
    sxx = a * tx * tx + c * n[:, 0] ** 2 + 2 * d * tx * n[:, 0]
    syy = a * ty * ty + c * n[:, 1] ** 2 + 2 * d * ty * n[:, 1]
    sxy = a * tx * ty + c * n[:, 0] * n[:, 1] + d * (tx * n[:, 1] + ty * n[:, 0])
    return np.column_stack([sxx, syy, z, sxy])


def cracks(sim) -> dict:
    """The broken bonds, in order of breaking: arrays ``bond``, ``time`` (s), ``x``, ``y`` (the
    contact point, m, now), ``nx``, ``ny`` (the bond normal = the crack face's normal),
    ``half_length`` (m, half the contact face), ``mode`` (index into :data:`MODES`), ``value``
    (criterion ratio at breaking), ``energy`` (J, released) and ``state`` (pair state now)."""
    s, p = sim.state, sim.packing
    if not sim.contacts:
        return {k: np.zeros(0) for k in ("bond", "time", "x", "y", "nx", "ny", "half_length", "mode", "value",
                                         "energy", "state")}
    b = np.flatnonzero(s.brk[:, BR_T] >= 0.0)
    b = b[np.argsort(s.brk[b, BR_T], kind="stable")]
    n = s.bf[b, 0:2]
    c = _contact_point(sim, b)
    return dict(bond=b, time=s.brk[b, BR_T], x=c[:, 0], y=c[:, 1], nx=n[:, 0], ny=n[:, 1],
                half_length=0.5 * p.S[b], mode=s.brk[b, BR_MODE].astype(int), value=s.brk[b, BR_VAL],
                energy=s.brk[b, BR_E], state=s.status[b].astype(int))


def _contact_point(sim, b):
    """The contact points (B, 2), m, of bonds ``b`` now: on the line of centres at q_i / (q_i + q_j)
    from i (periodic cells: j's image along the bond normal at its current length)."""
    s, p = sim.state, sim.packing
    x = s.kin[:, :2]
    i, j = p.bi[b], p.bj[b]
    dx = s.bf[b, 0:2] * s.bst[b, 0:1] if sim.model.periodic else x[j] - x[i]
    return x[i] + dx * (p.qi[b] / (p.qi[b] + p.qj[b]))[:, None]


def touching(sim) -> dict:
    """The contacts that touch now: unlinked bonds in contact (``STICK``, ``SLIP``) and the broad
    phase's contacts (``dem.contacts``), as arrays ``i``, ``j`` (elements), ``normal`` (N) and
    ``tangential`` (N) force on i along the contact normal and t = (-ny, nx) (normal < 0:
    compression), ``state`` (1 stick, 2 slip) and ``kind`` (0 a broken or unlinked bond, 1 a
    contact of the broad phase)."""
    from .contacts import CC_ST

    s, p = sim.state, sim.packing
    out = {k: np.zeros(0) for k in ("i", "j", "normal", "tangential", "state", "kind")}
    if not sim.contacts:
        return out
    b = np.flatnonzero((s.status != LINKED) & (s.status != SEPARATED))
    n, f = s.bf[b, 0:2], s.bf[b, 2:4]
    parts = [(p.bi[b], p.bj[b], np.sum(n * f, axis=1), n[:, 0] * f[:, 1] - n[:, 1] * f[:, 0], s.status[b],
              np.zeros(len(b)))]
    c = np.flatnonzero(s.cst[:, CS_CODE] > 0) if len(s.cst) else np.zeros(0, int)
    if len(c):
        St = sim.broad.bundle.con[c, CC_ST] * s.cst[c, CS_PHI]
        parts.append((s.cpair[c, 0], s.cpair[c, 1], St * s.cst[c, CS_SIG], St * s.cst[c, CS_TAU],
                      s.cst[c, CS_CODE], np.ones(len(c))))
    cols = [np.concatenate([q[k] for q in parts]) for k in range(6)]
    return dict(i=cols[0].astype(np.int64), j=cols[1].astype(np.int64), normal=cols[2].astype(float),
                tangential=cols[3].astype(float), state=cols[4].astype(float), kind=cols[5].astype(float))


def face_fraction(sim) -> np.ndarray:
    """Per bond, the fraction of its contact face that touches (``dem.contact_shape = "cells"``: an
    unlinked pair's two faces overlap over ``1 - |offset along the face| / width``, at least 0, as
    :func:`dem.kernels._pair` computes it, at the positions of the last bond pass, ``x - du``: those of
    the pairs' stresses ``bst`` and forces ``bf``); 1 for linked pairs and for faces of no finite
    extent ("discs")."""
    s, p = sim.state, sim.packing
    out = np.ones(p.n_bonds)
    if not sim.contacts or not len(s.brk):
        return out
    b = np.flatnonzero((s.status != LINKED) & (s.brk[:, BR_WINV] > 0.0))
    x = s.kin[:, :2] - s.kin[:, 2:4]
    d = x[p.bj[b]] - x[p.bi[b]]
    off = s.brk[b, BR_NX] * d[:, 1] - s.brk[b, BR_NY] * d[:, 0]
    out[b] = np.maximum(1.0 - np.abs(off) * s.brk[b, BR_WINV], 0.0)
    return out


def energies(sim) -> dict:
    """Fracture energy released, friction and contact damping dissipated so far (J), and the
    accumulated slip (m) of all unlinked pairs and of the contacts between elements never bonded
    (``dem.contacts = "all"``; ``contact_elastic``: the elastic energy those contacts store now);
    ``bonding``: the elastic energy released where pairs bonded stress-free (J, :mod:`scene.bonding`)."""
    if not sim.contacts:
        return dict(fracture=0.0, friction=0.0, contact_damping=0.0, slip=0.0, contact_elastic=0.0, bonding=0.0)
    brk, ca = sim.state.brk, sim.state.cacc
    return dict(fracture=float(brk[:, BR_E].sum()), friction=float(brk[:, BR_FRIC].sum() + ca[CA_FRIC]),
                contact_damping=float(brk[:, BR_DAMP].sum() + ca[CA_DAMP]),
                slip=float(brk[:, BR_SLIP].sum() + ca[CA_SLIP]),
                contact_elastic=sim.broad.energy() if getattr(sim, "broad", None) is not None else 0.0,
                bonding=float(brk[:, BR_EB].sum()))


def bondings(sim) -> dict:
    """The pairs that bonded again (:mod:`scene.bonding`), in order of their last bonding: arrays
    ``bond``, ``time`` (s, the last bonding), ``count`` (how many times it bonded), ``x``, ``y`` (the
    contact point now, m), ``state`` (its pair state now: 0 linked; a pair that broke again is
    unlinked), ``value`` (the criterion's value when it last bonded: the compressive stress, Pa,
    the pair strain, or the friction work, J/m^2) and ``energy`` (J, released by stress-free
    bonding)."""
    s = sim.state
    if not sim.contacts:
        return {k: np.zeros(0) for k in ("bond", "time", "count", "x", "y", "state", "value", "energy")}
    b = np.flatnonzero(s.brk[:, BR_NB] > 0.0)
    b = b[np.argsort(s.brk[b, BR_TB], kind="stable")]
    c = _contact_point(sim, b)
    return dict(bond=b, time=s.brk[b, BR_TB], count=s.brk[b, BR_NB].astype(int), x=c[:, 0], y=c[:, 1],
                state=s.status[b].astype(int), value=s.brk[b, BR_BVAL], energy=s.brk[b, BR_EB])


def damage(sim) -> np.ndarray:
    """Per element, the fraction of its bonds that are not linked (0 without fracture)."""
    p = sim.packing
    if not sim.contacts:
        return np.zeros(p.n)
    un = (sim.state.status != LINKED).astype(float)
    cnt = np.bincount(p.bi, minlength=p.n) + np.bincount(p.bj, minlength=p.n)
    dmg = np.bincount(p.bi, un, minlength=p.n) + np.bincount(p.bj, un, minlength=p.n)
    return dmg / np.maximum(cnt, 1)
