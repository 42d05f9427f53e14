"""The numba kernels against a slow pure-numpy reference of the same step (issue 2, item 5),
Newton's third law, and the scene deciding what is computed (item 8)."""
import numpy as np
import pytest

from dem import kernels as K
from dem.homogeneous import periodic_scene
from dem.packing_random import random_packing
from dem.simulation import Simulation
from dem.state import BondState, Motion
from scene import PeriodicCell, material


def reference_step(sim, dm):
    """One bonds + stress-average pass in plain numpy (no periodic image changes)."""
    m, s, p = sim.model, sim.state, sim.packing
    x = s.kin[:, :2]
    du = s.kin[:, 2:4]
    dth = s.kin[:, 4]
    H = s.H_prev
    dx = x[p.bj] - x[p.bi] + m.sh @ H.T
    r = np.linalg.norm(dx, axis=1)
    n = dx / r[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    dr = r - s.bst[:, 0]
    ds = np.einsum("ij,ij->i", du[p.bj] - du[p.bi], t) - dth[p.bi] * p.qi - dth[p.bj] * p.qj
    G = np.array([mm.G for mm in m.materials])[m.mat_id]
    nu = np.array([mm.nu for mm in m.materials])[m.mat_id]
    c = 3 * nu / (1 + nu)
    ai, aj = p.qi / (2 * G[p.bi]), p.qj / (2 * G[p.bj])
    sig = s.bst[:, 1] + (dr + ai * c[p.bi] * dm[p.bi] + aj * c[p.bj] * dm[p.bj]) / (ai + aj)
    tau = s.bst[:, 2] + ds / (ai + aj)
    St = p.S * m.thickness
    f = St[:, None] * (sig[:, None] * n + tau[:, None] * t)
    F = np.zeros((p.n, 2))
    np.add.at(F, p.bi, f)
    np.add.at(F, p.bj, -f)
    stress = np.zeros((p.n, 2, 2))
    for q, idx in ((p.qi, p.bi), (p.qj, p.bj)):
        np.add.at(stress, idx, q[:, None, None] * n[:, :, None] * f[:, None, :])
    stress /= m.V[:, None, None]
    stress = 0.5 * (stress + stress.transpose(0, 2, 1))
    M = np.zeros(p.n)
    np.add.at(M, p.bi, p.qi * St * tau)
    np.add.at(M, p.bj, p.qj * St * tau)
    return sig, tau, F, stress, M


@pytest.fixture(scope="module")
def random_sim():
    mats = material("a", rho=2000.0, E=70e9, nu=0.3)
    sc = periodic_scene(mats, "strain", (0, 0, 0), n_cells=8, damping="none")
    p = random_packing(PeriodicCell(sc.geometry.width, sc.geometry.height), sc.dem.spacing, 0.3, 3)
    sim = Simulation(sc, p)
    rng = np.random.default_rng(0)
    sim.state.vel[:, :3] = rng.standard_normal((sim.n, 3)) * [1e-3, 1e-3, 1e-2]
    sim.advance(50)  # a non-trivial, non-affine state
    return sim


def test_kernels_match_numpy_reference(random_sim):
    sim = random_sim
    m, s = sim.model, sim.state
    rng = np.random.default_rng(1)
    s.kin[:, 2:5] = rng.standard_normal((sim.n, 3)) * [1e-6, 1e-6, 1e-5]
    s.kin[:, 0:2] += s.kin[:, 2:4]
    dm = rng.standard_normal(sim.n) * 1e5
    sig, tau, F, stress, M = reference_step(sim, dm)
    bst = s.bst.copy()
    bf = s.bf.copy()
    dH = np.zeros((2, 2))
    K.bonds(s.kin, m.topo, s.H_prev, dH, m.periodic, dm, m.shear_scale, BondState(bst, bf, s.status, s.brk), False,
            (s.s, np.zeros(0)), False, 0.0)
    rtol = 2e-6  # the kernels keep bond constants in single precision
    assert np.allclose(bst[:, 1], sig, rtol=rtol, atol=rtol * np.abs(sig).max())
    assert np.allclose(bst[:, 2], tau, rtol=rtol, atol=rtol * np.abs(tau).max())
    kin, vel, st, f = s.kin.copy(), s.vel.copy(), s.s.copy(), s.f.copy()
    fixmask = np.full(sim.n, 7, dtype=np.int8)  # freeze motion, keep the gathered force in f
    loads = sim.bc.loads._replace(fext=np.zeros((sim.n, 2)), fixmask=fixmask)
    mo = Motion(kin, vel, st, f, s.m_prev.copy(), dm.copy(), s.H_prev, s.E_free, np.zeros(8))
    ctl = K.Step(load=0.0, dt=sim.dt, damp_local=0.0, damp_visc=0.0, max_step=1.0, lagged=False, affine=False,
                 corr=False, diag=True, incr=False, A=np.zeros((2, 2)), gx=0.0, gy=0.0,
                 frac=False)
    _, _, pl = s.bundles(np.zeros(8))
    K.elements(m.topo, m.elem, loads, mo, BondState(s.bst, bf, s.status, s.brk), pl, ctl, False, False,
               np.zeros((2, 2)), (np.zeros(0), np.zeros((0, 6)), np.zeros(0)))
    scale = np.abs(F).max() + np.abs(f).max()
    assert np.allclose(f, F, atol=rtol * scale)
    ss = np.abs(stress).max()
    assert np.allclose(st[:, 0], stress[:, 0, 0], atol=rtol * ss)
    assert np.allclose(st[:, 1], stress[:, 1, 1], atol=rtol * ss)
    assert np.allclose(st[:, 2], stress[:, 0, 1], atol=rtol * ss)


def test_volumetric_kernel_matches_reference(random_sim):
    sim = random_sim
    m, s = sim.model, sim.state
    rng = np.random.default_rng(2)
    du = rng.standard_normal((sim.n, 2)) * 1e-7
    kin = s.kin.copy()
    kin[:, 2:4] = du
    dm = np.zeros(sim.n)
    K.volumetric(kin, m.topo, m.elem, np.zeros((2, 2)), m.periodic, s.bf, dm, False, s.status)
    p = sim.packing
    dr = np.einsum("ij,ij->i", du[p.bj] - du[p.bi], s.bf[:, :2])
    r0 = np.linalg.norm(p.bond_vectors(), axis=1)
    th = np.zeros(p.n)
    St = p.S * m.thickness
    np.add.at(th, p.bi, p.qi * St * dr / r0)
    np.add.at(th, p.bj, p.qj * St * dr / r0)
    ref = m.Keff * th / m.V
    assert np.allclose(dm, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_serial_volumetric_scatter_matches_gather(random_sim):
    """The one-thread kernel leaves the next step's volumetric term in ``dm``, scattered once per
    bond at its j end as the elements move; the gather of ``volumetric`` on the same state (this
    step's increments, the last bonds pass's normals) gives the same term."""
    sim = random_sim
    sim.kernel = "serial"
    try:
        sim.advance(7)
    finally:
        sim.kernel = "auto"
    m, s = sim.model, sim.state
    assert s.dm_ready
    ref = np.zeros(sim.n)
    K.volumetric(s.kin, m.topo, m.elem, np.zeros((2, 2)), m.periodic, s.bf, ref, False, s.status)
    assert np.abs(ref).max() > 0
    assert np.allclose(s.dm, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_newtons_third_law_and_momentum(random_sim):
    """Bond forces are equal and opposite to round-off: total force vanishes and the linear
    momentum of a free periodic cell is conserved."""
    sim = random_sim
    mass = 1.0 / sim.model.inv_m
    p0 = (mass[:, None] * sim.state.v).sum(axis=0)
    sim.advance(500)
    p1 = (mass[:, None] * sim.state.v).sum(axis=0)
    scale = (mass[:, None] * np.abs(sim.state.v)).sum()
    assert np.all(np.abs(p1 - p0) < 1e-12 * scale)


def test_elastic_scene_computes_no_plasticity_or_contacts():
    """The scene decides what is computed: an elastic scene has no yield stress, so no
    plasticity pass; fracture is off, so no contact search."""
    sc = periodic_scene(material(rho=1.0, E=1.0, nu=0.3), "strain", (1e-6, 0, 0), n_cells=4)
    sim = Simulation(sc)
    assert not sc.plastic and not sc.physics.fracture
    assert not sim.plastic and not sim.contacts


@pytest.mark.parametrize("mean_stress", ["stable", "lagged"])
def test_serial_and_parallel_steps_agree(mean_stress):
    """The one-thread kernel (volumetric term scattered) and the parallel passes give the same
    motion to round-off on a random periodic packing under a macroscopic strain ramp."""
    mats = material("a", rho=2000.0, E=70e9, nu=0.3)
    sc = periodic_scene(mats, "strain", (1e-4, -3e-5, 2e-5), n_cells=8, damping="none",
                        mean_stress=mean_stress)
    p = random_packing(PeriodicCell(sc.geometry.width, sc.geometry.height), sc.dem.spacing, 0.3, 5)
    out = []
    for kernel in ("serial", "parallel"):
        sim = Simulation(sc, p, kernel=kernel)
        rng = np.random.default_rng(0)
        sim.state.vel[:, :3] = rng.standard_normal((sim.n, 3)) * [1e-3, 1e-3, 1e-2]
        sim.advance(300)
        out.append(sim.state)
    a, b = out
    assert np.allclose(a.kin[:, :2], b.kin[:, :2], rtol=0, atol=1e-12)
    assert np.allclose(a.bst[:, 1:], b.bst[:, 1:], rtol=1e-9, atol=1e-9 * np.abs(b.bst[:, 1:]).max())
    assert np.allclose(a.s, b.s, rtol=1e-9, atol=1e-9 * np.abs(b.s).max())


def test_model_refuses_unsorted_bonds():
    """The one-thread kernel relies on bonds sorted by (i, j) with i < j; a hand-made Packing
    that breaks the order is refused when the model is built, not stepped wrongly."""
    from dataclasses import replace

    from dem.model import build_model
    from dem.packing import lattice_packing

    sc = periodic_scene(material(rho=1.0, E=1.0, nu=0.3), "strain", (0, 0, 0), n_cells=4)
    p = lattice_packing(sc.geometry, "hex", sc.dem.spacing)
    build_model(sc, p)  # as built: sorted
    o = np.arange(p.n_bonds)[::-1]
    bad = replace(p, bi=p.bi[o], bj=p.bj[o], S=p.S[o], qi=p.qi[o], qj=p.qj[o], shift=p.shift[o])
    with pytest.raises(ValueError, match="sorted by"):
        build_model(sc, bad)
    swapped = replace(p, bi=p.bj, bj=p.bi, qi=p.qj, qj=p.qi, shift=-p.shift)
    with pytest.raises(ValueError, match="sorted by"):
        build_model(sc, swapped)
