"""The measured cause of the sliding block's failure (issue 13, acceptance 5, a strict xfail in
tests/test_dem_fracture.py): an instability of the elastic problem with Coulomb friction, not of
the integrator (benchmarks/incline_study.py). Three runs of the 35-degree incline, about 1 s each."""
import math

import pytest

from benchmarks.incline_study import THETA, summary

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


@pytest.fixture(scope="module")
def runs():
    from benchmarks.cases_fracture import incline_run

    return {name: summary(incline_run(THETA, **kw)) for name, kw in (
        ("frictionless", dict(mu_s=0.0, mu_k=0.0)),
        ("mu", dict(mu_s=0.4, mu_k=0.4)),
        ("mu_dt2", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.5)))}


def test_frictionless_block_slides_in_contact(runs):
    """Without friction no pair comes apart and the interface row's sigma_yy stays within 10 %
    of the weight's pressure (measured 4.8 %); the acceleration is g sin theta (measured 3e-5)."""
    r = runs["frictionless"]
    assert r["apart"] == 0 and math.isinf(r["t_apart"])
    assert r["spread_end"] < 0.1
    assert abs(r["accel_err"]) < 1e-3


def test_chatter_onset_does_not_depend_on_the_time_step(runs):
    """With mu = 0.4 the pairs come apart (the spread grows past the preload: measured 8.7 x) at
    the same time at dt and dt / 2 (measured 0.353 ms both), within 3 %: an instability of the
    time-continuous problem. The friction's shortfall against mu N slip, the energy that goes
    into the vibration, is the same too (measured 0.824 / 0.814), within 0.03."""
    a, b = runs["mu"], runs["mu_dt2"]
    assert a["spread_end"] > 1.0 and b["spread_end"] > 1.0
    assert math.isfinite(a["t_apart"]) and abs(b["t_apart"] / a["t_apart"] - 1.0) <= 0.03
    assert a["friction_over_muN_slip"] < 0.95
    assert abs(a["friction_over_muN_slip"] - b["friction_over_muN_slip"]) <= 0.03


def test_acceleration_excess_is_first_order_in_the_time_step(runs):
    """The acceleration's excess over g (sin - mu cos) halves with the time step (measured
    +14.05 % and +7.36 %, ratio 1.91; +3.52 % at dt / 4): a first-order error of the integration
    of the chattering contacts. Asserted: ratio in [1.6, 2.4] (second order would give 4)."""
    a, b = runs["mu"]["accel_err"], runs["mu_dt2"]["accel_err"]
    assert a > 0.05 and b > 0.0
    assert 1.6 <= a / b <= 2.4
