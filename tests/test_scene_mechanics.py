"""One von Mises formula and one default-spacing rule, re-exported where the names were public."""
import numpy as np
import pytest

from scene import load_scene
from scene.mechanics import mean_stress_rows, von_mises, von_mises_rows


def test_von_mises_closed_forms():
    s = 2.5e8
    assert von_mises(s, 0.0, 0.0, 0.0) == pytest.approx(s, rel=1e-15)          # uniaxial
    assert von_mises(0.0, 0.0, s, 0.0) == pytest.approx(np.sqrt(3) * s, rel=1e-15)   # pure shear
    assert von_mises(s, s, 0.0, s) == 0.0                                          # hydrostatic
    nu = 0.3                                                                       # plane-strain uniaxial strain
    assert von_mises(s, nu / (1 - nu) * s, 0.0, nu / (1 - nu) * s) == pytest.approx((1 - 2 * nu) / (1 - nu) * s)
    rows = np.array([[s, 0, 0, 0], [0, 0, s, 0], [s, s, 0, s]])
    np.testing.assert_allclose(von_mises_rows(rows), [s, np.sqrt(3) * s, 0.0], rtol=1e-15, atol=0)
    assert mean_stress_rows(rows).tolist() == [s / 3, 0.0, s]


def test_every_public_name_is_the_one_formula():
    import coupling
    from coupling import analytic
    from fem import result

    rng = np.random.default_rng(3)
    rows = rng.normal(size=(50, 4)) * 1e8
    ref = von_mises_rows(rows)
    assert np.array_equal(analytic.von_mises(rows), ref)
    assert np.array_equal(coupling.intensity(rows), ref)
    assert np.array_equal(result.von_mises(rows.T), ref)
    assert np.array_equal(coupling.mean_stress(rows), mean_stress_rows(rows))


def test_von_mises_rows_refuses_three_components():
    with pytest.raises(ValueError, match=r"4 components .* got shape \(5, 3\)"):
        von_mises_rows(np.zeros((5, 3)))


def test_default_spacing_rule():
    from dem.packing import make_packing

    sc = load_scene("examples/kirsch.toml")
    assert sc.dem_spacing == sc.dem.spacing > 0
    free = sc.with_(dem=dict(spacing=0.0))
    x0, y0, x1, y1 = sc.geometry.bbox
    assert free.dem_spacing == min(x1 - x0, y1 - y0) / 40
    small = load_scene("examples/periodic.toml").with_(dem=dict(spacing=0.0))
    assert make_packing(small).d[0] == pytest.approx(small.dem_spacing, rel=1e-15)
