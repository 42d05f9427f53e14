"""Wilkins radial return written in pair forces (seed paper section 3.2, (16)-(22)).

Per step of a plastic scene, after the elastic (trial) bond update:

1. ``trial`` (per element): the trial average stress from the trial bond forces, its mean stress
   m_i, stress intensity sigma_int (von Mises), the yield radius sigma_pl = sigma_y(ep_i) of the
   element's hardening curve and the return coefficient ``M_i = min(1, sigma_pl/sigma_int)``.
   The equivalent plastic strain increment is solved consistently with the hardening curve:
   ``sigma_int - 3 G dep = sigma_y(ep + dep)``, so that ``M_i = sigma_y(ep + dep)/sigma_int``
   (a scalar Newton iteration; exact in one step for linear and piecewise-linear curves).
2. the matched correction (19)-(21), applied by the element pass as it gathers (see
   ``dem.gather.gather``): with ``k`` the end of smaller M, ``sigma' = (sigma - m_k) M_k + m_k``,
   ``tau' = tau M_k``; both ends see the same force (Newton's third law);
3. the element pass then integrates; plane strain corrects sigma_zz by (22),
   ``szz' = (szz - m_i) M_i + m_i``.

Plane stress (sigma_zz = 0 throughout): scaling the 3D deviator would create sigma_zz, so the
exact plane-stress return (Simo & Taylor) is used instead: it scales the in-plane deviator by
``beta = 1/(1 + 2 G dg)`` and the in-plane mean ``p = (sxx + syy)/2`` by
``alpha = 1/(1 + E dg / (3 (1 - nu)))``, with the multiplier ``dg`` solved (safeguarded secant)
from ``sqrt(alpha^2 p^2 + 3 beta^2 d^2) = sigma_y(ep + 2/3 dg sigma_eq')``, d the in-plane
deviator norm. In pair forces this is rule (19) with ``M = beta`` and the return centre
``m~ = p (alpha - beta)/(1 - beta)`` in place of the mean stress: for a homogeneous element the
corrected average stress is then exactly the plane-stress return. This plays the role of the
Newton-iterated coefficient of (22).

Elements of an elastic material (no yield stress) keep M = 1.

Skipping the trial where nothing can yield (stable mean-stress scheme, no periodic cell): the
change of an element's trial stress intensity over a step is bounded by the step's largest
displacement and rotation increments U = max(|du_x| + |du_y|) and Theta = max |dphi| and the
largest bond stress S = max(|sigma| + |tau|),
``d sigma_int_i <= K_i . (U, Theta, U^2, Theta U, S U)`` with per-element constants from
:func:`skip_bounds`. After a step in which no element yields, the kernel keeps the largest
ratio of K_i to the margin ``sigma_y - sigma_int`` of each element, sums the right-hand side
over the following steps and runs no trial (and no correction) while the sum cannot have used up
any element's margin. Those steps are exactly what the trial would have given (no element
yields), so results do not depend on the skipping.
"""
from __future__ import annotations

import math

import numpy as np

from scene.material import HARDENING_LINEAR, HARDENING_POWER, HARDENING_VOCE

from .gather import average_stress, gather
from .jit import njit, prange
from .model import AF_W
from .state import S_XX, S_YY, S_ZZ

ELASTIC = -1  # hardening code of a material without yield stress


def hardening_tables(materials):
    """(codes, params) arrays of the materials' hardening curves for the kernels."""
    n = len(materials)
    plist = [m.hardening.params if m.plastic else np.zeros(1) for m in materials]
    P = max(len(p) for p in plist)
    params = np.zeros((n, P))
    codes = np.full(n, ELASTIC, dtype=np.int64)
    for k, (m, p) in enumerate(zip(materials, plist)):
        params[k, :len(p)] = p
        if m.plastic:
            codes[k] = m.hardening.code
    return codes, params


def skip_bounds(model, shear_scale, safety=1.05):
    """Per-element constants ``K`` (N, 5) of the trial-intensity bound (module docstring) and
    the bond constants (max X_b, max Y_b) of the bond-stress growth ``dS <= X U + Y Theta``.

    Bond b (ends i, j, constants ``bcon[b] = [a, q_i cG_i, q_j cG_j, q_i, q_j, S_t]``): with
    |dd| <= 2U the relative displacement increment, |dm_i| <= 2U W_i (W_i the sum of |volumetric
    weights| of element i), |d sigma| + |d tau| <= X_b U + Y_b Theta with
    X_b = 2a (1 + |q_i cG_i| W_i + |q_j cG_j| W_j + |ss|), Y_b = a |ss| (q_i + q_j); the bond
    normal turns by |dn| <= 4U / r (r >= r0 / 2 assumed); the pair stress n (x) f changes by
    ``S_t ((X U + Y Theta)(1 + |dn|) + 2 S |dn|)``; the element's stress by the q/V-weighted sum of
    those and its intensity by at most sqrt(3/2 (1 + 2 nu^2)) times that (von Mises is
    sqrt(3/2) |dev|, and plane strain adds d szz = nu (d sxx + d syy), |d szz| <= sqrt(2) |nu|
    |d s|; 1.5 for nu <= 1/2, 2.1 for an auxetic nu -> -1). ``safety`` covers round-off."""
    bc = model.bcon.astype(np.float64)
    bi, bj = model.packing.bi, model.packing.bj
    n = model.Vinv.shape[0]
    W = np.zeros(n)
    np.add.at(W, np.repeat(np.arange(n), np.diff(model.adj_ptr)), np.abs(model.adj_f[:, AF_W].astype(np.float64)))
    a, c1, c2, qi, qj, St = bc.T
    ss = abs(float(shear_scale))
    X = 2.0 * a * (1.0 + np.abs(c1) * W[bi] + np.abs(c2) * W[bj] + ss)
    Y = a * ss * (qi + qj)
    rinv = 2.0 / np.linalg.norm(model.packing.bond_vectors(), axis=1)
    terms = np.column_stack([X, Y, 4.0 * X * rinv, 4.0 * Y * rinv, 8.0 * rinv]) * St[:, None]
    K = np.zeros((n, 5))
    np.add.at(K, bi, qi[:, None] * terms)
    np.add.at(K, bj, qj[:, None] * terms)
    nz = np.asarray(model.nuzz, dtype=np.float64)
    K *= (safety * np.sqrt(1.5 * (1.0 + 2.0 * nz * nz)) * model.Vinv)[:, None]
    return K, np.array([safety * X.max(initial=0.0), safety * Y.max(initial=0.0)])


@njit(inline="always")
def hardening_eval(code, P, row, ep):
    """Yield stress and slope d sigma_y / d ep of the hardening curve ``P[row]`` at ``ep``
    (indexed in place: a row view would cost a reference count per call)."""
    if code == HARDENING_LINEAR:
        return P[row, 0] + P[row, 1] * ep, P[row, 1]
    if code == HARDENING_POWER:
        # the value at ep itself (sigma_y(0) = yield stress); only the slope, infinite at 0 for
        # m < 1, is taken at max(ep, 1e-12), as scene.material.PowerHardening.slope does
        a, k, m = P[row, 0], P[row, 1], P[row, 2]
        es = max(ep, 1e-12)
        return a + k * max(ep, 0.0) ** m, k * m * es ** (m - 1.0)
    if code == HARDENING_VOCE:
        s0, sinf, beta, h = P[row, 0], P[row, 1], P[row, 2], P[row, 3]
        ex = math.exp(-beta * ep)
        return s0 + (sinf - s0) * (1.0 - ex) + h * ep, (sinf - s0) * beta * ex + h
    # HARDENING_TABLE: P[row] = [n, ep_0..ep_{n-1}, sy_0..sy_{n-1}], last slope extrapolated; at a
    # breakpoint the slope of the segment that starts there (as TableHardening.slope)
    n = int(P[row, 0])
    k = 0
    while k < n - 2 and ep >= P[row, 1 + k + 1]:
        k += 1
    e0 = P[row, 1 + k]
    e1 = P[row, 1 + k + 1]
    s0 = P[row, 1 + n + k]
    s1 = P[row, 1 + n + k + 1]
    slope = (s1 - s0) / (e1 - e0)
    return s0 + slope * (ep - e0), slope


@njit(inline="always")
def return_map(code, P, row, ep, sint, G3):
    """(M, dep) of the radial return of a trial intensity ``sint`` at plastic strain ``ep``."""
    sy, h = hardening_eval(code, P, row, ep)
    if sint <= sy:
        return 1.0, 0.0
    dep = (sint - sy) / (G3 + h)
    for _ in range(50):
        sy, h = hardening_eval(code, P, row, ep + dep)
        r = sint - G3 * dep - sy
        if abs(r) <= 1e-13 * sint:
            break
        dep += r / (G3 + h)
    return (sint - G3 * dep) / sint, dep


@njit(inline="always")
def plane_stress_return(code, P, row, ep, pm, d, G, Ey):
    """(alpha, beta, dep, sigma_eq') of the plane-stress return of in-plane mean ``pm`` and
    deviator norm ``d`` (``Ey = E / (3 (1 - nu))``). Safeguarded secant on the multiplier."""
    seq = math.sqrt(pm * pm + 3.0 * d * d)
    sy, _ = hardening_eval(code, P, row, ep)
    if seq <= sy:
        return 1.0, 1.0, 0.0, seq
    lo, hi = 0.0, 0.0
    glo = seq - sy
    # bracket: grow the upper end until the returned stress is inside the yield surface
    step = (seq - sy) / (3.0 * G * seq)
    ghi = 1.0
    for _ in range(200):
        hi = lo + step if hi == 0.0 else 2.0 * hi
        a = 1.0 / (1.0 + Ey * hi)
        b = 1.0 / (1.0 + 2.0 * G * hi)
        s2 = math.sqrt(a * a * pm * pm + 3.0 * b * b * d * d)
        ghi = s2 - hardening_eval(code, P, row, ep + 2.0 / 3.0 * hi * s2)[0]
        if ghi < 0.0:
            break
    x = hi
    for _ in range(200):
        x = hi - ghi * (hi - lo) / (ghi - glo)  # secant (regula falsi, Illinois)
        a = 1.0 / (1.0 + Ey * x)
        b = 1.0 / (1.0 + 2.0 * G * x)
        s2 = math.sqrt(a * a * pm * pm + 3.0 * b * b * d * d)
        g = s2 - hardening_eval(code, P, row, ep + 2.0 / 3.0 * x * s2)[0]
        if abs(g) <= 1e-13 * seq or hi - lo <= 1e-15 * hi:
            break
        if g > 0.0:
            lo, glo = x, g
            ghi *= 0.5
        else:
            hi, ghi = x, g
            glo *= 0.5
    a = 1.0 / (1.0 + Ey * x)
    b = 1.0 / (1.0 + 2.0 * G * x)
    s2 = math.sqrt(a * a * pm * pm + 3.0 * b * b * d * d)
    return a, b, 2.0 / 3.0 * x * s2, s2


@njit(inline="always")
def _may_yield(seq2, code, P, row, ep, i, marg):
    """Whether a squared stress intensity ``seq2`` is outside the yield surface at ``ep`` (no
    square root where not needed: most elements of most steps are inside); writes the margin
    sigma_y - sigma_int to ``marg[i]`` when ``marg`` is not empty (0 outside)."""
    sy, _ = hardening_eval(code, P, row, ep)
    out = seq2 > 0.0 and (sy <= 0.0 or seq2 > sy * sy)
    if marg.shape[0] > 0:
        marg[i] = 0.0 if out else sy - math.sqrt(seq2)
    return out


@njit(inline="always")
def _return_plane_stress(pm, d2, c, hpar, row, ep, G, Ey):
    """Plane-stress return of an element that may yield: (yields, M, m~, dep, s2)."""
    d = math.sqrt(d2)
    if d + abs(pm) > 0.0:
        a, b, dep, s2 = plane_stress_return(c, hpar, row, ep, pm, d, G, Ey)
        if b < 1.0:
            return True, b, pm * (a - b) / (1.0 - b), dep, s2
    return False, 1.0, 0.0, 0.0, 0.0


@njit(inline="always")
def _return_plane_strain(si2, c, hpar, row, ep, G3):
    """Radial return of a trial intensity sqrt(si2): (yields, M, dep, sigma_int)."""
    si = math.sqrt(si2)
    M, dep = return_map(c, hpar, row, ep, si, G3)
    return M < 1.0, M, dep, si


@njit(inline="always")
def trial_stress(i, sxx, syy, sxy, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl,
                 marg):
    """Return map of element i from its trial average stress (sxx, syy, sxy): sets M_i and
    commits dep to ep (the arrays of :class:`dem.model.Material` and :class:`dem.state.Plastic`
    one by one: inside a parallel region numba takes no bundle of arrays, see :mod:`dem.kernels`).

    Of a yielding element (M_i < 1) ``szz_pl`` receives the returned sigma_zz of (22), ``mt``
    the return centre (plane strain: the trial mean stress), ``sint_tr`` the trial intensity
    (plane stress: the returned intensity / M, so that M sint_tr is the target either way); an
    elastic element leaves all three as they were (only a yielding element's correction reads
    them). ``marg`` (when not empty) receives the margin to the yield surface (0 if it may
    yield, inf for an elastic material)."""
    c = hcode[mat_id[i]]
    row = mat_id[i]
    if c < 0 and marg.shape[0] > 0:  # (a plastic material's margin comes from _may_yield)
        marg[i] = np.inf
    if pstress:
        pm = 0.5 * (sxx + syy)
        ah = 0.5 * (sxx - syy)
        d2 = ah * ah + sxy * sxy
        if c >= 0 and _may_yield(pm * pm + 3.0 * d2, c, hpar, row, ep[i], i, marg):
            y, b, mc, dep, s2 = _return_plane_stress(pm, d2, c, hpar, row, ep[i], G3[i] / 3.0, Ey[i])
            if y:
                ep[i] += dep
                Mi[i] = b
                mt[i] = mc
                sint_tr[i] = s2 / b
                szz_pl[i] = 0.0
                return
    else:
        szz = s[i, S_ZZ] + nuzz[i] * ((sxx - s[i, S_XX]) + (syy - s[i, S_YY]))
        if c >= 0:
            si2 = 0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy * sxy
            if _may_yield(si2, c, hpar, row, ep[i], i, marg):
                y, M, dep, si = _return_plane_strain(si2, c, hpar, row, ep[i], G3[i])
                if y:
                    m = (sxx + syy + szz) / 3.0
                    ep[i] += dep
                    Mi[i] = M
                    mt[i] = m
                    sint_tr[i] = si
                    szz_pl[i] = (szz - m) * M + m
                    return
    if Mi[i] != 1.0:
        Mi[i] = 1.0


@njit(parallel=True)
def trial(topo, el, mat, pstress, s, bs, pl, marg, loads, load):
    """The trial pass: the trial average stress of every element, gathered from the trial bond
    forces ``bs.bf`` (:func:`dem.gather.average_stress`: with the applied force ``loads.fext``
    times the load factor ``load`` and the reactions on the external faces of surface elements),
    and its return map (:func:`trial_stress`; ``marg``: margins, or empty). Returns how many
    elements yield."""
    ny = 0
    Vinv = el.Vinv
    cslot = el.cslot
    tinv = el.tinv
    qn = el.qn
    fext = loads.fext
    fixmask = loads.fixmask
    nuzz = el.nuzz
    adj_ptr = topo.adj_ptr
    adj_b = topo.adj_b
    adj_f = topo.adj_f
    adj_nb = topo.adj_nb
    bcon = topo.bcon
    mat_id = mat.mat_id
    hcode = mat.hcode
    hpar = mat.hpar
    G3 = mat.G3
    Ey = mat.Ey
    bf = bs.bf
    bst = bs.bst
    ep = pl.ep
    Mi = pl.Mi
    mt = pl.mt
    sint_tr = pl.sint_tr
    szz_pl = pl.szz_pl
    for i in prange(Vinv.shape[0]):
        r = gather(i, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, False, Mi, mt, bst, bst[:0, 0])
        sxx, syy, sxy = average_stress(i, r, fext[i, 0] * load, fext[i, 1] * load, fixmask[i], Vinv, cslot, tinv, qn)
        trial_stress(i, sxx, syy, sxy, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl,
                     marg)
        if Mi[i] < 1.0:
            ny += 1
    return ny
