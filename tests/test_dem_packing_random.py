"""Random (Voronoi) packings: area partition, bonds, order, periodicity, divergence identity."""
import math

import numpy as np
import pytest

from dem.packing_random import random_packing
from scene import PeriodicCell, PlateWithHole, Polygon, Rectangle, SceneError

D = 1.0


@pytest.fixture(scope="module")
def periodic():
    return random_packing(PeriodicCell(14.0, 11.0), D, 0.2, 0)


@pytest.fixture(scope="module")
def plate():
    return random_packing(PlateWithHole(14.0, 12.0, 3.0), D, 0.2, 1)


def _divergence_tensor(p):
    """Per element sum_j S (c_ij - x_i) (x) n_ij over its faces (c_ij: face midpoint)."""
    dx = p.bond_vectors()
    n = dx / np.linalg.norm(dx, axis=1)[:, None]
    t = np.zeros((p.n, 2, 2))
    off = p.face_offset                       # c - x[bi]
    np.add.at(t, p.bi, p.S[:, None, None] * off[:, :, None] * n[:, None, :])
    np.add.at(t, p.bj, p.S[:, None, None] * (off - dx)[:, :, None] * (-n)[:, None, :])
    return t


def test_periodic_area_partition_is_exact(periodic):
    p = periodic
    assert p.kind == "random" and np.allclose(p.cell, [14.0, 11.0])
    assert abs(p.area.sum() - 14.0 * 11.0) <= 1e-10 * 14.0 * 11.0
    assert np.allclose(p.d, np.sqrt(4 * p.area / math.pi))
    assert not p.surface().any()
    # dense: mean cell area close to the hex cell of the drawn sizes
    hex_a = math.sqrt(3) / 2 * D * D * (1 + 0.2 ** 2 / 3)
    assert abs(p.area.mean() / hex_a - 1) < 0.05
    assert np.all((p.x >= 0) & (p.x < p.cell))


def test_plate_with_hole_area_partition(plate):
    shape = PlateWithHole(14.0, 12.0, 3.0)
    poly = shape.to_shapely(D / 8)
    assert abs(plate.area.sum() - poly.area) <= 1e-9 * poly.area
    # the polygonised hole (chords of length <= d/8) differs from the circle by < 2 pi r s^2/(8 r)
    assert abs(plate.area.sum() - shape.area) <= 2 * math.pi * (D / 8) ** 2 / 8 * 1.01
    assert np.all(shape.contains(plate.x))


def test_surface_is_the_clipped_layer(plate):
    shape = PlateWithHole(14.0, 12.0, 3.0)
    s = plate.surface()
    assert s.dtype == bool and s.shape == (plate.n,) and 20 < s.sum() < plate.n / 2
    k, dist = shape.nearest_part(plate.x)
    assert dist[s].max() < 1.5 * D           # clipped cells touch the boundary
    assert dist[~s].min() > 0.1 * D
    assert np.all(dist[dist > 2 * D] > 0) and not s[dist > 2 * D].any()


@pytest.mark.parametrize("which", ["periodic", "plate"])
def test_bonds_unique_symmetric_and_well_formed(which, request):
    p = request.getfixturevalue(which)
    key = np.column_stack([p.bi, p.bj, p.shift])
    assert len(np.unique(key, axis=0)) == p.n_bonds
    assert len(np.unique(np.column_stack([p.bi, p.bj]), axis=0)) == p.n_bonds
    assert np.all(p.bi < p.bj)
    assert np.all(np.diff(p.bi) >= 0)                       # sorted by (i, j)
    r = np.linalg.norm(p.bond_vectors(), axis=1)
    assert np.allclose(p.qi, r / 2, rtol=1e-12) and np.allclose(p.qj, r / 2, rtol=1e-12)
    assert np.all(p.S > 1e-6 * D)
    assert p.coordination().min() >= 3
    # the face midpoint lies on the perpendicular bisector of the bond
    dx = p.bond_vectors()
    n = dx / r[:, None]
    assert np.abs(np.sum((p.face_offset - dx / 2) * n, axis=1)).max() < 1e-9 * D
    # neighbour relation is symmetric: every element sees each neighbour once
    adj = {}
    for a, b in zip(p.bi, p.bj):
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)
    assert all(a in adj[b] for a in adj for b in adj[a])


def test_periodic_bond_vectors_consistent(periodic):
    p = periodic
    dx = p.bond_vectors()
    r = np.linalg.norm(dx, axis=1)
    assert r.max() < 2.5 * D and r.min() > 0.4 * D         # a wrong image would be ~ cell size
    across = np.any(p.shift != 0, axis=1)
    assert across.sum() > 10
    raw = p.x[p.bj] - p.x[p.bi]
    assert np.all(np.linalg.norm(raw[across], axis=1) > 5 * D)
    # the shift is the minimum image
    mi = raw - np.round(raw / p.cell) * p.cell
    assert np.allclose(mi, dx, atol=1e-12)


def test_morton_order(plate):
    step = np.linalg.norm(np.diff(plate.x, axis=0), axis=1).mean()
    shuffled = plate.x[np.random.default_rng(0).permutation(plate.n)]
    rand = np.linalg.norm(np.diff(shuffled, axis=0), axis=1).mean()
    assert step < 2.0 * D and step < rand / 4


def test_reproducible_for_a_seed():
    a = random_packing(PeriodicCell(8.0, 8.0), D, 0.3, 7)
    b = random_packing(PeriodicCell(8.0, 8.0), D, 0.3, 7)
    c = random_packing(PeriodicCell(8.0, 8.0), D, 0.3, 8)
    for f in ("x", "d", "area", "bi", "bj", "S", "qi", "qj", "shift"):
        assert np.array_equal(getattr(a, f), getattr(b, f))
    assert a.n != c.n or not np.allclose(a.x, c.x)


def test_dispersion_widens_the_size_distribution():
    cv = []
    for disp in (0.0, 0.4, 0.8):
        p = random_packing(PeriodicCell(16.0, 16.0), D, disp, 2)
        cv.append(p.d.std() / p.d.mean())
        lo, hi = p.source_d.min(), p.source_d.max()
        assert lo >= D * (1 - disp) - 1e-12 and hi <= D * (1 + disp) + 1e-12
    assert cv[0] < cv[1] < cv[2]


@pytest.mark.parametrize("which", ["periodic", "plate"])
def test_divergence_identity_interior_cells(which, request):
    p = request.getfixturevalue(which)
    t = _divergence_tensor(p)
    inner = ~p.surface()
    assert inner.sum() > 50
    err = np.linalg.norm(t[inner] - p.area[inner, None, None] * np.eye(2), axis=(1, 2)) / p.area[inner]
    assert err.max() < 1e-10
    # the q n approximation of the face moment is not exact for random cells
    g = p.geometric_identity_error()[inner]
    assert g.mean() > 1e-2


def test_rectangle_corners_and_lloyd_zero():
    p = random_packing(Rectangle(0.0, 0.0, 6.0, 4.0), D, 0.0, 3, lloyd=0)
    assert abs(p.area.sum() - 24.0) < 1e-9 * 24.0 and p.coordination().min() >= 3


def test_bad_input():
    with pytest.raises(SceneError):
        random_packing(PeriodicCell(10.0, 10.0), D, 0.95, 0)
    with pytest.raises(SceneError):
        random_packing(PeriodicCell(10.0, 10.0), 0.0, 0.2, 0)
    with pytest.raises(SceneError):
        random_packing(PeriodicCell(10.0, 10.0), D, 0.2, -1)
    with pytest.raises(SceneError):
        random_packing(PeriodicCell(2.0, 10.0), D, 0.2, 0)


def test_too_thin_geometry_is_a_scene_error():
    with pytest.raises(SceneError, match="thin parts"):
        random_packing(Rectangle(0.0, 0.0, 10.0, 0.6), 0.5, 0.2, 0)   # ~1 element across
    arms = Polygon(((0, 0), (10, 0), (10, 1), (1, 1), (1, 8), (0, 8)))   # arms 1 wide = 4 d
    p = random_packing(arms, 0.25, 0.2, 0)
    assert p.coordination().min() >= 3 and abs(p.area.sum() - 17.0) < 1e-9 * 17.0


def _imports(src):
    """Modules a source imports, plus ``module.name`` for every private name it imports."""
    import ast
    mods = set()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.ImportFrom):
            mods.add(("." * node.level) + (node.module or ""))
            mods.update(f"{'.' * node.level}{node.module or ''}.{a.name}" for a in node.names if a.name.startswith("_"))
        elif isinstance(node, ast.Import):
            mods.update(a.name for a in node.names)
    return mods


def test_no_import_circle_and_no_private_imports():
    """dem.packing -> dem.packing_random -> dem.packing_base, never back; nothing private crosses."""
    base, rand, lat = (_imports(open(f"dem/{m}.py").read()) for m in ("packing_base", "packing_random", "packing"))

    def private(mods):
        return {m for m in mods if m.split(".")[-1].startswith("_") and m != "__future__"}
    assert not {m for m in base if "packing" in m}
    assert ".packing" not in rand and not private(rand)
    assert ".packing_random" in lat and not private(lat)
    old = _imports("from .packing import Packing, _finish\n")   # the former packing_random line is caught
    assert ".packing" in old and private(old) == {".packing._finish"}


def test_every_packing_attribute_is_declared(plate):
    from dataclasses import fields

    from dem.packing import lattice_packing
    from dem.packing_base import Packing

    declared = {f.name for f in fields(Packing)}
    lat = lattice_packing(Rectangle(0.0, 0.0, 1.0, 1.0), "hex", 0.1)
    for p in (plate, lat):
        assert set(vars(p)) == declared
    assert plate.clipped is not None and plate.clipped.dtype == bool and np.array_equal(plate.surface(), plate.clipped)
    assert lat.clipped is None and lat.face_offset is None and lat.source_d is None
    with pytest.raises(ValueError, match=r"Packing.source_d must have shape \(%d,\)" % plate.n):
        Packing(plate.x, plate.d, plate.area, plate.bi, plate.bj, plate.S, plate.qi, plate.qj, plate.shift,
                kind="random", source_d=plate.d[:-1])
