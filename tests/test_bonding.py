"""Bonding of contacts (issue 14, acceptance 2 and 4; scene.bonding, dem.kernels._bond_test):
bad input names the field, the warnings, the new bond's start (carry: the contact's stresses,
stress-free: none, its energy recorded), the criterion met at the step it is crossed and not
before, checkpoints, and the verify case's bands failing on a wrong threshold."""
import numpy as np
import pytest

from benchmarks import cases_bonding as CB
from scene import SceneError
from scene.bonding import Bonding, make_bonding
from scene.support import warnings

SB = CB.BD["sigma_bond"]
#: a short press (to 1.5 sigma_bond) and hold: the pairs bond on the way
SHORT = dict(t_ramp=3e-4, t_hold=5e-5)


def _with_interface(block=None, **itf):
    from scene.scene import scene_from_dict
    p = CB.BD
    mat = dict(rho=p["rho"], E=p["E"], nu=p["nu"])
    base = {"materials": ["base", "block"], "state": "unlinked", "friction": 0.5,
            "fracture": {"criterion": "hmh", "sigma_c": 30e6}}
    base.update(itf)
    base = {k: v for k, v in base.items() if v is not None}
    return scene_from_dict({
        "physics": {"plane": "stress", "fracture": True},
        "materials": [dict(name="base", **mat), dict(name="block", **mat, **(block or {}))],
        "interfaces": [base],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": 0.04, "y1": 0.04, "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "rectangle", "x0": 0.0, "y0": 0.02,
                     "x1": 0.04, "y1": 0.04}],
        "bc": [{"part": "bottom", "kind": "fixed"}],
        "dem": {"packing": "square", "spacing": 0.004}})


@pytest.mark.parametrize("spec, field", [
    ({"sigma_bond": 0.0}, "b.sigma_bond"), ({"sigma_bond": -1e6}, "b.sigma_bond"),
    ({"eps_bond": 0.0}, "b.eps_bond"), ({"eps_bond": 1.0}, "b.eps_bond"), ({"eps_bond": 2.0}, "b.eps_bond"),
    ({"w_bond": 0.0}, "b.w_bond"), ({"w_bond": float("inf")}, "b.w_bond"),
    ({}, "b"), ({"sigma_bond": 1e6, "w_bond": 1.0}, "b.w_bond"), ({"sigma_bond": 1e6, "start": "glued"}, "b.start"),
    ({"sigma_bond": 1e6, "sigma_min": 1.0}, "b.sigma_min"), ({"w_bond": 1.0, "sigma_min": -1.0}, "b.sigma_min"),
    ({"sigma_bond": 1e6, "threshold": 1.0}, "b.threshold"), ("strong", "b")])
def test_bad_bonding_names_the_field(spec, field):
    with pytest.raises(SceneError) as e:
        make_bonding(spec, "b")
    assert e.value.path == field, (e.value.path, str(e.value))


def test_bonding_thresholds_met_at_rest_or_never_say_so():
    with pytest.raises(SceneError, match="every pair that touches"):
        make_bonding({"sigma_bond": 0.0}, "b")
    with pytest.raises(SceneError, match="never met"):
        make_bonding({"eps_bond": 1.0}, "b")
    b = make_bonding({"w_bond": 50.0, "sigma_min": 1e6}, "b")
    assert (b.code, b.criterion, b.threshold, b.start, b.sigma_min) == (3, "friction-work", 50.0, "carry", 1e6)
    assert Bonding("eps_bond", 1e-3, "stress-free").code == 2


def test_friction_work_without_friction_is_refused():
    with pytest.raises(SceneError) as e:
        _with_interface(friction=0.0, bonding={"w_bond": 10.0})
    assert e.value.path == "interfaces[0].bonding.w_bond" and "never be met" in str(e.value)
    _with_interface(friction=0.3, bonding={"w_bond": 10.0})  # (with friction: accepted)


def test_bonding_warnings():
    """A force threshold at or above the new bond's compressive strength with start = "carry" (it
    would break at once); pairs that never become unlinked; the broad phase never bonds."""
    w = warnings(_with_interface(bonding={"sigma_bond": 40e6}), "dem")
    assert any("interfaces[0].bonding.sigma_bond" in x and "breaks at once" in x for x in w)
    assert not any("breaks at once" in x for x in warnings(_with_interface(bonding={"sigma_bond": 20e6}), "dem"))
    assert not any("breaks at once" in x for x in
                   warnings(_with_interface(bonding={"sigma_bond": 40e6, "start": "stress-free"}), "dem"))
    w = warnings(_with_interface(block={"bonding": {"sigma_bond": 20e6}}), "dem")  # (block-block: no fracture)
    assert any("materials[1].bonding" in x and "never become unlinked" in x for x in w)
    assert not any("never become unlinked" in x for x in warnings(_with_interface(bonding={"sigma_bond": 2e7}), "dem"))


def _run_to_bond(start, key="sigma_bond", value=SB):
    """Step the press of the force run one step at a time until the interface bonds; returns the
    simulation, the interface's pairs, their carried (sigma, tau) at the bonding step, and the
    elastic energy before and after it."""
    from dem.simulation import Simulation
    from dem.state import BR_NB, LINKED

    p = dict(CB.BD, **SHORT)
    sc, p = CB.bonding_scene({key: value, "start": start}, CB._press_pull(p, 1.5 * SB), p)
    sim = Simulation(sc)
    itf = np.flatnonzero(sim.model.status0 != LINKED)
    prev = None
    for _ in range(20000):
        before = (sim.state.bst[itf].copy(), sim.elastic_energy())
        sim.advance(1)
        if (sim.state.brk[itf, BR_NB] > 0).any():
            break
        prev = before
    assert prev is not None
    bf = sim.state.bf[itf]
    sig = (bf[:, 0] * bf[:, 2] + bf[:, 1] * bf[:, 3]) / sim.model.bcon[itf, 5]
    tau = (bf[:, 0] * bf[:, 3] - bf[:, 1] * bf[:, 2]) / sim.model.bcon[itf, 5]
    return sim, itf, sig, tau, before, prev


def test_force_criterion_met_at_the_step_it_is_crossed():
    """Every pair bonds at the first step whose carried compression exceeds sigma_bond: the
    recorded value is above it, the step before was not."""
    from dem.state import BR_BVAL, BR_NB, LINKED

    sim, itf, sig, tau, before, prev = _run_to_bond("carry")
    bonded = sim.state.brk[itf, BR_NB] > 0
    assert bonded.all() and (sim.state.status[itf] == LINKED).all()
    assert np.all(-sig[bonded] > SB) and np.all(sim.state.brk[itf, BR_BVAL] > SB)
    assert np.all(-np.minimum(before[0][:, 1], 0.0) <= SB)   # (the step before: not yet)
    np.testing.assert_allclose(sim.state.brk[itf, BR_BVAL], -sig, rtol=1e-12)


def test_carry_start_keeps_the_contacts_stresses():
    """start = "carry": the new bond's stresses are the contact's (no jump, nothing released)."""
    from dem.state import BR_EB

    sim, itf, sig, tau, before, prev = _run_to_bond("carry")
    np.testing.assert_allclose(sim.state.bst[itf, 1], sig, rtol=1e-12)
    np.testing.assert_allclose(sim.state.bst[itf, 2], tau, rtol=1e-9, atol=1e-6 * SB)
    assert np.all(sim.state.brk[itf, BR_EB] == 0.0)
    assert sim.energy_balance()["bonding"] == 0.0


def test_stress_free_start_releases_the_contacts_energy():
    """start = "stress-free": the new bond's stresses are zero after the bonding step; the energy
    recorded is the contact's S (sigma^2 / a + tau^2 / (k a)) / 2 at that step (numpy), and the
    pairs' elastic energy drops by it, less what the press adds in that step (the step before's
    gain)."""
    from dem.state import BR_EB

    sim, itf, sig, tau, before, prev = _run_to_bond("stress-free")
    assert np.all(sim.state.bst[itf, 1:3] == 0.0)
    a = sim.model.bcon[itf, 0].astype(float)
    S = sim.model.bcon[itf, 5].astype(float)
    e_ref = 0.5 * S * (sig ** 2 / a + tau ** 2 / (sim.model.shear_scale * a))
    np.testing.assert_allclose(sim.state.brk[itf, BR_EB], e_ref, rtol=1e-9)
    drop = before[1] - sim.elastic_energy()
    gain = before[1] - prev[1]  # (what the press adds in a step, from the step before)
    assert abs((drop + gain) / e_ref.sum() - 1.0) < 2e-3, (drop, gain, e_ref.sum())
    assert not abs(drop / (2 * e_ref.sum()) - 1.0) < 0.1
    assert sim.energy_balance()["bonding"] == pytest.approx(e_ref.sum(), rel=1e-9)


def test_strain_criterion_counts_the_approach():
    """eps_bond: the pairs bond when their approach since touching, sum of dr / r, exceeds it;
    at that moment the carried compression over E is eps_bond (uniaxial stress, Hooke)."""
    from dem.state import BR_BVAL, BR_NB

    eps = 1.5e-4
    sim, itf, sig, tau, before, prev = _run_to_bond("carry", "eps_bond", eps)
    b = sim.state.brk[itf, BR_NB] > 0
    assert b.sum() >= len(itf) // 2
    assert np.all(sim.state.brk[itf, BR_BVAL][b] > eps)
    assert np.all(sim.state.brk[itf, BR_BVAL][b] < eps * (1 + 1 / 64))
    assert abs(float(-sig[b].mean()) / CB.BD["E"] / eps - 1.0) < 1 / 64


def test_bonding_checkpoint_resumes_bit_identically(tmp_path):
    """A state saved after bonding resumes to the same bits; a checkpoint written before the
    bonding columns existed loads with 'never bonded' (time -1)."""
    from dem.simulation import Simulation
    from dem.state import BR_COLS, BR_TB, State

    sim, itf, *_ = _run_to_bond("carry")
    sim.state.save(tmp_path / "c.npz")
    sim.advance(500)
    ref = sim.state.copy()
    p = dict(CB.BD, **SHORT)
    sc, _ = CB.bonding_scene({"sigma_bond": SB}, CB._press_pull(p, 1.5 * SB), p)
    sim2 = Simulation(sc)
    sim2.state, _ = State.load(tmp_path / "c.npz")
    sim2.advance(500)
    for name in ("kin", "bst", "brk", "status"):
        assert np.array_equal(getattr(sim2.state, name), getattr(ref, name)), name
    old = sim.state.copy()
    old.brk = old.brk[:, :10]
    old.save(tmp_path / "old.npz")
    st, _ = State.load(tmp_path / "old.npz")
    assert st.brk.shape[1] == BR_COLS and np.all(st.brk[:, BR_TB] == -1.0)


def test_case_bands_fail_on_a_wrong_threshold():
    """The verify case's band on the bonding value fails where the pairs bond at another
    threshold (a scene with sigma_bond 10 % low, measured against the case's)."""
    from benchmarks.registry import get

    p = dict(CB.BD, **SHORT)
    r = CB.bonding_run({"sigma_bond": 0.9 * SB}, CB._press_pull(p, 1.5 * SB), p)
    from dem.state import BR_BVAL
    err = float(r["sim"].state.brk[r["itf"], BR_BVAL].mean()) / SB - 1.0
    assert -0.11 < err < -0.09
    lo, hi = get("bonding").tolerances["force.bond_value_err"][1]
    assert not lo <= err <= hi
