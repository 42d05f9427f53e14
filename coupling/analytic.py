"""Closed-form stress fields (plane strain unless ``plane="stress"``), Cartesian (n, 4) xx, yy, xy, zz.

* :func:`lame` — thick cylinder a <= r <= b under internal pressure p (Lame).
* :func:`kirsch` — infinite plate with a circular hole of radius a under remote uniaxial stress S
  along x (Kirsch); hoop stress at the hole S (1 - 2 cos 2 theta), SCF 3.
* :func:`inclusion_inside` — uniform stress inside a circular elastic inclusion in an infinite
  plate under remote stress (Sxx, Syy) (Muskhelishvili / Eshelby), with Kolosov constants
  kappa = 3 - 4 nu (plane strain) or (3 - nu)/(1 + nu) (plane stress) and Gamma = G_i / G_m:
  mean in-plane stress factor Gamma (kappa_m + 1) / (2 Gamma + kappa_i - 1), deviatoric factor
  Gamma (kappa_m + 1) / (Gamma kappa_m + 1).
* :func:`heywood_scf` — Heywood's net-section SCF of a finite-width strip with a central hole,
  converted to the gross far-field stress.
"""
from __future__ import annotations

import numpy as np

from scene.mechanics import von_mises_rows


def cartesian(srr, stt, srt, th):
    c, s = np.cos(th), np.sin(th)
    sxx = srr * c * c + stt * s * s - 2 * srt * c * s
    syy = srr * s * s + stt * c * c + 2 * srt * c * s
    sxy = (srr - stt) * c * s + srt * (c * c - s * s)
    return sxx, syy, sxy


def _szz(sxx, syy, nu, plane):
    return nu * (sxx + syy) if plane == "strain" else np.zeros_like(sxx)


def lame(xy, a, b, p, nu, plane="strain", center=(0.0, 0.0)):
    d = np.atleast_2d(xy) - np.asarray(center)
    r = np.hypot(d[:, 0], d[:, 1])
    th = np.arctan2(d[:, 1], d[:, 0])
    A = p * a * a / (b * b - a * a)
    srr, stt = A * (1 - b * b / r ** 2), A * (1 + b * b / r ** 2)
    sxx, syy, sxy = cartesian(srr, stt, 0 * r, th)
    return np.column_stack([sxx, syy, sxy, _szz(sxx, syy, nu, plane)])


def lame_polar(r, a, b, p):
    A = p * a * a / (b * b - a * a)
    return A * (1 - b * b / r ** 2), A * (1 + b * b / r ** 2)


def kirsch(xy, a, S, nu, plane="strain", center=(0.0, 0.0)):
    d = np.atleast_2d(xy) - np.asarray(center)
    r = np.hypot(d[:, 0], d[:, 1])
    th = np.arctan2(d[:, 1], d[:, 0])
    q2, q4 = (a / r) ** 2, (a / r) ** 4
    c2, s2 = np.cos(2 * th), np.sin(2 * th)
    srr = S / 2 * (1 - q2) + S / 2 * (1 - 4 * q2 + 3 * q4) * c2
    stt = S / 2 * (1 + q2) - S / 2 * (1 + 3 * q4) * c2
    srt = -S / 2 * (1 + 2 * q2 - 3 * q4) * s2
    sxx, syy, sxy = cartesian(srr, stt, srt, th)
    return np.column_stack([sxx, syy, sxy, _szz(sxx, syy, nu, plane)])


def kolosov(nu, plane="strain"):
    return 3 - 4 * nu if plane == "strain" else (3 - nu) / (1 + nu)


def inclusion_inside(Sxx, Syy, G_m, nu_m, G_i, nu_i, plane="strain"):
    """Uniform stress [xx, yy, xy, zz] inside a circular inclusion (remote Sxx, Syy, no shear)."""
    km, ki = kolosov(nu_m, plane), kolosov(nu_i, plane)
    g = G_i / G_m
    fm = g * (km + 1) / (2 * g + ki - 1)
    fd = g * (km + 1) / (g * km + 1)
    m, dv = 0.5 * (Sxx + Syy) * fm, 0.5 * (Sxx - Syy) * fd
    sxx, syy = m + dv, m - dv
    szz = nu_i * (sxx + syy) if plane == "strain" else 0.0
    return np.array([sxx, syy, 0.0, szz])


def heywood_scf(a, W):
    """Gross-stress SCF of a strip of width W with a central hole of radius a (Heywood)."""
    lam = 2 * a / W
    kn = 2 + (1 - lam) ** 3
    return kn / (1 - lam)


def linear_field(xy, coeffs):
    """(n, 4) field with component k = c[k, 0] + c[k, 1] x + c[k, 2] y."""
    xy = np.atleast_2d(xy)
    c = np.asarray(coeffs, float).reshape(4, 3)
    return c[:, 0] + xy @ c[:, 1:].T


# --------------------------------------------------------------------------- J2 material point
def j2_return3d(mat, sig, ep, de):
    """One 3D radial-return increment ``de`` (3x3) of a linearly hardening von Mises material:
    (new stress 3x3, new equivalent plastic strain)."""
    G, K, H, sy0 = mat.G, mat.K, mat.hardening.H, mat.yield_stress
    tr = sig + 2 * G * de + (K - 2 * G / 3) * np.trace(de) * np.eye(3)
    m = np.trace(tr) / 3
    s = tr - m * np.eye(3)
    q = np.sqrt(1.5 * np.sum(s * s))
    f = q - (sy0 + H * ep)
    if f > 0:
        dep = f / (3 * G + H)
        ep += dep
        s = s * (1 - 3 * G * dep / q)
    return s + m * np.eye(3), ep


def j2_path(mat, strains, plane="strain"):
    """Stress [sxx, syy, sxy, szz] along an in-plane strain path [(exx, eyy, exy), ...] of a
    material point with linear isotropic hardening: plane strain (eps_zz = 0) or plane stress
    (eps_zz iterated by the secant method until sigma_zz = 0, a reference independent of any
    plane-stress return algorithm)."""
    sig = np.zeros((3, 3))
    ep = 0.0
    e_old = np.zeros(3)
    out = []
    for e in strains:
        e = np.asarray(e, float)
        d = e - e_old
        de = np.array([[d[0], d[2], 0.0], [d[2], d[1], 0.0], [0.0, 0.0, 0.0]])
        if plane == "strain":
            sig, ep = j2_return3d(mat, sig, ep, de)
        else:
            def szz(z):
                dd = de.copy()
                dd[2, 2] = z
                return j2_return3d(mat, sig, ep, dd)

            z0, z1 = 0.0, -mat.nu / (1 - mat.nu) * (d[0] + d[1])
            f0, f1 = szz(z0)[0][2, 2], szz(z1)[0][2, 2]
            for _ in range(60):
                if f1 == f0 or abs(f1) < 1e-12 * (1 + np.abs(sig).max()):
                    break
                z0, z1, f0 = z1, z1 - f1 * (z1 - z0) / (f1 - f0), f1
                f1 = szz(z1)[0][2, 2]
            sig, ep = szz(z1)
        e_old = e
        out.append([sig[0, 0], sig[1, 1], sig[0, 1], sig[2, 2]])
    return np.array(out)


def von_mises(s):
    """Equivalent stress of [sxx, syy, sxy, szz] rows (:func:`scene.mechanics.von_mises_rows`)."""
    return von_mises_rows(np.atleast_2d(s))
