"""Hardening curves in the DEM (issue 10, acceptance 4).

The kernels evaluate a material's hardening curve in compiled code
(``dem.plastic.hardening_eval`` on the tables of ``dem.plastic.hardening_tables``); the scene
defines it (``Hardening.sigma_y`` and ``.slope``, scene/material.py). Here, for every kind, the two
agree to 1e-12 relative from first yield (ep = 0) to large plastic strains, at, just before and
just after table breakpoints and beyond the last one; a homogeneous DEM path (a periodic cell in
monotonic plane-strain shear) with power and with table hardening follows the J2 closed form;
and the comparison rejects the old power-law value ``a + k max(ep, 1e-14)^n`` (269.9 MPa instead
of 250 MPa at ep = 0).
"""
import math

import numpy as np
import pytest

from dem.homogeneous import periodic_scene
from dem.packing import periodic_lattice
from dem.plastic import hardening_eval, hardening_tables
from dem.simulation import Simulation
from scene import LoadingProgramme, material

RTOL = 1e-12
SY = 250e6

# the hardening tables a user writes in a scene file (materials[k].hardening)
SPECS = {
    "linear": {"kind": "linear", "H": 20e9},
    "perfect": {"kind": "perfect"},
    "power": {"kind": "power", "k": 500e6, "n": 0.1},
    "power-n1": {"kind": "power", "k": 2e9, "n": 1.0},
    "voce": {"kind": "voce", "saturation": 400e6, "b": 300.0, "H": 1e9},
    "table": {"kind": "table", "ep": [0.0, 2e-4, 5e-4, 1e-3], "sy": [250e6, 280e6, 300e6, 310e6]},
}
TABLE_EP = SPECS["table"]["ep"]


def _materials():
    return [material(name, rho=7800.0, E=200e9, nu=0.3, yield_stress=SY, hardening=dict(spec))
            for name, spec in SPECS.items()]


def _ep_grid():
    """0 (first yield), a log sweep to ep = 2, every table breakpoint, 1e-9 relative either side
    of it, and points beyond the last one (the extrapolation)."""
    pts = [0.0, 1e-300, 1e-14, 1e-12, 1e-10]
    pts += list(np.logspace(-9, math.log10(2.0), 60))
    for e in TABLE_EP[1:]:
        pts += [e, e * (1 - 1e-9), e * (1 + 1e-9), np.nextafter(e, 0.0), np.nextafter(e, 1.0)]
    pts += [TABLE_EP[-1] * f for f in (1.5, 10.0, 1000.0)]
    return np.array(sorted(set(pts)))


def _rel_err(got, want):
    """|got - want| / |want| (0 where both are 0, inf where only want is 0)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    diff = np.abs(got - want)
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.where(want != 0.0, diff / np.abs(want), np.where(diff == 0.0, 0.0, np.inf))
    return err


def assert_curve_matches(evaluate, hardening, eps, name):
    """``evaluate(ep) -> (sigma_y, slope)`` equals the scene's curve to RTOL at every ep."""
    got = np.array([evaluate(float(e)) for e in eps])
    want_s, want_h = hardening.sigma_y(eps), hardening.slope(eps)
    es, eh = _rel_err(got[:, 0], want_s), _rel_err(got[:, 1], want_h)
    ks, kh = int(np.argmax(es)), int(np.argmax(eh))
    assert es[ks] <= RTOL, f"{name}: yield stress off by {es[ks]:.3g} relative at ep = {eps[ks]:.17g}"
    assert eh[kh] <= RTOL, f"{name}: slope off by {eh[kh]:.3g} relative at ep = {eps[kh]:.17g}"
    return float(es.max()), float(eh.max())


@pytest.mark.parametrize("name", list(SPECS))
def test_dem_curve_equals_scene_curve(name):
    """The compiled evaluation of the kernels equals the scene's curve to 1e-12 relative."""
    mats = _materials()
    codes, params = hardening_tables(mats)
    row = list(SPECS).index(name)
    m = mats[row]
    eps = _ep_grid()
    es, eh = assert_curve_matches(lambda e: hardening_eval(codes[row], params, row, e), m.hardening, eps, name)
    assert m.hardening.sigma_y(0.0) == SY  # first yield is at the yield stress itself
    print(f"{name}: max relative error sigma_y {es:.2e}, slope {eh:.2e}")


def _old_power_eval(a, k, n, ep):
    """The power-law evaluation before the fix (main before 2ad6c20)."""
    es = max(ep, 1e-14)
    return a + k * es ** n, k * n * es ** (n - 1.0)


def test_check_rejects_the_old_power_law_value():
    """The same assertion fails on the old formula: 269.9 MPa instead of 250 MPa at ep = 0."""
    m = material("p", rho=7800.0, E=200e9, nu=0.3, yield_stress=SY, hardening=dict(SPECS["power"]))
    h = m.hardening
    old = _old_power_eval(SY, h.k, h.n, 0.0)[0]
    assert abs(old - 269.9e6) < 0.05e6  # the value the review found
    with pytest.raises(AssertionError, match=r"power: yield stress off by .* at ep = 0"):
        assert_curve_matches(lambda e: _old_power_eval(SY, h.k, h.n, e), h, np.array([0.0, 1e-3]), "power")
    # a table whose breakpoint slope came from the segment ending there fails as well
    t = material("t", rho=7800.0, E=200e9, nu=0.3, yield_stress=SY, hardening=dict(SPECS["table"])).hardening
    e, s = np.asarray(t.ep), np.asarray(t.sy)

    def left_slope(ep):
        k = int(np.clip(np.searchsorted(e, ep, side="left") - 1, 0, len(e) - 2))
        return float(t.sigma_y(ep)), (s[k + 1] - s[k]) / (e[k + 1] - e[k])

    with pytest.raises(AssertionError, match="table: slope off"):
        assert_curve_matches(left_slope, t, np.array([TABLE_EP[1]]), "table")


# ---------------------------------------------------------------- homogeneous path against J2
def shear_closed_form(mat, exy):
    """Monotonic plane-strain pure shear (tensor shear strain ``exy`` >= 0) of a J2 material
    point with isotropic hardening ``sigma_y(ep)``: the path is radial, so the total-strain answer
    is exact. Yield: sqrt(3) sigma_xy = sigma_y(ep), sigma_xy = 2G (exy - sqrt(3)/2 ep).
    Returns (sigma_xy, ep); ep from the monotone scalar equation by bisection to round-off."""
    G, h = mat.G, mat.hardening
    q_el = 2.0 * math.sqrt(3.0) * G * exy
    if q_el <= float(h.sigma_y(0.0)):
        return 2.0 * G * exy, 0.0
    lo, hi = 0.0, 2.0 * exy / math.sqrt(3.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if q_el - 3.0 * G * mid - float(h.sigma_y(mid)) > 0.0:
            lo = mid
        else:
            hi = mid
    ep = 0.5 * (lo + hi)
    return float(h.sigma_y(ep)) / math.sqrt(3.0), ep


def shear_path_error(mat, amplitude=2.0, steps=600, ref=None):
    """Periodic hex cell (6 x 6) in plane-strain shear, ramped to ``amplitude`` x the tensor shear
    strain of first yield over ``steps`` undamped steps: the largest |Sxy - closed form| over the
    path relative to the peak closed-form stress, and the largest relative error of the elements'
    ep at the end. ``ref``: the material of the closed form (default ``mat``)."""
    ref = ref or mat
    e_y = mat.yield_stress / (2.0 * math.sqrt(3.0) * mat.G)
    exy = amplitude * e_y
    sc = periodic_scene(mat, "strain", (0.0, 0.0, exy), n_cells=6, damping="none")
    p = periodic_lattice("hex", sc.geometry.width, sc.geometry.height, sc.dem.spacing)
    dt = Simulation(sc, p).dt
    sc = sc.with_(loading=LoadingProgramme((0.0, steps * dt), (0.0, 1.0)))
    sim = Simulation(sc, p, dt=dt)
    got, want = [], []
    for _ in range(steps):
        sim.advance(1)
        f = sim.load_factor(sim.state.t - sim.dt)  # the stress of the step belongs to its start
        got.append(sim.macro_stress()[2])
        want.append(shear_closed_form(ref, f * exy)[0])
    got, want = np.array(got), np.array(want)
    err = float(np.abs(got - want).max() / np.abs(want).max())
    ep_ref = shear_closed_form(ref, sim.load_factor(sim.state.t - sim.dt) * exy)[1]
    ep_err = float(np.abs(sim.state.ep - ep_ref).max() / ep_ref)
    return err, ep_err, ep_ref


@pytest.mark.parametrize("name, amplitude", [("power", 2.0), ("table", 2.5)])
def test_homogeneous_shear_path_matches_j2(name, amplitude):
    """Power (250 MPa + 500 MPa ep^0.1) and table hardening (through, and for table beyond, its
    last breakpoint): the DEM cell's shear stress follows the J2 closed form within 1 % of the
    peak stress, and the elements' ep the closed form's within 2 %."""
    mat = material(name, rho=7800.0, E=200e9, nu=0.3, yield_stress=SY, hardening=dict(SPECS[name]))
    err, ep_err, ep_ref = shear_path_error(mat, amplitude)
    print(f"{name}: stress error {err:.2e} of the peak, ep error {ep_err:.2e} (ep = {ep_ref:.3e})")
    if name == "table":
        assert ep_ref > TABLE_EP[-1]  # the path ends on the extrapolated segment
    assert err < 0.01, err
    assert ep_err < 0.02, ep_err


def test_path_check_rejects_a_wrong_curve():
    """The same comparison fails when the DEM runs a curve other than the closed form's (power law
    with k 20 % too large)."""
    mat = material("power", rho=7800.0, E=200e9, nu=0.3, yield_stress=SY, hardening=dict(SPECS["power"]))
    wrong = material("power", rho=7800.0, E=200e9, nu=0.3, yield_stress=SY,
                     hardening={"kind": "power", "k": 600e6, "n": 0.1})
    err, _, _ = shear_path_error(wrong, 2.0, ref=mat)
    print(f"k 20 % too large: stress error {err:.2e} of the peak")
    assert err > 0.01, err
