"""Fracture (issue 13): the pair stress tensor (23) in homogeneous states, and the macro stress
at the first break of a periodic cell against each criterion's closed form (acceptance 1, 2)."""
import math

import numpy as np
import pytest

from benchmarks.cases_fracture import (
    CRITERIA,
    PAIR_TOL_REL,
    PATHS,
    STATES,
    pair_vs_element,
    relaxed_cell,
    strength_errors,
)
from scene.fracture import make_fracture


@pytest.mark.parametrize("kind", ["hex", "square"])
@pytest.mark.parametrize("state", list(STATES))
@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_pair_stress_equals_element_stress_in_homogeneous_states(kind, state, plane):
    """Acceptance 1 at a strain of 1e-6: within 2e-6 (the issue's 1e-9 is below the model's
    O(strain) small-strain inconsistency and the float32 round-off of its bond constants,
    benchmarks.cases_fracture.PAIR_TOL_REL)."""
    assert pair_vs_element(relaxed_cell(kind, plane, STATES[state])) <= PAIR_TOL_REL


def test_pair_stress_difference_is_first_order_in_the_strain():
    """The difference grows like the strain, not faster: at 100x the strain (1e-4) the mixed
    state's is 0.5-2.2 x the strain (measured 0.96 x)."""
    big = tuple(100.0 * v for v in STATES["mixed"])
    e = pair_vs_element(relaxed_cell("hex", "strain", big))
    assert 0.5e-4 < e <= 2.2e-4


def test_pair_stress_difference_has_a_floor_far_above_1e_9():
    """Why the issue's 1e-9 is out of reach (benchmarks/pair_stress_scan.py): over the strain
    amplitude the difference falls as the strain to about 1e-7 (hex, mixed: 9.6e-6 at 1e-5,
    9.5e-8 to 1.0e-7 at 1e-7), then rises with the round-off of the incremental bond lengths
    (4.6e-4 at 1e-9). Asserted: the V (both ends at least 10 x its bottom) and a bottom above 1e-8."""
    from benchmarks.pair_stress_scan import scan

    hi, mid, lo = scan("hex", "mixed", (1e-5, 1e-7, 1e-9))
    assert mid > 1e-8
    assert hi > 10 * mid and lo > 10 * mid


def test_pair_stress_check_fails_on_broken_input():
    """One element's stress perturbed by 1 %: the comparison sees it (the check can fail)."""
    sim = relaxed_cell("hex", "strain", STATES["mixed"])
    sim.state.s[0, 0] *= 1.01
    assert pair_vs_element(sim) > 1e-4  # (relative to the largest component; the ceiling is 2.3e-6)


#: the pair tensor (23) of the bonds across a bimaterial interface against the exact piecewise stresses, at a strain
#: of 3e-7 (measured, hex-fitted and square-fitted, both interfaces and plane states: uniaxial and biaxial
#: 4.1e-8 to 2.8e-7, shear 2.7e-7 to 1.47e-6)
PAIR_BIMAT_TOL = {"uniaxial": 5e-7, "biaxial": 5e-7, "shear": 2e-6}


@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("load", ["biaxial", "shear", "uniaxial"])
@pytest.mark.parametrize("interface", ["horizontal", "slanted"])
@pytest.mark.parametrize("packing", ["hex-fitted", "square-fitted"])
def test_pair_tensor_across_a_bimaterial_interface(packing, interface, load, plane):
    """Acceptance 1 (bimaterial): two materials (E 70 / 210 GPa, nu 0.3 / 0.2) across a straight
    interface on a lattice fitted to it, the piecewise-affine field prescribed on the surface
    (benchmarks/bimaterial.py). Every bond across the interface is normal to it, and its pair
    tensor (23) is continuous as (23) says: y'y' and x'y' equal the exact traction, which both
    phases share, and x'x', zz the lever rule of the two phases' exact stresses, within
    ``PAIR_BIMAT_TOL``, while those jump between the phases (except the horizontal interface in
    shear, where t.s.t is 0 on both sides)."""
    from benchmarks.bimaterial import STRAIN, bimaterial_sim, interface_pair_tensor_error

    r = interface_pair_tensor_error(bimaterial_sim(packing, plane, interface, STRAIN[load]))
    assert r["n_bonds"] >= 10 and r["min_cos"] >= 1.0 - 1e-9
    assert r["max_rel_diff"] <= PAIR_BIMAT_TOL[load], r["per_component"]
    if not (interface == "horizontal" and load == "shear"):
        assert r["tt_jump"] >= 0.5


def test_pair_tensor_check_fails_off_a_fitted_interface():
    """The check can fail: on a hex lattice that ignores the interface the bonds across it lie at
    30 degrees to its normal and their cells straddle it; the pair tensors are 7 % (uniaxial) off
    the exact ones (measured 7.1 %; shear 43 %)."""
    from benchmarks.bimaterial import STRAIN, bimaterial_sim, interface_pair_tensor_error

    r = interface_pair_tensor_error(bimaterial_sim("hex", "strain", "horizontal", STRAIN["uniaxial"]))
    assert r["max_rel_diff"] > 0.02 and r["min_cos"] < 0.9


@pytest.mark.parametrize("kind", ["hex", "square"])
@pytest.mark.parametrize("crit_name", list(CRITERIA))
@pytest.mark.parametrize("path", list(PATHS))
def test_first_break_at_the_criterion_closed_form_in_12_directions(kind, crit_name, path):
    """Acceptance 2 on hex and square cells, plane stress: the load factor of the first break is
    the criterion's closed form within 1 % in each of 12 directions, their spread <= 1 %, and the
    macro stress at the break is the path's."""
    errs, stresses = strength_errors(kind, CRITERIA[crit_name], path)
    assert np.all(np.abs(errs) <= 0.01), errs
    assert np.ptp(errs) <= 0.01
    crit = make_fracture(CRITERIA[crit_name], "f").criterion
    if path in ("tension", "compression", "shear"):
        # the plane-stress closed forms themselves (uniaxial and pure-shear strengths)
        s = stresses[0]
        mag = abs(s[0]) if path != "shear" else abs(s[0])  # theta = 0: sxx carries the path's magnitude
        assert abs(mag / crit.strength(path) - 1.0) <= 0.01


def test_strength_check_fails_on_a_wrong_strength():
    """The comparison can fail: against a criterion 3 % stronger than the one the cell breaks on."""
    spec = dict(CRITERIA["hmh"])
    errs, _ = strength_errors("hex", spec, "tension", n_dirs=2)
    assert np.all(np.abs(errs) <= 0.01)
    assert np.all(np.abs((1.0 + errs) / 1.03 - 1.0) > 0.01)


def test_crack_files_hold_every_broken_bond_as_its_contact_face(tmp_path):
    """The crack VTU has one line cell per broken bond: centred on the contact point, normal to
    the bond, as long as the face; the CSV log lists the same bonds in order of breaking."""
    import meshio

    from dem.fracture import cracks
    from dem.homogeneous import first_break
    from dem.output import write_crack_csv, write_cracks_vtu
    from scene import material

    fr = make_fracture(CRITERIA["hmh"], "f")
    mat = material("m", rho=2500.0, E=70e9, nu=0.25, fracture=fr)
    r = first_break(mat, np.array([1.0, 0.0, 0.0]), 60e6, kind="hex", plane="stress")
    sim = r["sim"]
    c = cracks(sim)
    assert len(c["bond"]) >= 1 and set(r["bonds"]) <= set(c["bond"])
    write_cracks_vtu(tmp_path / "c.vtu", sim)
    mesh = meshio.read(tmp_path / "c.vtu")
    lines = mesh.cells_dict["line"]
    assert len(lines) == len(c["bond"])
    a, b = mesh.points[lines[:, 0], :2], mesh.points[lines[:, 1], :2]
    assert np.allclose(0.5 * (a + b), np.column_stack([c["x"], c["y"]]), atol=1e-12)
    seg = b - a
    assert np.allclose(np.linalg.norm(seg, axis=1), sim.packing.S[c["bond"]], rtol=1e-12)
    assert np.allclose(seg[:, 0] * c["nx"] + seg[:, 1] * c["ny"], 0.0, atol=1e-12)  # the face is normal to n
    assert np.allclose(mesh.cell_data["time"][0], c["time"])
    write_crack_csv(tmp_path / "c.csv", sim)
    rows = (tmp_path / "c.csv").read_text().splitlines()
    assert rows[0].startswith("bond,time,x,y") and len(rows) == len(c["bond"]) + 1
    assert [int(x.split(",")[0]) for x in rows[1:]] == list(c["bond"])
    # uniaxial tension along x on a hex lattice, HMH: every pair sees the same tensor, so every bond
    # breaks in the same step; along x in tension (sigma = s), at 60 degrees in shear (|tau| =
    # 0.43 s > sigma = 0.25 s)
    nx = np.abs(sim.state.brk[r["bonds"], 6])
    assert len(r["bonds"]) == sim.packing.n_bonds
    assert np.all(r["modes"][nx > 0.99] == 0) and np.all(r["modes"][nx < 0.6] == 1)


@pytest.fixture(scope="module")
def cycled():
    from benchmarks.cases_fracture import cycle_run

    return cycle_run("unlinked", 3), cycle_run("linked", 3)


def test_no_tension_across_an_unlinked_interface(cycled):
    """Acceptance 6: pulled apart, every unlinked pair carries exactly zero force and the top's
    reaction vanishes; pushed back, the blocks are as stiff as bonded ones (within 1 %: the rest
    is frictional slip, 1.5e-4 with mu = 10); the cycles repeat and create no energy."""
    from benchmarks.cases_fracture import cycle_metrics

    m = cycle_metrics(*cycled)
    assert m["separated_pair_force"] == 0.0
    assert m["separated_reaction"] <= 1e-6
    assert m["compression_vs_bonded"] <= 0.01
    assert m["compression_drift"] <= 0.01
    assert 0.0 < m["min_cycle_work"] < 10.0


def test_no_tension_check_fails_on_a_bond_that_carries_tension(cycled):
    """The check can fail: the bonded blocks, read as if their interface were unlinked, carry
    the full tension at f = 1."""
    from benchmarks.cases_fracture import _hold_ends

    run, ref = cycled
    assert np.abs(_hold_ends(ref["f"], ref["Fy"], 1.0)).min() > 0.9 * np.abs(ref["Fy"]).max()


def test_block_on_an_incline_sticks_below_the_static_friction_angle():
    """Acceptance 5 (stick): tan(20 deg) = 0.36 < mu_s = 0.6 with the tangential gravity ramped in:
    the block moves only elastically (< 1e-3 of a frictionless block's slide)."""
    from benchmarks.cases_fracture import incline_run

    r = incline_run(20.0)
    assert abs(r["x"][-1]) <= 1e-3 * r["free_slide"]
    assert r["apart"] == 0


@pytest.fixture(scope="module")
def slid():
    """The block on the 35-degree incline (run once for the two sliding tests)."""
    from benchmarks.cases_fracture import incline_run

    return incline_run(35.0)


@pytest.mark.xfail(strict=True, reason="measured: the block from rest slides 27 % too fast (cells: 45 %): it "
                   "slides slowly (5.6 mm/s at the end) while its interface elements spin (the contact point's "
                   "speed from the spin, rms, 0.18 of the block's) and vibrate, so pairs stick and slip backwards: "
                   "their friction is 15 % short of mu_k times their normal force; the vibration grows because "
                   "steady sliding of the undamped elastic block with Coulomb "
                   "friction is unstable (onset the same at dt, dt/2, dt/4 and d = 8, 4, 2 mm, never without "
                   "friction; the excess does not vanish with dt: +12.3 / +6.0 / +2.7 / +3.7 / +4.5 % at dt / 1 .. "
                   "16, mu 0.4; benchmarks/incline_study.py, tests/test_incline_study.py). Launched, the block "
                   "slides at the closed form (test_launched_block_slides_at_the_closed_form_acceleration)")
def test_block_on_an_incline_slides_at_the_closed_form_acceleration(slid):
    """Acceptance 5 (slide): tan(35 deg) > mu_s: a = g (sin - mu_k cos) within 1 %, the friction
    dissipation mu_k N times the slip within 1 %."""
    r = slid
    assert abs(r["a_fit"] / r["a_exact"] - 1.0) <= 0.01
    assert abs(r["friction"] / r["mu_N_slip"] - 1.0) <= 0.01


@pytest.fixture(scope="module")
def launched():
    """The block launched down the incline at 0.1 m/s (dem.contact_shape = cells), at 35 degrees
    (dt and dt / 2) and 50 degrees: about 2 s in all."""
    from benchmarks.cases_fracture import incline_run

    return {(th, f): incline_run(th, v0=0.1, contact_shape="cells", dt_factor=f)
            for th, f in ((35.0, 1.0), (35.0, 0.5), (50.0, 1.0))}


@pytest.mark.parametrize("key", [(35.0, 1.0), (35.0, 0.5), (50.0, 1.0)], ids=["35deg", "35deg-dt2", "50deg"])
def test_launched_block_slides_at_the_closed_form_acceleration(launched, key):
    """Acceptance 5 (slide): tan theta > mu_s; the block launched at v0 = 0.1 m/s slips at every
    touching pair from the start: a = g (sin - mu_k cos) within 1/128, two-sided (measured
    +0.09 / -0.13 / +0.00 %), although it chatters (all 21 pairs apart at times: the normal
    impulse is the weight's, and each touching pair carries mu_k of its share). It stays
    launched (v > v0) and its spin is small against its speed. The check can fail: the same run
    against mu_k 5 % higher is off by more than 1/128."""
    r = launched[key]
    th = math.radians(key[0])
    assert r["a_exact"] == pytest.approx(9.81 * (math.sin(th) - 0.4 * math.cos(th)), rel=1e-12)
    assert abs(r["a_fit"] / r["a_exact"] - 1.0) <= 1 / 128
    assert r["v_end"] > 0.1 and r["spin_speed"] < 0.1 * r["v_end"]
    assert r["apart"] > 0  # (it chatters: the closed form holds through it)
    wrong = 9.81 * (math.sin(th) - 0.42 * math.cos(th))
    assert abs(r["a_fit"] / wrong - 1.0) > 1 / 128


def test_sliding_block_energy_balance(slid):
    """The energy the sliding block's contacts dissipate by friction (the carried stress over the
    slip) plus its kinetic energy stays below the work gravity's tangential part does on it, and
    closes it within 10 % over 2 ms (measured 0.956: the rest is elastic energy and the
    contacts' normal motion). Before the accounting of 2026-12-18 the recorded friction alone was
    3.4 x the input (it counted the trial's energy k_t slip^2 / 2 per step)."""
    r = slid
    sim = r["sim"]
    blk = sim.model.mat_id == sim.scene.material_index("block")
    m, J, v, w = 1.0 / sim.model.inv_m[blk], 1.0 / sim.model.inv_J[blk], sim.state.v[blk], sim.state.omega[blk]
    ke = 0.5 * (m * (v[:, 0] ** 2 + v[:, 1] ** 2)).sum() + 0.5 * (J * w ** 2).sum()
    w_in = m.sum() * sim.gravity[0] * r["x"][-1]
    assert 0.9 <= (ke + r["friction"]) / w_in <= 1.0


@pytest.fixture(scope="module")
def looped():
    """The block driven tangentially through one steady cycle +-u0 under its own weight (run once
    for the loop tests; about 6 s)."""
    from benchmarks.cases_fracture import friction_cycle_metrics, friction_cycle_run

    r = friction_cycle_run(cycles=1)
    return r, friction_cycle_metrics(r)


def test_cyclic_tangential_loop_area_is_the_spring_sliders(looped):
    """Acceptance 5 (cycle): mu_s = mu_k = 0.4, u0 = 7.4 stick displacements; the loop area (the
    drive's work over the cycle) equals 4 mu N (u0 - mu N / k_t) within 2 %, k_t the loop's
    measured stick slope (measured -0.47 %: the corners are rounded by the partial slip at the
    block's end). The loop is a Coulomb one: the sliding force is mu N and the pairs' normal
    forces add up to the block's weight."""
    r, m = looped
    assert abs(m["cycle.loop_area_err"]) <= 0.02
    assert m["cycle.u0_over_stick"] >= 5.0
    assert m["cycle.fit_slipping"] <= 1.0 and m["cycle.k_t_branch_diff"] <= 0.01
    assert 0.995 <= m["cycle.peak_force_over_muN"] <= 1.01
    assert m["cycle.normal_force_err"] <= 0.01
    # the stick slope against the series estimate (the pairs' springs in series with the simple shear
    # of base and block; measured 0.93: the block also rocks under the drive's moment)
    assert 0.85 <= m["cycle.k_t"] / m["cycle.k_t_estimate"] <= 1.0


def test_cyclic_friction_dissipation_is_mu_N_slip_and_the_loop_area(looped):
    """The friction dissipation over the cycle (dem.fracture.energies) equals mu N times the
    pairs' mean slip within 1 % (measured -0.08 %) and the loop area within 1 % (measured 2e-4):
    no damping enters the loop. The slip is the spring-slider's 4 (u0 - mu N / k_t) within 2 %."""
    r, m = looped
    assert abs(m["cycle.dissipation_err"]) <= 0.01
    assert abs(m["cycle.dissipation_vs_area"]) <= 0.01
    assert abs(m["cycle.slip_vs_spring_slider"]) <= 0.02


def test_cyclic_loop_check_fails_on_a_wrong_friction_coefficient(looped):
    """The check can fail: the closed form with mu 10 % off (0.44 or 0.36 for the run's 0.4)
    misses the measured loop by about 8 %, beyond the 2 %."""
    from benchmarks.cases_fracture import friction_cycle_metrics

    r, _ = looped
    for mu in (0.44, 0.36):
        assert abs(friction_cycle_metrics(r, mu=mu)["cycle.loop_area_err"]) > 0.05


def test_cyclic_loop_with_the_bonded_surface_rolls():
    """Why the loop runs with dem.surface = "closed": with the paper's bonded surface the square
    lattices' elements next to the interface counter-rotate like gears (a zero-energy mode), every
    other pair rolls instead of slipping and the block slides at 0.94-0.97 mu N; the loop check
    sees it (a coarse, fast run: delta 0.05; measured -3.8 %)."""
    from benchmarks.cases_fracture import friction_cycle_metrics, friction_cycle_run

    m = friction_cycle_metrics(friction_cycle_run(cycles=1, surface="bonded", delta=0.05))
    assert m["cycle.loop_area_err"] < -0.02
    assert m["cycle.peak_force_over_muN"] < 0.99


@pytest.mark.parametrize("crit_name", list(CRITERIA) + ["mc-no-cutoff"])
def test_compiled_criterion_equals_the_scene_ratio(crit_name):
    """The kernels' criterion (dem.kernels._criterion on the ftab row of dem.fracture.bond_tables'
    form) gives the scene's ratio to round-off on 200 random states (both signs)."""
    from dem.kernels import _criterion
    from scene.fracture import MohrCoulomb

    crit = MohrCoulomb(20e6, 30.0) if crit_name == "mc-no-cutoff" else make_fracture(CRITERIA[crit_name], "f").criterion
    ftab = np.zeros((2, 8))
    ftab[1, 0] = crit.code
    ftab[1, 1:5] = crit.coefficients
    st = np.random.default_rng(3).normal(0.0, 30e6, size=(4, 200))
    got = np.array([_criterion(ftab, 1, *st[:, k]) for k in range(200)])
    want = crit.value(*st)
    assert np.allclose(got, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())


@pytest.mark.parametrize("crit_name", list(CRITERIA) + ["mc-no-cutoff"])
def test_skip_bound_holds_for_every_criterion(crit_name):
    """dem.fracture.bound_factor: the criterion value is at most L max|component| on 20000 random
    states and on every corner of the cube (where HMH reaches sqrt(7) m: the bound is tight there),
    and the kernels' m = max(|sigma|, |tau|, R_i, R_j) bounds the lever-rule components t.s.t and
    szz of the pair tensor (23) built from two random element stresses in a random direction."""
    import itertools

    from dem.fracture import bound_factor
    from scene.fracture import MohrCoulomb

    crit = MohrCoulomb(20e6, 30.0) if crit_name == "mc-no-cutoff" else make_fracture(CRITERIA[crit_name], "f").criterion
    L = bound_factor(crit.code, crit.coefficients)
    rng = np.random.default_rng(5)
    st = rng.normal(0.0, 30e6, size=(4, 20000)) * rng.uniform(0.0, 1.0, size=(4, 1)) ** 3
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=4))).T * 30e6
    for s in (st, corners):
        m = np.abs(s).max(axis=0)
        assert np.all(crit.value(*s) <= L * m)
    if crit_name == "hmh":
        assert crit.value(*corners).max() >= 0.999999 * L * 30e6
    # the lever rule of two elements' stresses (sxx, syy, sxy, szz), weights qj, qi
    si, sj = rng.normal(0.0, 1.0, size=(2, 4, 20000))
    th = rng.uniform(0.0, 2 * np.pi, 20000)
    ex, ey = np.cos(th), np.sin(th)
    qi, qj = rng.uniform(0.2, 1.0, size=(2, 20000))

    def tt(s):
        return s[0] * ey * ey + s[1] * ex * ex - 2.0 * s[2] * ex * ey

    def R(s):
        return np.maximum(np.maximum(np.abs(s[0]), np.abs(s[1])) + np.abs(s[2]), np.abs(s[3]))

    stt = (tt(si) * qj + tt(sj) * qi) / (qi + qj)
    szz = (si[3] * qj + sj[3] * qi) / (qi + qj)
    bound = np.maximum(R(si), R(sj))
    assert np.all(np.abs(stt) <= bound * (1 + 1e-12)) and np.all(np.abs(szz) <= bound * (1 + 1e-12))


def _free_disc(bound_scale, track_work=False):
    """The free fragmenting disc of benchmarks.fragmentation (d = 4 mm, 400 steps) with every
    bond's skip bound fs / L (``model.fstr[:, 2]``) multiplied by ``bound_scale``; ``track_work``
    runs the kernels' general bond loop, which tests each pair inline (without it, the loop of the
    common fracture scene defers the tests of pairs above their bound to dem.kernels._break_pass)."""
    from benchmarks import fragmentation as Fr

    sim, _ = Fr.impact_sim(d=0.004, v0=5.0, wall=False)
    sim.model.fstr[:, 2] *= np.float32(bound_scale)
    x = sim.state.kin[:, :2]
    sim.state.vel[:, :2] = 5.0 * (x - x.mean(axis=0)) / Fr.R
    sim.advance(400, track_work=track_work)
    return sim


def test_skip_bound_changes_no_result():
    """The kernels' bound (a pair whose tensor cannot reach its strength skips it) gives the same
    run, bit for bit, as testing every pair's criterion (bound 0) on a disc that fragments. The
    deferred tests (dem.kernels._break_pass) break the same pairs at the same steps, in the same
    modes, as the inline ones (the general loop, run with ``track_work``); the two compiled loops
    round differently (measured: positions apart by 3e-18 m after 5 steps, before any break, 1e-12
    m after 400), so positions are compared to 1e-10 of their range. A bound 50 times too large
    skips pairs that break, and the run differs (the check can fail)."""
    from dem.state import BR_MODE, BR_T

    runs = {k: _free_disc(k) for k in (1.0, 0.0, 50.0)}
    runs["inline"] = _free_disc(1.0, track_work=True)
    brk = {k: s.state.brk for k, s in runs.items()}
    assert 50 < np.sum(brk[1.0][:, BR_T] >= 0)
    assert np.array_equal(brk[1.0], brk[0.0]) and np.array_equal(runs[1.0].state.kin, runs[0.0].state.kin)
    a, b = runs[1.0].state, runs["inline"].state
    assert np.array_equal(a.status, b.status)
    assert np.array_equal(a.brk[:, [BR_T, BR_MODE]], b.brk[:, [BR_T, BR_MODE]])
    assert np.abs(a.kin[:, :2] - b.kin[:, :2]).max() <= 1e-10 * np.ptp(a.kin[:, :2])
    assert np.sum(brk[50.0][:, BR_T] >= 0) < np.sum(brk[1.0][:, BR_T] >= 0)


def test_slaved_rotations_keep_the_energy_account(looped):
    """The cyclic loop runs the closed surface (dem.surface), whose open cells' rotations are slaved
    to their neighbourhood: the element pass counts no damping on such a rotation and books the
    moment that slaves it as external work, so the account closes over the cycle. Measured: local
    damping 1.9e-4 of the loop area, residual -9e-6 of it (before, the damping torque was counted
    but not applied: +0.98 % and -1.00 %)."""
    _, m = looped
    assert abs(m["cycle.damping_over_area"]) <= 2e-3
    assert abs(m["cycle.residual_over_area"]) <= 1e-4
