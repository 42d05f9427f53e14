"""Compiled kernels of the many-body DEM step (numba).

One step is three race-free passes over flat arrays in spatial order (``run_steps``, parallel):

1. ``volumetric`` (many-body, stable scheme only), per element: the element's in-plane volumetric
   strain increment ``dtheta_i = (1/V_i) sum_j q_ij S_ij dr_ij / r_ij`` from the current positions,
   and ``dm_i = K_eff,i dtheta_i``;
2. ``bonds``, per bond: current normal n, ``dr``, relative shear displacement (element rotations
   removed), the incremental pair law (13)-(14) and the bond force vector;
3. ``elements``, per element: gather bond forces, moments and the average stress (5), the
   out-of-plane stress (15), mean stress (6), damping, leapfrog update of translations and
   rotations, prescribed degrees of freedom and the blow-up check.

Symbols: ``hG = 1/(2G)``, ``cG = c/(2G)`` with ``c = 1 - 2G/(3K) = 3 nu/(1+nu)`` (K the true bulk
modulus), so that for a pair with ``a_i = q_i hG_i``

    d sigma_ij = (dr + q_i cG_i dm_i + q_j cG_j dm_j) / (a_i + a_j),   d tau_ij = ds / (a_i + a_j).

In the pair-wise baseline ``hG = 1/E_n``, ``cG = 0`` and the shear law is scaled by ks/kn.

Interface. Every compiled entry point takes bundles (numba-compatible named tuples of arrays,
built once; no entry point takes more than 12 arguments). The two drivers take the same eleven:

    run_steps(par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct)
    run_steps_serial(par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct)

``par`` :class:`Params` (step count, start time, step and scalar parameters), ``sw``
:class:`Switches` (what the scene computes), ``topo`` / ``el`` / ``mat``
:class:`dem.model.Topology` / :class:`~dem.model.Elements` / :class:`~dem.model.Material` (built by
the model), ``loads`` :class:`dem.boundary.Loads`, ``prog`` :class:`Programme` (the loading
programme), ``mo`` / ``bs`` / ``pl`` :class:`dem.state.Motion` / :class:`~dem.state.BondState` /
:class:`~dem.state.Plastic` (the state, updated in place). Both return (status, number of bad
elements, steps done, steps that ran the plastic trial). ``ct`` :class:`dem.contacts.Contacts`
holds the contacts between elements never bonded (a broad phase; empty arrays without one);
per-bond status goes into ``bs``. Columns are named by the
module-level constants of :mod:`dem.state` and :mod:`dem.model` (``bcon[b, BC_QI]`` is q_i).

One step skeleton (:func:`_drive`, serial code) serves both drivers; each supplies only its passes
(the literal ``serial`` argument selects them at compile time): the parallel driver calls the
parallel passes ``volumetric``, ``bonds``, :func:`dem.plastic.trial` and ``elements``, the
one-thread driver the fused bond loop (:func:`bonds_serial`) and the element pass with the
volumetric scatter (``elements`` (``serial``)), each a one-iteration parallel region.

Bundles stop at the parallel regions (numba 0.68, measured): a bundle of arrays used inside a
``prange`` body is either refused as a region argument ("scalar type ... given for non scalar
argument") or, when numba's dead-code elimination cannot trace an array back to an argument
(reached through a tuple built or unpacked next to the loop), its stores in the loop are dropped
without a word - the loop runs, the writes vanish. So every pass reads the arrays it needs out of
its bundles with one attribute access per line *before* its ``prange`` (``kin = mo.kin``) and the
per-item helpers inlined into the loops (``_vol``, ``_pair``, ``_element``, ``gather``,
``trial_stress``) take plain arrays. The kernel tests (numpy reference, one-thread against
parallel, plastic included) catch a pass whose stores vanish.

Passes are ``parallel=True`` even on one thread: numba then compiles the loop bodies as parallel
regions with non-aliasing arrays, which measured 1.3-3.6x faster than the same loops compiled
serially. Per-item helpers (``_vol``, ``_bond``, ``_element``) are inlined into the passes.
The hot loops index with unsigned integers (``np.uint64``): numba then leaves out the code that
wraps negative indices around (measured: the one-thread bond loop 25.1 -> 22.3 ns per element).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from .gather import average_stress, gather
from .jit import njit, prange
from .model import AF_SIGN, AF_W, AF_WNB, BC_A, BC_CI, BC_CJ, BC_QI, BC_QJ, BC_ST
from .plastic import trial, trial_stress
from .state import (
    BF_FX,
    BF_FY,
    BF_NX,
    BF_NY,
    BR_BVAL,
    BR_DAMP,
    BR_E,
    BR_EB,
    BR_EPS,
    BR_FRIC,
    BR_MODE,
    BR_NB,
    BR_NX,
    BR_NY,
    BR_SLIP,
    BR_T,
    BR_TB,
    BR_THETA,
    BR_VAL,
    BR_WB,
    BR_WINV,
    BS_R,
    BS_SIG,
    BS_TAU,
    CA_DAMP,
    CA_FRIC,
    CA_SLIP,
    CA_TRAVEL,
    CF_A,
    CF_B,
    CF_CELL,
    CF_DAMP,
    CF_DC,
    CF_IDT,
    CF_LAW,
    CF_MU0,
    CF_MUK,
    CF_MUS,
    CF_V0,
    CS_CODE,
    CS_PHI,
    CS_SIG,
    CS_TAU,
    CS_THETA,
    CT_APART,
    CT_SLIP,
    CT_STICK,
    FT_A,
    FT_B,
    FT_BMIN,
    FT_BOND,
    FT_BSTART,
    FT_BTH,
    FT_DAMP,
    FT_DC,
    FT_IDT,
    FT_LAW,
    FT_MU0,
    FT_V0,
    K_DTH,
    K_DUX,
    K_DUY,
    K_X,
    K_Y,
    LINKED,
    OUT_EKIN,
    OUT_RATIO,
    OUT_SXX,
    OUT_SXY,
    OUT_SYY,
    OUT_SZZ,
    OUT_T,
    OUT_WDAMP,
    OUT_WEXT,
    OUT_WORK,
    S_XX,
    S_XY,
    S_YY,
    S_ZZ,
    SEPARATED,
    SLIP,
    STICK,
    V_ROT,
    V_W,
    V_X,
    V_Y,
)

# status codes returned by run_steps (REBUILD: the broad phase's list must be built again before the
# next step, dem.contacts; the steps done are done)
OK, NONFINITE, RUNAWAY, REBUILD = 0, 1, 2, 3
CONVERGED = -1  # (internal: the unbalanced-force ratio fell below stop_ratio)

#: scalar parameters of one call: steps to do, start time, step, shear scale of the pair law,
#: local and viscous damping, runaway step, stop ratio (0: run all steps), gravity (m/s^2)
Params = namedtuple("Params", ["nsteps", "t0", "dt", "shear_scale", "damp_local", "damp_visc", "max_step",
                               "stop_ratio", "gx", "gy"])
#: what is computed: lagged / many-body mean-stress scheme, periodic cell, plasticity, plane
#: stress, energy tracking, whether ``mo.dm`` already holds the next step's volumetric term
#: (one-thread kernel), and fracture (bonds break, unlinked pairs carry no tension and slip:
#: :mod:`dem.fracture`)
Switches = namedtuple("Switches", ["lagged", "many_body", "periodic", "plastic", "pstress", "track_work",
                                   "dm_ready", "fracture"])
#: loading programme: times, load factors, macroscopic strains [exx, eyy, exy] at those times,
#: servo matrix of the stress-free components (see _step_cell) and the periodic cell at rest
Programme = namedtuple("Programme", ["t", "f", "E", "free_C", "L0"])
#: per-step values of the element pass: load factor, step, damping, runaway step, lagged scheme,
#: affine remap (periodic), corrections due (an element yields), diagnostics due, largest
#: increments due, the affine remap matrix A, gravity, fracture (unlinked pairs leave the
#: one-thread pass's volumetric scatter)
Step = namedtuple("Step", ["load", "dt", "damp_local", "damp_visc", "max_step", "lagged", "affine", "corr",
                           "diag", "incr", "A", "gx", "gy", "frac"])



@njit(inline="always")
def _rel_du(k, adj_nb, kin, uxi, uyi, adj_o, dH, periodic):
    """The neighbour of adjacency entry k (unsigned) and its displacement increment relative to
    the element's (``uxi``, ``uyi``), periodic image included: (j, ux, uy)."""
    j = np.uint64(adj_nb[k])
    ux = kin[j, K_DUX] - uxi
    uy = kin[j, K_DUY] - uyi
    if periodic:
        ux += dH[0, 0] * adj_o[k, 0] + dH[0, 1] * adj_o[k, 1]
        uy += dH[1, 0] * adj_o[k, 0] + dH[1, 1] * adj_o[k, 1]
    return j, ux, uy


@njit(inline="always")
def _vol(i, kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf, frac, status):
    """The volumetric term of element i over its bonds (with ``frac``: a pair apart is no part
    of the element's cell; a touching one is, with the same weight, along its contact normal)."""
    acc = 0.0
    i = np.uint64(i)  # (unsigned indices: no wraparound code, see _pair)
    uxi = kin[i, K_DUX]
    uyi = kin[i, K_DUY]
    for ks in range(adj_ptr[i], adj_ptr[i + np.uint64(1)]):
        k = np.uint64(ks)
        b = np.uint64(adj_b[k])
        if frac and status[b] == SEPARATED:
            continue
        _, ux, uy = _rel_du(k, adj_nb, kin, uxi, uyi, adj_o, dH, periodic)
        acc += adj_f[k, AF_W] * adj_f[k, AF_SIGN] * (bf[b, BF_NX] * ux + bf[b, BF_NY] * uy)
    return acc


@njit(inline="always")
def _vol_t(e, kin, adj_ptr, adj_nb, adj_b, adj_t, adj_o, dH, periodic, bf, frac, status):
    """Element e whose cell its bonds do not close (:mod:`dem.surface`; its weights in ``adj_f``
    are zero): (volumetric term, rotation increment) from the least-squares displacement
    gradient of the last step's increments, ``K_eff dG = sum_k du (x) w_k`` with
    ``w_k = adj_t[k, 0] n + adj_t[k, 1] t`` (du = du_nb - du_e, n the bond normal, t = (-ny, nx)):
    ``K_eff tr dG`` and ``K_eff (dG_yx - dG_xy) / 2``, and the number of pairs that entered. With
    ``frac`` a pair apart is left out (the crack's opening is no strain of the cell; the weights stay
    those of the intact cell)."""
    acc = 0.0
    rot = 0.0
    n_in = 0
    e = np.uint64(e)
    uxi = kin[e, K_DUX]
    uyi = kin[e, K_DUY]
    for ks in range(adj_ptr[e], adj_ptr[e + np.uint64(1)]):
        k = np.uint64(ks)
        b = np.uint64(adj_b[k])
        if frac and status[b] == SEPARATED:
            continue
        _, ux, uy = _rel_du(k, adj_nb, kin, uxi, uyi, adj_o, dH, periodic)
        nx = bf[b, BF_NX]
        ny = bf[b, BF_NY]
        wx = adj_t[k, 0] * nx - adj_t[k, 1] * ny
        wy = adj_t[k, 0] * ny + adj_t[k, 1] * nx
        acc += ux * wx + uy * wy
        rot += uy * wx - ux * wy
        n_in += 1
    return acc, 0.5 * rot, n_in


@njit(inline="always")
def _open_cells(clist, kinv, kin, adj_ptr, adj_nb, adj_b, adj_t, adj_o, dH, periodic, bf, dm, c, frac, status):
    """Cell c of ``clist``: adds its volumetric term to ``dm`` and slaves its rotation increment
    to its neighbourhood's (``kin[e, K_DTH]``, what the bond pass reads): a surface element's
    own moment balance misses its open faces (:mod:`dem.surface`). A cell left with fewer than two
    pairs (a loose element, or one end of a loose pair: with fracture) has no gradient to fit: no
    volumetric term, and its rotation goes on at its last rate (fitted to one pair with the intact
    cell's weights, a spinning loose pair compressed itself and blew up, the friction pair at 7
    wavelengths)."""
    e = clist[c]
    acc, rot, n_in = _vol_t(e, kin, adj_ptr, adj_nb, adj_b, adj_t, adj_o, dH, periodic, bf, frac, status)
    if n_in < 2 and frac:
        return
    dm[e] += acc
    kin[e, K_DTH] = rot * kinv[c]


@njit(parallel=True)
def volumetric(kin, topo, el, dH, periodic, bf, dm, frac, status):
    """dm_i = K_eff,i dtheta_i with dtheta_i = (1/V_i) sum_j q_ij S_ij dr_ij / r0_ij.

    ``dr_ij`` is this step's relative displacement increment projected on the bond normal of
    the last bonds pass (``bf[b, BF_NX:BF_NY + 1]``, times the entry's sign ``adj_f[k, AF_SIGN]``):
    exact to first order in the increment, no square root. ``adj_f[k, AF_W]`` holds
    K_eff,i q_ij S_ij / (V_i r0_ij), zero on the cells their bonds do not close (``el.clist``,
    :mod:`dem.surface`), whose term and slaved rotation :func:`_open_cells` computes from their
    least-squares weights; ``adj_o`` the signed periodic image of the neighbour. With ``frac``
    pairs apart do not count (``status``, :mod:`dem.fracture`)."""
    adj_ptr = topo.adj_ptr
    adj_b = topo.adj_b
    adj_nb = topo.adj_nb
    adj_f = topo.adj_f
    adj_o = topo.adj_o
    adj_t = topo.adj_t
    clist = el.clist
    kinv = el.kinv
    for i in prange(kin.shape[0]):
        dm[i] = _vol(i, kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf, frac, status)
    for c in prange(clist.shape[0]):
        _open_cells(clist, kinv, kin, adj_ptr, adj_nb, adj_b, adj_t, adj_o, dH, periodic, bf, dm, c, frac, status)


@njit(inline="always")
def _criterion(ftab, f, sxx, syy, szz, sxy):
    """The fracture criterion ratio (breaks at >= 1) of criterion row ``f`` of ``ftab`` = [code,
    c0, c1, c2, c3, ...] on the stress (tension positive; szz out of plane): codes and the
    coefficients of ``Criterion.coefficients`` (:mod:`scene.fracture`), no division and no
    trigonometry: 0 HMH and 1 Drucker-Prager (24) ``c0 s_int + c1 (sxx + syy + szz)``, 2
    Mohr-Coulomb ``c0 (s1 - s3) + c1 (s1 + s3)``, at least ``c2 s1`` where ``c2 > 0`` (tension
    cut-off)."""
    if ftab[f, 0] < 1.5:
        dxy = sxx - syy
        dyz = syy - szz
        dzx = szz - sxx
        sint = math.sqrt(0.5 * (dxy * dxy + dyz * dyz + dzx * dzx) + 3.0 * sxy * sxy)
        return ftab[f, 1] * sint + ftab[f, 2] * (sxx + syy + szz)
    c = 0.5 * (sxx + syy)
    rr = math.sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy)
    s1 = max(c + rr, szz)
    s3 = min(c - rr, szz)
    val = ftab[f, 1] * (s1 - s3) + ftab[f, 2] * (s1 + s3)
    if ftab[f, 3] > 0.0:
        val = max(val, ftab[f, 3] * s1)
    return val


@njit(inline="always")
def _rbound(s, i):
    """R_i = max(max(|sxx|, |syy|) + |sxy|, |szz|) of element i's stress: |t.s.t| <= R_i for every
    unit t (the fracture bound of :func:`_contact`)."""
    return max(max(abs(s[i, S_XX]), abs(s[i, S_YY])) + abs(s[i, S_XY]), abs(s[i, S_ZZ]))


@njit(inline="always")
def _holds(b, sig, tau, rb, i, j, fstr):
    """Linked pair b (i, j) with pair stresses ``sig``, ``tau`` is below its bound: no component of
    its pair tensor reaches ``fstr[b, 2]`` = fs / L, so it cannot break (:func:`_contact`)."""
    return max(max(abs(sig), abs(tau)), max(rb[i], rb[j])) < fstr[b, 2]


@njit(inline="always")
def _slip_dissipation(st, t_old, tc, dsl):
    """The friction dissipation (J) of a step that slips by ``dsl`` (m) while carrying ``tc``: the
    carried stress, trapezoid with last step's ``t_old``, times the slip, on face area ``st``
    (as the bond work counts it; Coulomb and rate-and-state, bonds and the broad phase)."""
    return st * 0.5 * (t_old + tc) * (dsl if tc > 0.0 else -dsl)


@njit(inline="always")
def _coulomb(t_tr, sig, mus, muk, slipping, kt, t_old, st):
    """Coulomb friction on a touching pair (normal stress ``sig`` < 0, tangential spring ``kt``,
    face area ``st``) given its trial tangential stress ``t_tr``: capped at mu_s |sig| to start
    slipping, mu_k |sig| while ``slipping``. Returns (the tangential stress carried, the slip of
    this step ``(|t_tr| - mu_k |sig|) / kt`` (0 when it sticks), its dissipation: the carried
    stress (trapezoid with last step's ``t_old``, as the work counts it) over the slip, slips?)."""
    cap = (muk if slipping else mus) * (-sig)
    if abs(t_tr) > cap:
        capk = muk * (-sig)
        tc = capk if t_tr > 0.0 else -capk
        dsl = (abs(t_tr) - capk) / kt
        return tc, dsl, _slip_dissipation(st, t_old, tc, dsl), True
    return t_tr, 0.0, 0.0, False


@njit
def _rate_state(t_tr, p, kt, dt, th, a, b, dc, v0, mu0, slip_law):
    """Rate-and-state friction on a touching pair (:class:`scene.fracture.RateStateFriction`):
    normal pressure ``p`` > 0, tangential spring ``kt`` (stress per metre), trial tangential stress
    ``t_tr`` (the pair law's, all of this step's tangential motion elastic), step ``dt``, state
    ``th`` (s) at the start of the step. Returns (the tangential stress carried, the slip of this
    step, the state at its end).

    The slip rate V solves ``|t_tr| - kt V dt = p a asinh(V / (2 V0) exp(psi / a))``, psi = mu0 +
    b ln(V0 th / Dc) (the law at the step's start state: implicit in V, so the direct effect
    never destabilises the step): Newton's method on ln V inside a bracket that halves when a
    step leaves it (both sides are monotone in V: one root); then the state is advanced exactly
    for that constant rate, aging law ``th e^-r + dt (1 - e^-r) / r``, slip law ``ln th' = ln(Dc /
    V) + ln(V th / Dc) e^-r`` (r = V dt / Dc). A separate call, not inlined: only rate-and-state
    pairs reach it (Coulomb friction is :func:`_coulomb`)."""
    T = abs(t_tr)
    if not T > 0.0:  # (no tangential load: no slip; the aging law heals with time, the slip law not)
        return 0.0, 0.0, th if slip_law else th + dt
    psi = mu0 + b * math.log(v0 * th / dc)
    q = psi / a - math.log(2.0 * v0)  # x = V exp(psi / a) / (2 V0) = exp(ln V + q)
    kdt = kt * dt
    pa = p * a
    y_hi = math.log(T / kdt)  # (there the spring alone unloads T: the residual is negative)
    y_lo = min(math.log(0.25 * T / kdt), math.log(0.25 * T / pa) - q)  # (the residual above T / 2)
    u = T / pa  # the guess: friction alone carries T
    y = (u - math.log(2.0) if u > 20.0 else math.log(math.sinh(u))) - q
    if not y_lo < y < y_hi:
        y = 0.5 * (y_lo + y_hi)
    for _ in range(100):
        z = y + q
        if z > 20.0:  # asinh(x) = ln(2x) + O(x^-2)
            fr = pa * (z + math.log(2.0))
            dfr = pa
        else:
            x = math.exp(z)
            fr = pa * math.asinh(x)
            dfr = pa * x / math.sqrt(1.0 + x * x)
        el = kdt * math.exp(y)
        h = T - el - fr
        if h > 0.0:
            y_lo = y
        else:
            y_hi = y
        dy = h / (el + dfr)
        if abs(dy) <= 1e-14 * (1.0 + abs(y)) or abs(h) <= 1e-15 * T:
            y += dy
            break
        y += dy
        if not y_lo < y < y_hi:
            y = 0.5 * (y_lo + y_hi)
    V = math.exp(y)
    dsl = V * dt
    tc = T - kt * dsl
    r = dsl / dc
    if slip_law:
        th_new = math.exp(math.log(dc) - y + (y + math.log(th / dc)) * math.exp(-r))
    elif r > 1e-9:
        th_new = th * math.exp(-r) - dt * math.expm1(-r) / r
    else:
        th_new = th * (1.0 - r) + dt * (1.0 - 0.5 * r)
    return (tc if t_tr > 0.0 else -tc), dsl, th_new


def _breaks_py(b, s, i, j, pr, tabs, tnow):
    """Whether linked pair b breaks now, on the criterion of its pair stress tensor (23) (see
    :func:`_contact`; ``pr`` = (qi, qj, ex, ey, s_new, t_new, k_n, k_t, st), ``tabs`` = (fid,
    fstr, ftab, brk)); a break is recorded in ``brk[b]`` (``BR_E``: the elastic energy the pair
    held, from which the caller subtracts what it still carries). Compiled twice: ``_breaks``, a
    call, for the bond loops (inlined there, its code, even where never run, cost the pairs far
    from their strength a third of the fracture step, measured), and ``_breaks_inline`` for
    :func:`_break_pass`, which tests pairs near their strength (as a call per pair, with its arrays
    passed, testing every pair was 5x slower, measured)."""
    qi, qj, ex, ey, s_new, t_new, k_n, k_t, st = pr
    fid, fstr, ftab, brk = tabs
    f = fid[b]
    if ftab[f, 0] < 0.0:  # (this pair never breaks)
        return False
    # the pair stress tensor (23) in the pair's frame: t.s.t and szz by the lever rule (23b)
    w = 1.0 / (qi + qj)
    exx = ex * ex
    eyy = ey * ey
    exy = ex * ey
    tti = s[i, S_XX] * eyy + s[i, S_YY] * exx - 2.0 * s[i, S_XY] * exy
    ttj = s[j, S_XX] * eyy + s[j, S_YY] * exx - 2.0 * s[j, S_XY] * exy
    stt_ = (tti * qj + ttj * qi) * w
    szz = (s[i, S_ZZ] * qj + s[j, S_ZZ] * qi) * w
    val = _criterion(ftab, f, stt_, s_new, szz, t_new)
    fs = fstr[b, 0]
    if val < fs:  # (no division on the path of the pairs that hold)
        return False
    brk[b, BR_T] = tnow
    brk[b, BR_NX] = ex  # (the contact face's normal from now on)
    brk[b, BR_NY] = ey
    brk[b, BR_VAL] = val / fs
    brk[b, BR_MODE] = 2.0 if s_new < 0.0 else (0.0 if s_new >= abs(t_new) else 1.0)
    brk[b, BR_E] = st * (s_new * s_new / k_n + t_new * t_new / k_t) * 0.5
    return True


_breaks = njit(_breaks_py)
_breaks_inline = njit(inline="always")(_breaks_py)


@njit(inline="always")
def _touch(b, stt, broke, s_new, t_new, k_n, k_t, st, status, fid, fstr, ftab, brk, dr, t_old, rinv, tnow):
    """The contact law of unlinked pair b (state ``stt``; ``broke``: it broke this step) on the
    pair law's (``s_new``, ``t_new``): returns the (sigma, tau) it carries (:func:`_contact`).
    Where the pair has a bonding criterion (``ftab[f, FT_BOND]``), :func:`_bond_test` then decides
    whether it is linked again (``rinv``: 1 / the distance of the centres, ``tnow``: the time)."""
    f = fid[b]
    dfr = 0.0
    sc = min(s_new, 0.0)
    tc = 0.0
    if sc < 0.0 and ftab[f, FT_DAMP] > 0.0 and not broke:  # contact damping of the normal motion
        sd = ftab[f, FT_DAMP] * fstr[b, 1] * dr
        sc = min(sc + sd, 0.0)
        brk[b, BR_DAMP] += st * (sc - min(s_new, 0.0)) * dr
    if sc == 0.0:
        status[b] = SEPARATED
    else:
        law = ftab[f, FT_LAW]
        if law > 0.0:  # rate-and-state friction (its state in brk, theta)
            tc, dsl, thn = _rate_state(t_new, -sc, k_t, 1.0 / ftab[f, FT_IDT], brk[b, BR_THETA], ftab[f, FT_A],
                                       ftab[f, FT_B], ftab[f, FT_DC], ftab[f, FT_V0], ftab[f, FT_MU0], law > 1.5)
            brk[b, BR_THETA] = thn
            dfr = _slip_dissipation(st, t_old, tc, dsl)
            slips = dsl > 0.0
        else:
            tc, dsl, dfr, slips = _coulomb(t_new, sc, ftab[f, 5], ftab[f, 6], stt == SLIP, k_t, t_old, st)
        if slips:
            brk[b, BR_SLIP] += dsl
            if not broke:  # (a break's step: the released energy counts it)
                brk[b, BR_FRIC] += dfr
            status[b] = SLIP
        else:
            status[b] = STICK
    if broke:  # (_breaks wrote the elastic energy before the break)
        brk[b, BR_E] = brk[b, BR_E] - st * (sc * sc / k_n + tc * tc / k_t) * 0.5
    elif ftab[f, FT_BOND] > 0.0:
        _bond_test(b, f, sc, tc, dr * rinv, dfr, (k_n, k_t, st), status, ftab, brk, tnow)
    return sc, tc


@njit
def _bond_test(b, f, sc, tc, deps, dfr, kks, status, ftab, brk, tnow):
    """The bonding criterion (:mod:`scene.bonding`) of unlinked pair b (row ``f`` of ``ftab``) after
    its contact law gave (``sc``, ``tc``) this step: updates its pair strain (``deps`` = dr / r of
    this step, summed while it touches, reset apart) and its friction work per face area (``dfr``,
    J, this step's friction dissipation, counted while it is compressed by at least
    ``ftab[f, FT_BMIN]``), and links the pair (``status[b] = LINKED``) where the criterion is met:
    compressive stress ``-sc > threshold`` (force), pair strain ``-eps > threshold`` (strain),
    work ``>= threshold`` (friction work). A bonding is recorded (time, count; the elastic energy
    ``S (sc^2 / k_n + tc^2 / k_t) / 2`` released where the new bond starts stress-free) and the
    pair's strain and work restart; the caller (:func:`_pair`) sets the new bond's stresses. A
    separate call, not inlined: only pairs with a bonding criterion reach it. ``kks`` = (k_n, k_t,
    S): the pair's stiffnesses and face area."""
    k_n, k_t, st = kks
    if not sc < 0.0:  # (apart: no bonding; the approach restarts when it touches again)
        brk[b, BR_EPS] = 0.0
        return
    brk[b, BR_EPS] += deps
    if -sc >= ftab[f, FT_BMIN]:
        brk[b, BR_WB] += dfr / st
    code = ftab[f, FT_BOND]
    th = ftab[f, FT_BTH]
    if code < 1.5:
        val = -sc
        met = val > th
    elif code < 2.5:
        val = -brk[b, BR_EPS]
        met = val > th
    else:
        val = brk[b, BR_WB]
        met = val >= th
    if not met:
        return
    status[b] = LINKED
    brk[b, BR_BVAL] = val
    brk[b, BR_TB] = tnow
    brk[b, BR_NB] += 1.0
    brk[b, BR_EPS] = 0.0
    brk[b, BR_WB] = 0.0
    if ftab[f, FT_BSTART] > 0.5:
        brk[b, BR_EB] += st * (sc * sc / k_n + tc * tc / k_t) * 0.5


@njit(inline="always")
def _contact(b, stt, sr, i, j, qi, qj, ex, ey, s_new, t_new, k_n, k_t, st, status, fid, fstr, ftab, brk, tnow, dr,
             t_old, defer, rinv):
    """Fracture and the contact law of bond b (:mod:`dem.fracture`) after its pair law gave
    (``s_new``, ``t_new``): returns the (sigma, tau) the pair carries this step.

    A linked pair breaks when its criterion on the pair stress tensor (23) reaches its strength
    (``fstr[b, 0]``, the Weibull factor; :func:`_breaks`): in the pair's frame (x' = t, y' = n) sigma_y'y' and
    sigma_x'y' are the pair's own sigma and tau, sigma_x'x' and sigma_z'z' the lever rule (23b) of
    the two elements' average stresses, rows ``i`` and ``j`` of ``s`` (``mo.s``: those of the last
    element pass). The break is recorded in ``brk[b]``. An unlinked pair (also the one that just broke)
    carries the compressive part of its elastic history only, ``min(sigma, 0)`` (``bst`` keeps
    the history: it touches again where the pair law says it is back in compression), and a
    tangential stress capped by Coulomb friction, mu_s |sigma| to start slipping, mu_k |sigma|
    while slipping; apart it carries nothing and its tangential history restarts. ``stt``: the
    pair's state (``status[b]``, read once by the caller). ``k_n``,
    ``k_t``: the pair's normal and tangential stiffness (stress per metre). A touching pair's
    normal motion (``dr`` this step) is damped viscously where the scene asks
    (``dem.contact_damping`` = zeta: the stress ``zeta/dt * fstr[b, 1] * dr``, never tension;
    from the step after its break), its dissipation recorded in ``brk``. ``t_old``: the
    tangential stress it carried last step; a slipping step dissipates ``S (t_old + tau) / 2``
    times its slip ``(|tau_trial| - mu_k |sigma|) / k_t`` (the trapezoid of the carried
    stress, as the bond work counts it).

    ``sr`` = (``s``, ``rb``): the element stresses and their bounds :func:`_rbound`.

    A linked pair first tries a bound (:func:`dem.fracture.bound_factor`): every component of its
    pair tensor is at most ``m = max(|sigma|, |tau|, R_i, R_j)`` in magnitude (``R_e``, ``rb[e]``,
    bounds t.s.t and the lever rule's szz), and the criterion is at most ``L m``; ``fstr[b, 2]`` =
    fs / L (inf where the pair never breaks). Below it the pair holds without building its tensor
    or reading the criterion's row. With ``defer`` (every loop but the one-thread plastic one)
    a linked pair above the bound is only counted: returns (sigma, tau, 1) as if it held, and
    :func:`_break_pass` tests it after the bond loop (the code of the test in the loop, even not
    taken, cost the pairs far from their strength a third of the step). Returns (sigma, tau, deferred: 0 or 1)."""
    s, rb = sr
    broke = False
    if stt == LINKED:
        if _holds(b, s_new, t_new, rb, i, j, fstr):
            return s_new, t_new, 0  # (the pair cannot reach its strength this step)
        if defer:
            return s_new, t_new, 1
        if not _breaks(b, s, i, j, (qi, qj, ex, ey, s_new, t_new, k_n, k_t, st), (fid, fstr, ftab, brk), tnow):
            return s_new, t_new, 0
        broke = True
    sc, tc = _touch(b, stt, broke, s_new, t_new, k_n, k_t, st, status, fid, fstr, ftab, brk, dr, t_old, rinv, tnow)
    return sc, tc, 0


@njit(inline="always")
def _pair(b, j, ie, kin, sh, bcon, H, dH, shear_scale, periodic, track_work, dm, bst, bf, frac, i, sr, status, fid,
          fstr, ftab, brk, tnow, defer):
    """The pair law of bond b = (i, j), given the i end ``ie`` = (x, y, dux, duy, dtheta, dm)
    read once; returns (work increment, |f|_1, normal, force on i, deferred: 1 where ``defer``
    left the pair's fracture test to :func:`_break_pass`).
    ``b`` and ``j`` are unsigned (np.uint64): numba then indexes without the code that
    wraps negative indices around (~10 % of this loop). With ``frac`` the pair may break and,
    unlinked, carries what :func:`_contact` allows (``sr``: the element stresses and their
    bounds, ``status``,
    ``fid``, ``fstr``, ``ftab``, ``brk``: :mod:`dem.fracture`; ``tnow``: the time of this step)."""
    xi, yi, uxi, uyi, ti, dmi = ie
    dx = kin[j, K_X] - xi
    dy = kin[j, K_Y] - yi
    ux = kin[j, K_DUX] - uxi
    uy = kin[j, K_DUY] - uyi
    if periodic:
        sxb = sh[b, 0]
        syb = sh[b, 1]
        dx += H[0, 0] * sxb + H[0, 1] * syb
        dy += H[1, 0] * sxb + H[1, 1] * syb
        ux += dH[0, 0] * sxb + dH[0, 1] * syb
        uy += dH[1, 0] * sxb + dH[1, 1] * syb
    r = math.sqrt(dx * dx + dy * dy)
    rinv = 1.0 / r
    ex = dx * rinv
    ey = dy * rinv
    dr = r - bst[b, BS_R]
    phi = 1.0
    stt = status[b] if frac else LINKED
    unlinked = stt != LINKED
    if frac and unlinked:
        # an unlinked pair touches across its contact face, whose normal turns with the pair's
        # mean rotation, not with the line of centres (sliding along a flat face opens no gap):
        # the normal and the gap increment from the face normal
        wv = brk[b, BR_WINV]
        if wv > 0.0:  # dem.contact_shape = "cells": the square cells do not turn (a loose element's spin
            ex = brk[b, BR_NX]  # turned the face of a pair far apart onto it, which then touched with
            ey = brk[b, BR_NY]  # the history of its gap along a turning normal), and the faces overlap
            phi = max(1.0 - abs(ex * dy - ey * dx) * wv, 0.0)  # over 1 - |offset along the face| / width
        else:
            th = 0.5 * (ti + kin[j, K_DTH])
            cx = brk[b, BR_NX] - th * brk[b, BR_NY]
            cy = brk[b, BR_NY] + th * brk[b, BR_NX]
            cn = 1.0 / math.sqrt(cx * cx + cy * cy)
            ex = cx * cn
            ey = cy * cn
            brk[b, BR_NX] = ex
            brk[b, BR_NY] = ey
        dr = ex * ux + ey * uy
    # relative shear displacement with both rotations removed
    ds = -ey * ux + ex * uy - ti * bcon[b, BC_QI] - kin[j, K_DTH] * bcon[b, BC_QJ]
    a = bcon[b, BC_A]
    s_old = bst[b, BS_SIG]
    t_old = bst[b, BS_TAU]
    s_new = s_old + a * (dr + bcon[b, BC_CI] * dmi + bcon[b, BC_CJ] * dm[j])
    t_new = t_old + shear_scale * a * ds
    bst[b, BS_R] = r
    bst[b, BS_SIG] = s_new
    if not frac:
        bst[b, BS_TAU] = t_new
    st = bcon[b, BC_ST] * phi
    work = 0.0
    nd = 0
    if frac:
        # the work of what the pair carried over the step (an unlinked pair: its compressive part
        # and the tangential stress it carries, capped; the slip's share is brk's friction
        # dissipation, a break's the released energy); the elastic history s_new stays in bst
        if track_work:
            if unlinked:  # (its tangential part below, from the stress it carries)
                work = st * 0.5 * (min(s_old, 0.0) + min(s_new, 0.0)) * dr
            else:
                work = st * (0.5 * (s_old + s_new) * dr + 0.5 * (t_old + t_new) * ds)
        s_in = s_new if phi > 0.0 else 0.0  # (faces that no longer overlap: apart, the history kept in bst)
        s_new, t_new, nd = _contact(b, stt, sr, i, j, bcon[b, BC_QI], bcon[b, BC_QJ], ex, ey, s_in, t_new, a,
                                    shear_scale * a, st, status, fid, fstr, ftab, brk, tnow, dr, t_old, defer, rinv)
        bst[b, BS_TAU] = t_new
        if unlinked:
            if track_work:
                work += st * 0.5 * (t_old + t_new) * ds
            if status[b] == LINKED:  # (bonded this step, scene.bonding: the new bond starts from the
                if ftab[fid[b], FT_BSTART] > 0.5:  # contact's stresses, or from none; a new bond acts on
                    bst[b, BS_SIG] = 0.0             # its whole face: the contact's force over the shared
                    bst[b, BS_TAU] = 0.0             # part, phi, carried on to it, dem.contact_shape)
                else:
                    bst[b, BS_SIG] = s_new * phi
                    bst[b, BS_TAU] = t_new * phi
    elif track_work:
        work = st * (0.5 * (s_old + s_new) * dr + 0.5 * (t_old + t_new) * ds)
    bfx = st * (s_new * ex - t_new * ey)
    bfy = st * (s_new * ey + t_new * ex)
    bf[b, BF_NX] = ex
    bf[b, BF_NY] = ey
    bf[b, BF_FX] = bfx
    bf[b, BF_FY] = bfy
    return work, abs(bfx) + abs(bfy), ex, ey, bfx, bfy, nd


@njit
def _break_pass(bonds_, bst, bf, shear_scale, s, rb, status, tabs, tnow):
    """The fracture test that :func:`_pair` deferred (``defer``): after the bond loop, every
    linked pair above its bound (:func:`_contact`) is tested on the stresses it got this step
    (``bst``, the normal in ``bf``); one that breaks carries the contact law from now on (its
    force in ``bf`` and its tau in ``bst`` replaced). Pairs are independent, so the result is
    the loop's own. ``bonds_`` = (bond_ptr, bj, bcon), ``tabs`` = (fid, fstr, ftab, brk).
    Returns the change of the sum of |f|_1."""
    bptr, bj, bcon = bonds_
    fid, fstr, ftab, brk = tabs
    dfs = 0.0
    for e in range(bptr.shape[0] - 1):
        i = np.uint64(e)
        for bs_ in range(bptr[e], bptr[e + 1]):
            b = np.uint64(bs_)
            if status[b] != LINKED:
                continue
            j = np.uint64(bj[b])
            a = bcon[b, BC_A]
            st = bcon[b, BC_ST]
            ex = bf[b, BF_NX]
            ey = bf[b, BF_NY]
            sg = bst[b, BS_SIG]
            tu = bst[b, BS_TAU]
            if _holds(b, sg, tu, rb, i, j, fstr):
                continue  # (below its bound: not deferred)
            kt = shear_scale * a
            if _breaks_inline(b, s, i, j, (bcon[b, BC_QI], bcon[b, BC_QJ], ex, ey, sg, tu, a, kt, st), tabs, tnow):
                sc, tc = _touch(b, LINKED, True, sg, tu, a, kt, st, status, fid, fstr, ftab, brk, 0.0, tu, 0.0, tnow)
                bst[b, BS_TAU] = tc
                fx = st * (sc * ex - tc * ey)
                fy = st * (sc * ey + tc * ex)
                dfs += abs(fx) + abs(fy) - abs(bf[b, BF_FX]) - abs(bf[b, BF_FY])
                bf[b, BF_FX] = fx
                bf[b, BF_FY] = fy
    return dfs


@njit(inline="always")
def _i_end(kin, dm, i):
    """What the pair law reads of a bond's i end: (x, y, dux, duy, dtheta, dm)."""
    return kin[i, K_X], kin[i, K_Y], kin[i, K_DUX], kin[i, K_DUY], kin[i, K_DTH], dm[i]


@njit(parallel=True)
def bonds(kin, topo, H, dH, periodic, dm, shear_scale, bs, track_work, sr, frac, tnow):
    """Incremental pair law per bond; returns (internal work increment, sum of |f|_1).

    ``topo.bcon[b]`` = [1/(a_i + a_j), q_i cG_i, q_j cG_j, q_i, q_j, S_t] (columns ``BC_*``);
    ``bs.bst[b]`` = [r_prev, sigma, tau] (updated); ``bs.bf[b]`` = [nx, ny, fx, fy] (written:
    normal from i to j, force on i). With ``frac`` (:mod:`dem.fracture`) linked pairs break on
    their pair stress tensor, built with the element stresses of the last element pass (``sr`` =
    (stresses, their bounds :func:`_rbound`)),
    and unlinked pairs carry no tension (``bs.status``, ``bs.brk``; ``tnow`` the time
    recorded for a break; the fracture tests of pairs above their bound deferred to
    :func:`_break_pass`)."""
    s, rb = sr  # (unpacked here: a tuple argument cannot enter the parallel region)
    bst = bs.bst
    bf = bs.bf
    status = bs.status
    brk = bs.brk
    bi = topo.bi
    bj = topo.bj
    sh = topo.sh
    bcon = topo.bcon
    fid = topo.fid
    fstr = topo.fstr
    ftab = topo.ftab
    bptr = topo.bond_ptr
    work = 0.0
    fsum = 0.0
    nd = 0
    for bs_ in prange(bi.shape[0]):
        b = np.uint64(bs_)  # (unsigned indices: no negative-index wraparound code, see _pair)
        i = np.uint64(bi[b])
        ie = _i_end(kin, dm, i)
        w, fs, _, _, _, _, d_ = _pair(b, np.uint64(bj[b]), ie, kin, sh, bcon, H, dH, shear_scale, periodic,
                                      track_work, dm, bst, bf, frac, i, (s, rb), status, fid, fstr, ftab, brk, tnow,
                                      True)
        work += w
        fsum += fs
        nd += d_
    if frac and nd > 0:  # (the deferred fracture tests, one thread: few pairs are near their strength)
        fsum += _break_pass((bptr, bj, bcon), bst, bf, shear_scale, s, rb, status, (fid, fstr, ftab, brk), tnow)
    return work, fsum


@njit(parallel=True)
def contacts(kin, ct, shear_scale, track_work):
    """The contacts between elements never bonded (:mod:`dem.contacts`), one parallel region of
    one iteration (the scatter into the elements' sums ``ct.fc`` is serial): zeroes ``ct.fc``,
    then per pair of ``ct.pair`` its compressive normal stress ``a (r - q_i - q_j)`` along the line
    of centres, damped where ``ct.ctab`` asks, its tangential spring capped by friction (Coulomb,
    or rate-and-state: :func:`_rate_state`, the state in ``ct.cst``),
    and adds force, moment and the share ``q n (x) f`` of the average stress to both elements.
    Returns (work over the step: of the elastic normal stress and the carried tangential one, as
    :func:`_pair` counts an unlinked bond's; the damping's dissipation goes to ``ct.acc``, the
    slip's share of the tangential work is also in ``ct.acc``; sum of |f|_1)."""
    pair = ct.pair
    row = ct.row
    con = ct.con
    cst = ct.cst
    ctab = ct.ctab
    fc = ct.fc
    acc = ct.acc
    res = np.zeros(2)
    for _c in prange(1):
        for e in range(fc.shape[0]):
            for k in range(6):
                fc[e, k] = 0.0
        work = 0.0
        fsum = 0.0
        for c in range(pair.shape[0]):
            i = pair[c, 0]
            j = pair[c, 1]
            dx = kin[j, K_X] - kin[i, K_X]
            dy = kin[j, K_Y] - kin[i, K_Y]
            f = row[c]
            code = cst[c, CS_CODE]
            phi = 1.0
            if ctab[f, CF_CELL] > 0.0:  # square cells (dem.contact_shape = "cells"): the axis of least overlap
                px = con[c, 1] - abs(dx)
                py = con[c, 1] - abs(dy)
                if py <= px:
                    gap = -py
                    ex = 0.0
                    ey = 1.0 if dy >= 0.0 else -1.0
                    phi = min(px * con[c, 6], 1.0)
                else:
                    gap = -px
                    ex = 1.0 if dx >= 0.0 else -1.0
                    ey = 0.0
                    phi = min(py * con[c, 6], 1.0)
            else:
                r = math.sqrt(dx * dx + dy * dy)
                gap = r - con[c, 1]
                ex = dx / r
                ey = dy / r
            if gap >= 0.0:  # apart: nothing carried, the tangential history restarts
                if code != CT_APART:
                    cst[c, CS_SIG] = 0.0
                    cst[c, CS_TAU] = 0.0
                    cst[c, CS_PHI] = 0.0
                    cst[c, CS_CODE] = CT_APART
                continue
            ux = kin[j, K_DUX] - kin[i, K_DUX]
            uy = kin[j, K_DUY] - kin[i, K_DUY]
            dr = ex * ux + ey * uy
            qi = con[c, 3]
            qj = con[c, 4]
            ds = -ey * ux + ex * uy - kin[i, K_DTH] * qi - kin[j, K_DTH] * qj
            a = con[c, 0]
            St = con[c, 2] * phi
            sig = a * gap
            sel = sig  # (the elastic stress: the work below, as the bonds count it, leaves the damping out)
            if ctab[f, CF_DAMP] > 0.0:  # damping of the normal motion (never tension)
                sd = min(sig + ctab[f, CF_DAMP] * con[c, 5] * dr, 0.0)
                acc[CA_DAMP] += St * (sd - sig) * dr
                sig = sd
            kt = shear_scale * a
            t_old = cst[c, CS_TAU]
            t_tr = t_old + kt * ds
            if ctab[f, CF_LAW] > 0.0:  # rate-and-state friction (its state in cst, theta)
                tc, dsl, thn = _rate_state(t_tr, -sig, kt, 1.0 / ctab[f, CF_IDT], cst[c, CS_THETA], ctab[f, CF_A],
                                           ctab[f, CF_B], ctab[f, CF_DC], ctab[f, CF_V0], ctab[f, CF_MU0],
                                           ctab[f, CF_LAW] > 1.5)
                cst[c, CS_THETA] = thn
                dfr = _slip_dissipation(St, t_old, tc, dsl)
                slips = dsl > 0.0
            else:
                tc, dsl, dfr, slips = _coulomb(t_tr, sig, ctab[f, CF_MUS], ctab[f, CF_MUK], code == CT_SLIP, kt,
                                               t_old, St)
            if slips:
                acc[CA_SLIP] += dsl
                acc[CA_FRIC] += dfr
                code = CT_SLIP
            else:
                code = CT_STICK
            if track_work:  # (the trapezoid of the elastic normal stress, last step's from the gap then)
                work += St * (0.5 * (min(sel - a * dr, 0.0) + sel) * dr + 0.5 * (t_old + tc) * ds)
            cst[c, CS_SIG] = sig
            cst[c, CS_TAU] = tc
            cst[c, CS_PHI] = phi
            cst[c, CS_CODE] = code
            fx = St * (sig * ex - tc * ey)  # (on i; on j the opposite)
            fy = St * (sig * ey + tc * ex)
            mz = ex * fy - ey * fx  # (n x f: the moment q n x f has the same sign on both ends)
            pxx = ex * fx
            pyy = ey * fy
            pxy = 0.5 * (ex * fy + ey * fx)
            fc[i, 0] += fx
            fc[i, 1] += fy
            fc[j, 0] -= fx
            fc[j, 1] -= fy
            fc[i, 2] += qi * mz
            fc[j, 2] += qj * mz
            fc[i, 3] += qi * pxx
            fc[i, 4] += qi * pyy
            fc[i, 5] += qi * pxy
            fc[j, 3] += qj * pxx
            fc[j, 4] += qj * pyy
            fc[j, 5] += qj * pxy
            fsum += abs(fx) + abs(fy)
        res[0] = work
        res[1] = fsum
    return res[0], res[1]


@njit(inline="always")
def _element(i, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, Vinv, nuzz, m_prev, dm, fext, inv_m, inv_J, fixmask, A,
             kin, vel, s, f, szz_pl, Mi, mt, bst, cslot, tinv, qn, sc, fc, status):
    """Gather, stresses and the leapfrog update of element i (see ``elements``; ``fc``: the
    contact pass's sums, :func:`contacts`, none without a broad phase; ``status``: the pair
    states, whose unlinked pairs the plastic correction leaves out; ``sc`` = (load
    factor, dt, local and viscous damping, runaway step, lagged, affine, plastic correction,
    diagnostics, gravity x and y), scalars); returns (bad, |F|_1 over free DOFs, kinetic energy,
    volume-weighted stresses xx, yy, xy, zz, the work of applied forces, gravity and supports, the
    damping's dissipation; the last seven on ``diag`` steps only). Plain arrays, no bundles: see
    the module docstring (and at most 30 arguments: CPython passes more as ``*args``, which numba cannot inline)."""
    load, dt, damp_local, damp_visc, max_step, lagged, affine, plastic, diag, gx, gy = sc
    r = gather(i, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, plastic, Mi, mt, bst, status)
    fax = fext[i, 0] * load
    fay = fext[i, 1] * load
    fixm = fixmask[i]
    sxx, syy, sxy = average_stress(i, r, fax, fay, fixm, Vinv, cslot, tinv, qn)
    im = inv_m[i]
    Fx = r[0] + fax
    Fy = r[1] + fay
    M = r[2]
    if fc.shape[0] > 0:  # contacts between elements never bonded (dem.contacts)
        Fx += fc[i, 0]
        Fy += fc[i, 1]
        M += fc[i, 2]
        sxx += fc[i, 3] * Vinv[i]
        syy += fc[i, 4] * Vinv[i]
        sxy += fc[i, 5] * Vinv[i]
    if gx != 0.0 or gy != 0.0:  # gravity: a body force, not a face's (so not in the stress above)
        Fx += gx / im
        Fy += gy / im
    vi = Vinv[i]
    # out-of-plane stress (15): plane strain d szz = nu (d sxx + d syy) (of the corrected stress
    # in plastic scenes); plane stress szz = 0; a yielding element: the returned value of (22)
    if plastic and Mi[i] < 1.0:
        szz = szz_pl[i]
    else:
        szz = s[i, S_ZZ] + nuzz[i] * ((sxx - s[i, S_XX]) + (syy - s[i, S_YY]))
    if lagged:
        m_new = (sxx + syy + szz) * (1.0 / 3.0)
        dm[i] = m_new - m_prev[i]
        m_prev[i] = m_new
    s[i, S_XX] = sxx
    s[i, S_YY] = syy
    s[i, S_XY] = sxy
    s[i, S_ZZ] = szz
    vx = vel[i, V_X]
    vy = vel[i, V_Y]
    wi = vel[i, V_W]
    vx0 = vx
    vy0 = vy
    w0 = wi
    Fx0 = Fx  # (the forces before damping: the energy terms below)
    Fy0 = Fy
    M0 = M
    ub = 0.0
    if fixm == 0:
        ub = abs(Fx) + abs(Fy)
        if damp_local > 0.0:
            Fx -= damp_local * abs(Fx) * _sign(vx)
            Fy -= damp_local * abs(Fy) * _sign(vy)
            M -= damp_local * abs(M) * _sign(wi)
        vx += dt * (Fx * im - damp_visc * vx)
        vy += dt * (Fy * im - damp_visc * vy)
        wi += dt * (M * inv_J[i] - damp_visc * wi)
    else:
        f[i, 0] = Fx
        f[i, 1] = Fy
        if damp_local > 0.0:
            Fx -= damp_local * abs(Fx) * _sign(vx)
            Fy -= damp_local * abs(Fy) * _sign(vy)
            M -= damp_local * abs(M) * _sign(wi)
        if fixm & 1 == 0:  # (fixmask bits: dem.boundary.FIX_X, FIX_Y, FIX_ROT)
            ub += abs(Fx)
            vx += dt * (Fx * im - damp_visc * vx)
        if fixm & 2 == 0:
            ub += abs(Fy)
            vy += dt * (Fy * im - damp_visc * vy)
        if fixm & 4 == 0:
            wi += dt * (M * inv_J[i] - damp_visc * wi)
    if cslot[i] >= 0:  # a rotation slaved to the neighbourhood (dem.surface): the one just used
        wi = kin[i, K_DTH] / dt
    vel[i, V_X] = vx
    vel[i, V_Y] = vy
    vel[i, V_W] = wi
    vel[i, V_ROT] += dt * wi
    ddx = dt * vx
    ddy = dt * vy
    bad = 0
    if not (abs(ddx) < max_step and abs(ddy) < max_step):
        bad = 1
    if affine:
        ddx += A[0, 0] * kin[i, K_X] + A[0, 1] * kin[i, K_Y]
        ddy += A[1, 0] * kin[i, K_X] + A[1, 1] * kin[i, K_Y]
    kin[i, K_X] += ddx
    kin[i, K_Y] += ddy
    kin[i, K_DUX] = ddx
    kin[i, K_DUY] = ddy
    kin[i, K_DTH] = dt * wi
    if not diag:  # the diagnostics below cost six divisions: only on the steps that report them
        return bad, ub, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # kinetic energy at the full step: velocities averaged over the two half steps
    ax = 0.5 * (vx + vx0)
    ay = 0.5 * (vy + vy0)
    aw = 0.5 * (wi + w0)
    ij = inv_J[i]
    ekin = 0.5 * ((ax * ax + ay * ay) / im + aw * aw / ij)
    # energy over this step's motion (dt v; a periodic cell's affine remap left out): the work of the
    # applied force and gravity on a free component, of the support on a prescribed one (minus the
    # bonds' and contacts' force on it: its own inertia is left out, prescribe() has already set the
    # step's velocity), and the dissipation of the damping force of a free component (local: what it
    # took off the force; viscous: m c v); a rotation slaved to the neighbourhood (dem.surface) is
    # a constraint: the work of the moment it needs beyond the pairs' counts as external
    mx = dt * vx
    my = dt * vy
    mw = dt * wi
    px = fax + gx / im
    py = fay + gy / im
    wex = 0.0
    wdm = 0.0
    if fixm & 1 == 0:
        wex += px * mx
        wdm -= ((Fx - Fx0) - damp_visc * vx0 / im) * mx
    else:
        wex -= (Fx0 - px) * mx
    if fixm & 2 == 0:
        wex += py * my
        wdm -= ((Fy - Fy0) - damp_visc * vy0 / im) * my
    else:
        wex -= (Fy0 - py) * my
    if cslot[i] >= 0:  # a slaved rotation: the moment that makes it (J dw / dt) less the pairs' is the
        wex += ((wi - w0) / (dt * ij) - M0) * mw  # constraint's, its work external; no damping acted on it
    elif fixm & 4 == 0:
        wdm -= ((M - M0) - damp_visc * w0 / ij) * mw
    else:
        wex -= M0 * mw
    return bad, ub, ekin, sxx / vi, syy / vi, sxy / vi, szz / vi, wex, wdm


@njit(inline="always")
def _scatter_next(i, kin, adj_ptr, adj_mid, adj_b, adj_nb, adj_f, adj_o, bf, dHn, nxt, affine, frac, status):
    """The one-thread element pass's scatter of the next step's volumetric term of element i's
    bonds, once per bond at its j end (its i moved earlier): both ends add w n . (du_j - du_i +
    dH_next s); with ``frac`` (a constant) a pair apart is no part of the cells."""
    uxi = kin[i, K_DUX]
    uyi = kin[i, K_DUY]
    own = 0.0
    for ks in range(adj_ptr[i], adj_mid[i]):
        k = np.uint64(ks)
        b = np.uint64(adj_b[k])
        if frac and status[b] == SEPARATED:
            continue
        o = np.uint64(adj_nb[k])
        px = uxi - kin[o, K_DUX]
        py = uyi - kin[o, K_DUY]
        if affine:  # (periodic; adj_o: the image of the neighbour, here -s)
            px -= dHn[0, 0] * adj_o[k, 0] + dHn[0, 1] * adj_o[k, 1]
            py -= dHn[1, 0] * adj_o[k, 0] + dHn[1, 1] * adj_o[k, 1]
        proj = bf[b, BF_NX] * px + bf[b, BF_NY] * py
        own += adj_f[k, AF_W] * proj
        nxt[o] += adj_f[k, AF_WNB] * proj
    nxt[i] = own  # (its first write this step: later elements add to it)


@njit(parallel=True)
def elements(topo, el, loads, mo, bs, pl, ctl, serial, stable, dHn, bufs):
    """Gather forces, moments and the average stress; integrate (leapfrog).

    ``bs.bf[b]`` = [nx, ny, fx, fy] of bond b (from its i to its j; force on i), used with the
    entry's sign ``adj_f[k, AF_SIGN]`` and the element's ``q = adj_f[k, AF_Q]``. ``mo.kin[i]`` =
    [x, y, dux, duy, dtheta] (positions updated, increments of this step written), ``mo.vel[i]`` =
    [vx, vy, omega, theta]. ``ctl`` (:class:`Step`): ``ctl.A`` is the affine remap of the periodic
    cell for this step (used when ``ctl.affine``): every position moves by ``A x`` in addition to
    ``dt v``. Returns (number of runaway or non-finite elements, unbalanced force |F|_1 over free
    DOFs, kinetic energy, volume-weighted stress sums xx, yy, xy, zz, when ``ctl.incr`` the
    largest displacement and rotation increments max(|dux| + |duy|), max |dtheta|, and on
    ``ctl.diag`` steps the work of applied forces, gravity and supports and the damping's
    dissipation over the step).

    ``serial``: the one-thread driver's pass, one parallel region of one iteration, elements in
    order; in the stable scheme (``stable``) it also scatters the next step's volumetric term
    into ``nxt`` as each element moves: each of its bonds whose other end has moved already (the
    element is the bond's j, ``adj_ptr[i] .. adj_mid[i]-1``) adds its share to both ends (serial
    code may scatter, and the data are in cache; ``dHn``: the next step's cell increment).
    Otherwise a parallel loop over the elements (``stable``, ``dHn``, ``nxt`` unused). ``fc``: the
    per-element sums of the contact pass (:func:`contacts`; no rows: no broad phase). ``rb``: with
    ``ctl.frac``, each element's stress bound :func:`_rbound` (written; the next bond pass reads it).
    ``bufs`` = (``nxt``, ``fc``, ``rb``)."""
    nxt, fc, rb = bufs
    adj_ptr = topo.adj_ptr
    adj_mid = topo.adj_mid
    adj_b = topo.adj_b
    adj_nb = topo.adj_nb
    adj_f = topo.adj_f
    adj_o = topo.adj_o
    bcon = topo.bcon
    Vinv = el.Vinv
    nuzz = el.nuzz
    cslot = el.cslot
    tinv = el.tinv
    qn = el.qn
    inv_m = el.inv_m
    inv_J = el.inv_J
    fext = loads.fext
    fixmask = loads.fixmask
    kin = mo.kin
    vel = mo.vel
    s = mo.s
    f = mo.f
    m_prev = mo.m_prev
    dm = mo.dm
    bst = bs.bst
    bf = bs.bf
    status = bs.status
    Mi = pl.Mi
    mt = pl.mt
    szz_pl = pl.szz_pl
    frac = ctl.frac
    load = ctl.load
    dt = ctl.dt
    damp_local = ctl.damp_local
    damp_visc = ctl.damp_visc
    max_step = ctl.max_step
    lagged = ctl.lagged
    affine = ctl.affine
    corr = ctl.corr
    diag = ctl.diag
    incr = ctl.incr
    A = ctl.A
    gx = ctl.gx
    gy = ctl.gy
    if serial:
        res = np.zeros(11)  # the sums of ``elements``, bad elements first
        for _c in prange(1):
            nbad = 0
            unbal = ekin = vsxx = vsyy = vsxy = vszz = umax = tmax = wex = wdm = 0.0
            for ie in range(kin.shape[0]):
                i = np.uint64(ie)  # (unsigned: no wraparound code)
                sc = (load, dt, damp_local, damp_visc, max_step, lagged, affine, corr, diag, gx, gy)
                r = _element(i, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, Vinv, nuzz, m_prev, dm, fext, inv_m, inv_J,
                             fixmask, A, kin, vel, s, f, szz_pl, Mi, mt, bst, cslot, tinv, qn, sc, fc, status)
                if frac:
                    rb[i] = _rbound(s, i)
                nbad, unbal, ekin = nbad + r[0], unbal + r[1], ekin + r[2]
                vsxx, vsyy, vsxy, vszz = vsxx + r[3], vsyy + r[4], vsxy + r[5], vszz + r[6]
                if diag:  # (the energy terms: zero on other steps, and not summed)
                    wex, wdm = wex + r[7], wdm + r[8]
                if incr:
                    umax, tmax = max(umax, abs(kin[i, K_DUX]) + abs(kin[i, K_DUY])), max(tmax, abs(kin[i, K_DTH]))
                if stable:  # (fracture: its own compiled loop, the elastic one is left as it was)
                    if frac:
                        _scatter_next(i, kin, adj_ptr, adj_mid, adj_b, adj_nb, adj_f, adj_o, bf, dHn, nxt, affine,
                                      True, status)
                    else:
                        _scatter_next(i, kin, adj_ptr, adj_mid, adj_b, adj_nb, adj_f, adj_o, bf, dHn, nxt, affine,
                                      False, status)
            res[0] = nbad
            for k, v in enumerate((unbal, ekin, vsxx, vsyy, vsxy, vszz, umax, tmax, wex, wdm)):
                res[k + 1] = v
        return int(res[0]), res[1], res[2], res[3], res[4], res[5], res[6], res[7], res[8], res[9], res[10]
    bad = 0
    unbal = 0.0
    ekin = 0.0
    vsxx = 0.0
    vsyy = 0.0
    vsxy = 0.0
    vszz = 0.0
    umax = 0.0
    tmax = 0.0
    wex = 0.0
    wdm = 0.0
    for ie in prange(kin.shape[0]):
        i = np.uint64(ie)
        sc = (load, dt, damp_local, damp_visc, max_step, lagged, affine, corr, diag, gx, gy)
        r = _element(i, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, Vinv, nuzz, m_prev, dm, fext, inv_m, inv_J, fixmask,
                     A, kin, vel, s, f, szz_pl, Mi, mt, bst, cslot, tinv, qn, sc, fc, status)
        if frac:
            rb[i] = _rbound(s, i)
        bad += r[0]
        unbal += r[1]
        ekin += r[2]
        vsxx += r[3]
        vsyy += r[4]
        vsxy += r[5]
        vszz += r[6]
        if diag:
            wex += r[7]
            wdm += r[8]
        if incr:
            umax = max(umax, abs(kin[i, K_DUX]) + abs(kin[i, K_DUY]))
            tmax = max(tmax, abs(kin[i, K_DTH]))
    return bad, unbal, ekin, vsxx, vsyy, vsxy, vszz, umax, tmax, wex, wdm


@njit
def _sign(a):
    return 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)


@njit
def _interp(t, tt, ff):
    n = tt.shape[0]
    if t <= tt[0]:
        return ff[0]
    if t >= tt[n - 1]:
        return ff[n - 1]
    k = 0
    while tt[k + 1] < t:
        k += 1
    return ff[k] + (ff[k + 1] - ff[k]) * (t - tt[k]) / (tt[k + 1] - tt[k])


@njit
def _cell(E, Ef, L0, H):
    """H = (I + E + Ef) L0 with E = [[exx, exy], [exy, eyy]] (Ef: servo strain of the free
    components)."""
    a00 = 1.0 + E[0] + Ef[0]
    a11 = 1.0 + E[1] + Ef[1]
    a01 = E[2] + Ef[2]
    H[0, 0] = a00 * L0[0, 0] + a01 * L0[1, 0]
    H[0, 1] = a00 * L0[0, 1] + a01 * L0[1, 1]
    H[1, 0] = a01 * L0[0, 0] + a11 * L0[1, 0]
    H[1, 1] = a01 * L0[0, 1] + a11 * L0[1, 1]


@njit
def prescribe(vel, loads, f_now, f_next, f_mid, dt):
    """Set the velocities of prescribed DOFs for the step t -> t + dt.

    kind 0: displacement u = val * f(t); kind 1: velocity v = val * f(t); kind 2: fixed (0)
    (dem.boundary.P_*). comp 0/1: x/y translation, 2: rotation."""
    p_elem, p_comp, p_val, p_kind = loads.p_elem, loads.p_comp, loads.p_val, loads.p_kind
    for k in range(p_elem.shape[0]):
        kind = p_kind[k]
        if kind == 0:
            val = p_val[k] * (f_next - f_now) / dt
        elif kind == 1:
            val = p_val[k] * f_mid
        else:
            val = 0.0
        vel[p_elem[k], p_comp[k]] = val


@njit
def _step_cell(t, dt, prog, mo, cell):
    """Load factors and periodic-cell matrices ``cell`` = (H, Hn, dH, A) of the step t -> t + dt
    (updates ``mo.H_prev`` and the servo strain ``mo.E_free``).

    ``prog.E[k]`` is the macroscopic strain [exx, eyy, exy] of the periodic cell at ``prog.t[k]``
    (piecewise linear in time, each component on its own). Mixed control: a component c with
    ``free_C[c, c] > 0`` is stress-free. Its strain
    ``E_free[c]`` follows the prescribed increment through the elastic coupling
    (``free_C[c, p] = -C_cp / C_cc``, p prescribed) and is servo-corrected by the last macro
    stress, ``-S_c / C_cc`` (a fixed-point iteration that converges since the elastic C_cc is at
    least the tangent stiffness)."""
    prog_t, prog_f, prog_E, free_C, L0 = prog.t, prog.f, prog.E, prog.free_C, prog.L0
    E_free, out, H_prev = mo.E_free, mo.out, mo.H_prev
    H, Hn, dH, A = cell
    f_now = _interp(t, prog_t, prog_f)
    f_next = _interp(t + dt, prog_t, prog_f)
    f_mid = _interp(t + 0.5 * dt, prog_t, prog_f)
    E0 = np.empty(3)
    E1 = np.empty(3)
    for c in range(3):
        E0[c] = _interp(t, prog_t, prog_E[:, c])
        E1[c] = _interp(t + dt, prog_t, prog_E[:, c])
    _cell(E0, E_free, L0, H)
    for c in range(3):
        if free_C[c, c] > 0.0:
            E_free[c] -= out[OUT_SXX + c] / free_C[c, c]
            for p in range(3):
                if p != c:
                    E_free[c] += free_C[c, p] * (E1[p] - E0[p])
    _cell(E1, E_free, L0, Hn)
    for a in range(2):
        for c in range(2):
            dH[a, c] = H[a, c] - H_prev[a, c]
            H_prev[a, c] = H[a, c]
    # affine remap A = Hn H^-1 - I
    det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
    i00 = H[1, 1] / det
    i01 = -H[0, 1] / det
    i10 = -H[1, 0] / det
    i11 = H[0, 0] / det
    A[0, 0] = Hn[0, 0] * i00 + Hn[0, 1] * i10 - 1.0
    A[0, 1] = Hn[0, 0] * i01 + Hn[0, 1] * i11
    A[1, 0] = Hn[1, 0] * i00 + Hn[1, 1] * i10
    A[1, 1] = Hn[1, 0] * i01 + Hn[1, 1] * i11 - 1.0
    return f_now, f_next, f_mid


@njit
def _finish_step(t, out, work, fsum, r, vol, stop_ratio, step, diag):
    """Write the step's report into ``out`` (energy and macro stress only on ``diag`` steps;
    ``r``: the element pass's sums) and return its status (CONVERGED: the ratio fell below
    ``stop_ratio``)."""
    ratio = r[1] / fsum if fsum > 0.0 else 0.0
    out[OUT_T] = t
    out[OUT_RATIO] = ratio
    out[OUT_WORK] = work
    if diag:
        out[OUT_EKIN] = r[2]
        out[OUT_SXX] = r[3] / vol
        out[OUT_SYY] = r[4] / vol
        out[OUT_SXY] = r[5] / vol
        out[OUT_SZZ] = r[6] / vol
    if r[0] > 0:
        return RUNAWAY
    if not (r[2] < 1e300):
        return NONFINITE
    if stop_ratio > 0.0 and ratio < stop_ratio and step > 0:  # >= 2 steps at the held load
        return CONVERGED
    return OK


@njit(inline="always")
def _skip_step(armed, smax, umax, tmax, gsum, kap, kmax, bst):
    """Trial skipping (:func:`dem.plastic.skip_bounds`): add the coming step's terms (the last
    step's largest increments ``umax``, ``tmax`` and bond-stress bound ``smax``) to the sums
    since the last trial; returns (whether the trial must run, the bond-stress bound after the
    step). ``smax < 0``: unknown (after corrections), taken from ``bst``."""
    if not armed:
        return True, smax
    if smax < 0.0:
        smax = 0.0
        for b in range(bst.shape[0]):
            smax = max(smax, abs(bst[b, BS_SIG]) + abs(bst[b, BS_TAU]))
    gsum[0] += umax
    gsum[1] += tmax
    gsum[2] += umax * umax
    gsum[3] += tmax * umax
    gsum[4] += smax * umax
    used = 0.0
    for c in range(5):
        used += kap[c] * gsum[c]
    return not (used < 1.0), smax + kmax[0] * umax + kmax[1] * tmax


@njit(inline="always")
def _skip_arm(ny, marg, kskip, kap, gsum):
    """After a step that ran the trial: restart the sums and, if no element yields, keep the
    largest K_i / margin per term; returns whether the following steps may skip."""
    gsum[:] = 0.0
    if ny > 0:
        return False
    kap[:] = 0.0
    for i in range(marg.shape[0]):
        if marg[i] > 0.0:
            inv = 1.0 / marg[i]
            for c in range(5):
                kap[c] = max(kap[c], kskip[i, c] * inv)
        elif marg[i] == 0.0:  # on the yield surface
            return False
    return True


@njit(inline="always")
def _trial_of(e, ax, ay, axy, acc, tp):
    """Return map (:func:`dem.plastic.trial_stress`) of element e from its summed trial stress
    (before the 1/V: the i-end sums ``ax, ay, axy`` plus ``acc[e]``, which is zeroed for the
    next step); returns 1 if it yields. ``tp``: the arrays of the return map (a plain tuple
    built outside the parallel region, as :func:`bonds_serial` does)."""
    (Vinv, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, marg, cslot, tinv, qn, load,
     fext, fixmask, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, bst) = tp
    vi = Vinv[e]
    sxx = (acc[e, 0] + ax) * vi
    syy = (acc[e, 1] + ay) * vi
    sxy = (acc[e, 2] + axy) * vi
    if cslot[e] >= 0:  # a cell its bonds do not close (dem.surface): gathered again, with its face
        r = gather(e, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, False, Mi, mt, bst, bst[:0, 0])
        sxx, syy, sxy = average_stress(e, r, fext[e, 0] * load, fext[e, 1] * load, fixmask[e], Vinv, cslot, tinv,
                                       qn)
    trial_stress(e, sxx, syy, sxy, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, marg)
    acc[e, 0] = 0.0
    acc[e, 1] = 0.0
    acc[e, 2] = 0.0
    return 1 if Mi[e] < 1.0 else 0


@njit(inline="always")
def _bond_loop(bptr, kin, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work, plastic, acc, tp, fr,
               frac, tnow, defer):
    """The one-thread bond loop, element by element over the bonds it is the i of (``bptr``;
    bonds sorted by i), the i end read once: (internal work, sum of |f|_1, number of yielding
    elements). ``fr``: the fracture arrays :func:`_pair` takes (``frac``: fracture on, ``tnow`` the
    time a break records; a plain tuple built outside the parallel region, as ``tp``; ``defer``:
    the fracture tests of pairs near their strength after the loop, :func:`_break_pass`).

    In plastic scenes it also sums each bond's share (q / V) n (x) f of the trial average stress
    (5) into its elements (the i end in registers, the j end into ``acc``) and runs element e's
    return map right after its bonds: all bonds of e have i <= e, so e is complete then. No
    second gather of the bond forces, no separate trial loop."""
    s_, rb, status, fid, fstr, ftab, brk = fr
    work = 0.0
    fsum = 0.0
    ny = 0
    nd = 0
    for e in range(kin.shape[0]):
        ie = _i_end(kin, dm, e)
        fe = 0.0
        ax = 0.0
        ay = 0.0
        axy = 0.0
        for bs_ in range(bptr[e], bptr[e + 1]):
            b = np.uint64(bs_)
            j = np.uint64(bj[b])
            w, fs, ex, ey, fx, fy, d_ = _pair(b, j, ie, kin, sh, bcon, H, dH, shear_scale, periodic, track_work, dm,
                                              bst, bf, frac, np.uint64(e), (s_, rb), status, fid, fstr, ftab, brk, tnow,
                                              defer)
            nd += d_
            work += w
            fe += fs
            if plastic:
                pxx = ex * fx
                pyy = ey * fy
                pxy = 0.5 * (ex * fy + ey * fx)
                qi = bcon[b, BC_QI]
                qj = bcon[b, BC_QJ]
                ax += qi * pxx
                ay += qi * pyy
                axy += qi * pxy
                acc[j, 0] += qj * pxx
                acc[j, 1] += qj * pyy
                acc[j, 2] += qj * pxy
        fsum += fe
        if plastic:
            ny += _trial_of(e, ax, ay, axy, acc, tp)
    if defer and nd > 0:
        fsum += _break_pass((bptr, bj, bcon), bst, bf, shear_scale, s_, rb, status, (fid, fstr, ftab, brk), tnow)
    return work, fsum, ny


@njit(parallel=True)
def bonds_serial(flags, sw, cell, topo, el, mat, mo, dm, bs, pl, bufs):
    """The one-thread driver's bond pass of a step (one parallel region of one iteration).
    ``flags`` = (gather, full, fracture): with ``gather``, first the volumetric gather into ``dm``; then
    the fused bond loop (:func:`_bond_loop`, with the trial where ``full``), compiled with the
    switches as constants in the common cases. ``cell`` = (H, dH, shear scale, load factor,
    external forces, fixed DOFs, time of the step). Returns
    (internal work, sum of |f|_1, yielding elements)."""
    acc, marg, rb = bufs  # (the driver's buffers: trial sums, plastic margins, fracture bounds)
    gather_dm = flags[0]
    full = flags[1]
    frac = flags[2]
    H = cell[0]
    dH = cell[1]
    shear_scale = cell[2]
    tnow = cell[6]
    periodic = sw.periodic
    track_work = sw.track_work
    kin = mo.kin
    bst = bs.bst
    bf = bs.bf
    bptr = topo.bond_ptr
    bj = topo.bj
    sh = topo.sh
    bcon = topo.bcon
    adj_ptr = topo.adj_ptr
    adj_b = topo.adj_b
    adj_nb = topo.adj_nb
    adj_f = topo.adj_f
    adj_o = topo.adj_o
    adj_t = topo.adj_t
    clist = el.clist
    kinv = el.kinv
    status = bs.status
    stable = sw.many_body and not sw.lagged
    tp = (el.Vinv, el.nuzz, mo.s, mat.mat_id, mat.hcode, mat.hpar, mat.G3, mat.Ey, sw.pstress, pl.ep, pl.Mi, pl.mt,
          pl.sint_tr, pl.szz_pl, marg, el.cslot, el.tinv, el.qn, cell[3], cell[4], cell[5], adj_ptr, adj_b, adj_f,
          adj_nb, bcon, bf, bs.bst)
    fr = (mo.s, rb, status, topo.fid, topo.fstr, topo.ftab, bs.brk)
    res = np.zeros(3)
    for _c in prange(1):
        if gather_dm:
            for i in range(kin.shape[0]):
                dm[i] = _vol(i, kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf, frac, status)
        if stable:  # the cells their bonds do not close (dem.surface)
            for c in range(clist.shape[0]):
                _open_cells(clist, kinv, kin, adj_ptr, adj_nb, adj_b, adj_t, adj_o, dH, periodic, bf, dm, c, frac,
                            status)
        if periodic or track_work or (frac and full):
            w, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work,
                                     full, acc, tp, fr, frac, tnow, frac and not full)
        elif frac:  # (the common fracture scene: its own constants, as the elastic one below; tests deferred)
            w, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, False, bcon, dm, shear_scale, bst, bf, False, False,
                                     acc, tp, fr, True, tnow, True)
        elif full:
            w, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, False, bcon, dm, shear_scale, bst, bf, False, True, acc,
                                     tp, fr, False, tnow, False)
        else:
            w, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, False, bcon, dm, shear_scale, bst, bf, False, False,
                                     acc, tp, fr, False, tnow, False)
        res[0] = w
        res[1] = fsum
        res[2] = ny
    return res[0], res[1], int(res[2])


@njit(inline="always")
def _drive(serial, par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct):
    """The step skeleton of both drivers: ``par.nsteps`` steps from ``par.t0``; ``serial`` (a
    literal: the passes are chosen at compile time) selects the one-thread passes
    (:func:`bonds_serial`, ``elements`` (``serial``)) or the parallel ones (``volumetric``,
    ``bonds``, :func:`dem.plastic.trial`, ``elements``). With a broad phase (``ct.fc`` has rows:
    :mod:`dem.contacts`) the contact pass :func:`contacts` follows the bonds pass, and a call stops
    with ``REBUILD`` after the step where the travel bound ``ct.acc[CA_TRAVEL]`` passes half the
    skin ``ct.lim``. Returns (status, bad elements, steps done, steps that ran the trial);
    ``mo.out`` receives the report of the last step."""
    n = el.Vinv.shape[0]
    H = np.empty((2, 2))
    Hn = np.empty((2, 2))
    dH = np.empty((2, 2))
    dHn = np.empty((2, 2))
    A = np.zeros((2, 2))
    cell = (H, Hn, dH, A)
    t = par.t0
    dt = par.dt
    work = 0.0
    wext = 0.0
    wdmp = 0.0
    vol = 0.0
    for i in range(n):
        vol += 1.0 / el.Vinv[i]
    lag = sw.lagged and sw.many_body
    stable = sw.many_body and not sw.lagged
    servo = prog.free_C.max() > 0.0
    broad = ct.fc.shape[0] > 0
    finish = False
    # skipping the trial where nothing can yield (dem.plastic, skip_bounds): margins of the last
    # trial, the largest K_i / margin per term, and the bound's terms summed since that trial
    skip_ok = sw.plastic and mat.kskip.shape[0] == n  # (empty kskip: the scene cannot skip)
    marg = np.zeros(n if skip_ok else 0)
    kap = np.zeros(5)
    gsum = np.zeros(5)
    armed = False
    smax = -1.0
    umax = 0.0
    tmax = 0.0
    # the one-thread driver: the trial sums of the j ends, and the next step's volumetric term
    # (``dm`` and ``nxt`` swap roles each step)
    acc = np.zeros((n if serial and sw.plastic else 0, 3))
    nxt = np.zeros(n if serial else 0)
    # fracture: each element's stress bound (_rbound) of the last element pass, for the bond pass
    rb = np.zeros(n if sw.fracture else 0)
    for i in range(rb.shape[0]):
        rb[i] = _rbound(mo.s, i)
    dm = mo.dm
    swapped = False
    status, nbad, done, ntrial = OK, 0, par.nsteps, 0
    for step in range(par.nsteps):
        f_now, f_next, f_mid = _step_cell(t, dt, prog, mo, cell)
        for a in range(2):
            for c in range(2):
                dHn[a, c] = Hn[a, c] - H[a, c]
        prescribe(mo.vel, loads, f_now, f_next, f_mid, dt)
        # energy and macro stress: on the last step, or every step for the servo / energy tracking
        diag = step == par.nsteps - 1 or servo or sw.track_work or finish
        full = sw.plastic
        if skip_ok and step > 0:  # (before the bonds pass: the bound starts from the bond stresses of now)
            full, smax = _skip_step(armed, smax, umax, tmax, gsum, kap, mat.kmax, bs.bst)
        if serial:
            flags = (stable and step == 0 and not sw.dm_ready, full, sw.fracture)
            wk, fsum, ny = bonds_serial(flags, sw, (H, dH, par.shear_scale, f_now, loads.fext, loads.fixmask, t), topo,
                                        el, mat, mo, dm, bs, pl, (acc, marg, rb))
        else:
            if stable:
                volumetric(mo.kin, topo, el, dH, sw.periodic, bs.bf, dm, sw.fracture, bs.status)
            wk, fsum = bonds(mo.kin, topo, H, dH, sw.periodic, dm, par.shear_scale, bs, sw.track_work, (mo.s, rb),
                             sw.fracture, t)  # (a break's time: that of the positions the pass sees)
            ny = 0
            if full:
                ny = trial(topo, el, mat, sw.pstress, mo.s, bs, pl, marg, loads, f_now)
        if broad:
            wc, fc_ = contacts(mo.kin, ct, par.shear_scale, sw.track_work)
            wk += wc
            fsum += fc_
        work += wk
        if full:
            ntrial += 1
            if skip_ok:
                armed = _skip_arm(ny, marg, mat.kskip, kap, gsum)
                if ny > 0:  # corrections change the bond stresses: S unknown
                    smax = -1.0
        # no element yields: the element pass needs no correction (the trial is the answer)
        ctl = Step(f_now, dt, par.damp_local, par.damp_visc, par.max_step, lag, sw.periodic, sw.plastic and ny > 0,
                   diag, skip_ok or broad, A, par.gx, par.gy, sw.fracture)
        if serial:
            r = elements(topo, el, loads, mo, bs, pl, ctl, True, stable, dHn, (nxt, ct.fc, rb))
            if stable:  # the next step's term is in nxt: the two arrays swap roles
                dm, nxt = nxt, dm
                swapped = not swapped
        else:
            r = elements(topo, el, loads, mo, bs, pl, ctl, False, False, dHn, (nxt, ct.fc, rb))
        umax = r[7]  # the increments the next step's bonds will see
        tmax = r[8]
        t += dt
        st = _finish_step(t, mo.out, work, fsum, r, vol, par.stop_ratio, step, diag)
        if sw.track_work:  # (energy: every step is a diag step)
            wext += r[9]
            wdmp += r[10]
            mo.out[OUT_WEXT] = wext
            mo.out[OUT_WDAMP] = wdmp
        if st != OK and st != CONVERGED:
            status, nbad, done = st, r[0], step + 1
            break
        if broad:
            ct.acc[CA_TRAVEL] += umax
            if ct.acc[CA_TRAVEL] > ct.lim:  # the list must be built before the next step
                status, done = REBUILD, step + 1
                break
        if st == CONVERGED or finish:
            if diag:  # converged (the reporting step after convergence ends the call too)
                done = step + 1
                break
            finish = True  # converged: one more step that also reports energy and macro stress
    if swapped:  # (dm and nxt swapped an odd number of times)
        mo.dm[:] = dm
    return status, nbad, done, ntrial


@njit
def run_steps(par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct):
    """Advance ``par.nsteps`` steps from time ``par.t0`` with the three parallel passes (four in
    plastic scenes: the trial pass of :mod:`dem.plastic` follows the bonds pass, except on steps
    where the bound of :func:`dem.plastic.skip_bounds` proves that no element can yield; the
    element pass applies the matched correction while it gathers).

    Returns (status, number of bad elements, steps done, steps that ran the trial). ``mo.out``
    receives [time, unbalanced-force ratio, kinetic energy, internal work increment, Sxx, Syy,
    Sxy, Szz (volume averages)] (columns ``OUT_*`` of :mod:`dem.state`). Stops early when
    ``par.stop_ratio > 0`` and the unbalanced-force ratio falls below it."""
    return _drive(False, par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct)


@njit
def run_steps_serial(par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct):
    """``run_steps`` on one thread with the volumetric pass replaced by a scatter and, in plastic
    scenes, the trial pass fused into the bond loop (:func:`bonds_serial`) and skipped on steps
    where the bound of :func:`dem.plastic.skip_bounds` proves that no element can yield
    (non-periodic scenes, stable scheme).

    ``mo.dm`` leaves holding the next step's volumetric term (see ``elements`` (``serial``));
    ``sw.dm_ready`` says it does on entry (otherwise the first step gathers, like
    ``volumetric``), so that results do not depend on how a run is cut into calls. Each pass runs
    inside a one-iteration ``prange`` so that numba compiles it as a parallel region
    (non-aliasing arrays): as plain serial code the loops are ~3x slower.
    Same model as ``run_steps``; the volumetric and trial-stress sums are taken in another order
    (round-off)."""
    return _drive(True, par, sw, topo, el, mat, loads, prog, mo, bs, pl, ct)
