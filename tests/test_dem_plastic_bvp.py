"""Elastic-plastic boundary-value problems of the many-body DEM (issue 5): the thick cylinder
under internal pressure, perfectly plastic, plane strain, against Lame (elastic part) and Hill's
limit pressure p_lim = (2/sqrt3) sigma_y ln(b/a)."""
import math

import numpy as np
import pytest

from dem.simulation import Simulation, SimulationError
from scene import BoundaryCondition, LoadingProgramme, load_scene, material

EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"


def cylinder(p_over_plim, spacing=0.02):
    sc = load_scene(EXAMPLES / "lame.toml")
    a, b = sc.geometry.inner_radius, sc.geometry.outer_radius
    mat = material("al", rho=2700.0, E=70e9, nu=0.3, yield_stress=250e6, hardening={"kind": "perfect"})
    plim = 2 / math.sqrt(3) * mat.yield_stress * math.log(b / a)
    bcs = tuple(BoundaryCondition(bc.part, bc.kind, {"p": plim} if bc.kind == "pressure" else bc.values)
                for bc in sc.bcs)
    cp = math.sqrt(mat.p_wave_modulus("strain") / mat.rho)
    T = 400 * (b - a) / cp
    sc = sc.with_(materials=(mat,), bcs=bcs, material="",
                  loading=LoadingProgramme((0.0, T), (0.0, p_over_plim)),
                  dem=dict(spacing=spacing, damping="local", damping_coefficient=0.7,
                           equilibrium_tol=1e-5, max_settle_time=2 * T))
    return sc, mat, plim, a, b


def inner_radial_displacement(sim):
    el = np.flatnonzero(sim.bc.fext.any(axis=1))
    x0 = sim.x0[el]
    return float(np.mean(np.einsum("ij,ij->i", sim.displacement[el], x0) / np.linalg.norm(x0, axis=1)))


def test_elastic_slope_matches_lame():
    sc, mat, plim, a, b = cylinder(0.4)
    sim = Simulation(sc)
    sim.run()
    p = 0.4 * plim
    ur = p * a * (1 + mat.nu) / mat.E * ((1 - 2 * mat.nu) * a * a + b * b) / (b * b - a * a)
    assert abs(inner_radial_displacement(sim) / ur - 1) < 0.02
    assert not np.any(sim.state.Mi < 1.0)  # below first yield (0.59 p_lim for b/a = 2)


def test_hill_limit_pressure_bracketed_within_3_percent():
    """Below the limit (0.97 p_lim) the cylinder settles to equilibrium; above it (1.03 p_lim) it
    does not, and the bore keeps expanding: the DEM limit pressure lies within 3 % of Hill's."""
    res = {}
    for f in (0.97, 1.03):
        sc, mat, plim, a, b = cylinder(f)
        sim = Simulation(sc)
        sim.run(settle=False)
        u_end_ramp = inner_radial_displacement(sim)
        try:
            settled = sim.settle()
            msg = ""
        except SimulationError as e:  # the collapse runs away
            settled, msg = False, str(e)
        res[f] = (settled, u_end_ramp, inner_radial_displacement(sim), float(np.mean(sim.state.Mi < 1)), msg)
    ok_lo, _, u_lo, _, _ = res[0.97]
    ok_hi, _, u_hi, _, msg = res[1.03]
    assert ok_lo and not ok_hi, res
    assert u_hi > 3 * u_lo or "plastic collapse" in msg, res


@pytest.mark.parametrize("kernel", ["serial", "parallel"])
def test_trial_skipping_is_exact(kernel):
    """The kernels skip the plastic trial on steps where the bound of dem.plastic proves that
    no element can yield: a ramp through first yield (0.59 p_lim) to 0.8 p_lim gives the same
    state with and without skipping (bit for bit, measured), and most of the elastic part of
    the ramp is skipped."""
    sc, mat, plim, a, b = cylinder(0.8, spacing=0.04)
    sims = []
    for skip in (True, False):
        sim = Simulation(sc, kernel=kernel)
        if not skip:
            sim.kskip = np.zeros((0, 5))
        sim.run(settle=False)
        sims.append(sim)
    on, off = sims
    assert off.trial_steps == off.state.step
    assert 0.25 * on.state.step < off.state.step - on.trial_steps  # (measured: 0.5 of the steps skipped)
    assert np.any(on.state.Mi < 1.0) and np.array_equal(on.state.Mi < 1.0, off.state.Mi < 1.0)
    scale = np.abs(off.state.s).max()
    assert np.abs(on.state.s - off.state.s).max() < 1e-9 * scale
    assert np.abs(on.state.ep - off.state.ep).max() < 1e-9 * off.state.ep.max()


@pytest.mark.parametrize("plane, nu_inc", [("strain", 0.3), ("strain", -0.9), ("stress", 0.45)])
def test_trial_skip_bound_holds_step_by_step(plane, nu_inc):
    """The bound behind the skipping (dem.plastic.skip_bounds) against the measured change of
    every element's stress intensity per step: a random packing (dispersion 0.3) with a soft
    disc of another Poisson's ratio in a steel plate, free, undamped, shaken by random
    velocities. The bound is never exceeded; it is not loose by orders of magnitude either."""
    from dem.plastic import skip_bounds
    from scene import DemSettings, Disc, Physics, Rectangle, Region, Scene

    hard = material("steel", rho=7800.0, E=200e9, nu=0.3, yield_stress=1e12)
    soft = material("soft", rho=2000.0, E=2e9, nu=nu_inc, yield_stress=1e12)
    sc = Scene(Rectangle(0, 0, 1.0, 1.0), (hard, soft), material="steel",
               regions=(Region("disc", Disc((0.5, 0.5), 0.25), "soft"),), physics=Physics(plane=plane),
               dem=DemSettings(packing="random", spacing=0.05, dispersion=0.3, damping="none"))
    sim = Simulation(sc, kernel="serial")
    rng = np.random.default_rng(1)
    sim.state.v[:, :2] = 1e-3 * rng.standard_normal((sim.n, 2))
    sim.state.vel[:, 2] = 1e-1 * rng.standard_normal(sim.n)
    K, _ = skip_bounds(sim.model, sim.model.shear_scale)
    kin, bst = sim.state.kin, sim.state.bst
    sim.advance(1)
    worst, mean_ratio = 0.0, []
    for _ in range(200):
        s0 = sim.intensity().copy()
        U = np.max(np.abs(kin[:, 2]) + np.abs(kin[:, 3]))
        T = np.max(np.abs(kin[:, 4]))
        S = np.max(np.abs(bst[:, 1]) + np.abs(bst[:, 2]))
        bound = K @ np.array([U, T, U * U, T * U, S * U])
        sim.advance(1)
        ratio = np.abs(sim.intensity() - s0) / bound
        worst = max(worst, ratio.max())
        mean_ratio.append(ratio.mean())
    assert 0.0 < worst < 1.0            # measured: 0.077 / 0.082 / 0.087 (global maxima: ~12x safe)
    assert np.mean(mean_ratio) > 1e-3   # measured: 0.0068 / 0.0054 / 0.0083
