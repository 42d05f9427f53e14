"""The friction pair (issue 14, acceptance 3, in progress; benchmarks/friction_pair.py): the rough
profiles, the wear measure, bit-for-bit repeats, and the smooth interface's mean friction
against mu, which fails today (a strict xfail with the measured reason)."""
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
    b = int(np.flatnonzero(pk.bi == e + 100)[0])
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


@pytest.mark.xfail(strict=True, reason="a flat interface slid 3 wavelengths (12 d) chatters: the drive's mu "
                   "swings from -0.36 to 1.29 about 0.21 for mu = 0.3, the contacts' tangential over normal "
                   "force is 0.106, 71 bonds break; causes in benchmarks/friction_pair.py")
def test_smooth_interface_mean_friction_is_mu():
    r = FPM.friction_pair_run(3.0, "flat", samples=200)
    sel = r["slip"] > 0.3 * r["slip"].max()
    mu = r["p"]["mu"]
    assert abs(float(r["mu_drive"][sel].mean()) / mu - 1.0) < 0.01
    assert abs(float(r["mu_contacts"][sel].mean()) / mu - 1.0) < 0.01
