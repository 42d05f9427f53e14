"""Contacts between elements never bonded (issue 13: the broad phase, and item 9's column of grains
collapsing into a heap): the cell list against brute force, the contact pass against a numpy
reference, no contact ever missed or in tension, energy, momentum, resume, bad input."""
import math

import numpy as np
import pytest

from dem import kernels as K
from dem.contacts import CC_A, CC_R0, CC_ST, ContactList, Contacts, near_pairs
from dem.fracture import energies
from dem.model import BC_A, BC_ST
from dem.simulation import Simulation
from dem.state import (
    BF_FX,
    BF_FY,
    BF_NX,
    BF_NY,
    BS_SIG,
    BS_TAU,
    CF_CELL,
    CF_COLS,
    CS_SIG,
    CS_TAU,
    LINKED,
    SEPARATED,
    State,
)
from scene import SceneError, scene_from_dict
from scene.support import require

W, C, H, RHO, E, NU = 0.6, 0.05, 0.1, 2500.0, 1e7, 0.25


def column(d=0.005, mu=0.5, damping=0.1, contact_damping=0.3, t_end=0.6, dt_safety=0.8, gravity=-9.81, floor=True,
           contacts="granular", fracture=None):
    """A column C x H of loose grains (hex, size d) on a floor of one fixed row, width W."""
    return scene_from_dict(column_spec(d, mu, damping, contact_damping, t_end, dt_safety, gravity, floor, contacts,
                                       fracture))


def column_spec(d=0.005, mu=0.5, damping=0.1, contact_damping=0.3, t_end=0.6, dt_safety=0.8, gravity=-9.81,
                floor=True, contacts="granular", fracture=None):
    x0 = W / 2 - C / 2
    return ({
        "physics": {"plane": "strain", "fracture": True, "gravity": [0.0, gravity]},
        "materials": [dict(name="grain", rho=RHO, E=E, nu=NU, friction=mu,
                           **({"fracture": fracture} if fracture else {}))],
        "geometry": {"kind": "polygon", "vertices": [[0, 0], [W, 0], [W, d], [x0 + C, d], [x0 + C, H], [x0, H],
                                                     [x0, d], [0, d]]},
        "bc": [{"part": "edge0", "kind": "displacement", "ux": 0.0, "uy": 0.0}] if floor else [],
        "loading": {"programme": [["ramp", 1e-9, 1.0], ["hold", t_end]]},
        "dem": {"packing": "hex", "spacing": d, "damping": "local" if damping else "none",
                "damping_coefficient": damping, "contact_damping": contact_damping, "contacts": contacts,
                "settle": False, "dt_safety": dt_safety}})


def missed(sim):
    """Never-bonded pairs that overlap now but are not in the contact list."""
    s, p = sim.state, sim.packing
    touch = near_pairs(s.kin[:, :2], sim.broad.rad, 0.0)
    key = touch[:, 0] * p.n + touch[:, 1]
    bonds = p.bi.astype(np.int64) * p.n + p.bj
    listed = s.cpair[:, 0] * p.n + s.cpair[:, 1]
    return np.setdiff1d(np.setdiff1d(key, bonds), listed)


def tension(sim):
    """The largest tension any contact carries now (N: bonds along their normal, contacts' sigma)."""
    s = sim.state
    touching = (s.status != LINKED) & (s.status != SEPARATED)
    fn = s.bf[:, BF_FX] * s.bf[:, BF_NX] + s.bf[:, BF_FY] * s.bf[:, BF_NY]  # (on i along n: > 0 pulls)
    apart = np.abs(s.bf[s.status == SEPARATED, BF_FX:BF_FY + 1]).max(initial=0.0)
    return max(float(fn[touching].max(initial=0.0)), float(apart), float(s.cst[:, CS_SIG].max(initial=0.0)))


def run_checked(sim, chunk=250, broken=False):
    """Run to the end of the programme checking every chunk; returns (worst tension, largest
    number of missed contacts)."""
    if broken:  # (the list is never built again: contacts are missed)
        sim.broad.rebuild = sim.broad.refresh
    worst, miss = 0.0, 0
    while sim.state.t < sim.scene.loading.duration - 0.5 * sim.dt:
        sim.advance(chunk)
        worst = max(worst, tension(sim))
        miss = max(miss, len(missed(sim)))
    return worst, miss


def heap_profile(sim, d):
    s = sim.state
    free = sim.bc.fixmask == 0
    x = s.kin[free, :2]
    return x[:, 0].min(), x[:, 0].max(), x[:, 1].max()


def flank_angle(sim, d):
    """Mean slope (degrees) of the heap's two flanks between 25 % and 75 % of its height."""
    s = sim.state
    g = (sim.bc.fixmask == 0) & (s.kin[:, 1] > 1.5 * d)
    xs, ys = s.kin[g, 0], s.kin[g, 1]
    bins = np.arange(0.0, W + d, 2 * d)
    idx = np.digitize(xs, bins)
    top = np.array([ys[idx == k].max() if np.any(idx == k) else 0.0 for k in range(1, len(bins))])
    xc = 0.5 * (bins[1:] + bins[:-1])
    out = []
    for side in (xc < W / 2, xc > W / 2):
        sel = side & (top > 0.25 * top.max()) & (top < 0.75 * top.max())
        out.append(math.degrees(math.atan(abs(np.polyfit(xc[sel], top[sel], 1)[0]))))
    return float(np.mean(out))


def balance(sim, y0):
    """(released potential energy, its residual after kinetic, elastic and dissipated energy), J."""
    s, m = sim.state, sim.model
    free = sim.bc.fixmask == 0
    mass = 1.0 / m.inv_m
    dpe = float(np.sum(mass[free] * 9.81 * (y0[free] - s.kin[free, 1])))
    sc = np.where(s.status != LINKED, np.minimum(s.bst[:, BS_SIG], 0.0), s.bst[:, BS_SIG])
    a, St = m.bcon[:, BC_A].astype(float), m.bcon[:, BC_ST].astype(float)
    bonds = 0.5 * np.sum(St * (sc ** 2 / a + s.bst[:, BS_TAU] ** 2 / (m.shear_scale * a)))
    assert bonds + sim.broad.energy() == pytest.approx(sim.elastic_energy(), rel=1e-12)
    e = energies(sim)
    return dpe, dpe - sim.kinetic_energy - bonds - e["contact_elastic"] - e["friction"] - e["contact_damping"]


# ----------------------------------------------------------------------------- broad phase
@pytest.mark.parametrize("seed", [0, 1])
def test_cell_list_finds_exactly_the_brute_force_pairs(seed):
    rng = np.random.default_rng(seed)
    n = 700
    x = rng.random((n, 2)) * [0.3, 0.1]
    x[:100] = x[:100] * 0.02 + 0.1  # (a dense cluster)
    rad = rng.uniform(0.001, 0.004, n)
    skin = 0.001
    got = near_pairs(x, rad, skin)
    dist = np.linalg.norm(x[:, None] - x[None], axis=2)
    i, j = np.nonzero(np.triu(dist < rad[:, None] + rad[None] + skin, 1))
    want = np.column_stack([i, j])
    assert np.array_equal(got, want[np.lexsort((want[:, 1], want[:, 0]))])
    assert len(got) > n  # (the case is not trivial)


def contact_reference(kin, ct, ss, cells=False):
    """Numpy reference of kernels.contacts: (fc, cst, acc increments). ``cells``: square cells
    (dem.contact_shape = "cells": the normal along the axis of least overlap, the face fraction the
    overlap along the other axis over the smaller face), else discs."""
    i, j = ct.pair[:, 0], ct.pair[:, 1]
    d = kin[j, :2] - kin[i, :2]
    if cells:
        p_ = ct.con[:, CC_R0, None] - np.abs(d)  # (overlaps along x and y)
        ax = np.where(p_[:, 1] <= p_[:, 0], 1, 0)
        n = np.zeros_like(d)
        n[np.arange(len(d)), ax] = np.where(d[np.arange(len(d)), ax] >= 0.0, 1.0, -1.0)
        gap = np.where(np.min(p_, axis=1) > 0.0, -p_[np.arange(len(d)), ax], 1.0)
        phi = np.minimum(p_[np.arange(len(d)), 1 - ax] * ct.con[:, 6], 1.0)
    else:
        r = np.linalg.norm(d, axis=1)
        n = d / r[:, None]
        gap = r - ct.con[:, CC_R0]
        phi = np.ones(len(d))
    u = kin[j, 2:4] - kin[i, 2:4]
    dr = np.sum(n * u, axis=1)
    ds = -n[:, 1] * u[:, 0] + n[:, 0] * u[:, 1] - kin[i, 4] * ct.con[:, 3] - kin[j, 4] * ct.con[:, 4]
    a, St = ct.con[:, CC_A], ct.con[:, CC_ST] * np.where(gap < 0, phi, 0.0)
    tab = ct.ctab[ct.row]
    sig0 = a * gap
    sig = np.minimum(sig0 + tab[:, 2] * ct.con[:, 5] * dr, 0.0)
    damp = np.sum(St * (sig - sig0) * dr * (gap < 0))
    t_tr = ct.cst[:, CS_TAU] + ss * a * ds
    mu = np.where(ct.cst[:, 2] == 2, tab[:, 1], tab[:, 0])
    slip = np.abs(t_tr) > mu * -sig
    tc = np.where(slip, np.sign(t_tr) * tab[:, 1] * -sig, t_tr)
    on = gap < 0
    sig, tc = np.where(on, sig, 0.0), np.where(on, tc, 0.0)
    f = St[:, None] * (sig[:, None] * n + tc[:, None] * np.column_stack([-n[:, 1], n[:, 0]]))
    fc = np.zeros_like(ct.fc)
    mz = n[:, 0] * f[:, 1] - n[:, 1] * f[:, 0]
    p = np.column_stack([n[:, 0] * f[:, 0], n[:, 1] * f[:, 1], 0.5 * (n[:, 0] * f[:, 1] + n[:, 1] * f[:, 0])])
    for e, sgn, q in ((i, 1.0, ct.con[:, 3]), (j, -1.0, ct.con[:, 4])):
        np.add.at(fc[:, 0], e, sgn * f[:, 0])
        np.add.at(fc[:, 1], e, sgn * f[:, 1])
        np.add.at(fc[:, 2], e, q * mz)
        for k in range(3):
            np.add.at(fc[:, 3 + k], e, q * p[:, k])
    code = np.where(on, np.where(slip, 2.0, 1.0), 0.0)
    return fc, np.column_stack([sig, tc, code, np.where(on, phi, 0.0)]), damp


@pytest.mark.parametrize("cells", [False, True])
def test_contact_pass_matches_numpy_reference(cells):
    rng = np.random.default_rng(3)
    n, m = 60, 150
    kin = np.zeros((n, 5))
    kin[:, :2] = rng.random((n, 2)) * 0.05
    kin[:, 2:4] = rng.standard_normal((n, 2)) * 1e-5
    kin[:, 4] = rng.standard_normal(n) * 1e-3
    pair = np.unique(np.sort(rng.integers(0, n, (m, 2)), axis=1), axis=0)
    pair = pair[pair[:, 0] < pair[:, 1]]
    c = len(pair)
    r = np.linalg.norm(kin[pair[:, 1], :2] - kin[pair[:, 0], :2], axis=1)
    con = np.column_stack([rng.uniform(1e9, 2e9, c), r * rng.uniform(0.9, 1.1, c), rng.uniform(1e-3, 2e-3, c),
                           0.5 * r, 0.5 * r, rng.uniform(1e3, 2e3, c), 1.0 / r])
    if cells:  # (square cells of side ~ r: rotate the pairs' offsets so both overlaps are often positive)
        con[:, CC_R0] = np.abs(kin[pair[:, 1], :2] - kin[pair[:, 0], :2]).max(axis=1) * rng.uniform(0.95, 1.3, c)
    cst = np.column_stack([np.zeros(c), rng.standard_normal(c) * 1e5, rng.integers(0, 3, c).astype(float),
                           np.ones(c), np.ones(c)])  # (theta, unused by Coulomb friction, and the face fraction)
    cst[cst[:, 2] == 0, 1] = 0.0  # (a pair apart carries no tangential history)
    ctab = np.zeros((2, CF_COLS))
    ctab[:, :3] = [[0.5, 0.4, 0.0], [0.3, 0.3, 200.0]]
    ctab[:, CF_CELL] = float(cells)
    ct = Contacts(pair.astype(np.int64), rng.integers(0, 2, c).astype(np.int32), con, cst.copy(), ctab,
                  rng.standard_normal((n, 6)), np.zeros(4), 1.0)
    fc_ref, cst_ref, damp = contact_reference(kin, ct, 0.8, cells)
    K.contacts(kin, ct, 0.8, False)
    assert 0.2 * c < np.sum(cst_ref[:, 2] > 0) < c  # (some touch, some do not)
    assert np.allclose(ct.fc, fc_ref, rtol=1e-12, atol=1e-12 * np.abs(fc_ref).max())
    assert np.allclose(ct.cst[:, :3], cst_ref[:, :3], rtol=1e-12, atol=1e-12 * np.abs(cst_ref).max())
    assert np.all(ct.cst[:, 3] == 1.0)
    on = cst_ref[:, 2] > 0
    assert np.allclose(ct.cst[on, 4], cst_ref[on, 3], rtol=1e-12, atol=0.0)
    if cells:  # (partial faces: the case is not trivial)
        assert np.sum(cst_ref[on, 3] < 0.99) > 0.2 * on.sum()
    assert ct.acc[1] == pytest.approx(damp, rel=1e-12)
    assert np.allclose(ct.fc[:, :2].sum(axis=0), 0.0, atol=1e-12 * np.abs(ct.fc[:, :2]).max())  # (action = reaction)


# ----------------------------------------------------------------------------- a column collapses
@pytest.fixture(scope="module")
def heap():
    sim = Simulation(column(), kernel="serial")
    worst, miss = run_checked(sim)
    return sim, worst, miss


def test_column_collapses_into_a_heap_at_rest_without_tension_or_missed_contacts(heap):
    sim, worst, miss = heap
    assert worst == 0.0 and miss == 0
    assert np.all(np.isfinite(sim.state.kin))
    x0, x1, top = heap_profile(sim, 0.005)
    assert top < 0.7 * H and x1 - x0 > 3 * C          # it fell and spread
    assert x0 > 0.0 and x1 < W                          # on the floor
    assert np.all(sim.state.kin[sim.bc.fixmask == 0, 1] > 0.5 * 0.005)  # nothing fell through it
    assert sim.kinetic_energy < 1e-3 * 9.81 * RHO * C * H * H / 2  # at rest: KE << the potential energy released
    assert sim.broad.builds > 10  # (the list was rebuilt as the grains moved ...)
    assert sim.broad.builds < sim.state.step / 20  # (... only when the travel bound passed half the skin)


def test_the_floor_carries_the_heap_s_weight_and_the_contacts_file_shows_the_forces(heap, tmp_path):
    import meshio

    from dem.fracture import touching
    from dem.output import write_contacts_vtu

    sim = heap[0]
    m = 1.0 / sim.model.inv_m
    # statics of the heap at rest (measured: 0.15 % above the weight, a grain still settling)
    assert sim.reaction("edge0")[1] == pytest.approx(9.81 * m.sum(), rel=5e-3)
    c = touching(sim)
    assert len(c["i"]) > sim.n and np.all(c["normal"] <= 0.0) and set(np.unique(c["kind"])) == {0.0, 1.0}
    write_contacts_vtu(tmp_path / "c.vtu", sim)
    mesh = meshio.read(tmp_path / "c.vtu")
    assert len(mesh.cells[0].data) == len(c["i"])
    assert np.allclose(mesh.cell_data["normal"][0], c["normal"])


def test_the_check_finds_missed_contacts_when_the_list_is_not_rebuilt():
    sim = Simulation(column(t_end=0.15), kernel="serial")
    _, miss = run_checked(sim, broken=True)
    assert miss > 10


def test_friction_holds_the_heap_together():
    """Angle of repose against mu, recorded (hex grains, d = 5 mm, 0.6 s): the flank angle (25-75 %
    of the height) measured 24.8-32.3, 19.1-20.1, 19.5-23.8 and 22.6-28.4 degrees at mu = 0, 0.1,
    0.5 and 1 over two steps (dt_safety 0.8, 0.7): a collapse is chaotic (round-off in the compiled
    kernels changes the heap) and the monodisperse hex heap is in part a crystal whose 60-degree
    rows stand without friction, so the angle is no stable measure at this resolution. Asserted:
    frictional grains spread less than frictionless ones (mean distance from the column's axis,
    measured 0.0738-0.0744 m at mu = 1 against 0.0782-0.0789 m at mu = 0)."""
    spread = {}
    for mu in (0.0, 1.0):
        sim = Simulation(column(mu=mu, t_end=0.6), kernel="serial")
        worst, miss = run_checked(sim, chunk=2000)
        assert worst == 0.0 and miss == 0
        x = sim.state.kin[(sim.bc.fixmask == 0) & (sim.state.kin[:, 1] > 0.0)]
        spread[mu] = float(np.mean(np.abs(x[:, 0] - W / 2)))
        print(f"mu = {mu}: flank angle {flank_angle(sim, 0.005):.1f} degrees, spread {spread[mu]:.4f} m")
    assert spread[1.0] < 0.97 * spread[0.0]


def test_energy_balance_of_the_collapse_converges_with_the_step():
    """Without local damping: the potential energy released = kinetic + elastic + friction +
    contact damping, up to the leapfrog's first-order error at contact onsets (measured, mu = 0, no
    damping: 3.0 %, 1.2 %, 0.27 % at dt_safety 0.8, 0.2, 0.05)."""
    res = {}
    for safety in (0.8, 0.2):
        sim = Simulation(column(mu=0.0, damping=0.0, contact_damping=0.0, t_end=0.3, dt_safety=safety),
                         kernel="serial")
        y0 = sim.state.kin[:, 1].copy()
        run_checked(sim, chunk=2000)
        dpe, r = balance(sim, y0)
        res[safety] = r / dpe
    assert abs(res[0.2]) < 0.015
    assert abs(res[0.8]) > 2.0 * abs(res[0.2])  # (first order: the residual is the step's)


def test_energy_account_with_damping_closes_as_the_step_shrinks():
    """The running account of energy-tracking calls (Simulation.energy_balance): the work of gravity
    equals the potential energy released, and it equals kinetic + internal work + local damping +
    contact damping up to a residual first order in the step (measured, local damping 0.1, contact
    damping 0.3, mu = 0.5, 0.3 s: -5.6 % / -1.1 % at dt_safety 0.8 / 0.2)."""
    res = {}
    for safety in (0.8, 0.2):
        sim = Simulation(column(t_end=0.3, dt_safety=safety), kernel="serial")
        y0 = sim.state.kin[:, 1].copy()
        while sim.state.t < 0.3 - 0.5 * sim.dt:
            sim.advance(500, track_work=True)
        e = sim.energy_balance()
        dpe, _ = balance(sim, y0)
        assert e["external"] == pytest.approx(dpe, rel=1e-9)
        assert e["damping"] > 0.3 * dpe and e["contact_damping"] > 0.2 * dpe and e["friction"] > 0.1 * dpe
        res[safety] = e["residual"] / dpe
    assert abs(res[0.2]) < 0.02 and abs(res[0.8]) > 3.0 * abs(res[0.2])
    assert sim.history.as_array()[-1, -2] == pytest.approx(e["external"])  # (the history's running totals)


def test_momentum_of_a_free_granular_body_is_conserved():
    sim = Simulation(column(gravity=0.0, t_end=0.05, floor=False, damping=0.0), kernel="serial")
    rng = np.random.default_rng(0)
    sim.state.vel[:, :2] = rng.standard_normal((sim.n, 2)) * 0.5
    m = 1.0 / sim.model.inv_m
    p0 = (m[:, None] * sim.state.vel[:, :2]).sum(axis=0)
    scale = np.sum(m * np.abs(sim.state.vel[:, :2]).sum(axis=1))
    run_checked(sim, chunk=500)
    p1 = (m[:, None] * sim.state.vel[:, :2]).sum(axis=0)
    assert np.all(np.abs(p1 - p0) < 1e-12 * scale)
    assert sim.broad.builds > 5 and sim.state.cacc[0] > 0.0 and sim.state.cacc[1] > 0.0  # (contacts did act)


def test_resume_is_bit_identical_across_rebuilds(tmp_path):
    a = Simulation(column(t_end=0.1), kernel="serial")
    a.advance(3000)
    b = Simulation(column(t_end=0.1), kernel="serial")
    b.advance(1500)
    b.state.save(tmp_path / "c.npz")
    c = Simulation(column(t_end=0.1), kernel="serial")
    c.state, _ = State.load(tmp_path / "c.npz")
    c.advance(1500)
    assert a.broad.builds > 5
    assert np.array_equal(a.state.kin, c.state.kin) and np.array_equal(a.state.cst, c.state.cst)


# ----------------------------------------------------------------------------- what runs, bad input
def test_scenes_without_a_broad_phase_run_no_contact_pass():
    sim = Simulation(column(contacts="bonds", fracture={"criterion": "hmh", "sigma_c": 1e6}))
    assert sim.broad is None and sim._no_contacts.fc.shape[0] == 0
    assert ContactList(Simulation(column())).bundle.fc.shape == (Simulation(column()).n, 6)


@pytest.mark.parametrize("section, change, path", [
    ("physics", {"fracture": False}, "dem.contacts"),
    ("dem", {"contacts": "everything"}, "dem.contacts"),
    ("dem", {"skin": -0.1}, "dem.skin"),
    ("dem", {"skin": 3.0}, "dem.skin"),
])
def test_bad_contact_settings_name_the_field(section, change, path):
    spec = column_spec()
    spec[section].update(change)
    with pytest.raises(SceneError) as e:
        require(scene_from_dict(spec), "dem")
    assert path in str(e.value)


def test_periodic_cell_with_a_broad_phase_is_refused():
    sc = scene_from_dict({"physics": {"fracture": True},
                          "materials": [dict(name="m", E=E, nu=NU, rho=RHO, friction=0.5)],
                          "geometry": {"kind": "periodic", "width": 0.01, "height": 0.01},
                          "bc": [{"kind": "macro_strain", "exx": 1e-4}], "dem": {"contacts": "all", "spacing": 0.002}})
    with pytest.raises(SceneError, match="periodic"):
        require(sc, "dem")


def test_one_thread_and_parallel_drivers_agree():
    """150 steps from the same state in the middle of the collapse (contacts of the broad phase
    touching); the sums are taken in another order: round-off, which a granular flow amplifies
    (measured from the start: 1.4e-14 m after 100 steps, 2.4e-3 m after 2000)."""
    base = Simulation(column(), kernel="serial")
    base.advance(7500)
    out = {}
    for kernel in ("serial", "parallel"):
        sim = Simulation(column(), kernel=kernel)
        sim.state = base.state.copy()
        sim.advance(150)
        out[kernel] = sim
    a, b = out["serial"].state, out["parallel"].state
    assert np.sum(a.cst[:, 2] > 0) > 10  # (contacts of the broad phase act)
    assert np.allclose(a.kin[:, :2], b.kin[:, :2], rtol=0, atol=1e-9 * 0.005)
    assert np.array_equal(a.cpair, b.cpair)
