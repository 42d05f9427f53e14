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
"""
from __future__ import annotations

import math

import numpy as np

from scene.material import HARDENING_LINEAR, HARDENING_POWER, HARDENING_VOCE

from .jit import njit, prange
from .gather import gather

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


@njit(inline="always")
def hardening_eval(code, P, row, ep):
    """Yield stress and slope d sigma_y / d ep of the hardening curve ``P[row]`` at ``ep``
    (indexed in place: a row view would cost a reference count per call)."""
    if code == HARDENING_LINEAR:
        return P[row, 0] + P[row, 1] * ep, P[row, 1]
    if code == HARDENING_POWER:
        e = max(ep, 1e-14)
        a, k, m = P[row, 0], P[row, 1], P[row, 2]
        return a + k * e ** m, k * m * e ** (m - 1.0)
    if code == HARDENING_VOCE:
        s0, sinf, beta, h = P[row, 0], P[row, 1], P[row, 2], P[row, 3]
        ex = math.exp(-beta * ep)
        return s0 + (sinf - s0) * (1.0 - ex) + h * ep, (sinf - s0) * beta * ex + h
    # HARDENING_TABLE: P[row] = [n, ep_0..ep_{n-1}, sy_0..sy_{n-1}], last slope extrapolated
    n = int(P[row, 0])
    k = 0
    while k < n - 2 and ep > P[row, 1 + k + 1]:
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
def trial_stress(i, sxx, syy, sxy, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl):
    """Return map of element i from its trial average stress (sxx, syy, sxy): M_i and dep;
    commits ep and the corrected sigma_zz.

    ``mt`` receives the return centre (plane strain: the trial mean stress), ``sint_tr`` the
    trial intensity (plane stress: the returned intensity / M, so that M sint_tr is the target
    either way)."""
    c = hcode[mat_id[i]]
    if pstress:
        Mi[i] = 1.0
        szz_pl[i] = 0.0
        pm = 0.5 * (sxx + syy)
        ah = 0.5 * (sxx - syy)
        d = math.sqrt(ah * ah + sxy * sxy)
        mt[i] = 2.0 * pm / 3.0
        sint_tr[i] = math.sqrt(pm * pm + 3.0 * d * d)
        if c >= 0 and d + abs(pm) > 0.0:
            a, b, dep, s2 = plane_stress_return(c, hpar, mat_id[i], ep[i], pm, d, G3[i] / 3.0, Ey[i])
            if b < 1.0:
                ep[i] += dep
                Mi[i] = b
                mt[i] = pm * (a - b) / (1.0 - b)
                sint_tr[i] = s2 / b
        return
    szz = s[i, 3] + nuzz[i] * ((sxx - s[i, 0]) + (syy - s[i, 1]))
    m = (sxx + syy + szz) / 3.0
    si = math.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy * sxy)
    M = 1.0
    if c >= 0 and si > 0.0:
        M, dep = return_map(c, hpar, mat_id[i], ep[i], si, G3[i])
        ep[i] += dep
    Mi[i] = M
    mt[i] = m
    sint_tr[i] = si
    szz_pl[i] = (szz - m) * M + m


@njit(parallel=True)
def trial(adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt,
          sint_tr, szz_pl):
    """The trial pass: the trial average stress of every element, gathered from the trial bond
    forces, and its return map (:func:`trial_stress`)."""
    for i in prange(Vinv.shape[0]):
        _, _, _, sxx, syy, sxy = gather(i, adj_ptr, adj_b, adj_f, bf, Vinv, False, (adj_b, Mi, mt, bf, bf))
        trial_stress(i, sxx, syy, sxy, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr,
                     szz_pl)
