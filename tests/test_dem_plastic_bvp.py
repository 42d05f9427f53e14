"""Elastic-plastic boundary-value problems of the many-body DEM (issue 5): the thick cylinder
under internal pressure, perfectly plastic, plane strain, against Lame (elastic part) and Hill's
limit pressure p_lim = (2/sqrt3) sigma_y ln(b/a)."""
import math

import numpy as np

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


def test_trial_skipping_is_exact():
    """The one-thread kernel skips the plastic trial on steps where the bound of dem.plastic
    proves that no element can yield: a ramp through first yield (0.59 p_lim) to 0.8 p_lim gives
    the same state to round-off with and without skipping, and most of the elastic part of the
    ramp is skipped."""
    sc, mat, plim, a, b = cylinder(0.8, spacing=0.04)
    sims = []
    for skip in (True, False):
        sim = Simulation(sc, kernel="serial")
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
