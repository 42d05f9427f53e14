"""Small-strain J2 plasticity with isotropic hardening: return mapping and consistent tangent.

State at every quadrature point (flattened to ``N`` points): plastic strain tensor components
``eps_p`` (4, N) ordered ``xx, yy, xy, zz`` (tensor shear), equivalent plastic strain ``ep`` (N,).
Stresses are (4, N) ordered ``sxx, syy, sxy, szz``; tangents are in-plane Voigt (3, 3, N)
acting on ``[exx, eyy, gxy]``.

* Plane strain: full 3D radial return with ``eps_zz = 0``; ``szz`` follows from the return.
  Tangent: ``K 1x1 + 2 G a I_dev + b N x N`` with ``a = 1 - 3 G dg / q_tr`` and
  ``b = 6 G^2 (dg / q_tr - 1 / (3 G + H'))`` (Simo & Hughes 1998, box 3.2).
* Plane stress: projected return map of Simo & Taylor (1986): ``sigma(dg)`` in the eigenbasis of
  the projector ``P``, scalar equation ``q(dg) = sigma_y(ep_n + 2/3 dg q(dg))`` (monotone in dg)
  and tangent ``E~ - (E~ n)(E~ n)^T / (n^T E~ n + beta)``, ``E~ = (C^-1 + dg P)^-1``, ``n = P sigma``,
  ``beta = 2/3 xi H' / (1 - 2/3 H' dg)``.

The plastic multiplier is found by a safeguarded scalar Newton iteration (bracketed, bisection
fallback) on ``sigma_y``/``slope`` of the hardening curve: one step for linear hardening, exact
after finitely many steps for piecewise-linear tables.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SQ32 = np.sqrt(1.5)


@dataclass
class State:
    eps_p: np.ndarray   # (4, N): xx, yy, xy (tensor), zz
    ep: np.ndarray      # (N,)
    sig: np.ndarray     # (4, N): sxx, syy, sxy, szz

    @classmethod
    def zeros(cls, n: int) -> "State":
        return cls(np.zeros((4, n)), np.zeros(n), np.zeros((4, n)))

    def copy(self) -> "State":
        return State(self.eps_p.copy(), self.ep.copy(), self.sig.copy())


def hardening_eval(materials, mid: np.ndarray):
    """Factory: ``(ep) -> (sigma_y, slope)`` for points with material indices ``mid``."""
    groups = [(k, np.nonzero(mid == k)[0], m.hardening) for k, m in enumerate(materials)
              if m.hardening is not None]

    def ev(ep):
        sy = np.full(len(mid), np.inf)
        H = np.zeros(len(mid))
        for _, idx, hd in groups:
            if len(idx):
                sy[idx] = hd.sigma_y(ep[idx])
                H[idx] = hd.slope(ep[idx])
        return sy, H

    return ev


def _scalar_newton(fun, lo, hi, x, tol_abs, max_it=80):
    """Root of a decreasing function with ``fun(lo) >= 0 >= fun(hi)`` (vectorised, bracketed)."""
    ok = np.zeros(len(x), dtype=bool)
    for _ in range(max_it):
        r, dr = fun(x)
        ok = np.abs(r) <= tol_abs
        if ok.all():
            break
        pos = r > 0
        lo = np.where(pos, x, lo)
        hi = np.where(pos, hi, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = x - r / dr
        bad = ~np.isfinite(xn) | (xn <= lo) | (xn >= hi)
        xn = np.where(bad, 0.5 * (lo + hi), xn)
        step_small = np.abs(xn - x) <= 1e-15 * np.maximum(np.abs(x), 1e-300)
        x = np.where(ok, x, xn)
        if np.all(ok | step_small):
            ok = ok | step_small
            break
    return x, ok


def make_law(scene, mat_flat: np.ndarray, plane: str | None = None):
    """Factory: the J2 stress update ``update(eps, state_n) -> (sig, D, state, ok)`` for points of
    material indices ``mat_flat`` under ``scene.physics.plane``; ``eps`` is Voigt (3, N)."""
    mats = scene.materials
    G = np.array([m.G for m in mats])[mat_flat]
    K = np.array([m.K for m in mats])[mat_flat]
    E = np.array([m.E for m in mats])[mat_flat]
    nu = np.array([m.nu for m in mats])[mat_flat]
    can_yield = np.array([m.plastic and scene.plastic for m in mats])[mat_flat]
    hard = hardening_eval(mats, mat_flat)
    if (plane or scene.physics.plane) == "stress":
        return _plane_stress_law(G, E, nu, can_yield, hard)
    return _plane_strain_law(G, K, can_yield, hard)


def _plane_strain_law(G, K, can_yield, hard):
    def update(eps, st: State):
        """``eps`` (3, N) Voigt in-plane strain, or (4, N) with the total ``eps_zz`` appended."""
        pxx, pyy, pxy, pzz = st.eps_p
        ezz_tot = eps[3] if len(eps) == 4 else 0.0     # optional total eps_zz (default: plane strain)
        exx, eyy, exy, ezz = eps[0] - pxx, eps[1] - pyy, 0.5 * eps[2] - pxy, ezz_tot - pzz
        tr = exx + eyy + ezz
        dxx, dyy, dzz, dxy = exx - tr / 3, eyy - tr / 3, ezz - tr / 3, exy
        sxx, syy, szz, sxy = 2 * G * dxx, 2 * G * dyy, 2 * G * dzz, 2 * G * dxy
        nrm = np.sqrt(sxx ** 2 + syy ** 2 + szz ** 2 + 2 * sxy ** 2)
        q = SQ32 * nrm
        sy, H = hard(st.ep)
        yl = can_yield & (q - sy > 1e-12 * sy)
        ok = True
        a = np.ones_like(q)
        b = np.zeros_like(q)
        dg = np.zeros_like(q)
        new_p, new_ep = st.eps_p.copy(), st.ep.copy()
        if yl.any():
            i = np.nonzero(yl)[0]
            Gi, qi, epi = G[i], q[i], st.ep[i]
            sub = _sub_hard(hard, i, len(q))

            def g(x):
                s, h = sub(epi + x)
                return qi - 3 * Gi * x - s, -3 * Gi - h

            x0 = (qi - sy[i]) / (3 * Gi + H[i])
            x, conv = _scalar_newton(g, np.zeros_like(qi), qi / (3 * Gi), np.clip(x0, 0, qi / (3 * Gi)),
                                     1e-14 * sy[i])
            ok = bool(conv.all())
            _, Hn = sub(epi + x)
            dg[i] = x
            a[i] = 1 - 3 * Gi * x / qi
            b[i] = 6 * Gi ** 2 * (x / qi - 1 / (3 * Gi + Hn))
            f = SQ32 * x / nrm[i]                  # dg sqrt(3/2) N, N = s / |s|
            new_p[0, i] += f * sxx[i]
            new_p[1, i] += f * syy[i]
            new_p[2, i] += f * sxy[i]
            new_p[3, i] += f * szz[i]
            new_ep[i] += x
        with np.errstate(invalid="ignore", divide="ignore"):
            inv = np.where(nrm > 0, 1.0 / nrm, 0.0)
        Nxx, Nyy, Nxy = sxx * inv, syy * inv, sxy * inv
        ptr = K * tr
        sig = np.array([a * sxx + ptr, a * syy + ptr, a * sxy, a * szz + ptr])
        D = np.empty((3, 3, len(q)))
        D[0, 0] = K + 4 * G * a / 3 + b * Nxx ** 2
        D[1, 1] = K + 4 * G * a / 3 + b * Nyy ** 2
        D[0, 1] = D[1, 0] = K - 2 * G * a / 3 + b * Nxx * Nyy
        D[0, 2] = D[2, 0] = b * Nxx * Nxy
        D[1, 2] = D[2, 1] = b * Nyy * Nxy
        D[2, 2] = G * a + b * Nxy ** 2
        return sig, D, State(new_p, new_ep, sig), ok

    return update


def _sub_hard(hard, idx, n):
    """Hardening restricted to the points ``idx``."""
    def f(ep_sub):
        ep = np.zeros(n)
        ep[idx] = ep_sub
        sy, H = hard(ep)
        return sy[idx], H[idx]
    return f


_P = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, 0.0], [0.0, 0.0, 6.0]]) / 3.0


def _plane_stress_law(G, E, nu, can_yield, hard):
    c = E / (1 - nu ** 2)
    c1 = E / (3 * (1 - nu))
    Ce = np.zeros((3, 3, len(G)))
    Ce[0, 0] = Ce[1, 1] = c
    Ce[0, 1] = Ce[1, 0] = c * nu
    Ce[2, 2] = G

    def update(eps, st: State):
        pxx, pyy, pxy, _ = st.eps_p
        e0, e1, e2 = eps[0] - pxx, eps[1] - pyy, eps[2] - 2 * pxy
        sxx, syy, sxy = c * (e0 + nu * e1), c * (nu * e0 + e1), G * e2
        q = np.sqrt(sxx ** 2 + syy ** 2 - sxx * syy + 3 * sxy ** 2)
        sy, H = hard(st.ep)
        yl = can_yield & (q - sy > 1e-12 * sy)
        D = Ce.copy()
        new_p, new_ep = st.eps_p.copy(), st.ep.copy()
        ok = True
        if yl.any():
            i = np.nonzero(yl)[0]
            a1 = (sxx[i] + syy[i]) / np.sqrt(2.0)
            a2 = (syy[i] - sxx[i]) / np.sqrt(2.0)
            A1 = 0.5 * a1 ** 2
            A2 = 1.5 * a2 ** 2 + 3 * sxy[i] ** 2
            ci, Gi, epi = c1[i], G[i], st.ep[i]
            sub = _sub_hard(hard, i, len(q))

            def qf(x):
                u1, u2 = 1 + ci * x, 1 + 2 * Gi * x
                qq = np.sqrt(A1 / u1 ** 2 + A2 / u2 ** 2)
                dq = (-A1 * ci / u1 ** 3 - A2 * 2 * Gi / u2 ** 3) / qq
                return qq, dq

            def r(x):
                qq, dq = qf(x)
                s, h = sub(epi + 2.0 / 3.0 * x * qq)
                return qq - s, dq - h * 2.0 / 3.0 * (qq + x * dq)

            hi = (q[i] / sy[i] - 1) / np.minimum(ci, 2 * Gi) * (1 + 1e-12) + 1e-300
            x0 = (q[i] - sy[i]) / (3 * Gi + H[i]) / np.maximum(q[i], 1e-300) * 1.5
            x, conv = _scalar_newton(r, np.zeros_like(hi), hi, np.clip(x0, 0, hi), 1e-14 * sy[i])
            ok = bool(conv.all())
            qq, _ = qf(x)
            b1 = a1 / (1 + ci * x)
            b2 = a2 / (1 + 2 * Gi * x)
            s12 = sxy[i] / (1 + 2 * Gi * x)
            s11 = (b1 - b2) / np.sqrt(2.0)
            s22 = (b1 + b2) / np.sqrt(2.0)
            sxx[i], syy[i], sxy[i] = s11, s22, s12
            dep = 2.0 / 3.0 * x * qq
            new_ep[i] += dep
            new_p[0, i] += x * (2 * s11 - s22) / 3
            new_p[1, i] += x * (2 * s22 - s11) / 3
            new_p[2, i] += x * s12
            new_p[3, i] = -(new_p[0, i] + new_p[1, i])
            _, Hn = sub(new_ep[i])
            # consistent tangent
            Cinv = np.linalg.inv(np.moveaxis(Ce[:, :, i], 2, 0))
            Et = np.linalg.inv(Cinv + x[:, None, None] * _P[None])
            sv = np.stack([s11, s22, s12], axis=1)
            n = sv @ _P.T
            En = np.einsum("kij,kj->ki", Et, n)
            xi = np.einsum("ki,ki->k", sv, n)
            beta = 2.0 / 3.0 * xi * Hn / (1 - 2.0 / 3.0 * Hn * x)
            Dp = Et - En[:, :, None] * En[:, None, :] / (np.einsum("ki,ki->k", n, En) + beta)[:, None, None]
            D[:, :, i] = np.moveaxis(Dp, 0, 2)
        sig = np.array([sxx, syy, sxy, np.zeros_like(sxx)])
        return sig, D, State(new_p, new_ep, sig), ok

    return update
