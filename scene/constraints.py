"""Rigid-body modes a scene's boundary conditions leave free (shared by both solvers and ``check``).

A 2D body has three rigid-body motions, u(x, y) = (a - c y, b + c x): x translation (a), y
translation (b) and rotation (c). Each prescribed displacement or velocity component on a boundary
part (``fixed``: both; ``displacement``/``velocity``: the components given, whatever their value)
adds one linear condition on (a, b, c) per point of that part. The motions in the null space of
those conditions are unconstrained: a load that is not exactly self-equilibrated drives them
without bound (the DEM drifts, the FEM's stiffness matrix is singular). Tractions and pressures
constrain nothing. Periodic cells are excluded (their macro strain fixes the deformation; the
rigid translation is removed by the cell itself).
"""
from __future__ import annotations

import math

import numpy as np

from .errors import SceneError

_COMPONENTS = {"fixed": ("x", "y"), "displacement": ("ux", "uy"), "velocity": ("vx", "vy")}


def _prescribed(bc) -> tuple:
    """Which of the two components ``bc`` prescribes: a subset of ("x", "y")."""
    if bc.kind == "fixed":
        return ("x", "y")
    if bc.kind in ("displacement", "velocity"):
        names = _COMPONENTS[bc.kind]
        return tuple(c for c, key in zip(("x", "y"), names) if key in bc.values)
    return ()


def constraint_matrix(scene, samples_per_part: int = 16) -> np.ndarray:
    """Rows [1, 0, -y] (x component prescribed at (x, y)) and [0, 1, x] (y component), over points
    sampled along every constrained part, with x, y relative to the bounding-box centre and scaled
    by its size (so that the rank test is independent of units and position)."""
    g = scene.geometry
    x0, y0, x1, y1 = g.bbox
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    L = max(x1 - x0, y1 - y0, 1e-300)
    rows = []
    for bc in scene.bcs:
        comps = _prescribed(bc)
        if not comps or bc.part not in g.parts:
            continue
        part = g.parts[bc.part]
        pts = part.sample(max(part.length, 1e-300) / samples_per_part)
        for px, py in pts:
            xs, ys = (px - cx) / L, (py - cy) / L
            if "x" in comps:
                rows.append((1.0, 0.0, -ys))
            if "y" in comps:
                rows.append((0.0, 1.0, xs))
    return np.array(rows, float).reshape(-1, 3)


def rigid_body_modes(scene, rtol: float = 1e-8) -> list:
    """Names of the rigid-body motions the boundary conditions leave free, e.g. ``["x translation",
    "rotation about (0, 0)"]``; empty when the body is held (and always for a periodic cell)."""
    if scene.geometry.periodic:
        return []
    A = constraint_matrix(scene)
    if len(A) == 0:
        return ["x translation", "y translation", "rotation"]
    _, sv, vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(sv > rtol * max(sv[0], 1e-300)))
    null = vt[rank:]  # rows span the free motions (a, b, c)
    if len(null) == 0:
        return []
    if len(null) == 3:
        return ["x translation", "y translation", "rotation"]
    out = []

    def in_span(v):
        return np.linalg.norm(v - null.T @ (null @ v)) < 1e-6

    ex, ey = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    tx, ty = in_span(ex), in_span(ey)
    if tx:
        out.append("x translation")
    if ty:
        out.append("y translation")
    if len(null) == 1 and not (tx or ty):
        a, b, c = null[0]
        if abs(c) < 1e-9:
            out.append(f"translation along ({a / math.hypot(a, b):.3g}, {b / math.hypot(a, b):.3g})")
        else:  # a rotation about the point where u = 0
            g = scene.geometry
            x0, y0, x1, y1 = g.bbox
            L = max(x1 - x0, y1 - y0)
            px, py = 0.5 * (x0 + x1) - b / c * L, 0.5 * (y0 + y1) + a / c * L
            out.append(f"rotation about ({px:.4g}, {py:.4g})")
    elif len(out) < len(null):  # a rotation remains after the translations found
        out.append("rotation")
    return out


def load_resultant(scene, samples_per_part: int = 256) -> tuple:
    """Net force (Fx, Fy) in N per unit thickness and moment M about the bounding-box centre (N m)
    of the tractions and pressures at load factor 1, and the sum of their magnitudes (N) as the
    scale of what counts as zero."""
    g = scene.geometry
    x0, y0, x1, y1 = g.bbox
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    F, M, total = np.zeros(2), 0.0, 0.0
    for bc in scene.bcs:
        if bc.kind not in ("traction", "pressure") or bc.part not in g.parts:
            continue
        part = g.parts[bc.part]
        pts = part.sample(max(part.length, 1e-300) / samples_per_part)
        mid = 0.5 * (pts[1:] + pts[:-1])
        ds = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if bc.kind == "traction":
            t = np.tile([bc.values.get("tx", 0.0), bc.values.get("ty", 0.0)], (len(mid), 1))
        else:
            t = -bc.values["p"] * part.outward_normal(mid)
        f = t * ds[:, None]
        F += f.sum(axis=0)
        M += float(np.sum((mid[:, 0] - cx) * f[:, 1] - (mid[:, 1] - cy) * f[:, 0]))
        total += float(np.sum(np.linalg.norm(f, axis=1)))
    return F, M, total


def check_supported(scene, rtol: float = 1e-6) -> list:
    """Raise a :class:`SceneError` (path ``bc``) when the boundary conditions leave a rigid-body
    motion free and the loads drive it (their net force or moment along it is above ``rtol`` of the
    total load); return the free modes that no load drives (a warning for ``check``), else []."""
    modes = rigid_body_modes(scene)
    if not modes:
        return []
    F, M, total = load_resultant(scene)
    A = constraint_matrix(scene)
    g = scene.geometry
    x0, y0, x1, y1 = g.bbox
    L = max(x1 - x0, y1 - y0)
    gen = np.array([F[0], F[1], M / L])  # generalized forces on (a, b, c) of the scaled modes
    if len(A):
        _, sv, vt = np.linalg.svd(A, full_matrices=True)
        null = vt[int(np.sum(sv > 1e-8 * max(sv[0], 1e-300))):]
    else:
        null = np.eye(3)
    driven = float(np.linalg.norm(null @ gen))
    if driven > rtol * max(total, 1e-300):
        raise SceneError(f"the boundary conditions leave a rigid-body motion free ({', '.join(modes)}) and the "
                         f"loads drive it (net force ({F[0]:.4g}, {F[1]:.4g}) N/m, moment {M:.4g} N m/m about "
                         f"({0.5 * (x0 + x1):.4g}, {0.5 * (y0 + y1):.4g})): add 'fixed' or 'displacement' conditions "
                         "(e.g. symmetry rollers) that prevent it", "bc")
    return modes
