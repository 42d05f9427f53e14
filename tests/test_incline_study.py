"""The measured cause of the sliding block's failure (issue 13, acceptance 5, a strict xfail in
tests/test_dem_fracture.py): an instability of the elastic problem with Coulomb friction, not of
the integrator (benchmarks/incline_study.py), and why the launched block slides at the closed form.
Six runs of the 35-degree incline, about 8 s in all."""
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
        ("mu_dt2", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.5)),
        ("mu_dt8", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.125)),
        ("mu_dt16", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.0625)),
        ("launched", dict(mu_s=0.4, mu_k=0.4, v0=0.1, contact_shape="cells")))}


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


def test_acceleration_excess_falls_with_the_time_step_then_stays(runs):
    """The acceleration's excess over g (sin - mu cos) halves with the time step at first
    (measured +12.3 % and +6.0 %, ratio 2.04), then stays: +3.7 % and +4.5 % at dt / 8 and
    dt / 16. So the slide from rest is not a time-step error. Asserted: ratio in [1.6, 2.4]; at
    dt / 8 and dt / 16 above 2 %."""
    a, b = runs["mu"]["accel_err"], runs["mu_dt2"]["accel_err"]
    assert a > 0.05 and b > 0.0
    assert 1.6 <= a / b <= 2.4
    assert runs["mu_dt8"]["accel_err"] > 0.02 and runs["mu_dt16"]["accel_err"] > 0.02


def test_pairs_from_rest_stick_and_slip_backwards(runs):
    """Why the block from rest slides too fast: its interface pairs' friction falls short of
    mu_k times their normal force (measured 6.0 % at mu 0.4: 1.8 % from pairs that stick, 4.3 %
    from pairs whose friction points down the incline), while the launched block (every touching
    pair slipping forward) has none and slides at the closed form. Asserted: from rest above 3 %,
    with a backward part; launched within 1e-3, its acceleration within 1/128."""
    s = runs["mu"]
    assert s["shortfall_total"] > 0.03 and s["shortfall_backward"] > 0.01
    # (the slipping pairs carry mu_k of their normal force, to the tilt of their faces: measured -1.2e-4)
    assert s["shortfall_total"] == pytest.approx(s["shortfall_sticking"] + s["shortfall_backward"], abs=1e-3)
    assert abs(runs["launched"]["shortfall_total"]) <= 1e-3
    assert abs(runs["launched"]["accel_err"]) <= 1 / 128
