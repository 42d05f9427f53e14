"""A fragmenting body (issue 13, acceptance 7): a brittle disc hitting a rigid wall through the
broad phase, its energy balance, the crack front's speed, and the momentum of a free disc flying
apart (benchmarks/fragmentation.py)."""
import numpy as np
import pytest

from benchmarks import fragmentation as F


@pytest.fixture(scope="module")
def impacts():
    return {(mu, s): F.run_impact(d=0.002, v0=5.0, safety=s, mu=mu) for mu in (0.5, 0.0) for s in (0.8, 0.2)}


def test_energy_balance_of_the_impact_within_1_percent_of_the_input(impacts):
    """Measured (d = 2 mm, v0 = 5 m/s): the largest residual over the run 0.95 % / 0.11 % (mu = 0.5,
    dt_safety 0.8 / 0.2), 5.6 % / 0.32 % (mu = 0); first order in the step."""
    for mu in (0.5, 0.0):
        fine, coarse = impacts[mu, 0.2], impacts[mu, 0.8]
        assert fine["worst_residual"] < 0.01
        assert coarse["worst_residual"] > 3.0 * fine["worst_residual"]  # (the residual is the step's)
        assert 0.3 * fine["bonds"] < fine["breaks"] < fine["bonds"]      # (it fragments)
        assert fine["fracture_J"] > 0.02 * fine["input_J"]
    assert impacts[0.5, 0.8]["worst_residual"] < 0.01                   # (with friction, at the default step too)
    assert impacts[0.5, 0.2]["friction_J"] > 0.1 * impacts[0.5, 0.2]["input_J"]
    assert impacts[0.0, 0.2]["friction_J"] == 0.0


def test_crack_front_mostly_below_the_rayleigh_speed(impacts):
    """The front of the breaks (largest distance from the first break) against the Rayleigh speed:
    measured 1.6-7.1 % of its 10-step windows above it (breaks the stress wave nucleates ahead)."""
    for r in impacts.values():
        assert r["front_windows"] > 20
        assert r["front_above_rayleigh"] < 0.15


def test_the_disc_bounces_off_the_wall_only_through_the_broad_phase():
    from dem.state import V_Y

    sim, disc = F.impact_sim(d=0.004, v0=5.0)
    bonds_only = F.impact_sim(d=0.004, v0=5.0)[0].scene.with_(dem={"contacts": "bonds"})
    from dem.simulation import Simulation

    other = Simulation(bonds_only, packing=sim.packing, kernel="serial")
    other.state.vel[disc, V_Y] = -5.0
    for s in (sim, other):
        s.advance(int(2 * F.R / 5.0 / s.dt))
    m = 1.0 / sim.model.inv_m
    vy = [float(np.sum(m[disc] * s.state.vel[disc, V_Y]) / np.sum(m[disc])) for s in (sim, other)]
    assert vy[0] > -1.0      # stopped and turned back by the wall
    assert vy[1] == pytest.approx(-5.0, rel=1e-9)  # (without the broad phase it flies through the wall)


def test_momentum_of_a_free_fragmenting_disc_is_conserved():
    f = F.run_free(d=0.002, v0=5.0, steps=1000)
    assert f["breaks"] > 0.5 * f["bonds"]
    assert f["momentum_change"] < 1e-13  # measured 4.7e-16


def test_energy_balance_case_gates_the_residual_of_a_coarse_step(impacts):
    """The ``energy-balance`` verify case's gate sees an account that does not close: the
    frictionless impact at the default dt_safety 0.8 (measured 5.6 % of the input) fails
    ``frictionless.worst_residual``; at 0.2 it passes. The case's metrics are those of the same
    run (benchmarks.cases_energy)."""
    from benchmarks import cases as C

    case = C.CASES["energy-balance"]
    for safety, ok in ((0.2, True), (0.8, False)):
        r = impacts[0.0, safety]
        _, checks, _ = case.evaluate({"frictionless.worst_residual": r["worst_residual"]}, size="quick")
        assert checks["frictionless.worst_residual"] is ok


def test_energy_account_series_closes_at_every_chunk(impacts):
    """The account recorded per 100-step chunk (benchmarks.fragmentation.SERIES): kinetic + stored +
    fracture + friction + residual = the input at every chunk (the terms are Simulation.energy_balance's,
    external work zero: the wall does not move), and the kinetic energy falls from the input."""
    r = impacts[0.5, 0.2]
    s, e0 = r["series"], r["input_J"]
    total = s["kinetic"] + s["stored"] + s["fracture"] + s["friction"] + s["residual"] - s["external"]
    assert np.allclose(total, e0, rtol=1e-12, atol=0.0)
    assert np.all(np.abs(s["external"]) <= 1e-12 * e0)
    assert s["kinetic"][-1] < 0.8 * e0 and np.all(np.abs(s["residual"]) < 0.01 * e0)
