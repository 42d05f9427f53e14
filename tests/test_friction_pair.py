"""The friction pair (issue 14, acceptance 3; benchmarks/friction_pair.py): the rough profiles, the
wear measure, bit-for-bit repeats, and a smooth interface of square cells (dem.contact_shape =
"cells") sliding at mu, its energy account closing, its contact faces' overlap against numpy; the
old disc contacts' failure shown on the same scene."""
import math

import numpy as np
import pytest

from benchmarks import friction_pair as FPM

LAM, AMP = 0.008, 0.002


def test_sine_and_flat_profiles():
    x = np.linspace(0.0, 3 * LAM, 97)
    assert np.all(FPM.profile("flat", x, LAM, AMP) == 0.0)
    np.testing.assert_allclose(FPM.profile("sine", x, LAM, AMP), AMP * np.sin(2 * math.pi * x / LAM), atol=1e-18)
    with pytest.raises(ValueError, match="profile kind"):
        FPM.profile("fractal", x, LAM, AMP)


def test_self_affine_profile_rms_spectrum_and_seed():
    """rms = amp over a period; the amplitude spectrum falls like k^-(1/2 + H) (the PSD like
    q^-(1 + 2H)); the same seed gives the same profile, another seed another."""
    H = 0.7
    x = np.arange(1024) * LAM / 1024
    y = FPM.profile("self-affine", x, LAM, AMP, hurst=H, lam_min=LAM / 16, seed=3)
    assert abs(math.sqrt(np.mean(y ** 2)) / AMP - 1.0) < 1e-12
    c = np.abs(np.fft.rfft(y))[1:17]
    slope = np.polyfit(np.log(np.arange(1, 17)), np.log(c), 1)[0]
    assert abs(slope + 0.5 + H) < 1e-9
    assert np.array_equal(y, FPM.profile("self-affine", x, LAM, AMP, hurst=H, lam_min=LAM / 16, seed=3))
    assert not np.allclose(y, FPM.profile("self-affine", x, LAM, AMP, hurst=H, lam_min=LAM / 16, seed=4))


def test_detached_counts_clusters_held_by_neither_body():
    """Wear: an element whose bonds are all broken is a detached cluster of 1; two bonded
    elements cut from the rest, one cluster of 2; the bodies themselves are not counted."""
    from dem.simulation import Simulation
    from dem.state import SEPARATED

    sc, p = FPM.friction_pair_scene(0.5, "flat")
    sim = Simulation(sc)
    anchors = np.r_[sim.bc.parts["bottom"], sim.bc.parts["top"]]
    assert len(FPM.detached(sim, anchors)) == 0
    pk = sim.packing
    e = int(np.argmin(np.linalg.norm(pk.x - [0.5 * p["Lk"], p["Hb_d"] * p["d"] * 0.5], axis=1)))
    sim.state.status[(pk.bi == e) | (pk.bj == e)] = SEPARATED
    assert list(FPM.detached(sim, anchors)) == [1]
    e2 = int(np.argmin(np.linalg.norm(pk.x - [0.25 * p["Lk"], p["Hb_d"] * p["d"] * 0.5], axis=1)))
    b = int(np.flatnonzero(pk.bi == e2)[0])
    pair = (pk.bi[b], pk.bj[b])
    cut = ((np.isin(pk.bi, pair) | np.isin(pk.bj, pair)) & ~(np.arange(pk.n_bonds) == b))
    sim.state.status[cut] = SEPARATED
    assert list(FPM.detached(sim, anchors)) == [2, 1]


def test_friction_pair_repeats_bit_for_bit():
    """The same scene and seed twice: the same bits; another seed of the self-affine profile:
    other bits."""
    p = dict(t_hold=5e-5)
    a = FPM.friction_pair_run(0.25, "self-affine", p, samples=5)
    b = FPM.friction_pair_run(0.25, "self-affine", p, samples=5)
    c = FPM.friction_pair_run(0.25, "self-affine", dict(p, seed=2), samples=5)
    assert a["digest"] == b["digest"] and np.array_equal(a["mu_drive"], b["mu_drive"])
    assert c["digest"] != a["digest"]


@pytest.fixture(scope="module")
def smooth():
    return FPM.friction_pair_run(3.0, "flat", samples=200)


def test_smooth_interface_mean_friction_is_mu(smooth):
    """A flat interface of square cells (dem.contact_shape = "cells") slid 3 wavelengths (12 d):
    the drive's mean mu and the contacts' tangential over normal force equal mu within 1 % (measured
    +0.005 % and 0 %), the drive's mu stays within 2 % of mu everywhere past the first 30 % of the
    slip, nothing breaks or comes loose, the contacts cover the block's length (its 24 cells over
    its 23.5 d of top edge: 1.021) and the energy account closes within 1 % of the work."""
    r = smooth
    sel = r["slip"] > 0.3 * r["slip"].max()
    mu = r["p"]["mu"]
    assert abs(float(r["mu_drive"][sel].mean()) / mu - 1.0) < 0.01
    assert abs(float(r["mu_contacts"][sel].mean()) / mu - 1.0) < 0.01
    assert np.all(np.abs(r["mu_drive"][sel] / mu - 1.0) < 0.02)
    assert len(r["wear"]) == 0 and int((r["sim"].state.brk[:, 0] >= 0).sum()) == 0
    assert np.all(np.abs(r["contact_length"][sel] - 24.0 / 23.5) < 0.03)
    e = r["energy"]
    assert abs(e["residual"]) < 0.01 * e["external"]
    assert 0.98 * e["external"] < e["friction"] < e["external"]  # (the work goes to friction)


def _touching_offsets(sim):
    """|offset along the face| / d of the bond list's unlinked pairs that touch now."""
    from dem.state import BR_NX, BR_NY, LINKED, SEPARATED

    s, pk = sim.state, sim.packing
    b = np.flatnonzero((s.status != LINKED) & (s.status != SEPARATED))
    dx = s.kin[pk.bj[b], :2] - s.kin[pk.bi[b], :2]
    return np.abs(s.brk[b, BR_NX] * dx[:, 1] - s.brk[b, BR_NY] * dx[:, 0]) / float(pk.d.min())


def test_disc_faces_touch_past_each_other(smooth):
    """What cells change, and a check that fails on the old model: with dem.contact_shape =
    "discs" the bond list's interface pairs, slid 4 d apart, still hold each other across faces of
    no finite extent (the interface is "smooth" only because the original neighbours never let go:
    its drive's mean mu is 0.3003 over one wavelength); with cells no touching pair is more than a
    face width apart."""
    r = FPM.friction_pair_run(1.0, "flat", samples=20, shape="discs")
    assert _touching_offsets(r["sim"]).max() > 3.0
    off = _touching_offsets(smooth["sim"])
    assert len(off) == 0 or off.max() < 1.0


def test_unlinked_bond_forces_act_on_the_faces_overlap():
    """The kernel's unlinked pairs carry their stress on the overlap of their faces: for every
    touching pair of the bond list, |normal force| = S t phi |sigma| with phi from
    dem.fracture.face_fraction (numpy), and some pairs have partial faces."""
    from dem.fracture import face_fraction
    from dem.model import BC_ST
    from dem.state import BS_SIG, LINKED, SEPARATED

    sim = FPM.friction_pair_run(0.1, "flat", samples=10)["sim"]
    s = sim.state
    b = np.flatnonzero((s.status != LINKED) & (s.status != SEPARATED))
    phi = face_fraction(sim)[b]
    fn = -np.sum(s.bf[b, 0:2] * s.bf[b, 2:4], axis=1)
    want = sim.model.bcon[b, BC_ST].astype(float) * phi * -np.minimum(s.bst[b, BS_SIG], 0.0)
    assert len(b) > 10 and np.any((phi > 0.05) & (phi < 0.95))
    np.testing.assert_allclose(fn, want, rtol=1e-9, atol=1e-9 * want.max())


