"""Rate-and-state friction (issue 14, acceptance 1 and 4): the per-pair update
(:func:`dem.kernels._rate_state`) against a slow reference, the DEM's velocity step against the
law's closed forms (benchmarks/cases_friction.py), bad input."""
import math

import numpy as np
import pytest

from scene import SceneError
from scene.fracture import RateStateFriction, make_friction

LAW = dict(mu0=0.6, a=0.01, b=0.015, Dc=1e-5, V0=1e-6)


def _reference(t_tr, p, kt, dt, th, a, b, dc, v0, mu0, slip_law):
    """The same step, solved independently: bisection on V (mpmath-free, plain floats, 200
    halvings of ln V) for |t_tr| - kt V dt = p mu(V, th), then the state ODE integrated at that V
    by 2000 RK4 substeps."""
    T = abs(t_tr)

    def h(y):
        V = math.exp(y)
        return T - kt * V * dt - p * a * math.asinh(V / (2 * v0) * math.exp((mu0 + b * math.log(v0 * th / dc)) / a))

    lo, hi = -800.0, math.log(T / (kt * dt))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h(mid) > 0 else (lo, mid)
    V = math.exp(0.5 * (lo + hi))

    def f(x):
        return -(V * x / dc) * math.log(V * x / dc) if slip_law else 1.0 - V * x / dc

    x, n = th, 2000
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt / n * k1)
        k3 = f(x + 0.5 * dt / n * k2)
        k4 = f(x + dt / n * k3)
        x += dt / n / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return math.copysign(T - kt * V * dt, t_tr), V * dt, x


@pytest.mark.parametrize("slip_law", [False, True])
def test_rate_state_step_matches_a_slow_reference(slip_law):
    """Random steps over 8 decades of slip rate and 4 of state (creep to fast slip, V dt / Dc up
    to 3): the carried stress within 1e-9 relative, the slip within 1e-6 relative (or 1e-30 m),
    the state within 1e-6 relative, against bisection and RK4."""
    from dem.kernels import _rate_state

    rng = np.random.default_rng(3)
    p, kt = 5e6, 1e13
    for _ in range(60):
        th = 10.0 ** rng.uniform(-3, 1)
        dt = 10.0 ** rng.uniform(-7, -4)
        mu = rng.uniform(0.3, 0.75)
        t_tr = (1 if rng.random() < 0.5 else -1) * mu * p
        args = (t_tr, p, kt, dt, th, LAW["a"], LAW["b"], LAW["Dc"], LAW["V0"], LAW["mu0"], slip_law)
        got, ref = _rate_state.py_func(*args), _reference(*args)
        assert got[0] == pytest.approx(ref[0], rel=1e-9)
        assert got[1] == pytest.approx(ref[1], rel=1e-6, abs=1e-30)
        assert got[2] == pytest.approx(ref[2], rel=1e-6)
        assert _rate_state(*args) == pytest.approx(got, rel=1e-12, abs=1e-30)  # the compiled one


def test_spring_slider_velocity_step_on_one_pair():
    """One pair driven through a stiff spring (1e13 Pa/m, no inertia), V 1e-4 -> 1e-3 m/s: steady
    mu at both rates to 1e-9, the direct effect a ln 10 within 1 % (measured -0.22 %: the spring's
    finite stiffness lets the state move during the jump), the aging law's transient within 0.1 %
    of the exact solution (measured 2.1e-4)."""
    from benchmarks.cases_friction import theta_exact
    from dem.kernels import _rate_state

    law = RateStateFriction(**LAW)
    rs = _rate_state.py_func
    p, kt, dt, V1, V2 = 5e6, 1e13, 1e-6, 1e-4, 1e-3
    th, tau, slip, out = law.Dc / V1, float(law.steady_mu(V1)) * p, 0.0, []
    for n in range(170000):  # (15 Dc at V2: the transient's tail 9 e^-15 b, 4e-8)
        V = V1 if n < 20000 else V2
        tau, dsl, th = rs(tau + kt * V * dt, p, kt, dt, th, law.a, law.b, law.Dc, law.V0, law.mu0, False)
        slip += dsl if n >= 20000 else 0.0
        out.append((tau / p, th, slip))
    o = np.array(out)
    assert o[19999, 0] == pytest.approx(float(law.steady_mu(V1)), abs=1e-9)
    assert o[-1, 0] == pytest.approx(float(law.steady_mu(V2)), abs=1e-7)
    assert abs((o[20000:, 0].max() - o[19999, 0]) / (law.a * math.log(10)) - 1.0) <= 0.01
    s = o[20000:, 2]
    assert np.abs(o[20000:, 1] / theta_exact("aging", s, law.Dc, V1, V2) - 1.0).max() <= 1e-3


@pytest.mark.parametrize("key,value", [("a", -0.01), ("a", 0.0), ("Dc", 0.0), ("Dc", -1e-5), ("V0", 0.0),
                                       ("b", -0.1), ("mu0", 0.0), ("theta0", -1.0), ("evolution", "ageing")])
def test_rate_state_bad_input_names_the_field(key, value):
    spec = {"law": "rate-state", **LAW, key: value}
    with pytest.raises(SceneError) as e:
        make_friction(spec, "materials[1].friction")
    assert f"materials[1].friction.{key}" in str(e.value)


@pytest.mark.parametrize("missing", ["mu0", "a", "b", "Dc", "V0"])
def test_rate_state_missing_parameter_is_named(missing):
    spec = {"law": "rate-state", **{k: v for k, v in LAW.items() if k != missing}}
    with pytest.raises(SceneError, match=f"materials\\[0\\].friction.{missing}"):
        make_friction(spec, "materials[0].friction")


def test_rate_state_accepted_with_the_broad_phase():
    """Since 2026-12-22 the broad phase's contacts keep a state too (cst, CS_THETA): no refusal."""
    from dataclasses import replace

    from benchmarks.cases_friction import rate_state_scene

    sc, _ = rate_state_scene(1e-3, 1e-3)
    assert replace(sc, dem=replace(sc.dem, contacts="all")).dem.contacts == "all"


@pytest.mark.parametrize("evolution", ["aging", "slip"])
def test_broad_phase_contact_follows_the_law(evolution):
    """One contact of the broad phase (two elements never bonded, dem.contacts) pressed at 5 MPa and
    slid at V = 1 mm/s for 30 Dc: the contacts kernel's carried stress and state, step by step,
    equal _rate_state called directly on the same trial (the bonds' update), and its mu settles to
    the law's steady value at V within 1e-4 (its state to Dc / V within 1e-3)."""
    from dem import kernels as K
    from dem.contacts import Contacts
    from dem.kernels import _rate_state
    from dem.state import CF_A, CF_B, CF_COLS, CF_DC, CF_IDT, CF_LAW, CF_MU0, CF_V0, CS_COLS, CS_TAU, CS_THETA

    law = RateStateFriction(**LAW, evolution=evolution)
    a_n, R0, St, p, V, dt = 1e12, 1e-3, 1e-3, 5e6, 1e-3, 1e-5
    kin = np.zeros((2, 5))
    kin[1, 1] = R0 - p / a_n  # (j above i, pressed: a gap of -p / a)
    ctab = np.zeros((1, CF_COLS))
    ctab[0, [CF_LAW, CF_A, CF_B, CF_DC, CF_V0, CF_MU0, CF_IDT]] = (law.code, law.a, law.b, law.Dc, law.V0, law.mu0,
                                                                   1.0 / dt)
    cst = np.zeros((1, CS_COLS))
    th0 = law.Dc / (0.1 * V)
    cst[0, CS_THETA] = th0
    ct = Contacts(np.array([[0, 1]], np.int64), np.zeros(1, np.int32),
                  np.array([[a_n, R0, St, 0.5 * R0, 0.5 * R0, 0.0, 1.0 / R0]]), cst, ctab, np.zeros((2, 6)),
                  np.zeros(4), 1.0)
    kin[1, 2] = V * dt  # (j's displacement increment each step: ds = -ey ux + ex uy = -V dt)
    t_ref, th_ref = 0.0, th0
    n = int(round(30 * law.Dc / (V * dt)))
    worst = 0.0
    for _ in range(n):
        K.contacts(kin, ct, 1.0, False)
        t_ref, _, th_ref = _rate_state(t_ref - a_n * V * dt, p, a_n, dt, th_ref, law.a, law.b, law.Dc, law.V0,
                                       law.mu0, evolution == "slip")
        worst = max(worst, abs(cst[0, CS_TAU] - t_ref) / p, abs(cst[0, CS_THETA] / th_ref - 1.0))
    assert worst < 1e-12
    assert abs(abs(cst[0, CS_TAU]) / p / float(law.steady_mu(V)) - 1.0) < 1e-4
    assert abs(cst[0, CS_THETA] / (law.Dc / V) - 1.0) < 1e-3


def test_old_checkpoint_gains_the_state_column(tmp_path):
    """A checkpoint written before the state column (brk with 9 columns) loads with 10."""
    from dem.state import BR_COLS, State

    z = {"kin": np.zeros((2, 5)), "vel": np.zeros((2, 4)), "s": np.zeros((2, 4)), "f": np.zeros((2, 2)),
         "m_prev": np.zeros(2), "dm": np.zeros(2), "bst": np.zeros((1, 3)), "bf": np.zeros((1, 4)),
         "H_prev": np.eye(2), "status": np.zeros(1, np.int8), "brk": np.ones((1, 9)),
         **{k: np.zeros(2) for k in ("ep", "Mi", "mt", "sint_tr", "szz_pl")}, "E_free": np.zeros(3)}
    st = State(**z)
    st.brk = np.ones((1, 9))
    st.save(tmp_path / "c.npz")
    back, _ = State.load(tmp_path / "c.npz")
    assert back.brk.shape == (1, BR_COLS) and back.brk[0, :9].tolist() == [1.0] * 9 and back.brk[0, 9] == 0.0


@pytest.fixture(scope="module")
def stepped():
    """The DEM block's velocity step, aging law, 3 Dc at V1 and 8 at V2 (about 5 s)."""
    from benchmarks.cases_friction import velocity_step_run

    return velocity_step_run("aging", slips1=3.0, slips2=8.0)


def test_dem_velocity_step_follows_the_law(stepped):
    """Acceptance 1 (velocity step, DEM): the interface's jump at constant state a ln(V2/V1)
    within 1 % (measured +0.23 %), the steady change (a - b) ln(V2/V1) within 1 % (+0.05 %), the
    state's transient within 2 % of the aging law's exact solution (0.85 %), no pair apart."""
    from benchmarks.cases_friction import velocity_step_metrics

    m = velocity_step_metrics(stepped)
    assert m["direct_effect_samples"] >= 3
    assert abs(m["direct_effect_err"]) <= 0.01
    assert abs(m["steady_change_err"]) <= 0.01
    assert m["theta_transient_err"] <= 0.02
    assert m["pairs_apart"] == 0


def test_velocity_step_checks_can_fail(stepped):
    """The same run judged against a law with a 5 % larger a, or b = 0.75 of its value, fails the
    1 % checks: the metrics see the law's parameters."""
    from benchmarks.cases_friction import velocity_step_metrics

    bad_a = dict(stepped, p=dict(stepped["p"], a=1.05 * stepped["p"]["a"]))
    assert abs(velocity_step_metrics(bad_a)["direct_effect_err"]) > 0.01
    bad_b = dict(stepped, p=dict(stepped["p"], b=0.75 * stepped["p"]["b"]))
    assert abs(velocity_step_metrics(bad_b)["steady_change_err"]) > 0.01


def test_rate_state_energy_account_closes():
    """The velocity-step block's energy account (advance(track_work=True)): while it slides (from
    10 ms to the end, 24 ms: V1 then V2), the work of the drive and gravity equals friction plus
    the change of the stored energy and the damping within 0.1 % (measured: friction 9.08 J of
    9.08 J between 10 and 18 ms), and the residual moves by less than 1e-4 of that work (measured
    -0.0105 J in all, set where the pairs first touch, under the first 2 ms; the same with
    Coulomb friction)."""
    from benchmarks.cases_friction import rate_state_scene
    from dem.simulation import Simulation

    sc, _ = rate_state_scene(0.02, 0.004)
    sim = Simulation(sc)
    marks = {}
    while sim.state.t < 0.024 - 0.5 * sim.dt:
        sim.advance(2000, track_work=True)
        if "a" not in marks and sim.state.t >= 0.010:
            marks["a"] = sim.energy_balance()
    b, a = sim.energy_balance(), marks["a"]
    d = {k: b[k] - a[k] for k in ("external", "friction", "stored", "damping", "kinetic", "residual")}
    assert d["external"] > 10.0
    assert abs(d["friction"] + d["stored"] + d["damping"] + d["kinetic"] - d["external"]) <= 1e-3 * d["external"]
    assert abs(d["residual"]) <= 1e-4 * d["external"]
    assert d["friction"] >= 0.95 * d["external"]
