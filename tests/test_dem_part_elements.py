"""Which DEM elements lie on a boundary part (issue 11 finding 6: uniaxial.toml's top got none)."""
import numpy as np
import pytest

from dem.packing import make_packing, part_elements
from scene import load_scene


def _rows(x, axis):
    return np.round(x[:, axis] / 1e-9).astype(np.int64)


@pytest.mark.parametrize("d", [0.05, 0.02, 0.015, 0.01])
def test_every_edge_of_the_block_gets_exactly_its_outer_layer(d):
    """Top/bottom: exactly the highest/lowest lattice row; left/right: exactly the outermost element
    of every row (an odd hex row ends d/2 further in than an even one), corners in both."""
    sc = load_scene("examples/uniaxial.toml").with_(dem={"spacing": d})
    p = make_packing(sc)
    parts = part_elements(p, sc.geometry)
    y = _rows(p.x, 1)
    assert set(parts["top"]) == set(np.flatnonzero(y == y.max()))
    assert set(parts["bottom"]) == set(np.flatnonzero(y == y.min()))
    for row in np.unique(y):
        idx = np.flatnonzero(y == row)
        assert idx[np.argmax(p.x[idx, 0])] in parts["right"]
        assert idx[np.argmin(p.x[idx, 0])] in parts["left"]
    nrows = len(np.unique(y))
    assert len(parts["right"]) == len(parts["left"]) == nrows


@pytest.mark.parametrize("d, gap", [(0.02, 0.637), (0.015, 0.849)])
def test_the_distance_rule_alone_misses_the_top(d, gap):
    """The old rule (surface elements within 0.6 d of the part) finds no element on the top: the
    top row ends ``gap * d`` below it (the check above fails on it)."""
    sc = load_scene("examples/uniaxial.toml").with_(dem={"spacing": d})
    p = make_packing(sc)
    dist = sc.geometry.parts["top"].distance(p.x)
    assert dist.min() / d == pytest.approx(gap, abs=5e-4)
    assert not np.any(p.surface() & (dist <= 0.6 * d))
    assert len(part_elements(p, sc.geometry)["top"]) > 0


@pytest.mark.parametrize("example", ["lame", "kirsch", "inclusion"])
def test_examples_with_curves_keep_the_distance_rule_selection(example):
    """Where the 0.6 d rule already found the layer (all verify scenes: checked), nothing changes."""
    sc = load_scene(f"examples/{example}.toml")
    p = make_packing(sc)
    new = part_elements(p, sc.geometry)
    surf = p.surface()
    for bc in sc.bcs:
        if bc.kind in ("fixed", "displacement", "velocity"):
            old = np.flatnonzero(surf & (sc.geometry.parts[bc.part].distance(p.x) <= 0.6 * p.d))
            assert np.array_equal(new[bc.part], old), bc.part


def test_random_packing_uses_the_clipped_cells():
    sc = load_scene("examples/uniaxial.toml").with_(dem={"packing": "random", "spacing": 0.05})
    p = make_packing(sc)
    parts = part_elements(p, sc.geometry)
    for name, part in sc.geometry.parts.items():
        assert len(parts[name]) > 0
        assert p.clipped[parts[name]].all() and (part.distance(p.x[parts[name]]) <= 0.6 * p.d[parts[name]]).all()
