"""Linear elasticity on scikit-fem: weak forms, material laws, boundary conditions, one linear solve.

Conventions: in-plane strain in Voigt form ``[exx, eyy, gxy]`` with the engineering shear
``gxy = 2 exy``; stresses ``[sxx, syy, sxy]`` (plus ``szz`` kept separately). Every integral carries
the out-of-plane thickness, so forces and reactions are in newtons for the whole thickness.
Plane stress uses the reduced Lame constant ``lam* = 2 G lam / (lam + 2 G)``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, FacetBasis, LinearForm
from skfem.helpers import ddot, dot, sym_grad, trace

from .errors import FemError
from .linsolve import solve_linear


# ----------------------------------------------------------------------------- material laws
def elastic_constants(mat, plane: str) -> tuple[float, float]:
    """(lam_eff, G) of a material for ``plane`` = 'strain' | 'stress'."""
    G, lam = mat.G, mat.lam
    if plane == "stress":
        lam = 2.0 * G * lam / (lam + 2.0 * G)
    return lam, G


def voigt_stiffness(lam: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Isotropic in-plane Voigt stiffness ``D`` (3, 3, ...) for arrays of lam and G."""
    z = np.zeros_like(lam)
    return np.array([[lam + 2 * G, lam, z], [lam, lam + 2 * G, z], [z, z, G]])


# ----------------------------------------------------------------------------- weak forms
def voigt_strain(w) -> np.ndarray:
    """Voigt strain ``[exx, eyy, gxy]`` of a vector field (its gradient) at quadrature points."""
    g = w.grad
    return np.array([g[0, 0], g[1, 1], g[0, 1] + g[1, 0]])


@BilinearForm
def isotropic_stiffness(u, v, w):
    eu, ev = sym_grad(u), sym_grad(v)
    return w.thick * (2.0 * w.mu * ddot(eu, ev) + w.lam * trace(eu) * trace(ev))


@BilinearForm
def tangent_stiffness(u, v, w):
    """Stiffness with a Voigt tangent ``D`` (3, 3, nel, nqp) given at the quadrature points."""
    eu, ev = voigt_strain(u), voigt_strain(v)
    D = np.asarray(w.D)
    out = 0.0
    for i in range(3):
        out = out + ev[i] * (D[i, 0] * eu[0] + D[i, 1] * eu[1] + D[i, 2] * eu[2])
    return w.thick * out


@LinearForm
def internal_force(v, w):
    """Internal virtual work with the Voigt stress ``sig`` (3, nel, nqp)."""
    ev, s = voigt_strain(v), np.asarray(w.sig)
    return w.thick * (ev[0] * s[0] + ev[1] * s[1] + ev[2] * s[2])


@LinearForm
def traction_load(v, w):
    """Surface traction ``t = tvec - p n`` (n the outward normal) on a boundary part."""
    t = np.array([w.tx - w.p * w.n[0], w.ty - w.p * w.n[1]])
    return w.thick * dot(t, v)


@LinearForm
def scalar_load(v, w):
    return w.s * v


@BilinearForm
def mass(u, v, w):
    return u * v


# ----------------------------------------------------------------------------- fast assembly
class VoigtAssembler:
    """Vectorised assembly of ``int B^T D B dx`` for a vector basis (same result as
    :data:`tangent_stiffness`, several times faster): the strain-displacement matrices ``B`` at
    the quadrature points and the element DOF index arrays are computed once; each assembly is two
    ``einsum`` calls and one COO -> CSR conversion (which sums the duplicates)."""

    def __init__(self, basis):
        import scipy.sparse as sp

        nb, nel = basis.Nbfun, basis.nelems
        g = np.array([np.asarray(basis.basis[i][0].grad) for i in range(nb)])   # (nb, 2, 2, nel, nqp)
        B = np.array([g[:, 0, 0], g[:, 1, 1], g[:, 0, 1] + g[:, 1, 0]])          # (3, nb, nel, nqp)
        self.B = np.ascontiguousarray(B.transpose(2, 3, 0, 1))                   # (nel, nqp, 3, nb)
        self.dx = np.asarray(basis.dx)
        ed = basis.element_dofs.T.astype(np.int32)                               # (nel, nb)
        self.ed = ed
        self.rows = np.broadcast_to(ed[:, :, None], (nel, nb, nb)).ravel()
        self.cols = np.broadcast_to(ed[:, None, :], (nel, nb, nb)).ravel()
        self.shape = (basis.N, basis.N)
        self._sp = sp

    def assemble(self, D: np.ndarray, thick: float = 1.0):
        """``D``: Voigt tangent (3, 3, nel, nqp). Returns the CSR stiffness matrix."""
        Dq = np.moveaxis(D, (0, 1), (2, 3))                                      # (nel, nqp, 3, 3)
        DB = np.einsum("eqkl,eqlj->eqkj", Dq, self.B)
        Bw = self.B * (thick * self.dx)[:, :, None, None]
        Ke = np.einsum("eqki,eqkj->eij", Bw, DB)
        return self._sp.coo_matrix((Ke.ravel(), (self.rows, self.cols)), shape=self.shape).tocsr()

    def strain(self, u: np.ndarray) -> np.ndarray:
        """Voigt strain (3, nel, nqp) of the DOF vector ``u`` (same as interpolating the basis)."""
        return np.einsum("eqkj,ej->keq", self.B, u[self.ed])

    def internal(self, sig: np.ndarray, thick: float = 1.0) -> np.ndarray:
        """Internal force vector ``int B^T sig dx`` of the Voigt stress ``sig`` (>= 3, nel, nqp)."""
        sw = np.asarray(sig[:3]) * (thick * self.dx)[None]
        fe = np.einsum("eqkj,keq->ej", self.B, sw)
        return np.bincount(self.ed.ravel(), weights=fe.ravel(), minlength=self.shape[0])


# ----------------------------------------------------------------------------- the discrete problem
@dataclass
class Problem:
    """Everything the solvers need: bases, Dirichlet data, unit loads, materials at quadrature points."""

    scene: object
    fmesh: object
    basis: Basis                    # vector basis
    sbasis: Basis                   # scalar basis (same quadrature) for projections
    dirichlet: np.ndarray           # constrained DOFs
    dvalues: np.ndarray             # their values at load factor 1 (fixed: 0)
    free: np.ndarray                # free DOFs
    f_ext: np.ndarray               # external force vector at load factor 1
    part_dofs: dict                 # part name -> (x DOFs, y DOFs)
    mat_qp: np.ndarray              # material index at every quadrature point (nel, nqp)
    lam_qp: np.ndarray              # effective lam (plane stress: lam*) per qp
    G_qp: np.ndarray
    thickness: float
    node_dofs: np.ndarray = field(default=None)   # (n_nodes, 2) vector DOFs of every scalar node
    _assembler: object = field(default=None, repr=False)

    @property
    def assembler(self) -> VoigtAssembler:
        if self._assembler is None:
            self._assembler = VoigtAssembler(self.basis)
        return self._assembler

    def stiffness(self, D: np.ndarray):
        """Stiffness matrix of the Voigt tangent ``D`` (3, 3, nel, nqp), thickness included."""
        return self.assembler.assemble(D, self.thickness)

    @property
    def nqp(self):
        return self.basis.X.shape[1]

    @property
    def ndofs(self):
        return self.basis.N


def element(order: int):
    return ElementTriP2() if order == 2 else ElementTriP1()


def build_problem(scene, fmesh) -> Problem:
    order = scene.fem.order
    m = fmesh.mesh
    intorder = 2 * order
    e = element(order)
    vb = Basis(m, ElementVector(e), intorder=intorder)
    sb = Basis(m, e, intorder=intorder)
    plane, thick = scene.physics.plane, scene.physics.thickness
    consts = np.array([elastic_constants(mt, plane) for mt in scene.materials])
    nqp = vb.X.shape[1]
    mat_qp = np.repeat(fmesh.mat_ids[:, None], nqp, axis=1)
    lam_qp, G_qp = consts[mat_qp, 0], consts[mat_qp, 1]

    # node <-> vector dof map (skfem ordering: nodal then facet dofs)
    nd = np.zeros((sb.N, 2), dtype=np.int64)
    nd[sb.nodal_dofs[0]] = vb.nodal_dofs.T
    if order == 2:
        nd[sb.facet_dofs[0]] = vb.facet_dofs.T

    part_dofs = {}
    for name, facets in fmesh.boundaries.items():
        d = vb.get_dofs(facets)
        part_dofs[name] = (np.sort(d.all(["u^1"])), np.sort(d.all(["u^2"])))

    # Dirichlet data (later conditions override earlier ones on shared DOFs)
    dval = {}
    for k, bc in enumerate(scene.bcs):
        if bc.kind in ("velocity", "macro_strain"):
            raise FemError(f"bc[{k}]: boundary condition kind {bc.kind!r} is not supported by the FEM solver "
                           "(use 'displacement' with the loading programme)")
        if bc.part not in part_dofs:
            raise FemError(f"bc[{k}]: boundary part {bc.part!r} has no facets in the mesh")
        dx, dy = part_dofs[bc.part]
        if bc.kind == "fixed":
            dval.update(dict.fromkeys(dx.tolist(), 0.0))
            dval.update(dict.fromkeys(dy.tolist(), 0.0))
        elif bc.kind == "displacement":
            if "ux" in bc.values:
                dval.update(dict.fromkeys(dx.tolist(), bc.values["ux"]))
            if "uy" in bc.values:
                dval.update(dict.fromkeys(dy.tolist(), bc.values["uy"]))
    D = np.array(sorted(dval), dtype=np.int64)
    Dv = np.array([dval[i] for i in D.tolist()], dtype=float)
    free = np.setdiff1d(np.arange(vb.N), D)

    f = np.zeros(vb.N)
    for bc in scene.bcs:
        if bc.kind not in ("traction", "pressure"):
            continue
        fb = FacetBasis(m, ElementVector(e), facets=fmesh.boundaries[bc.part], intorder=intorder)
        f += traction_load.assemble(fb, tx=bc.values.get("tx", 0.0), ty=bc.values.get("ty", 0.0),
                                    p=bc.values.get("p", 0.0), thick=thick)
    if len(D) == 0:
        raise FemError("the scene constrains no displacement (no 'fixed' or 'displacement' boundary "
                       "condition): the FEM problem is singular")
    return Problem(scene, fmesh, vb, sb, D, Dv, free, f, part_dofs, mat_qp, lam_qp, G_qp, thick, nd)


def elastic_matrix(pb: Problem):
    """Elastic stiffness (vectorised assembly; equals :data:`isotropic_stiffness`)."""
    return pb.stiffness(voigt_stiffness(pb.lam_qp, pb.G_qp))


def solve_dirichlet(K, rhs, pb: Problem, u_d: np.ndarray, method: str = "auto") -> np.ndarray:
    """Solve ``K x = rhs`` with ``x[D] = u_d`` prescribed."""
    x = np.zeros(pb.ndofs)
    x[pb.dirichlet] = u_d
    I = pb.free
    b = rhs[I] - K[I][:, pb.dirichlet] @ u_d
    x[I] = solve_linear(K[I][:, I], b, method)
    return x


def solve_unit(pb: Problem, method: str = "auto"):
    """Linear elastic solution at load factor 1 and the stiffness matrix."""
    K = elastic_matrix(pb)
    u = solve_dirichlet(K, pb.f_ext, pb, pb.dvalues, method)
    return u, K


# ----------------------------------------------------------------------------- strains and stresses
def strain_qp(pb: Problem, u: np.ndarray) -> np.ndarray:
    """Voigt strain (3, nel, nqp) of the displacement DOF vector ``u`` (vectorised; equals
    ``pb.basis.interpolate(u).grad`` in Voigt form)."""
    return pb.assembler.strain(u)


def elastic_stress_qp(pb: Problem, eps: np.ndarray) -> np.ndarray:
    """Stress (4, nel, nqp) ``[sxx, syy, sxy, szz]`` of an elastic material."""
    lam, G = pb.lam_qp, pb.G_qp
    tr = eps[0] + eps[1]
    sxx = lam * tr + 2 * G * eps[0]
    syy = lam * tr + 2 * G * eps[1]
    sxy = G * eps[2]
    if pb.scene.physics.plane == "strain":
        lam_true = np.array([m.lam for m in pb.scene.materials])[pb.mat_qp]
        szz = lam_true * tr
    else:
        szz = np.zeros_like(tr)
    return np.array([sxx, syy, sxy, szz])


def internal_forces(pb: Problem, sig: np.ndarray) -> np.ndarray:
    """Internal force vector of the stress (>= 3, nel, nqp) (vectorised; equals
    :data:`internal_force` assembled on ``pb.basis``)."""
    return pb.assembler.internal(sig, pb.thickness)


def reactions(pb: Problem, residual: np.ndarray) -> dict:
    """Reaction force (Fx, Fy) of every part with a boundary condition: the residual summed over the
    part's constrained DOFs (zero for a part without constrained DOFs)."""
    out = {}
    con = np.zeros(pb.ndofs, dtype=bool)
    con[pb.dirichlet] = True
    for bc in pb.scene.bcs:
        dx, dy = pb.part_dofs[bc.part]
        dx, dy = dx[con[dx]], dy[con[dy]]
        out[bc.part] = [float(residual[dx].sum()), float(residual[dy].sum())]
    return out
