"""Error metrics between stress fields sampled at DEM element centres.

Stress arrays are (n, 4): xx, yy, xy, zz. :func:`compare` reports, per component and for the mean
stress and the stress intensity (von Mises), the relative L2 error and the max error (both
normalised, see below), over the whole body and over the interior that excludes ``k`` layers of
surface elements (:func:`surface_layers` counts layers through the bond graph, so it works on
lattices and random packings alike).

Normalisation: the L2 error of a field f is ``sqrt(sum w (f - f_ref)^2) / sqrt(sum w f_ref^2)``,
with the denominator floored at 1 % of the reference intensity's norm (a component that is
nearly zero everywhere does not blow the ratio up); the max error is ``max |f - f_ref|``
divided by ``max |f_ref|`` with the same floor (relative to the reference intensity's max).
``all`` is the tensor error ``||sigma - sigma_ref|| / ||sigma_ref||`` (Frobenius, xy counted twice).
"""
from __future__ import annotations

import numpy as np

from scene.mechanics import mean_stress_rows, von_mises_rows

COMPONENTS = ("xx", "yy", "xy", "zz")


def mean_stress(s):
    """Mean stress of (n, 4) rows (:func:`scene.mechanics.mean_stress_rows`)."""
    return mean_stress_rows(s)


def intensity(s):
    """Stress intensity (von Mises) of (n, 4) rows (:func:`scene.mechanics.von_mises_rows`)."""
    return von_mises_rows(s)


def polar(s, xy, center=(0.0, 0.0)):
    """(srr, stt, srt) of Cartesian stresses at points ``xy`` about ``center``."""
    s = np.asarray(s)
    d = np.asarray(xy) - np.asarray(center)
    th = np.arctan2(d[:, 1], d[:, 0])
    c, sn = np.cos(th), np.sin(th)
    srr = c * c * s[:, 0] + sn * sn * s[:, 1] + 2 * c * sn * s[:, 2]
    stt = sn * sn * s[:, 0] + c * c * s[:, 1] - 2 * c * sn * s[:, 2]
    srt = (s[:, 1] - s[:, 0]) * c * sn + s[:, 2] * (c * c - sn * sn)
    return srr, stt, srt


def surface_layers(packing, max_layers=50, surface=None):
    """Layer index of every element: 0 on the surface (``packing.surface()``), 1 for their
    bonded neighbours, ... (breadth-first over bonds), capped at ``max_layers``."""
    n = packing.n
    surf = packing.surface() if surface is None else np.asarray(surface, bool)
    import scipy.sparse as sp

    A = sp.csr_matrix((np.ones(2 * packing.n_bonds), (np.concatenate([packing.bi, packing.bj]),
                                                       np.concatenate([packing.bj, packing.bi]))), shape=(n, n))
    layer = np.full(n, max_layers, dtype=np.int64)
    front = surf.copy()
    layer[front] = 0
    seen = front.copy()
    for k in range(1, max_layers):
        if not front.any():
            break
        nxt = (A @ front.astype(float)) > 0
        nxt &= ~seen
        layer[nxt] = k
        seen |= nxt
        front = nxt
    return layer


def _err(f, r, w, floor_l2, floor_max):
    d = f - r
    l2 = float(np.sqrt(np.sum(w * d * d)) / max(np.sqrt(np.sum(w * r * r)), floor_l2, 1e-300))
    mx = float(np.max(np.abs(d)) / max(np.max(np.abs(r)), floor_max, 1e-300)) if len(d) else 0.0
    return l2, mx


def compare(stress, ref, weights=None, interior=None, k_layers=None):
    """Metrics of ``stress`` against ``ref`` (both (n, 4)); rows with NaN in either are skipped
    (and counted). ``interior`` (bool mask) restricts the second set of metrics. Returns a flat
    dict ``{<set>.<field>.<l2|max>: value}`` with sets ``all`` and ``interior``."""
    s, r = np.asarray(stress, float), np.asarray(ref, float)
    w = np.ones(len(s)) if weights is None else np.asarray(weights, float)
    good = np.isfinite(s).all(axis=1) & np.isfinite(r).all(axis=1)
    out = {"n_points": int(len(s)), "n_skipped": int((~good).sum())}
    sets = {"all": good}
    if interior is not None:
        sets["interior"] = good & np.asarray(interior, bool)
        out["n_interior"] = int(sets["interior"].sum())
    if k_layers is not None:
        out["k_layers"] = int(k_layers)
    for name, m in sets.items():
        if not m.any():
            continue
        ss, rr, ww = s[m], r[m], w[m]
        ir = intensity(rr)
        fl2 = 0.01 * np.sqrt(np.sum(ww * ir * ir))
        fmx = 0.01 * np.max(np.abs(ir))
        fields = {c: (ss[:, k], rr[:, k]) for k, c in enumerate(COMPONENTS)}
        fields["mean"] = (mean_stress(ss), mean_stress(rr))
        fields["intensity"] = (intensity(ss), ir)
        for f, (a, b) in fields.items():
            l2, mx = _err(a, b, ww, fl2, fmx)
            out[f"{name}.{f}.l2"] = l2
            out[f"{name}.{f}.max"] = mx
        wt = np.array([1.0, 1.0, 2.0, 1.0])
        dd = np.sqrt(np.sum(ww[:, None] * wt * (ss - rr) ** 2))
        out[f"{name}.tensor.l2"] = float(dd / max(np.sqrt(np.sum(ww[:, None] * wt * rr ** 2)), 1e-300))
    return out
