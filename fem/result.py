"""The :class:`FemResult`: nodal fields from quadrature data by L2 projection, and point probes.

Nodes are the DOF locations of the scalar basis (P2: vertices and curved mid-side nodes). Stress
components and the equivalent plastic strain are L2-projected onto that basis with the same
quadrature rule as the stiffness (degree 2 p, exact for the P2 mass matrix).

Plane strain, P2: the mean stress ``(sxx + syy + szz)/3`` is projected onto continuous P1 instead
(and interpolated to the mid-side nodes), the deviatoric part onto P2. The pure-displacement P2
element does not lock, but its pressure oscillates element to element as nu -> 1/2 (and in
isochoric plastic flow); the P1 projection filters that mode. Measured on the Lame cylinder,
nu = 0.499, h = 0.025: bore hoop stress error 7.7 % (P2 projection) -> 0.05 % (this); for
nu = 0.3 it is also smaller (0.056 % -> 0.008 %).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from scene.mechanics import von_mises as _von_mises

from .elastic import mass, scalar_load
from .linsolve import factorize


def von_mises(s: np.ndarray) -> np.ndarray:
    """von Mises stress of ``[sxx, syy, sxy, szz]`` along the first axis (:func:`scene.mechanics.von_mises`)."""
    return _von_mises(*s)


def project(sbasis, fields_qp) -> np.ndarray:
    """L2 projection of quadrature fields (k, nel, nqp) onto the scalar basis: (n_nodes, k)."""
    M = mass.assemble(sbasis)
    solve = factorize(M, "superlu")
    rhs = np.column_stack([scalar_load.assemble(sbasis, s=f) for f in fields_qp])
    return np.asarray(solve(rhs)).reshape(sbasis.N, -1)


@dataclass
class FemResult:
    """A FEM solution with nodal fields. Public surface (what :mod:`coupling` and the reports use;
    everything else, ``problem`` and the ``*_qp`` arrays, is the solver's own and may change):

    * ``nodes`` (n_nodes, 2): the nodes of the nodal fields (P2: vertices and mid-side nodes);
    * ``u`` (n_nodes, 2), ``stress`` (n_nodes, 4: sxx, syy, sxy, szz), ``von_mises``, ``ep``
      (n_nodes,): nodal displacement, projected stress, its von Mises value, equivalent plastic strain;
    * :meth:`triangulation`: the straight-sided triangle mesh on the element vertices, ``(p, t)``
      with ``p`` (2, n_vertices) and ``t`` (3, n_triangles), skfem's layout; ``vertices`` is ``p.T``;
    * :meth:`stress_at`, :meth:`displacement_at`: fields at arbitrary points (NaN outside the mesh);
    * :meth:`reaction`, ``history``, ``converged``, ``message``, ``mat_ids`` (per element), ``scene``.
    """

    scene: object
    mesh: object                  # skfem mesh (MeshTri2 for P2)
    basis: object                 # vector basis
    u: np.ndarray                 # (n_nodes, 2) nodal displacement
    stress: np.ndarray            # (n_nodes, 4) sxx, syy, sxy, szz
    von_mises: np.ndarray         # (n_nodes,)
    ep: np.ndarray                # (n_nodes,) equivalent plastic strain
    mat_ids: np.ndarray           # (n_elements,) material index
    history: list                 # per increment: time, factor, iterations, residuals, reactions, max_ep
    problem: object = field(repr=False, default=None)
    u_dofs: np.ndarray = field(repr=False, default=None)
    stress_qp: np.ndarray = field(repr=False, default=None)   # (4, nel, nqp)
    ep_qp: np.ndarray = field(repr=False, default=None)       # (nel, nqp)
    converged: bool = True
    message: str = ""
    u_history: list = field(repr=False, default=None)        # DOF vectors per increment (on request)
    stress_history: list = field(repr=False, default=None)   # (4, nel, nqp) stress per increment (on request)

    @property
    def nodes(self) -> np.ndarray:
        """(n_nodes, 2) locations of the nodal values (rows of ``u``, ``stress``, ``ep``)."""
        return self.problem.sbasis.doflocs.T

    def triangulation(self) -> tuple[np.ndarray, np.ndarray]:
        """The straight triangle mesh on the element vertices: ``p`` (2, n_vertices) float and
        ``t`` (3, n_triangles) int, copies. On curved boundaries (P2) its edges are the chords."""
        m1 = self.problem.fmesh.mesh1
        return np.array(m1.p, dtype=float), np.array(m1.t[:3], dtype=np.int64)

    @property
    def vertices(self) -> np.ndarray:
        """(n_vertices, 2) element vertices (columns of :meth:`triangulation`'s ``p``)."""
        return self.problem.fmesh.mesh1.p.T.copy()

    @property
    def sbasis(self):
        return self.problem.sbasis

    def reaction(self, part: str) -> np.ndarray:
        """Reaction force (Fx, Fy) on a constrained part at the last converged state, N."""
        r = self.history[-1]["reactions"]
        if part not in r:
            from .errors import FemError
            raise FemError(f"no reaction for part {part!r}; parts with boundary conditions: {sorted(r)}")
        return np.asarray(r[part], float)

    @staticmethod
    def _bary_inside(p, t, pts, cand, tol=1e-10):
        """Which candidate triangles ``cand`` (n, k) contain the points (n, 2)."""
        a, b, c = p[:, t[0, cand]], p[:, t[1, cand]], p[:, t[2, cand]]   # (2, n, k)
        x = pts.T[:, :, None]
        det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        l1 = ((x[0] - a[0]) * (c[1] - a[1]) - (x[1] - a[1]) * (c[0] - a[0])) / det
        l2 = ((b[0] - a[0]) * (x[1] - a[1]) - (b[1] - a[1]) * (x[0] - a[0])) / det
        return (l1 >= -tol) & (l2 >= -tol) & (1 - l1 - l2 >= -tol)

    def _locate(self, pts):
        """Element index of each point (-1 outside) on the straight mesh, with a curved fallback."""
        m1 = self.problem.fmesh.mesh1
        p, t = m1.p, m1.t
        cen = p[:, t].mean(axis=1).T
        k = min(16, t.shape[1])
        _, cand = cKDTree(cen).query(pts, k)
        cand = cand.reshape(len(pts), -1)
        inside = self._bary_inside(p, t, pts, cand)
        hit = inside.any(axis=1)
        el = np.where(hit, cand[np.arange(len(pts)), inside.argmax(axis=1)], -1)
        allel = np.arange(t.shape[1])[None, :]
        for i in np.nonzero(~hit)[0]:            # elongated elements: search all
            ins = self._bary_inside(p, t, pts[i:i + 1], allel)[0]
            if ins.any():
                el[i] = np.argmax(ins)
        miss = np.nonzero(el < 0)[0]
        tol = 1e-10
        if len(miss) and self.problem.fmesh.mesh is not m1:      # curved edges: use the true mapping
            mp = self.problem.sbasis.mapping
            for i in miss:                      # few points: try the candidates one by one
                for tind in cand[i]:
                    try:
                        X = mp.invF(pts[i][:, None, None], tind=np.array([tind]))[:, 0, 0]
                    except Exception:           # skfem's Newton fails far outside the element
                        continue
                    if X[0] >= -tol and X[1] >= -tol and 1 - X[0] - X[1] >= -tol:
                        el[i] = tind
                        break
        return el

    def _probe(self, sbasis, pts, el):
        mp = sbasis.mapping
        X = mp.invF(pts.T[:, :, None], tind=el)
        vals = np.array([np.asarray(sbasis.elem.gbasis(mp, X, j, tind=el)[0])[:, 0]
                         for j in range(sbasis.Nbfun)])          # (nbfun, n)
        return vals, sbasis.element_dofs[:, el]

    def stress_at(self, points) -> np.ndarray:
        """Projected stress ``(n, 4)`` (sxx, syy, sxy, szz) at points; NaN outside the mesh."""
        return self._field_at(points, self.stress)

    def element_stress_at(self, points) -> np.ndarray:
        """Stress ``(n, 4)`` at points from the element holding each point alone: its quadrature
        stresses fitted by a linear function of the reference coordinates (exact for P2
        displacements on straight elements, whose stress is linear), NaN outside the mesh.
        Unlike :meth:`stress_at` (the continuous L2 projection, which smears a jump over about an
        element on each side) it keeps the jump of the stress at a material interface the mesh
        follows: next to a circular inclusion, 0.43 of the DEM spacing off the interface, the
        projection moved with h by up to 4 % of the stress, this by < 0.01 % (h = 0.05, 0.025,
        0.0125 m)."""
        pts = np.atleast_2d(np.asarray(points, float))
        out = np.full((len(pts), 4), np.nan)
        el = self._locate(pts)
        ok = el >= 0
        if ok.any():
            sb = self.sbasis
            Xq = sb.quadrature[0]                                 # (2, nqp) reference points
            P = np.column_stack([np.ones(Xq.shape[1]), Xq.T])      # (nqp, 3): 1, X, Y
            coef = np.linalg.pinv(P) @ self.stress_qp[:, el[ok], :].transpose(2, 0, 1).reshape(Xq.shape[1], -1)
            coef = coef.reshape(3, 4, -1)                          # (3, 4 components, n)
            X = self._reference_coords(pts[ok], el[ok])            # (2, n), NaN where skfem fails
            out[ok] = (coef[0] + coef[1] * X[0] + coef[2] * X[1]).T
        return out

    def _reference_coords(self, pts, el):
        """Reference coordinates (2, n) of points in their elements; NaN where skfem's Newton
        iteration does not converge (curved elements, points on their edge)."""
        mp = self.sbasis.mapping
        try:
            return mp.invF(pts.T[:, :, None], tind=el)[:, :, 0]
        except Exception:  # skfem raises a bare Exception: one point at a time
            out = np.full((2, len(pts)), np.nan)
            for i in range(len(pts)):
                try:
                    out[:, i] = mp.invF(pts[i][:, None, None], tind=el[i:i + 1])[:, 0, 0]
                except Exception:
                    pass
        return out

    def displacement_at(self, points) -> np.ndarray:
        """Displacement ``(n, 2)`` at points; NaN outside the mesh."""
        return self._field_at(points, self.u)

    def _field_at(self, points, nodal):
        pts = np.atleast_2d(np.asarray(points, float))
        out = np.full((len(pts), nodal.shape[1]), np.nan)
        el = self._locate(pts)
        ok = el >= 0
        if ok.any():
            vals, dofs = self._probe(self.sbasis, pts[ok], el[ok])
            out[ok] = np.einsum("jn,jnk->nk", vals, nodal[dofs])
        return out


def _project_stress(pb, sig_qp, ep_qp):
    """Nodal stress (n_nodes, 4) and ep (n_nodes,) by L2 projection (see the module notes)."""
    if pb.scene.physics.plane != "strain" or pb.scene.fem.order != 2:
        proj = project(pb.sbasis, np.concatenate([sig_qp, ep_qp[None]], axis=0))
        return proj[:, :4], proj[:, 4]
    from skfem import Basis, ElementTriP1

    m = (sig_qp[0] + sig_qp[1] + sig_qp[3]) / 3.0
    dev = sig_qp.copy()
    for c in (0, 1, 3):
        dev[c] -= m
    proj = project(pb.sbasis, np.concatenate([dev, ep_qp[None]], axis=0))
    b1 = Basis(pb.sbasis.mesh, ElementTriP1(), quadrature=pb.sbasis.quadrature)
    m1 = project(b1, m[None])[:, 0]
    mesh = pb.sbasis.mesh
    mn = np.empty(pb.sbasis.N)
    mn[pb.sbasis.nodal_dofs[0]] = m1[b1.nodal_dofs[0]]
    mn[pb.sbasis.facet_dofs[0]] = 0.5 * (m1[b1.nodal_dofs[0][mesh.facets[0]]] + m1[b1.nodal_dofs[0][mesh.facets[1]]])
    stress = proj[:, :4]
    for c in (0, 1, 3):
        stress[:, c] += mn
    return stress, proj[:, 4]


def make_result(scene, pb, u, sig_qp, ep_qp, history, converged=True) -> FemResult:
    stress, ep = _project_stress(pb, sig_qp, ep_qp)
    return FemResult(scene=scene, mesh=pb.fmesh.mesh, basis=pb.basis, u=u[pb.node_dofs],
                     stress=stress, von_mises=von_mises(stress.T), ep=ep, mat_ids=pb.fmesh.mat_ids,
                     history=history, problem=pb, u_dofs=u, stress_qp=sig_qp, ep_qp=ep_qp,
                     converged=converged)
