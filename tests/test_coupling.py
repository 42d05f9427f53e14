"""Coupling: FEM <-> DEM field transfer round trips and metrics (issue 4, item 1)."""
import numpy as np
import pytest

from coupling import TriMesh, analytic, compare, dem_to_fem, evaluate_p0, evaluate_p1, fem_to_dem, surface_layers
from dem.packing import lattice_packing
from dem.packing_random import random_packing
from scene import Rectangle, load_scene

COEF = np.array([[1e6, 2e6, -1e6], [-3e5, 5e5, 4e6], [2e5, -1e6, 1e6], [1e5, 1e5, 3e5]])


def _grid_mesh(n=12, L=1.0):
    import skfem

    m = skfem.MeshTri.init_tensor(np.linspace(0, L, n + 1), np.linspace(0, L, n + 1))
    return TriMesh(m.p, m.t)


@pytest.mark.parametrize("kind", ["hex", "square", "random"])
def test_linear_field_round_trip(kind):
    """A linear stress field sampled on DEM centres, projected (P1 least squares) onto the FEM
    mesh and evaluated back, is reproduced to the projection accuracy (1e-6 relative)."""
    shape = Rectangle(0.0, 0.0, 1.0, 1.0)
    p = random_packing(shape, 0.05, 0.2, 1) if kind == "random" else lattice_packing(shape, kind, 0.05)
    tm = _grid_mesh()
    s = analytic.linear_field(p.x, COEF)
    nodal = dem_to_fem(tm, p.x, s, weights=p.area, space="P1")
    back = evaluate_p1(tm, nodal, p.x)
    inside = np.isfinite(back).all(axis=1)
    assert inside.mean() > 0.9
    err = compare(back, s, p.area)
    assert err["all.tensor.l2"] < 1e-6
    # the vertex values are the field itself
    assert np.allclose(nodal, analytic.linear_field(tm.p.T, COEF), rtol=0, atol=1e-5 * np.abs(COEF).max())
    # L2 projection (mass matrix, element-centre quadrature of the DEM field): first order near the
    # boundary, accurate inside
    l2 = dem_to_fem(tm, p.x, s, weights=p.area, space="P1", method="l2")
    e2 = compare(evaluate_p1(tm, l2, p.x), s, p.area)
    assert e2["all.tensor.l2"] < 0.1
    # P0: cell means of a linear field, error O(h)
    cells = dem_to_fem(tm, p.x, s, weights=p.area, space="P0")
    e0 = compare(evaluate_p0(tm, cells, p.x), s, p.area)
    assert e0["all.tensor.l2"] < 0.1


def test_fem_to_dem_outside_points_and_lame():
    """FEM stress at the DEM centres of the Lame quarter annulus: points outside the polygonal
    mesh are reported and filled from the boundary; the FEM matches the closed form inside."""
    import fem

    sc = load_scene("examples/lame.toml").with_(fem=dict(mesh_size=0.05, order=2))
    res = fem.solve(sc)
    p = lattice_packing(sc.geometry, "hex", 0.05)
    out = fem_to_dem(res, p.x)
    assert np.isfinite(out["stress"]).all()
    assert out["inside"].sum() >= 0.95 * p.n
    nan = fem_to_dem(res, p.x, outside="nan")
    assert np.isnan(nan["stress"][~nan["inside"]]).all()
    ref = analytic.lame(p.x, 0.5, 1.0, 100e6, 0.3)
    layer = surface_layers(p)
    m = compare(out["stress"], ref, p.area, interior=layer >= 1)
    assert m["interior.tensor.l2"] < 0.01
    assert m["all.tensor.l2"] < 0.02


def test_surface_layers_hex():
    p = lattice_packing(Rectangle(0.0, 0.0, 1.0, 1.0), "hex", 0.1)
    layer = surface_layers(p)
    assert (layer[p.surface()] == 0).all()
    assert layer.max() >= 3
    inner = p.x[layer >= 2]
    assert inner[:, 0].min() > 0.15 and inner[:, 1].max() < 0.85


def test_metrics_normalisation():
    r = np.tile([1.0, 0.0, 0.0, 0.3], (10, 1))
    s = r.copy()
    s[:, 0] *= 1.02
    m = compare(s, r)
    assert abs(m["all.xx.l2"] - 0.02) < 1e-12
    assert m["all.yy.l2"] == 0.0
    assert abs(m["all.xx.max"] - 0.02) < 1e-12


def test_dem_to_fem_on_fem_mesh():
    """The projection works on a FemResult's own (curved-boundary) mesh: a linear field sampled
    on the hex packing of the Lame annulus comes back at the mesh vertices."""
    import fem

    sc = load_scene("examples/lame.toml").with_(fem=dict(mesh_size=0.1, order=2))
    res = fem.solve(sc)
    p = lattice_packing(sc.geometry, "hex", 0.04)
    s = analytic.linear_field(p.x, COEF)
    nodal = dem_to_fem(res, p.x, s, weights=p.area)
    verts = res.vertices
    err = np.abs(nodal - analytic.linear_field(verts, COEF)).max() / np.abs(s).max()
    assert err < 1e-5


def test_fem_probe_failure_is_handled():
    """A DEM centre exactly on the inclusion outline (a vertex of the polygon region) makes the
    FEM's isoparametric probe raise; fem_to_dem reports it and interpolates there instead."""
    import fem
    from benchmarks.cases import inclusion_scene

    sc = inclusion_scene("tiny", "stiff")
    res = fem.solve(sc)
    pts = np.array([[0.1, 0.2 * np.sqrt(3) / 2], [0.5, 0.5]])
    out = fem_to_dem(res, pts)
    assert np.isfinite(out["stress"]).all()
    assert abs(out["stress"][1, 0] - res.stress_at(pts[1:])[0, 0]) < 1e-6 * abs(out["stress"][1, 0])


def test_coupling_needs_only_the_public_fem_surface():
    """fem_to_dem / dem_to_fem on an object that has only FemResult's documented surface give the
    same numbers as on the FemResult itself (coupling reaches no solver internals)."""
    import fem

    sc = load_scene("examples/lame.toml").with_(fem=dict(mesh_size=0.1, order=2))
    res = fem.solve(sc)

    class Surface:
        nodes, u, stress = res.nodes, res.u, res.stress
        triangulation = staticmethod(res.triangulation)
        stress_at = staticmethod(res.stress_at)
        displacement_at = staticmethod(res.displacement_at)

    p, t = res.triangulation()
    assert p.shape == (2, len(res.vertices)) and t.shape[0] == 3 and t.min() == 0 and t.max() == p.shape[1] - 1
    assert np.array_equal(p.T, res.vertices)
    a, b = 0.5, 1.0                          # quarter annulus: the chords cut off the sagitta segments
    area = TriMesh(p, t).areas.sum()
    assert 0.99 * np.pi / 4 * (b * b - a * a) < area < np.pi / 4 * (b * b - a * a)
    pts = lattice_packing(sc.geometry, "hex", 0.04).x
    o1, o2 = fem_to_dem(res, pts), fem_to_dem(Surface(), pts)
    assert np.array_equal(o1["stress"], o2["stress"]) and np.array_equal(o1["displacement"], o2["displacement"])
    s = analytic.linear_field(pts, COEF)
    assert np.array_equal(dem_to_fem(res, pts, s), dem_to_fem(Surface(), pts, s))


def test_p1_mesh_refuses_other_objects():
    from coupling import p1_mesh

    with pytest.raises(TypeError, match="expected a FemResult, a triangle mesh .* got object"):
        p1_mesh(object())
