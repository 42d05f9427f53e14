"""Field transfer between the DEM (element centres, per-element average stress) and the FEM mesh.

* :func:`fem_to_dem` evaluates the FEM stress and displacement at DEM element centres. Points
  the FEM mesh does not cover (DEM centres on a curved boundary lie outside the polygonal P1
  mesh by up to the chord sagitta, lattice staircases poke out by a fraction of ``d``) are
  handled explicitly by ``outside``: ``"nan"`` leaves NaN, ``"nearest"`` (default) takes the
  value at the closest point of the mesh boundary (found by projecting onto the nearest boundary
  facet, moved a hair inside). The returned ``inside`` mask says which points were inside.
* :func:`dem_to_fem` projects DEM per-element values (weighted by the element areas) onto P1
  (vertex values, weighted least squares with a tiny gradient penalty that only fills nodes no
  DEM centre sees) or P0 (per-triangle area-weighted means, empty triangles filled from the
  nearest non-empty one) on the straight FEM mesh. A field linear in x, y is reproduced by the
  P1 least-squares projection to the penalty's size (~1e-8 relative).

Only :class:`skfem.MeshTri1`-like data (``p`` (2, nv), ``t`` (3, nt)) is needed: :func:`p1_mesh`
gets it from a :class:`fem.FemResult` (its public :meth:`~fem.FemResult.triangulation`) or any skfem
mesh. Of a FEM result this module uses only its documented surface: ``triangulation()``,
``nodes``, ``stress``, ``u``, ``stress_at`` and ``displacement_at``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve
from scipy.spatial import cKDTree


@dataclass
class TriMesh:
    """Straight triangle mesh: vertices ``p`` (2, nv), triangles ``t`` (3, nt)."""

    p: np.ndarray
    t: np.ndarray

    def __post_init__(self):
        self.p = np.asarray(self.p, float)
        self.t = np.asarray(self.t, np.int64)[:3]
        a, b, c = (self.p[:, self.t[k]] for k in range(3))
        det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        flip = det < 0
        if flip.any():
            self.t[[1, 2]] = np.where(flip, self.t[[2, 1]], self.t[[1, 2]])
        self._tf = None

    @property
    def nv(self):
        return self.p.shape[1]

    @property
    def nt(self):
        return self.t.shape[1]

    @property
    def areas(self):
        a, b, c = (self.p[:, self.t[k]] for k in range(3))
        return 0.5 * np.abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    @property
    def centroids(self):
        return self.p[:, self.t].mean(axis=1).T

    def locate(self, pts, tol=1e-10):
        """(triangle index or -1, barycentric coordinates (n, 3)) of each point."""
        pts = np.atleast_2d(np.asarray(pts, float))
        cen = self.centroids
        k = min(12, self.nt)
        _, cand = cKDTree(cen).query(pts, k)
        cand = cand.reshape(len(pts), -1)
        lam = self._bary(pts[:, None, :], cand)               # (n, k, 3)
        ok = (lam >= -tol).all(axis=2)
        hit = ok.any(axis=1)
        first = ok.argmax(axis=1)
        el = np.where(hit, cand[np.arange(len(pts)), first], -1)
        bc = lam[np.arange(len(pts)), first]
        for i in np.flatnonzero(~hit):                         # slivers: search all triangles
            lam_i = self._bary(pts[i][None, None, :], np.arange(self.nt)[None, :])[0]
            ins = (lam_i >= -tol).all(axis=1)
            if ins.any():
                j = int(np.argmax(ins))
                el[i], bc[i] = j, lam_i[j]
        return el, bc

    def _bary(self, x, cand):
        a, b, c = (self.p[:, self.t[k, cand]] for k in range(3))   # (2, n, k)
        det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        xx, yy = x[..., 0], x[..., 1]
        l1 = ((xx - a[0]) * (c[1] - a[1]) - (yy - a[1]) * (c[0] - a[0])) / det
        l2 = ((b[0] - a[0]) * (yy - a[1]) - (b[1] - a[1]) * (xx - a[0])) / det
        return np.stack([1.0 - l1 - l2, l1, l2], axis=-1)

    def boundary_facets(self):
        e = np.sort(np.hstack([self.t[[0, 1]], self.t[[1, 2]], self.t[[2, 0]]]), axis=0)
        u, cnt = np.unique(e, axis=1, return_counts=True)
        return u[:, cnt == 1]

    def closest_boundary_point(self, pts, inset=1e-9):
        """Closest point on the mesh boundary to each point, moved ``inset`` (relative to the
        facet length) towards the facet's triangle so that it is located inside."""
        pts = np.atleast_2d(pts)
        f = self.boundary_facets()
        A, B = self.p[:, f[0]].T, self.p[:, f[1]].T
        mid = 0.5 * (A + B)
        k = min(8, len(mid))
        _, cand = cKDTree(mid).query(pts, k)
        cand = cand.reshape(len(pts), -1)
        a, b = A[cand], B[cand]                                 # (n, k, 2)
        ab = b - a
        s = np.clip(np.einsum("nkj,nkj->nk", pts[:, None] - a, ab) / np.einsum("nkj,nkj->nk", ab, ab), 0, 1)
        q = a + s[..., None] * ab
        dist = np.linalg.norm(q - pts[:, None], axis=2)
        j = dist.argmin(axis=1)
        n = np.arange(len(pts))
        qq = q[n, j]
        # nudge towards the mesh: towards the centroid of the nearest triangle
        _, tri = cKDTree(self.centroids).query(qq)
        c = self.centroids[tri]
        return qq + 1e-6 * (c - qq), dist[n, j]


def p1_mesh(obj) -> TriMesh:
    """A :class:`TriMesh` from a :class:`fem.FemResult` (anything with ``triangulation()``), a
    skfem mesh (``p``, ``t``) or a tuple ``(p, t)``."""
    if isinstance(obj, TriMesh):
        return obj
    if isinstance(obj, tuple):
        return TriMesh(*obj)
    if callable(getattr(obj, "triangulation", None)):
        return TriMesh(*obj.triangulation())
    if hasattr(obj, "p") and hasattr(obj, "t"):
        return TriMesh(obj.p, obj.t[:3])
    raise TypeError(f"expected a FemResult, a triangle mesh (p, t) or a TriMesh, got {type(obj).__name__}")


# ----------------------------------------------------------------------------- FEM -> DEM
def _vertex_values(result, nodal):
    """Nodal values at the straight mesh's vertices (nearest FEM node to each vertex)."""
    tm = p1_mesh(result)
    nodes = result.nodes
    _, nn = cKDTree(nodes).query(tm.p.T)
    return tm, np.asarray(nodal)[nn]


def _safe_at(result, pts, which, failures=None):
    """``result.stress_at``/``displacement_at`` made robust: the FEM's probe can raise (skfem's
    inverse isoparametric mapping failing to converge for a point); such points are evaluated by
    P1 interpolation of the vertex values instead (bisecting the batch to find them)."""
    fn = getattr(result, f"{which}_at")
    try:
        return np.asarray(fn(pts), float)
    except Exception:
        if len(pts) > 1:
            h = len(pts) // 2
            return np.vstack([_safe_at(result, pts[:h], which, failures), _safe_at(result, pts[h:], which, failures)])
        if failures is not None:
            failures.append(pts[0].copy())
        tm, vv = _vertex_values(result, result.stress if which == "stress" else result.u)
        return evaluate_p1(tm, vv, pts)


def fem_to_dem(result, points, outside="nearest"):
    """FEM stress (n, 4) and displacement (n, 2) at ``points`` (DEM centres).

    ``outside``: ``"nearest"`` (value at the closest point of the mesh boundary) or ``"nan"``.
    Returns dict(stress, displacement, inside (bool), distance_outside (m, 0 inside),
    probe_failures (points where the FEM's own probe raised; P1-interpolated instead))."""
    pts = np.atleast_2d(np.asarray(points, float))
    fails = []
    s = _safe_at(result, pts, "stress", fails)
    u = _safe_at(result, pts, "displacement") if hasattr(result, "displacement_at") else None
    inside = np.isfinite(s).all(axis=1)
    dist = np.zeros(len(pts))
    if outside not in ("nearest", "nan"):
        raise ValueError(f"outside must be 'nearest' or 'nan', got {outside!r}")
    if (~inside).any() and outside == "nearest":
        tm = p1_mesh(result)
        q, dq = tm.closest_boundary_point(pts[~inside])
        dist[~inside] = dq
        s_q = _safe_at(result, q, "stress", fails)
        still = ~np.isfinite(s_q).all(axis=1)
        if still.any():   # curved P2 boundary: fall back to the nearest node value
            _, nn = cKDTree(result.nodes).query(q[still])
            s_q[still] = result.stress[nn]
        s[~inside] = s_q
        if u is not None:
            u_q = _safe_at(result, q, "displacement")
            if still.any():
                u_q[still] = result.u[nn]
            u[~inside] = u_q
    return dict(stress=s, displacement=u, inside=inside, distance_outside=dist,
                probe_failures=np.array(fails).reshape(-1, 2))


# ----------------------------------------------------------------------------- DEM -> FEM
def p1_matrix(tm: TriMesh, points):
    """Sparse (n_points, nv) evaluation matrix of the P1 hat functions; rows of points outside
    the mesh are empty. Returns (Phi, inside)."""
    el, lam = tm.locate(points)
    ok = el >= 0
    rows = np.repeat(np.flatnonzero(ok), 3)
    cols = tm.t[:, el[ok]].T.ravel()
    vals = lam[ok].ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(el), tm.nv)), ok


def _p1_stiffness(tm: TriMesh):
    p, t = tm.p, tm.t
    a, b, c = (p[:, t[k]] for k in range(3))
    area = tm.areas
    # gradients of barycentric coordinates
    g = np.stack([np.stack([b[1] - c[1], c[0] - b[0]]), np.stack([c[1] - a[1], a[0] - c[0]]),
                  np.stack([a[1] - b[1], b[0] - a[0]])]) / (2 * area)   # (3, 2, nt)
    K = np.einsum("ixt,jxt->ijt", g, g) * area
    rows = np.repeat(t[:, None, :], 3, axis=1).ravel()
    cols = np.repeat(t[None, :, :], 3, axis=0).ravel()
    return sp.csr_matrix((K.ravel(), (rows, cols)), shape=(tm.nv, tm.nv))


def _p1_mass(tm: TriMesh):
    area = tm.areas
    Me = (np.ones((3, 3)) + np.eye(3))[:, :, None] * area / 12.0
    rows = np.repeat(tm.t[:, None, :], 3, axis=1).ravel()
    cols = np.repeat(tm.t[None, :, :], 3, axis=0).ravel()
    return sp.csr_matrix((np.broadcast_to(Me, (3, 3, tm.nt)).ravel(), (rows, cols)), shape=(tm.nv, tm.nv))


def dem_to_fem(mesh, points, values, weights=None, space="P1", penalty=1e-8, method="lsq"):
    """Project DEM per-element values (n, k) at ``points`` onto the FEM mesh.

    P1: weighted least squares ``min sum_i w_i |u_h(x_i) - v_i|^2 + penalty * s * |grad u_h|^2``
    (``s`` scales the penalty to the data term); returns (nv, k) vertex values. ``method="l2"``
    instead takes the lumped-mass L2 projection ``u_j = sum_i w_i phi_j(x_i) v_i / sum_i w_i
    phi_j(x_i)`` (the DEM integral by the element-centre rule; the consistent mass matrix amplifies
    that rule's noise when triangles hold few centres): exact for constants, first order otherwise,
    never overshoots. P0: per-triangle
    weighted mean; returns (nt, k). Points outside the mesh are attributed to the triangle at
    their closest boundary point (P1: its hat functions extrapolated, exact for linear fields).
    ``mesh`` may be a FemResult, a skfem mesh or a :class:`TriMesh`."""
    tm = p1_mesh(mesh)
    pts = np.atleast_2d(np.asarray(points, float))
    v = np.asarray(values, float)
    one = v.ndim == 1
    v = v.reshape(len(pts), -1)
    w = np.ones(len(pts)) if weights is None else np.asarray(weights, float)
    el, lam = tm.locate(pts)
    out_ = el < 0
    if out_.any():   # outside: the triangle at the closest boundary point, its hat functions extrapolated
        q, _ = tm.closest_boundary_point(pts[out_])
        el2, _ = tm.locate(q)
        lam2 = tm._bary(pts[out_][:, None, :], el2[:, None])[:, 0]
        el[out_], lam[out_] = el2, lam2
    ok = el >= 0
    if space == "P0":
        num = np.zeros((tm.nt, v.shape[1]))
        den = np.zeros(tm.nt)
        np.add.at(num, el[ok], w[ok, None] * v[ok])
        np.add.at(den, el[ok], w[ok])
        full = den > 0
        out = np.zeros_like(num)
        out[full] = num[full] / den[full, None]
        if (~full).any():
            cen = tm.centroids
            _, nn = cKDTree(cen[full]).query(cen[~full])
            out[~full] = out[full][nn]
        return out[:, 0] if one else out
    if space != "P1":
        raise ValueError(f"space must be 'P1' or 'P0', got {space!r}")
    rows = np.repeat(np.flatnonzero(ok), 3)
    Phi = sp.csr_matrix((lam[ok].ravel(), (rows, tm.t[:, el[ok]].T.ravel())), shape=(len(pts), tm.nv))
    rhs = Phi.T @ (w[:, None] * v)
    if method == "l2":   # lumped-mass L2 projection: sum_i w_i phi_j(x_i) v_i / sum_i w_i phi_j(x_i)
        den = np.asarray(Phi.T @ w).ravel()
        out = np.zeros((tm.nv, v.shape[1]))
        okv = den > 1e-12 * den.max()
        out[okv] = np.asarray(rhs)[okv] / den[okv, None]
        if (~okv).any():
            _, nn = cKDTree(tm.p.T[okv]).query(tm.p.T[~okv])
            out[~okv] = out[okv][nn]
        return out[:, 0] if one else out
    if method != "lsq":
        raise ValueError(f"method must be 'lsq' or 'l2', got {method!r}")
    W = sp.diags(w)
    A = (Phi.T @ W @ Phi).tocsr()
    K = _p1_stiffness(tm)
    scale = A.diagonal().mean() / max(K.diagonal().mean(), 1e-300)
    M = (A + penalty * scale * K).tocsc()
    out = spsolve(M, rhs)
    out = np.asarray(out).reshape(tm.nv, -1)
    return out[:, 0] if one else out


def evaluate_p1(mesh, nodal, points):
    """Evaluate P1 vertex values (nv, k) at points; NaN outside."""
    tm = p1_mesh(mesh)
    Phi, ok = p1_matrix(tm, points)
    out = np.asarray(Phi @ np.asarray(nodal, float))
    out = out.reshape(len(ok), -1) if out.ndim == 1 else out
    out[~ok] = np.nan
    return out


def evaluate_p0(mesh, cell_values, points):
    tm = p1_mesh(mesh)
    el, _ = tm.locate(points)
    cv = np.asarray(cell_values, float).reshape(tm.nt, -1)
    out = np.full((len(el), cv.shape[1]), np.nan)
    out[el >= 0] = cv[el[el >= 0]]
    return out
