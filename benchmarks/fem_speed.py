"""FEM speed benchmark: P2 elasticity assembly/solve and one plastic Newton iteration.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/fem_speed.py --out fem_speed.json [--dofs 1e4 1e5 4e5]

For each target size a unit square (plane strain, bottom fixed, top traction) is meshed with P2
triangles; the script times meshing, the elastic stiffness assembly, the linear solve with each
available solver (SuperLU with MMD(A^T+A) in symmetric mode, SuperLU with COLAMD, spsolve,
CHOLMOD when scikit-sparse is installed), and one plastic Newton iteration (return mapping at
all quadrature points, tangent assembly, internal forces, solve). Prints a table and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np
import scipy.sparse.linalg as spla


def _timed(fn, repeat=1):
    best, out = math.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def scene_for(ndofs: float, plastic: bool):
    from scene import scene_from_dict

    h = math.sqrt(14.9 / ndofs)           # P2 on this mesher: about 14.9 / h^2 DOFs
    mat = dict(name="steel", rho=7800.0, E=200e9, nu=0.3)
    if plastic:
        mat.update(yield_stress=1e6)          # low yield stress: most points yield in the iteration
    return scene_from_dict(dict(
        materials=[mat], geometry=dict(kind="rectangle", x0=0.0, y0=0.0, x1=1.0, y1=1.0),
        bc=[dict(part="bottom", kind="fixed"), dict(part="top", kind="traction", tx=2e6, ty=1e6)],
        fem=dict(order=2, mesh_size=h)))


def bench(ndofs: float, solvers, repeat: int):
    from fem import linsolve
    from fem.elastic import build_problem, elastic_matrix, internal_forces, isotropic_stiffness, strain_qp
    from fem.mesh import build_mesh
    from fem.plasticity import State, make_law

    sc = scene_for(ndofs, plastic=True)
    row = {}
    row["mesh_s"], fm = _timed(lambda: build_mesh(sc))
    pb = build_problem(sc, fm)
    row["ndofs"] = int(pb.ndofs)
    row["elements"] = int(fm.n_elements)
    row["assemble_setup_s"], _ = _timed(lambda: pb.assembler)          # B matrices, index arrays (once)
    row["assemble_s"], K = _timed(lambda: elastic_matrix(pb), repeat)
    row["assemble_skfem_form_s"], _ = _timed(
        lambda: isotropic_stiffness.assemble(pb.basis, mu=pb.G_qp, lam=pb.lam_qp, thick=pb.thickness), repeat)
    I = pb.free
    KII = K[I][:, I].tocsc()
    b = pb.f_ext[I]
    row["nnz"] = int(KII.nnz)
    runs = {"superlu": lambda: linsolve.factorize(KII, "superlu")(b),     # MMD(A^T+A), symmetric mode
            "superlu_colamd": lambda: spla.splu(KII, permc_spec="COLAMD").solve(b),
            "spsolve": lambda: spla.spsolve(KII, b),
            "cholmod": lambda: linsolve.factorize(KII, "cholmod")(b)}
    for name in solvers:
        if name not in runs:
            raise SystemExit(f"unknown solver {name!r}")
        if name == "cholmod" and "cholmod" not in linsolve.available():
            continue
        fn = runs[name]
        t, x = _timed(fn, repeat)
        row[f"solve_{name}_s"] = t
        row[f"residual_{name}"] = float(np.linalg.norm(KII @ x - b) / np.linalg.norm(b))
    # one plastic Newton iteration from the elastic solution (strains well beyond yield)
    u = np.zeros(pb.ndofs)
    u[I] = linsolve.solve_linear(KII, b)
    nel, nqp = pb.mat_qp.shape
    law = make_law(sc, pb.mat_qp.reshape(-1))
    st = State.zeros(nel * nqp)
    t0 = time.perf_counter()
    eps = strain_qp(pb, u).reshape(3, -1)
    t1 = time.perf_counter()
    sig, D, st1, ok = law(eps, st)
    t2 = time.perf_counter()
    R = internal_forces(pb, sig.reshape(4, nel, nqp))
    t3 = time.perf_counter()
    Kt = pb.stiffness(D.reshape(3, 3, nel, nqp))
    t4 = time.perf_counter()
    linsolve.solve_linear(Kt[I][:, I], -R[I])
    t5 = time.perf_counter()
    row.update(plastic_fraction=float(np.mean(st1.ep > 0)), newton_strain_s=t1 - t0, newton_return_s=t2 - t1,
               newton_fint_s=t3 - t2, newton_tangent_s=t4 - t3, newton_solve_s=t5 - t4,
               newton_iteration_s=t5 - t0)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="JSON output path")
    ap.add_argument("--dofs", type=float, nargs="+", default=[1e4, 1e5, 4e5])
    ap.add_argument("--solvers", nargs="+", default=["superlu", "superlu_colamd", "spsolve", "cholmod"])
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    rows = [bench(n, a.solvers, a.repeat) for n in a.dofs]
    cols = ["ndofs", "mesh_s", "assemble_setup_s", "assemble_s", "assemble_skfem_form_s"] + \
           [c for c in rows[0] if c.startswith("solve_")] + \
           ["newton_strain_s", "newton_return_s", "newton_fint_s", "newton_tangent_s", "newton_solve_s",
            "newton_iteration_s"]
    print(" ".join(f"{c:>18s}" for c in cols))
    for r in rows:
        print(" ".join(f"{r.get(c, float('nan')):>18.3f}" if c != "ndofs" else f"{r[c]:>18d}" for c in cols))
    meta = dict(python=platform.python_version(), machine=platform.machine(), cpus=os.cpu_count(),
                omp_num_threads=os.environ.get("OMP_NUM_THREADS", ""), time=time.strftime("%Y-%m-%dT%H:%M:%S"))
    from scene.io import atomic_write_text

    atomic_write_text(a.out, json.dumps(dict(meta=meta, rows=rows), indent=1))


if __name__ == "__main__":
    main()
