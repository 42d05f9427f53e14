"""The FEM's failure-initiation prediction (coupling.initiation, issue 13 item 4): uniform tension
against the criteria's closed forms, the Kirsch hole against its hoop stress, the scaling with the
strength, the homogeneity the prediction rests on, and bad input. FEM only (fast)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import fem
from coupling import analytic, check_homogeneous, initiation_factor, initiation_from_stress
from scene.fracture import HMH, Criterion, DruckerPrager, MohrCoulomb
from scene.scene import scene_from_dict

E, NU, S = 70e9, 0.25, 1e6
CRITS = {"hmh": HMH(10e6), "drucker-prager": DruckerPrager(3e6, 30e6),
         "mohr-coulomb": MohrCoulomb(20e6, 30.0, 12e6)}


def plate_scene(plane, width=0.4, height=0.6, h=0.1, hole=None, factor=1.0):
    """A plate in uniaxial tension S along y (traction on 'top', rollers on 'bottom' and 'left':
    the uniform state is exact), or a quarter plate with a hole of radius ``hole`` loaded along x."""
    if hole is None:
        geom = {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": width, "y1": height}
        load = {"part": "top", "kind": "traction", "ty": S}
    else:
        geom = {"kind": "plate_with_hole", "width": width, "height": height, "radius": hole, "quarter": True}
        load = {"part": "right", "kind": "traction", "tx": S}
    return scene_from_dict({
        "scene": {"name": "initiation"}, "physics": {"plane": plane},
        "materials": [dict(name="m", rho=2500.0, E=E, nu=NU)], "geometry": geom,
        "bc": [load, {"part": "left", "kind": "displacement", "ux": 0.0},
               {"part": "bottom", "kind": "displacement", "uy": 0.0}],
        "loading": {"programme": [["ramp", 1.0, factor]]}, "fem": {"order": 2, "mesh_size": h}})


@pytest.fixture(scope="module")
def uniform():
    """FEM solutions of the uniform plate, plane stress and strain, solved at load factor 2.5
    (the prediction divides it out), and points inside and on its edges."""
    rng = np.random.default_rng(3)
    pts = np.vstack([rng.uniform([0.01, 0.01], [0.39, 0.59], (40, 2)), [[0.0, 0.3], [0.4, 0.3], [0.2, 0.6]]])
    return {pl: fem.solve(plate_scene(pl, factor=2.5)) for pl in ("stress", "strain")}, pts


def unit_state(plane):
    """The exact unit-load stress of the uniform plate [sxx, syy, sxy, szz]."""
    return np.array([0.0, S, 0.0, NU * S if plane == "strain" else 0.0])


@pytest.mark.parametrize("name", list(CRITS))
def test_uniform_tension_closed_form(uniform, name):
    """Plane stress: the factor is the criterion's closed-form uniaxial tensile strength over S
    (HMH sigma_c, Drucker-Prager its tensile strength, Mohr-Coulomb min(2 c cos / (1 + sin), T))."""
    res, pts = uniform
    crit = CRITS[name]
    ini = initiation_factor(res["stress"], crit, pts)
    assert ini.unit_factor == 2.5
    assert np.allclose(ini.stress, unit_state("stress"), rtol=0, atol=1e-9 * S)
    lam = crit.strength("tension") / S
    assert ini.factor == pytest.approx(lam, rel=1e-9)
    if name == "mohr-coulomb":                  # the cut-off governs: T = 12 MPa < 2 c cos/(1 + sin) = 23.1 MPa
        assert lam == pytest.approx(12.0)
    # every point reaches the criterion at the same factor (uniform state)
    assert np.ptp(ini.factors()) <= 1e-8 * lam
    assert ini.n_fallback == 0


def test_uniform_tension_plane_strain_hmh(uniform):
    """Plane strain: szz = nu S from the FEM, s_int = S sqrt(1 - nu + nu^2), lam = sigma_c / s_int."""
    res, pts = uniform
    ini = initiation_factor(res["strain"], CRITS["hmh"], pts)
    assert np.allclose(ini.stress, unit_state("strain"), rtol=0, atol=1e-9 * S)
    assert ini.factor == pytest.approx(10e6 / (S * math.sqrt(1 - NU + NU * NU)), rel=1e-9)
    proj = initiation_factor(res["strain"], CRITS["hmh"], pts, field="projected")
    assert proj.factor == pytest.approx(ini.factor, rel=1e-8)


@pytest.mark.parametrize("name", list(CRITS))
def test_double_strength_doubles_factor(uniform, name):
    """A criterion with every strength doubled doubles the factor (two-sided: exactly 2, not more
    or less); with the strength halved, half."""
    res, pts = uniform
    crit = CRITS[name]
    lam = initiation_factor(res["stress"], crit, pts).factor
    dbl = {"hmh": lambda k: HMH(k * 10e6), "drucker-prager": lambda k: DruckerPrager(k * 3e6, k * 30e6),
           "mohr-coulomb": lambda k: MohrCoulomb(k * 20e6, 30.0, k * 12e6)}[name]
    assert initiation_factor(res["stress"], dbl(2.0), pts).factor / lam == pytest.approx(2.0, rel=1e-12)
    assert initiation_factor(res["stress"], dbl(0.5), pts).factor / lam == pytest.approx(0.5, rel=1e-12)


@pytest.mark.parametrize("name", list(CRITS))
def test_criteria_homogeneous(name):
    """f(l s) = l f(s) for l > 0 on random 3D stress states (both signs, shear), as the prediction
    assumes, and 1 / f equals the criterion's own bisection on ``value`` alone."""
    rng = np.random.default_rng(7)
    s = rng.normal(0.0, 1e6, (200, 4))
    crit = CRITS[name]
    assert check_homogeneous(crit, s) <= 1e-13
    for lam in (1e-3, 0.37, 5.0, 1e4):
        f = crit.value(s[:, 0], s[:, 1], s[:, 3], s[:, 2])
        fl = crit.value(lam * s[:, 0], lam * s[:, 1], lam * s[:, 3], lam * s[:, 2])
        assert np.allclose(fl, lam * f, rtol=1e-13, atol=1e-13 * np.abs(f).max() * lam)
    ini = initiation_from_stress(s, crit)
    k = ini.index
    bis = crit.load_factor_bisect(s[k, 0], s[k, 1], s[k, 3], s[k, 2])
    assert ini.factor == pytest.approx(bis, rel=1e-10)


class _Squared(Criterion):
    """A broken criterion, (s_int / 10 MPa)^2: homogeneous of degree two."""

    def value(self, sxx, syy, szz, sxy):
        return (HMH(10e6).value(sxx, syy, szz, sxy)) ** 2

    def describe(self):
        return "squared HMH"


def test_bad_input():
    """A criterion that is not homogeneous of degree one, non-finite stresses, a wrong shape and
    a zero unit factor are refused; a state that never breaks gives an infinite factor."""
    s = np.array([[1e6, 2e6, 0.5e6, 0.0]])
    with pytest.raises(ValueError, match="not positively homogeneous"):
        initiation_from_stress(s, _Squared())
    with pytest.raises(ValueError, match="no finite stress"):
        initiation_from_stress(np.array([[np.nan, 0, 0, 0]]), CRITS["hmh"])
    with pytest.raises(ValueError, match="shape"):
        initiation_from_stress(np.zeros((3, 3)), CRITS["hmh"])
    with pytest.raises(ValueError, match="unit_factor"):
        initiation_from_stress(s, CRITS["hmh"], unit_factor=0.0)
    hydro = initiation_from_stress(np.array([[-1e6, -1e6, 0.0, -1e6]]), CRITS["drucker-prager"])
    assert hydro.factor == math.inf and hydro.index == -1


@pytest.fixture(scope="module")
def kirsch():
    """A quarter plate 40 R wide (full plate: 2 R / W = 0.05) with a hole of R = 0.1 m, plane
    stress, h = 0.02 m (12 s here)."""
    return fem.solve(plate_scene("stress", width=4.0, height=4.0, h=0.02, hole=0.1))


def test_kirsch_hole_hmh(kirsch):
    """HMH at the hole edge: in an infinite plate the hoop stress at the top of the hole is 3 S
    (radial 0), so lam = sigma_c / (3 S). Measured on this plate (edge points r = R (1 + 1e-9)):
    -0.82 % (element stress) and -0.62 % (projected); Heywood's finite-width SCF (2 + (1 - 2R/W)^3)
    / (1 - 2R/W) = 3.007 accounts for -0.23 %, the plate's finite height for most of the rest
    (the same at h = 0.01: -0.82 %). Band: -1.5 % .. 0. At 1.05 R (the DEM's first-layer points at
    R/d = 10) the FEM against Kirsch's field there: measured -1.44 %."""
    R = 0.1
    th = np.linspace(0.0, math.pi / 2, 181)
    crit = CRITS["hmh"]
    edge = R * (1 + 1e-9) * np.column_stack([np.cos(th), np.sin(th)])
    lam_inf = 10e6 / (3 * S)
    for field in ("element", "projected"):
        ini = initiation_factor(kirsch, crit, edge, field=field)
        assert -0.015 <= ini.factor / lam_inf - 1 <= 0.0, field
        ang = math.degrees(math.atan2(ini.point[1], ini.point[0]))
        assert 85.0 <= ang <= 90.0, (field, ang)   # the top (load along x); measured 89.5 and 87.5 deg
    ring = 1.05 * R * np.column_stack([np.cos(th), np.sin(th)])
    ex = analytic.kirsch(ring, R, S, NU, "stress")
    lam_ex = initiation_from_stress(ex, crit, ring).factor
    ini = initiation_factor(kirsch, crit, ring)
    assert -0.02 <= ini.factor / lam_ex - 1 <= 0.0
    # a point next to the hole's side (theta = 0, hoop stress -S) breaks later than the top
    side = initiation_factor(kirsch, crit, ring[:1])
    assert side.factor > 2.5 * ini.factor


# --------------------------------------------------------------------------- the verify case (DEM)
#: the closed-surface run's first break against the FEM at tiny size (R/d = 5): measured -3.25 %
TINY_CLOSED_BAND = (-0.05, -0.015)


def test_hole_initiation_case_tiny():
    """``hole-initiation`` at tiny size (R/d = 5; runs the DEM): the physics, two-sided. The loading
    is quasi-static (the dynamic first break equals the DEM's own static prediction to 0.1 %),
    the first break is in the first pair layer at the hole, next to where the FEM predicts it, at a
    factor within a band about the measured value (hex-fitted with the closed surface -3.25 %, hex
    bonded +6.5 % against the FEM: the bonded surface's error, see docs/verification.md), and
    every crack runs perpendicular to the load within 10 degrees."""
    from benchmarks import cases as C

    r = C.get("hole-initiation").run(size="tiny")
    m = r["metrics"]
    assert r["passed"], {k: m.get(k) for k, ok in r["checks"].items() if not ok}
    for pk in ("hex-fitted", "hex"):
        assert m[f"{pk}.quasi_static_err"] <= 1e-3
        assert m[f"{pk}.first_in_layer"] == 1.0
        assert 0.0 < m[f"{pk}.first_break_depth_over_d"] <= 1.0      # at the hole, not elsewhere
        assert 0.0 <= m[f"{pk}.crack_angle_max_deg"] <= 10.0
        assert m[f"{pk}.n_cracks"] >= 1 and m[f"{pk}.crack_length_max_over_R"] >= 0.3
    assert TINY_CLOSED_BAND[0] <= m["hex-fitted.first_break_err"] <= TINY_CLOSED_BAND[1]
    assert 0.03 <= m["hex.first_break_err"] <= 0.10


def test_first_layer_points():
    """The DEM's first-layer points: the contact points of exactly the bonds with a surface element,
    on a hex plate with a hole at x_i + q_i n (the bond midpoint on this uniform lattice), within
    1.5 spacings of a surface (a staircase cell lies deeper); every other bond's point is at least
    one row (0.866 d) in."""
    from benchmarks.cases_fracture import bond_points, first_layer_points, hole_scene
    from dem.packing import make_packing

    sc = hole_scene("hex", R_over_d=5, h=0.02)
    pk = make_packing(sc)
    d = sc.dem.spacing
    pts, b = first_layer_points(pk)
    surf = pk.surface()
    assert set(b.tolist()) == set(np.flatnonzero(surf[pk.bi] | surf[pk.bj]).tolist()) and 0 < len(b) < pk.n_bonds
    mid = 0.5 * (pk.x[pk.bi[b]] + pk.x[pk.bj[b]])
    assert np.allclose(pts, mid, rtol=0, atol=1e-12)

    def depth(p):   # distance to the plate's edges or the hole's circle
        return np.minimum.reduce([p[:, 0] + 0.3, 0.3 - p[:, 0], p[:, 1] + 0.3, 0.3 - p[:, 1],
                                  np.hypot(p[:, 0], p[:, 1]) - 0.1])
    assert depth(pts).max() <= 1.5 * d          # (the staircase: measured 1.34 d)
    rest = np.setdiff1d(np.arange(pk.n_bonds), b)
    assert depth(bond_points(pk)[rest]).min() >= 0.85 * d   # measured 0.866 d (sqrt(3)/2: the next row)
