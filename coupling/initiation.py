"""Failure initiation from an elastic FEM solution: the load factor at which a fracture criterion is
first met, evaluated at given points (issue 13, "FEM side (coupling)").

An elastic solution is linear in the load factor ``lam``: the stress at a point is ``lam * s1`` with
``s1`` the stress at unit load. Every criterion of :mod:`scene.fracture` (HMH, Drucker-Prager (24),
Mohr-Coulomb with or without its tension cut-off) is a ratio ``f`` positively homogeneous of degree
one in the stress, ``f(l s) = l f(s)`` for ``l > 0`` (this module checks it on the stresses it is
given), so the criterion is met at a point at ``lam = 1 / f(s1)`` (never where ``f(s1) <= 0``) and
first met at

    lam_init = min over points of 1 / f(s1(point)).

The points are where the DEM evaluates its criterion: the contact points ``x_i + q_i n`` of the bonds
of the first pair layer at a surface (``benchmarks.cases_fracture.first_layer_points`` builds them
from a packing; this module never needs the DEM). The out-of-plane stress is the FEM's own (its
``szz`` column: ``nu (sxx + syy)`` in plane strain, 0 in plane stress).

The stress at a point is :meth:`fem.FemResult.element_stress_at` by default: the stress of the
element holding the point alone (its quadrature stresses fitted linearly, exact for P2 displacements
on straight elements). It is local: a peak next to a free surface is not smoothed by neighbours,
and the value does not depend on the L2 projection's treatment of the whole mesh (the continuous
projection, :meth:`~fem.FemResult.stress_at`, ``field="projected"``, is the alternative; the tests
measure both at the Kirsch hole). Points where the element fit has no value (outside the straight
mesh, e.g. a lattice staircase poking out, or where skfem's inverse mapping fails on a curved
element) take :func:`coupling.fem_to_dem`'s value (the projected stress, at the closest point of the
mesh boundary when outside); how many did is reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .transfer import fem_to_dem

FIELDS = ("element", "projected")


@dataclass(frozen=True)
class Initiation:
    """The predicted failure initiation (see the module docstring).

    ``factor``: the load factor ``lam_init`` at which the criterion is first met (inf: never);
    ``index``, ``point`` (m): the point where it is met first (-1 and NaN when never); ``ratio``
    (n,): the criterion ratio ``f`` of each point at unit load (``factor = 1 / ratio.max()``);
    ``stress`` (n, 4): the stress at unit load, Pa, columns sxx, syy, sxy, szz (the FEM's order);
    ``unit_factor``: the FEM result's load factor that was divided out; ``n_fallback``: points
    whose stress is :func:`coupling.fem_to_dem`'s (no element value there)."""

    factor: float
    index: int
    point: np.ndarray
    ratio: np.ndarray
    stress: np.ndarray
    unit_factor: float
    n_fallback: int

    def factors(self) -> np.ndarray:
        """Per point, the load factor at which the criterion is met there (inf: never)."""
        from scene.fracture import factor_of_ratio

        return factor_of_ratio(self.ratio)


def check_homogeneous(criterion, stress, rtol: float = 1e-12) -> float:
    """The largest relative departure of ``f(2 s)`` from ``2 f(s)`` and of ``f(s / 2)`` from
    ``f(s) / 2`` over the stresses ``stress`` (n, 4: sxx, syy, sxy, szz), relative to the largest
    ``|f|``; raises ValueError above ``rtol`` (the prediction ``1 / f`` would be wrong)."""
    return _homogeneity(criterion, np.asarray(stress, float), rtol)[0]


def _homogeneity(criterion, s, rtol: float = 1e-12):
    """(the departure of :func:`check_homogeneous`, raising above ``rtol``; the ratios f(s))."""
    f = _ratio(criterion, s)
    scale = max(float(np.max(np.abs(f))), 1e-300)
    err = max(float(np.max(np.abs(_ratio(criterion, 2.0 * s) - 2.0 * f))),
              float(np.max(np.abs(_ratio(criterion, 0.5 * s) - 0.5 * f)))) / scale
    if err > rtol:
        raise ValueError(f"criterion {criterion.describe()!r} is not positively homogeneous of degree one in the "
                         f"stress (relative departure {err:.3g} > {rtol:g}): its first-break factor is not 1 / f")
    return err, f


def _ratio(criterion, s):
    """The criterion ratio of stresses (n, 4) in the FEM's column order sxx, syy, sxy, szz."""
    return np.asarray(criterion.value(s[:, 0], s[:, 1], s[:, 3], s[:, 2]), float).reshape(len(s))


def initiation_from_stress(stress, criterion, points=None, unit_factor: float = 1.0, n_fallback: int = 0) -> Initiation:
    """The initiation factor from the stress at the points at load factor ``unit_factor``
    (``stress`` (n, 4): sxx, syy, sxy, szz, Pa; ``points`` (n, 2) only labels the result)."""
    s = np.asarray(stress, float)
    if s.ndim != 2 or s.shape[1] != 4 or len(s) == 0:
        raise ValueError(f"stress must have shape (n, 4) with n >= 1, got {s.shape}")
    if not np.isfinite(s).all():
        bad = np.flatnonzero(~np.isfinite(s).all(axis=1))
        raise ValueError(f"{len(bad)} of {len(s)} points have no finite stress (first: index {bad[0]})")
    uf = float(unit_factor)
    if not (np.isfinite(uf) and uf > 0.0):
        raise ValueError(f"unit_factor must be a finite number > 0, got {unit_factor!r}")
    s1 = s / uf
    f = _homogeneity(criterion, s1)[1]
    pts = np.full((len(s), 2), np.nan) if points is None else np.asarray(points, float).reshape(len(s), 2)
    k = int(np.argmax(f))
    if not f[k] > 0.0:
        return Initiation(float("inf"), -1, np.full(2, np.nan), f, s1, uf, int(n_fallback))
    return Initiation(float(1.0 / f[k]), k, pts[k].copy(), f, s1, uf, int(n_fallback))


def initiation_factor(result, criterion, points, field: str = "element", unit_factor: float | None = None
                      ) -> Initiation:
    """The load factor at which ``criterion`` (a :class:`scene.fracture.Criterion`) is first met
    at ``points`` (n, 2, m) in the elastic FEM solution ``result`` (a :class:`fem.FemResult`).

    ``field``: ``"element"`` (default, :meth:`~fem.FemResult.element_stress_at`) or ``"projected"``
    (:meth:`~fem.FemResult.stress_at`); see the module docstring. ``unit_factor``: the load factor
    of ``result``'s stress (default: the factor of its last increment, ``history[-1]["factor"]``,
    which a linear scene's solution is computed at)."""
    if field not in FIELDS:
        raise ValueError(f"field must be one of {FIELDS}, got {field!r}")
    pts = np.atleast_2d(np.asarray(points, float))
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise ValueError(f"points must have shape (n, 2) with n >= 1, got {np.shape(points)}")
    if unit_factor is None:
        unit_factor = float(result.history[-1]["factor"])
    if field == "element":
        s = np.asarray(result.element_stress_at(pts), float)
    else:
        s = np.asarray(result.stress_at(pts), float)
    bad = ~np.isfinite(s).all(axis=1)
    if bad.any():
        s[bad] = fem_to_dem(result, pts[bad])["stress"]
    return initiation_from_stress(s, criterion, pts, unit_factor, int(bad.sum()))
