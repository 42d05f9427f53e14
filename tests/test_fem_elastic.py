"""FEM linear elasticity: Lame cylinder convergence, incompressibility, Kirsch, meshing, reactions."""
import math
from pathlib import Path

import numpy as np
import pytest

import fem
from scene import load_scene, scene_from_dict

EX = Path(__file__).resolve().parents[1] / "examples" / "lame.toml"


def lame_errors(res, a=0.5, b=1.0, p=100e6):
    """Relative L2 errors of stress and displacement against the closed-form Lame solution."""
    sc = res.scene
    mt = sc.materials[0]
    E, nu, G = mt.E, mt.nu, mt.G
    A, B = p * a * a / (b * b - a * a), p * a * a * b * b / (b * b - a * a)
    bs = res.basis
    x, y = bs.mapping.F(bs.quadrature[0])
    r = np.hypot(x, y)
    c, s = x / r, y / r
    sr, st = A - B / r ** 2, A + B / r ** 2
    sxx, syy, sxy = sr * c * c + st * s * s, sr * s * s + st * c * c, (sr - st) * c * s
    if sc.physics.plane == "strain":
        ur = ((1 - 2 * nu) * A * r + B / r) / (2 * G)
        szz = 2 * mt.lam * A / (mt.lam + mt.G) * 0 + nu * (sr + st)
    else:
        ur = ((1 - nu) * A * r + (1 + nu) * B / r) / E
        szz = 0 * r
    sig = res.stress_qp
    uh = np.asarray(bs.interpolate(res.u_dofs))
    dx = bs.dx
    es = np.sqrt(np.sum(((sig[0] - sxx) ** 2 + (sig[1] - syy) ** 2 + 2 * (sig[2] - sxy) ** 2
                         + (sig[3] - szz) ** 2) * dx)
                 / np.sum((sxx ** 2 + syy ** 2 + 2 * sxy ** 2 + szz ** 2) * dx))
    eu = np.sqrt(np.sum(((uh[0] - ur * c) ** 2 + (uh[1] - ur * s) ** 2) * dx) / np.sum(ur ** 2 * dx))
    return es, eu


def polar_mesh(sc, k, nr0=4, nt0=8, a=0.5, b=1.0):
    """Mapped mesh family of the quarter annulus: level ``k`` has ``nr0 2^k`` x ``nt0 2^k`` cells
    (radii graded geometrically, r_i = a (b/a)^(i/nr), so cells keep their shape along r), each cell
    split into two triangles with alternating diagonals; P2 mid-side nodes on the arcs are snapped."""
    from fem.mesh import from_triangles

    nr, nt = nr0 * 2 ** k, nt0 * 2 ** k
    r = a * (b / a) ** np.linspace(0.0, 1.0, nr + 1)
    th = np.linspace(0.0, 0.5 * math.pi, nt + 1)
    R, T = np.meshgrid(r, th, indexing="ij")
    p = np.array([(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel()])
    i, j = np.meshgrid(np.arange(nr), np.arange(nt), indexing="ij")
    n00, n10, n01, n11 = i * (nt + 1) + j, (i + 1) * (nt + 1) + j, i * (nt + 1) + j + 1, (i + 1) * (nt + 1) + j + 1
    alt = ((i + j) % 2).astype(bool)
    t1 = np.where(alt, [n00, n10, n01], [n00, n10, n11]).reshape(3, -1)
    t2 = np.where(alt, [n10, n11, n01], [n00, n11, n01]).reshape(3, -1)
    return from_triangles(sc, p, np.hstack([t1, t2]))


def lame_polar_errors(sc, k):
    from fem.elastic import build_problem
    from fem.solver import solve_linear_scene

    return lame_errors(solve_linear_scene(sc, build_problem(sc, polar_mesh(sc, k))))


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_lame_p2_convergence_rates(plane):
    """P2 with curved boundary edges: L2 stress error O(h^2), displacement O(h^3).

    The stress is the raw quadrature-point stress (a discontinuous P1 field on straight elements),
    integrated with the stiffness rule; a degree-6 or degree-10 rule changes the errors in the
    4th digit only. On nested refinements of the generated (unstructured) mesh the pairwise rates
    are 1.83, 1.88, 1.93, 1.97 (strain): the error constant still changes with the level - the
    refined pattern is irregular along the edges of the coarse mesh, a fraction 2^-k of the
    elements - and non-nested generated meshes give rates scattered around 2 (1.79 .. 2.05).
    On this smooth mapped family the remaining deficit is the O(h^3) term of the error
    (e = C h^2 (1 + c h)): it halves with each level, measured rates (strain) 1.952, 1.977, 1.989,
    1.995; (stress) 1.948, 1.975, 1.988, 1.994. Least-squares slope over levels 1..4: 1.987 (strain),
    1.986 (stress), i.e. 2.0 to two significant figures; displacement rates 3.19 .. 3.02."""
    sc = load_scene(EX).with_(physics=dict(plane=plane))
    errs = np.array([lame_polar_errors(sc, k) for k in range(5)])
    rates = np.log2(errs[:-1] / errs[1:])
    slope = np.polyfit(np.arange(1, 5), -np.log2(errs[1:, 0]), 1)[0]
    assert round(slope, 1) >= 2.0 and slope >= 1.98, (slope, rates)
    assert rates[-1, 0] >= 1.99 and np.all(rates[1:, 0] >= 1.97), rates
    deficit = 2.0 - rates[:, 0]                      # O(h^3) term: the deficit halves per level
    ratio = deficit[1:] / deficit[:-1]
    assert np.all(deficit > 0) and np.all((ratio > 0.35) & (ratio < 0.65)), rates
    assert np.all(rates[:, 1] >= 2.95) and np.all(rates[:, 1] <= 3.25), rates
    assert errs[-1, 0] < 6e-5 and errs[-1, 1] < 1e-6, errs


def test_lame_p2_generated_mesh_rates():
    """The generated (triangle) mesh under nested refinement: rates rise towards 2 (see above)."""
    base = load_scene(EX).with_(fem=dict(mesh_size=0.1, arc_segments=24))
    errs = np.array([lame_errors(fem.solve(base.with_(fem=dict(refine=k)))) for k in range(4)])
    rates = np.log2(errs[:-1] / errs[1:])
    assert np.all(rates[:, 0] >= 1.8) and np.all(np.diff(rates[:, 0]) > 0) and rates[-1, 0] >= 1.9, rates
    assert np.all(rates[:, 1] >= 2.9), rates
    assert errs[-1, 0] < 2e-4 and errs[-1, 1] < 5e-6


def test_lame_p1_rates():
    base = load_scene(EX).with_(fem=dict(order=1, mesh_size=0.1, arc_segments=24))
    errs = np.array([lame_errors(fem.solve(base.with_(fem=dict(refine=k)))) for k in range(3)])
    rates = np.log2(errs[:-1] / errs[1:])
    assert np.all(rates[:, 0] >= 0.85) and rates[-1, 0] >= 0.9 and np.all(rates[:, 1] >= 1.8), rates


def test_lame_nearly_incompressible_no_locking():
    """nu = 0.499 plane strain with P2: displacements do not lock (error ~1e-5, same as nu = 0.3).
    The quadrature-point mean stress of the displacement element oscillates at this nu; the nodal
    stress (deviator projected on P2, mean stress on P1) is within 1 % in L2 and at the bore."""
    d = dict(materials=[dict(name="rubber", rho=1000.0, E=200e9, nu=0.499)],
             geometry=dict(kind="annulus", inner_radius=0.5, outer_radius=1.0, theta=[0.0, 90.0]),
             bc=[dict(part="inner", kind="pressure", p=100e6), dict(part="start", kind="displacement", uy=0.0),
                 dict(part="end", kind="displacement", ux=0.0)],
             physics=dict(plane="strain"), fem=dict(mesh_size=0.05))
    res = fem.solve(scene_from_dict(d))
    es, eu = lame_errors(res)
    assert eu < 1e-4, eu
    st = res.stress_at([[0.0, 0.5], [0.5, 0.0]])[:, [0, 1]]     # hoop stress at the bore
    assert st[0, 0] == pytest.approx(100e6 * 1.25 / 0.75, rel=0.01)
    assert st[1, 1] == pytest.approx(100e6 * 1.25 / 0.75, rel=0.01)
    # L2 error of the nodal (projected) stress field
    a, b, p, nu = 0.5, 1.0, 100e6, 0.499
    A, B = p * a * a / (b * b - a * a), p * a * a * b * b / (b * b - a * a)
    bs = res.sbasis
    x, y = bs.mapping.F(bs.quadrature[0])
    r = np.hypot(x, y)
    c, s = x / r, y / r
    sr, st = A - B / r ** 2, A + B / r ** 2
    ex = [sr * c * c + st * s * s, sr * s * s + st * c * c, (sr - st) * c * s, nu * (sr + st)]
    w = [1, 1, 2, 1]
    num = sum(w[k] * np.sum((np.asarray(bs.interpolate(res.stress[:, k])) - ex[k]) ** 2 * bs.dx) for k in range(4))
    den = sum(w[k] * np.sum(ex[k] ** 2 * bs.dx) for k in range(4))
    assert math.sqrt(num / den) < 0.01, math.sqrt(num / den)


def test_lame_reactions_and_stress_at():
    res = fem.solve(load_scene(EX))
    a, b, p = 0.5, 1.0, 100e6
    A, B = p * a * a / (b * b - a * a), p * a * a * b * b / (b * b - a * a)
    hoop_force = A * (b - a) + B * (1 / a - 1 / b)   # integral of sigma_theta over a..b = p a
    assert hoop_force == pytest.approx(p * a)
    assert res.reaction("start") == pytest.approx([0.0, -p * a], abs=1e-6 * p * a)
    assert res.reaction("end") == pytest.approx([-p * a, 0.0], abs=1e-6 * p * a)
    s = res.stress_at([[0.75, 0.0], [5.0, 5.0]])
    assert s[0, 1] == pytest.approx(A + B / 0.75 ** 2, rel=2e-3)
    assert s[0, 3] == pytest.approx(0.6 * A * 0 + 0.3 * 2 * A, rel=2e-3)   # szz = nu (sr + st) = 2 nu A
    assert np.all(np.isnan(s[1]))


def kirsch_scene(W=40.0, h=2.0, refine=0):
    d = dict(materials=[dict(name="s", rho=1.0, E=200e9, nu=0.3)],
             geometry=dict(kind="plate_with_hole", width=W, height=W, radius=1.0, quarter=True),
             bc=[dict(part="top", kind="traction", ty=1e6), dict(part="bottom", kind="displacement", uy=0.0),
                 dict(part="left", kind="displacement", ux=0.0)],
             physics=dict(plane="stress"), fem=dict(mesh_size=h, arc_segments=128, refine=refine))
    return scene_from_dict(d)


def test_kirsch_peak_hoop_stress():
    # Finite-width reference: Heywood's formula (Peterson's SCF, chart 4.1, fits Howland's solution)
    # gross-section Kt = (2 + (1 - d/W)^3) / (1 - d/W); here d/W = 2 r / W = 0.05 -> 3.0078.
    W = 40.0
    dW = 2.0 / W
    kt_ref = (2 + (1 - dW) ** 3) / (1 - dW)
    res = fem.solve(kirsch_scene(W))
    kt = res.stress_at([[1.0, 0.0]])[0, 1] / 1e6
    assert kt == pytest.approx(kt_ref, rel=0.01)
    assert kt == pytest.approx(3.0, rel=0.01)
    # hoop stress at the top of the hole is -1 x far field (Kirsch), far field is uniform
    s = res.stress_at([[0.0, 1.0], [10.0, 19.0]])[:, 0] / 1e6
    assert s[0] == pytest.approx(-1.0, abs=0.03)
    assert res.stress_at([[10.0, 19.0]])[0, 1] / 1e6 == pytest.approx(1.0, abs=1e-3)


GEOMS = [
    dict(kind="rectangle", x0=0.0, y0=0.0, x1=2.0, y1=1.0),
    dict(kind="disc", center=[0.0, 0.0], radius=1.0),
    dict(kind="annulus", center=[0.0, 0.0], inner_radius=0.5, outer_radius=1.0),
    dict(kind="annulus", center=[0.0, 0.0], inner_radius=0.5, outer_radius=1.0, theta=[30.0, 150.0]),
    dict(kind="plate_with_hole", width=2.0, height=1.0, radius=0.2),
    dict(kind="plate_with_hole", width=2.0, height=1.0, radius=0.2, quarter=True),
    dict(kind="polygon", vertices=[[0, 0], [3, 0], [3, 2], [0, 2]], holes=[[[1, 0.5], [2, 0.5], [1.5, 1.5]]]),
]


@pytest.mark.parametrize("geo", GEOMS, ids=[f"{g['kind']}{k}" for k, g in enumerate(GEOMS)])
def test_meshing_every_geometry(geo):
    from fem.mesh import build_mesh

    d = dict(materials=[dict(name="s", rho=1.0, E=1e9, nu=0.3)], geometry=geo)
    sc = scene_from_dict(d)
    fm = build_mesh(sc)
    from skfem import Basis, ElementTriP2, Functional

    area = Functional(lambda w: 1.0 + 0 * w.x[0]).assemble(Basis(fm.mesh, ElementTriP2(), intorder=4))
    assert area == pytest.approx(sc.geometry.area, rel=1e-5)    # curved P2 edges: O(h^4) area error
    assert set(fm.boundaries) == set(sc.geometry.parts)
    for name, f in fm.boundaries.items():
        assert len(f) > 0, name
        mid = fm.mesh.doflocs[:, fm.mesh.nvertices + f]
        assert np.max(sc.geometry.parts[name].distance(mid.T)) < 1e-9


def test_region_inclusion_is_meshed_conformingly():
    from skfem import Basis, ElementTriP2

    from fem.mesh import build_mesh

    d = dict(materials=[dict(name="matrix", rho=1.0, E=1e9, nu=0.3), dict(name="fibre", rho=1.0, E=1e10, nu=0.2)],
             geometry=dict(kind="rectangle", x0=-1.0, y0=-1.0, x1=1.0, y1=1.0),
             regions=[dict(name="inc", kind="disc", center=[0.1, 0.0], radius=0.3, material="fibre")],
             bc=[dict(part="bottom", kind="fixed"), dict(part="top", kind="traction", ty=1e6)],
             fem=dict(mesh_size=0.2))
    sc = scene_from_dict(d)
    fm = build_mesh(sc)
    b = Basis(fm.mesh, ElementTriP2(), intorder=4)
    area_inc = float(np.sum(b.dx[fm.mat_ids == 1]))
    assert area_inc == pytest.approx(math.pi * 0.09, rel=1e-5)
    res = fem.solve(sc)
    # vertical equilibrium: the bottom reaction balances the top load 1e6 * 2 m
    assert res.reaction("bottom")[1] == pytest.approx(-2e6, rel=1e-9)
    assert set(np.unique(res.mat_ids)) == {0, 1}


def test_write_outputs(tmp_path):
    import json

    import meshio

    res = fem.run(load_scene(EX), tmp_path)
    m = meshio.read(tmp_path / "fem.vtu")
    assert "triangle6" in m.cells_dict
    for key in ("displacement", "stress_xx", "stress_yy", "stress_xy", "stress_zz", "von_mises",
                "equivalent_plastic_strain"):
        assert key in m.point_data
    assert np.allclose(m.point_data["stress_yy"], res.stress[:, 1])
    h = json.loads((tmp_path / "history.json").read_text())
    assert h["converged"] and h["history"][-1]["factor"] == 1.0
    csv = (tmp_path / "history.csv").read_text().splitlines()
    assert csv[0].startswith("step,time,factor") and len(csv) == 3
    assert not list(tmp_path.glob("*.tmp"))


def test_linear_solvers_agree():
    sc = load_scene(EX).with_(fem=dict(mesh_size=0.1))
    u = [fem.solve(sc.with_(fem=dict(linear_solver=k))).u for k in ("superlu", "spsolve", "auto")]
    assert np.allclose(u[0], u[1], rtol=0, atol=1e-12 * np.abs(u[0]).max())
    assert np.allclose(u[0], u[2], rtol=0, atol=1e-12 * np.abs(u[0]).max())


def test_vectorised_assembly_equals_skfem_forms():
    from fem.elastic import build_problem, isotropic_stiffness, tangent_stiffness
    from fem.mesh import build_mesh

    for order in (1, 2):
        sc = load_scene(EX).with_(fem=dict(order=order, mesh_size=0.1), physics=dict(thickness=2.5))
        pb = build_problem(sc, build_mesh(sc))
        K0 = isotropic_stiffness.assemble(pb.basis, mu=pb.G_qp, lam=pb.lam_qp, thick=2.5)
        from fem.elastic import elastic_matrix
        K1 = elastic_matrix(pb)
        assert abs(K0 - K1).max() <= 1e-13 * abs(K0).max()
        D = np.random.default_rng(1).random((3, 3) + pb.G_qp.shape)
        T0 = tangent_stiffness.assemble(pb.basis, D=D, thick=2.5)
        assert abs(T0 - pb.stiffness(D)).max() <= 1e-13 * abs(T0).max()
        # vectorised strains and internal forces equal the skfem interpolation / linear form
        from fem.elastic import internal_force, internal_forces, strain_qp
        u = np.random.default_rng(2).random(pb.ndofs)
        g = pb.basis.interpolate(u).grad
        e0 = np.array([g[0, 0], g[1, 1], g[0, 1] + g[1, 0]])
        assert np.allclose(strain_qp(pb, u), e0, rtol=0, atol=1e-13 * np.abs(e0).max())
        sig = np.random.default_rng(3).random((4,) + pb.G_qp.shape)
        f0 = internal_force.assemble(pb.basis, sig=sig[:3], thick=2.5)
        assert np.allclose(internal_forces(pb, sig), f0, rtol=0, atol=1e-13 * np.abs(f0).max())
