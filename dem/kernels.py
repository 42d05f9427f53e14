"""Compiled kernels of the elastic many-body DEM step (numba).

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

Passes are ``parallel=True`` even on one thread: numba then compiles the loop bodies as parallel
regions with non-aliasing arrays, which measured 1.3-3.6x faster than the same loops compiled
serially. Per-item helpers (``_vol``, ``_bond``, ``_element``) are inlined into the passes.
The hot loops index with unsigned integers (``np.uint64``): numba then leaves out the code that
wraps negative indices around (measured: the one-thread bond loop 25.1 -> 22.3 ns per element).
"""
from __future__ import annotations

import math

import numpy as np

from .gather import gather
from .jit import njit, prange
from .plastic import trial, trial_stress

# status codes returned by run_steps
OK, NONFINITE, RUNAWAY = 0, 1, 2


@njit(inline="always")
def _vol(i, kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf):
    acc = 0.0
    i = np.uint64(i)  # (unsigned indices: no wraparound code, see _pair)
    uxi = kin[i, 2]
    uyi = kin[i, 3]
    for ks in range(adj_ptr[i], adj_ptr[i + np.uint64(1)]):
        k = np.uint64(ks)
        j = np.uint64(adj_nb[k])
        ux = kin[j, 2] - uxi
        uy = kin[j, 3] - uyi
        if periodic:
            ux += dH[0, 0] * adj_o[k, 0] + dH[0, 1] * adj_o[k, 1]
            uy += dH[1, 0] * adj_o[k, 0] + dH[1, 1] * adj_o[k, 1]
        b = np.uint64(adj_b[k])
        acc += adj_f[k, 2] * adj_f[k, 0] * (bf[b, 0] * ux + bf[b, 1] * uy)
    return acc


@njit(parallel=True)
def volumetric(kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf, dm):
    """dm_i = K_eff,i dtheta_i with dtheta_i = (1/V_i) sum_j q_ij S_ij dr_ij / r0_ij.

    ``dr_ij`` is this step's relative displacement increment projected on the bond normal of
    the last bonds pass (``bf[b, 0:2]``, times the entry's sign ``adj_f[k, 0]``): exact to first
    order in the increment, no square root. ``adj_f[k, 2]`` holds K_eff,i q_ij S_ij / (V_i r0_ij);
    ``adj_o`` the signed periodic image of the neighbour."""
    for i in prange(kin.shape[0]):
        dm[i] = _vol(i, kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf)


@njit(inline="always")
def _bond(b, kin, bi, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work):
    b = np.uint64(b)  # (unsigned indices: no negative-index wraparound code, see _pair)
    i = np.uint64(bi[b])
    return _pair(b, np.uint64(bj[b]), kin[i, 0], kin[i, 1], kin[i, 2], kin[i, 3], kin[i, 4], dm[i], kin, sh, H, dH,
                 periodic, bcon, dm, shear_scale, bst, bf, track_work)


@njit(inline="always")
def _pair(b, j, xi, yi, uxi, uyi, ti, dmi, kin, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work):
    """The pair law of bond b = (i, j), given the i end's position, increments and dm; returns
    (work increment, |f|_1, normal, force on i). ``b`` and ``j`` are unsigned (np.uint64): numba
    then indexes without the code that wraps negative indices around (~10 % of this loop)."""
    dx = kin[j, 0] - xi
    dy = kin[j, 1] - yi
    ux = kin[j, 2] - uxi
    uy = kin[j, 3] - uyi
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
    dr = r - bst[b, 0]
    # relative shear displacement with both rotations removed
    ds = -ey * ux + ex * uy - ti * bcon[b, 3] - kin[j, 4] * bcon[b, 4]
    a = bcon[b, 0]
    s_old = bst[b, 1]
    t_old = bst[b, 2]
    s_new = s_old + a * (dr + bcon[b, 1] * dmi + bcon[b, 2] * dm[j])
    t_new = t_old + shear_scale * a * ds
    bst[b, 0] = r
    bst[b, 1] = s_new
    bst[b, 2] = t_new
    st = bcon[b, 5]
    work = 0.0
    if track_work:
        work = st * (0.5 * (s_old + s_new) * dr + 0.5 * (t_old + t_new) * ds)
    bfx = st * (s_new * ex - t_new * ey)
    bfy = st * (s_new * ey + t_new * ex)
    bf[b, 0] = ex
    bf[b, 1] = ey
    bf[b, 2] = bfx
    bf[b, 3] = bfy
    return work, abs(bfx) + abs(bfy), ex, ey, bfx, bfy


@njit(parallel=True)
def bonds(kin, bi, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work):
    """Incremental pair law per bond; returns (internal work increment, sum of |f|_1).

    ``bcon[b]`` = [1/(a_i + a_j), q_i cG_i, q_j cG_j, q_i, q_j, S_t]; ``bst[b]`` = [r_prev, sigma,
    tau] (updated); ``bf[b]`` = [nx, ny, fx, fy] (written: normal from i to j, force on i)."""
    work = 0.0
    fsum = 0.0
    for b in prange(bi.shape[0]):
        w, fs, _, _, _, _ = _bond(b, kin, bi, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf,
                                  track_work)
        work += w
        fsum += fs
    return work, fsum


@njit(inline="always")
def _element(i, adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, lagged, m_prev, dm,
             fext, load, inv_m, inv_J, fixmask, damp_local, damp_visc, dt, A, affine,
             kin, vel, s, f, max_step, plastic, szz_pl, pl, diag):
    Fx, Fy, M, sxx, syy, sxy = gather(i, adj_ptr, adj_b, adj_f, bf, Vinv, plastic, pl)
    Fx += fext[i, 0] * load
    Fy += fext[i, 1] * load
    vi = Vinv[i]
    # out-of-plane stress (15): plane strain d szz = nu (d sxx + d syy) (of the corrected stress
    # in plastic scenes); plane stress szz = 0; a yielding element: the returned value of (22)
    if plastic and pl[1][i] < 1.0:
        szz = szz_pl[i]
    else:
        szz = s[i, 3] + nuzz[i] * ((sxx - s[i, 0]) + (syy - s[i, 1]))
    if lagged:
        m_new = (sxx + syy + szz) * (1.0 / 3.0)
        dm[i] = m_new - m_prev[i]
        m_prev[i] = m_new
    s[i, 0] = sxx
    s[i, 1] = syy
    s[i, 2] = sxy
    s[i, 3] = szz
    fixm = fixmask[i]
    vx = vel[i, 0]
    vy = vel[i, 1]
    wi = vel[i, 2]
    vx0 = vx
    vy0 = vy
    w0 = wi
    im = inv_m[i]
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
        if fixm & 1 == 0:
            ub += abs(Fx)
            vx += dt * (Fx * im - damp_visc * vx)
        if fixm & 2 == 0:
            ub += abs(Fy)
            vy += dt * (Fy * im - damp_visc * vy)
        if fixm & 4 == 0:
            wi += dt * (M * inv_J[i] - damp_visc * wi)
    vel[i, 0] = vx
    vel[i, 1] = vy
    vel[i, 2] = wi
    vel[i, 3] += dt * wi
    ddx = dt * vx
    ddy = dt * vy
    bad = 0
    if not (abs(ddx) < max_step and abs(ddy) < max_step):
        bad = 1
    if affine:
        ddx += A[0, 0] * kin[i, 0] + A[0, 1] * kin[i, 1]
        ddy += A[1, 0] * kin[i, 0] + A[1, 1] * kin[i, 1]
    kin[i, 0] += ddx
    kin[i, 1] += ddy
    kin[i, 2] = ddx
    kin[i, 3] = ddy
    kin[i, 4] = dt * wi
    if not diag:  # the diagnostics below cost six divisions: only on the steps that report them
        return bad, ub, 0.0, 0.0, 0.0, 0.0, 0.0
    # kinetic energy at the full step: velocities averaged over the two half steps
    ax = 0.5 * (vx + vx0)
    ay = 0.5 * (vy + vy0)
    aw = 0.5 * (wi + w0)
    ekin = 0.5 * ((ax * ax + ay * ay) / im + aw * aw / inv_J[i])
    return bad, ub, ekin, sxx / vi, syy / vi, sxy / vi, szz / vi


@njit(parallel=True)
def elements(adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, lagged, m_prev, dm,
             fext, load, inv_m, inv_J, fixmask, damp_local, damp_visc, dt, A, affine,
             kin, vel, s, f, max_step, plastic, szz_pl, pl, diag, incr):
    """Gather forces, moments and the average stress; integrate (leapfrog).

    ``bf[b]`` = [nx, ny, fx, fy] of bond b (from its i to its j; force on i), used with the
    entry's sign ``adj_f[k, 0]`` and the element's ``q = adj_f[k, 1]``. ``kin[i]`` = [x, y, dux,
    duy, dtheta] (positions updated, increments of this step written), ``vel[i]`` = [vx, vy,
    omega, theta]. ``A`` is the affine remap of the periodic cell for this step (used when
    ``affine``): every position moves by ``A x`` in addition to ``dt v``. Returns (number of
    runaway or non-finite elements, unbalanced force |F|_1 over free DOFs, kinetic energy,
    volume-weighted stress sums xx, yy, xy, zz, and when ``incr`` the largest displacement and
    rotation increments max(|dux| + |duy|), max |dtheta|)."""
    bad = 0
    unbal = 0.0
    ekin = 0.0
    vsxx = 0.0
    vsyy = 0.0
    vsxy = 0.0
    vszz = 0.0
    umax = 0.0
    tmax = 0.0
    for ie in prange(kin.shape[0]):
        i = np.uint64(ie)
        r = _element(i, adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, lagged, m_prev, dm, fext, load, inv_m,
                     inv_J, fixmask, damp_local, damp_visc, dt, A, affine, kin, vel, s, f, max_step,
                     plastic, szz_pl, pl, diag)
        bad += r[0]
        unbal += r[1]
        ekin += r[2]
        vsxx += r[3]
        vsyy += r[4]
        vsxy += r[5]
        vszz += r[6]
        if incr:
            umax = max(umax, abs(kin[i, 2]) + abs(kin[i, 3]))
            tmax = max(tmax, abs(kin[i, 4]))
    return bad, unbal, ekin, vsxx, vsyy, vsxy, vszz, umax, tmax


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
def prescribe(vel, p_elem, p_comp, p_val, p_kind, f_now, f_next, f_mid, dt):
    """Set the velocities of prescribed DOFs for the step t -> t + dt.

    kind 0: displacement u = val * f(t); kind 1: velocity v = val * f(t); kind 2: fixed (0).
    comp 0/1: x/y translation, 2: rotation."""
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
def _step_cell(t, dt, prog_t, prog_f, prog_E, E_free, free_C, out, L0, H_prev, H, Hn, dH, A):
    """Load factors and periodic-cell matrices of the step t -> t + dt (updates H_prev).

    ``prog_E[k]`` is the macroscopic strain [exx, eyy, exy] of the periodic cell at ``prog_t[k]``
    (piecewise linear in time, each component on its own). Mixed control: a component c with
    ``free_C[c, c] > 0`` is stress-free. Its strain
    ``E_free[c]`` follows the prescribed increment through the elastic coupling
    (``free_C[c, p] = -C_cp / C_cc``, p prescribed) and is servo-corrected by the last macro
    stress, ``-S_c / C_cc`` (a fixed-point iteration that converges since the elastic C_cc is at
    least the tangent stiffness)."""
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
            E_free[c] -= out[4 + c] / free_C[c, c]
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
def _finish_step(t, out, work, fsum, bad, unbal, ekin, vsxx, vsyy, vsxy, vszz, vol, stop_ratio, step, diag):
    """Write the step's report into ``out`` (energy and macro stress only on ``diag`` steps)
    and return its status (-1: converged)."""
    ratio = unbal / fsum if fsum > 0.0 else 0.0
    out[0] = t
    out[1] = ratio
    out[3] = work
    if diag:
        out[2] = ekin
        out[4] = vsxx / vol
        out[5] = vsyy / vol
        out[6] = vsxy / vol
        out[7] = vszz / vol
    if bad > 0:
        return RUNAWAY
    if not (ekin < 1e300):
        return NONFINITE
    if stop_ratio > 0.0 and ratio < stop_ratio and step > 0:  # >= 2 steps at the held load
        return -1  # converged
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
            smax = max(smax, abs(bst[b, 1]) + abs(bst[b, 2]))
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


@njit(parallel=True)
def run_steps(nsteps, t0, dt, prog_t, prog_f, lagged, many_body, track_work,
              adj_ptr, adj_b, adj_nb, adj_f, adj_o, bi, bj, sh, bcon, periodic,
              Vinv, inv_m, inv_J, nuzz, shear_scale, fext, fixmask,
              p_elem, p_comp, p_val, p_kind,
              prog_E, E_free, free_C, L0, H_prev,
              damp_local, damp_visc, max_step, stop_ratio,
              kin, vel, s, f, m_prev, dm, bst, bf, out,
              plastic, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, kskip, kmax):
    """Advance ``nsteps`` steps from time ``t0`` with the three parallel passes (four in plastic
    scenes: the trial pass of :mod:`dem.plastic` follows the bonds pass, except on steps where
    the bound of :func:`dem.plastic.skip_bounds` proves that no element can yield; the element
    pass applies the matched correction while it gathers).

    Returns (status, number of bad elements, steps done, steps that ran the trial). ``out`` receives [time,
    unbalanced-force ratio, kinetic energy, internal work increment, Sxx, Syy, Sxy, Szz (volume
    averages)]. Stops early when ``stop_ratio > 0`` and the unbalanced-force ratio falls below it."""
    H = np.empty((2, 2))
    Hn = np.empty((2, 2))
    dH = np.empty((2, 2))
    A = np.zeros((2, 2))
    t = t0
    work = 0.0
    vol = 0.0
    for i in range(Vinv.shape[0]):
        vol += 1.0 / Vinv[i]
    lag = lagged and many_body
    servo = free_C.max() > 0.0
    finish = False
    n = Vinv.shape[0]
    skip_ok = plastic and kskip.shape[0] == n  # (empty kskip: the scene cannot skip)
    marg = np.zeros(n if skip_ok else 0)
    kap = np.zeros(5)
    gsum = np.zeros(5)
    armed = False
    smax = -1.0
    umax = 0.0
    tmax = 0.0
    ntrial = 0
    for step in range(nsteps):
        f_now, f_next, f_mid = _step_cell(t, dt, prog_t, prog_f, prog_E, E_free, free_C, out, L0, H_prev, H,
                                              Hn, dH, A)
        prescribe(vel, p_elem, p_comp, p_val, p_kind, f_now, f_next, f_mid, dt)
        # energy and macro stress: on the last step, or every step for the servo / energy tracking
        diag = step == nsteps - 1 or servo or track_work or finish
        ny = 0
        full = plastic
        if skip_ok and step > 0:  # (before the bonds pass: the bound starts from the bond stresses of now)
            full, smax = _skip_step(armed, smax, umax, tmax, gsum, kap, kmax, bst)
        if many_body and not lagged:
            volumetric(kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf, dm)
        wk, fsum = bonds(kin, bi, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work)
        work += wk
        if full:
            ny = trial(adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi,
                       mt, sint_tr, szz_pl, marg)
            ntrial += 1
            if skip_ok:
                armed = _skip_arm(ny, marg, kskip, kap, gsum)
                if ny > 0:
                    smax = -1.0
        # no element yields: the element pass needs no correction (the trial is the answer)
        r = elements(adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, lag, m_prev, dm, fext, f_now, inv_m,
                     inv_J, fixmask, damp_local, damp_visc, dt, A, periodic, kin, vel, s, f, max_step,
                     plastic and ny > 0, szz_pl, (adj_nb, Mi, mt, bcon, bst), diag, skip_ok)
        umax = r[7]  # the increments the next step's bonds will see
        tmax = r[8]
        t += dt
        st = _finish_step(t, out, work, fsum, r[0], r[1], r[2], r[3], r[4], r[5], r[6], vol,
                          stop_ratio, step, diag)
        if st != OK and st != -1:
            return st, r[0], step + 1, ntrial
        if st == -1 or finish:
            if diag:  # converged (the reporting step after convergence ends the call too)
                return OK, 0, step + 1, ntrial
            finish = True  # converged: one more step that also reports energy and macro stress
    return OK, 0, nsteps, ntrial


@njit(inline="always")
def _trial_of(e, ax, ay, axy, acc, tp):
    """Return map (:func:`dem.plastic.trial_stress`) of element e from its summed trial stress
    (before the 1/V: the i-end sums ``ax, ay, axy`` plus ``acc[e]``, which is zeroed for the
    next step); returns 1 if it yields."""
    Vinv, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, marg = tp
    vi = Vinv[e]
    trial_stress(e, (acc[e, 0] + ax) * vi, (acc[e, 1] + ay) * vi, (acc[e, 2] + axy) * vi, nuzz, s, mat_id, hcode,
                 hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, marg)
    acc[e, 0] = 0.0
    acc[e, 1] = 0.0
    acc[e, 2] = 0.0
    return 1 if Mi[e] < 1.0 else 0


@njit(inline="always")
def _bond_loop(bptr, kin, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf, track_work, plastic, acc, tp):
    """The one-thread bond loop, element by element over the bonds it is the i of (``bptr``;
    bonds sorted by i), the i end read once: (internal work, sum of |f|_1, number of yielding
    elements).

    In plastic scenes it also sums each bond's share (q / V) n (x) f of the trial average stress
    (5) into its elements (the i end in registers, the j end into ``acc``) and runs element e's
    return map right after its bonds: all bonds of e have i <= e, so e is complete then. No
    second gather of the bond forces, no separate trial loop."""
    work = 0.0
    fsum = 0.0
    ny = 0
    for e in range(kin.shape[0]):
        xi = kin[e, 0]
        yi = kin[e, 1]
        uxi = kin[e, 2]
        uyi = kin[e, 3]
        ti = kin[e, 4]
        dmi = dm[e]
        fe = 0.0
        ax = 0.0
        ay = 0.0
        axy = 0.0
        for bs in range(bptr[e], bptr[e + 1]):
            b = np.uint64(bs)
            j = np.uint64(bj[b])
            w, fs, ex, ey, fx, fy = _pair(b, j, xi, yi, uxi, uyi, ti, dmi, kin, sh, H, dH, periodic, bcon, dm,
                                          shear_scale, bst, bf, track_work)
            work += w
            fe += fs
            if plastic:
                pxx = ex * fx
                pyy = ey * fy
                pxy = 0.5 * (ex * fy + ey * fx)
                qi = bcon[b, 3]
                qj = bcon[b, 4]
                ax += qi * pxx
                ay += qi * pyy
                axy += qi * pxy
                acc[j, 0] += qj * pxx
                acc[j, 1] += qj * pyy
                acc[j, 2] += qj * pxy
        fsum += fe
        if plastic:
            ny += _trial_of(e, ax, ay, axy, acc, tp)
    return work, fsum, ny


@njit(parallel=True)
def run_steps_serial(nsteps, t0, dt, prog_t, prog_f, lagged, many_body, track_work,
                     adj_ptr, adj_b, adj_nb, adj_f, adj_o, bi, bj, sh, bcon, periodic,
                     Vinv, inv_m, inv_J, nuzz, shear_scale, fext, fixmask,
                     p_elem, p_comp, p_val, p_kind,
                     prog_E, E_free, free_C, L0, H_prev,
                     damp_local, damp_visc, max_step, stop_ratio,
                     kin, vel, s, f, m_prev, dm, bst, bf, out,
                     plastic, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, bptr,
                     adj_mid, dm_ready, kskip, kmax):
    """``run_steps`` on one thread with the volumetric pass replaced by a scatter and, in plastic
    scenes, the trial pass fused into the bond loop (:func:`_bond_loop`) and skipped on steps
    where the bound of :func:`dem.plastic.skip_bounds` proves that no element can yield
    (non-periodic scenes, stable scheme; returns the number of steps that ran the trial as a
    fourth value).

    As each element moves, each of its bonds whose other end has moved already (the element is
    the bond's j, ``adj_ptr[i] .. adj_mid[i]-1``) adds its share of the next step's volumetric
    term to both ends; serial code may scatter, and the data are in cache. ``dm`` leaves holding
    the next step's term (``dm`` and ``nxt`` swap roles each step); ``dm_ready`` says it does on
    entry (otherwise the first step gathers, like ``volumetric``), so that results do not depend
    on how a run is cut into calls. The loops run inside a one-iteration ``prange`` so that numba
    compiles them as a parallel region (non-aliasing arrays): as plain serial code they are ~3x
    slower.
    Same model as ``run_steps``; the volumetric and trial-stress sums are taken in another order
    (round-off)."""
    res = np.zeros(4, dtype=np.int64)  # status, bad elements, steps done, steps with a trial
    n = Vinv.shape[0]
    nxt = np.zeros(n)
    acc = np.zeros((n if plastic else 0, 3))
    # skipping the trial where nothing can yield (dem.plastic, skip_bounds): margins of the last
    # trial, the largest K_i / margin per term, and the bound's terms summed since that trial
    skip_ok = plastic and kskip.shape[0] == n  # (empty kskip: the scene cannot skip)
    marg = np.zeros(n if skip_ok else 0)
    tp = (Vinv, nuzz, s, mat_id, hcode, hpar, G3, Ey, pstress, ep, Mi, mt, sint_tr, szz_pl, marg)
    kap = np.zeros(5)
    gsum = np.zeros(5)
    dm0 = dm
    for _c in prange(1):
        H = np.empty((2, 2))
        Hn = np.empty((2, 2))
        dH = np.empty((2, 2))
        dHn = np.empty((2, 2))
        A = np.zeros((2, 2))
        t = t0
        work = 0.0
        vol = 0.0
        for i in range(n):
            vol += 1.0 / Vinv[i]
        lag = lagged and many_body
        stable = many_body and not lagged
        servo = free_C.max() > 0.0
        finish = False
        res[0] = OK
        res[2] = nsteps
        smax = -1.0
        umax = 0.0
        tmax = 0.0
        armed = False
        swapped = False
        for step in range(nsteps):
            f_now, f_next, f_mid = _step_cell(t, dt, prog_t, prog_f, prog_E, E_free, free_C, out, L0, H_prev, H,
                                              Hn, dH, A)
            for a in range(2):
                for c in range(2):
                    dHn[a, c] = Hn[a, c] - H[a, c]
            prescribe(vel, p_elem, p_comp, p_val, p_kind, f_now, f_next, f_mid, dt)
            diag = step == nsteps - 1 or servo or track_work or finish
            if stable and step == 0 and not dm_ready:
                for i in range(n):
                    dm[i] = _vol(i, kin, adj_ptr, adj_b, adj_nb, adj_f, adj_o, dH, periodic, bf)
            full = plastic
            if skip_ok and step > 0:
                full, smax = _skip_step(armed, smax, umax, tmax, gsum, kap, kmax, bst)
            # the bond loop (and, in plastic scenes where an element may yield, the trial stress
            # and return map), compiled with the switches as constants in the common cases
            if periodic or track_work:
                w, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, periodic, bcon, dm, shear_scale, bst, bf,
                                         track_work, full, acc, tp)
                work += w
            elif full:
                _, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, False, bcon, dm, shear_scale, bst, bf,
                                         False, True, acc, tp)
            else:
                _, fsum, ny = _bond_loop(bptr, kin, bj, sh, H, dH, False, bcon, dm, shear_scale, bst, bf,
                                         False, False, acc, tp)
            # no element yields: the element pass needs no correction (the trial is the answer)
            corr = plastic and ny > 0
            if full:
                res[3] += 1
                if skip_ok:
                    armed = _skip_arm(ny, marg, kskip, kap, gsum)
                    if ny > 0:  # corrections change the bond stresses: S unknown
                        smax = -1.0
            umax = 0.0
            tmax = 0.0
            bad = 0
            unbal = 0.0
            ekin = 0.0
            vsxx = 0.0
            vsyy = 0.0
            vsxy = 0.0
            vszz = 0.0
            for ie in range(n):
                i = np.uint64(ie)  # (unsigned: no wraparound code)
                r = _element(i, adj_ptr, adj_b, adj_f, bf, Vinv, nuzz, lag, m_prev, dm, fext, f_now,
                             inv_m, inv_J, fixmask, damp_local, damp_visc, dt, A, periodic, kin, vel, s, f,
                             max_step, corr, szz_pl, (adj_nb, Mi, mt, bcon, bst), diag)
                bad += r[0]
                unbal += r[1]
                ekin += r[2]
                vsxx += r[3]
                vsyy += r[4]
                vsxy += r[5]
                vszz += r[6]
                if skip_ok:
                    umax = max(umax, abs(kin[i, 2]) + abs(kin[i, 3]))
                    tmax = max(tmax, abs(kin[i, 4]))
                if stable:
                    # the next step's volumetric term, once per bond at its j end (its i moved
                    # earlier): both ends add w n . (du_j - du_i + dH_next s)
                    uxi = kin[i, 2]
                    uyi = kin[i, 3]
                    own = 0.0
                    for ks in range(adj_ptr[i], adj_mid[i]):
                        k = np.uint64(ks)
                        b = np.uint64(adj_b[k])
                        o = np.uint64(adj_nb[k])
                        px = uxi - kin[o, 2]
                        py = uyi - kin[o, 3]
                        if periodic:  # (adj_o: the image of the neighbour, here -s)
                            px -= dHn[0, 0] * adj_o[k, 0] + dHn[0, 1] * adj_o[k, 1]
                            py -= dHn[1, 0] * adj_o[k, 0] + dHn[1, 1] * adj_o[k, 1]
                        proj = bf[b, 0] * px + bf[b, 1] * py
                        own += adj_f[k, 2] * proj
                        nxt[o] += adj_f[k, 3] * proj
                    nxt[i] = own  # (its first write this step: later elements add to it)
            if stable:
                dm, nxt = nxt, dm
                swapped = not swapped
            t += dt
            st = _finish_step(t, out, work, fsum, bad, unbal, ekin, vsxx, vsyy, vsxy, vszz, vol,
                              stop_ratio, step, diag)
            if st != OK and st != -1:
                res[0] = st
                res[1] = bad
                res[2] = step + 1
                break
            if st == -1 or finish:
                if diag:  # converged (the reporting step after convergence ends the call too)
                    res[0] = OK
                    res[2] = step + 1
                    break
                finish = True  # converged: one more step that also reports energy and macro stress
        if swapped:  # (dm and nxt swapped an odd number of times)
            dm0[:] = dm
    return res[0], res[1], res[2], res[3]
