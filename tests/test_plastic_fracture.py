"""Fracture of an elastic-plastic material (issue 13, acceptance 9): a hardening bar pulled past
yield breaks where its hardened yield stress reaches the HMH strength, and the crack unloads it.

The plastic correction of the pair forces (dem.gather) leaves unlinked pairs out: they carry what
their contact law allows and keep their elastic history. A bar (hex-fitted, closed surface, plane
stress or strain), E = 200 GPa, sigma_y = 250 MPa, linear hardening H = 10 GPa, HMH sigma_c = 300 MPa,
pulled slowly to 1 % strain: every element yields at 250 MPa; the pair stress tensor equals the
element stress (closed surface), so the first pair breaks when sigma_y + H ep = sigma_c, at ep =
(sigma_c - sigma_y) / H = 5e-3."""
import math

import numpy as np
import pytest

from dem.simulation import Simulation
from dem.state import BF_FX, BF_FY, BF_NX, BF_NY, BR_T, LINKED, SEPARATED
from scene import scene_from_dict

E, NU, RHO, SY, H, SC = 200e9, 0.3, 7800.0, 250e6, 10e9, 300e6
L, B, D, STRAIN = 0.1, 0.02, 0.0025, 0.01


def bar(plane, t_end, sigma_c=SC):
    return scene_from_dict({
        "physics": {"plane": plane, "fracture": True},
        "materials": [dict(name="steel", rho=RHO, E=E, nu=NU, yield_stress=SY, hardening={"kind": "linear", "H": H},
                           fracture={"criterion": "hmh", "sigma_c": sigma_c})],
        "geometry": {"kind": "rectangle", "x1": L, "y1": B},
        "bc": [{"part": "left", "kind": "displacement", "ux": 0.0},
               {"part": "bottom", "kind": "displacement", "uy": 0.0},
               {"part": "right", "kind": "displacement", "ux": STRAIN * L}],
        "loading": {"programme": [["ramp", t_end, 1.0]]},
        "dem": {"packing": "hex-fitted", "spacing": D, "surface": "closed", "damping": "local",
                "damping_coefficient": 0.7, "settle": False}})


def pull(plane, sigma_c=SC):
    sim = Simulation(bar(plane, 100 * L / math.sqrt(E / RHO), sigma_c), kernel="serial")
    first, worst, ep_max_before = None, 0.0, 0.0
    while sim.state.t < sim.scene.loading.duration - 0.5 * sim.dt:
        sim.advance(100)
        s = sim.state
        broke = s.brk[:, BR_T] >= 0.0
        if first is None and broke.any():
            b = int(np.flatnonzero(broke)[np.argmin(s.brk[broke, BR_T])])
            first = (b, float(s.ep[sim.packing.bi[b]]), float(s.ep[sim.packing.bj[b]]))
        if first is None:
            ep_max_before = float(s.ep.max())
        touching = (s.status != LINKED) & (s.status != SEPARATED)
        fn = s.bf[:, BF_FX] * s.bf[:, BF_NX] + s.bf[:, BF_FY] * s.bf[:, BF_NY]
        worst = max(worst, float(fn[touching].max(initial=0.0)),
                    float(np.abs(s.bf[s.status == SEPARATED, BF_FX:BF_FY + 1]).max(initial=0.0)))
    return sim, first, worst, ep_max_before


@pytest.fixture(scope="module", params=["stress", "strain"])
def pulled(request):
    return pull(request.param)


def test_breaks_where_the_hardened_yield_stress_reaches_the_strength(pulled):
    """Measured (plane stress): the first pair's elements at ep = 5.02e-3 and 4.99e-3 (expected 5e-3)."""
    sim, first, _, ep_before = pulled
    assert first is not None
    _, epi, epj = first
    target = (SC - SY) / H
    assert epi == pytest.approx(target, rel=0.03) and epj == pytest.approx(target, rel=0.03)
    assert ep_before == pytest.approx(target, rel=0.03)   # (every element hardened to the strength first)


def test_the_crack_cuts_the_bar_and_unloads_it(pulled):
    sim, _, worst, _ = pulled
    s, p = sim.state, sim.packing
    broke = np.flatnonzero(s.brk[:, BR_T] >= 0.0)
    mid = 0.5 * (p.x[p.bi[broke]] + p.x[p.bj[broke]])
    assert mid[:, 1].max() - mid[:, 1].min() > 0.8 * B             # through the whole width
    # every pair broke hardened to the strength (measured, plane stress: one crack near the grip,
    # 4.6 d wide, the rows' zig-zag, 34 bonds; plane strain: 201 bonds within 0.3 % of the load,
    # the homogeneous bar reaching the strength everywhere at once)
    ep_pair = np.maximum(s.ep[p.bi[broke]], s.ep[p.bj[broke]])
    assert ep_pair.min() > 0.95 * (SC - SY) / H
    assert worst == 0.0                                              # no contact ever in tension
    assert np.all(np.isfinite(s.kin)) and np.all(np.isfinite(s.s))
    # unloaded: the two halves part (the load's stress sxx; in plane strain the plastic flow leaves
    # a residual szz, measured 64-138 MPa of intensity)
    assert np.abs(s.s[:, 0]).max() < 0.3 * SY
    assert np.mean(s.Mi < 1.0) == 0.0 and s.ep.max() < 1.1 * (SC - SY) / H  # (and stop flowing)


def test_a_wrong_strength_is_caught():
    """The same check fails when the strength is 10 % higher (the first break at ep = 8e-3)."""
    _, first, _, _ = pull("stress", sigma_c=1.1 * SC)
    assert first is None or first[1] != pytest.approx((SC - SY) / H, rel=0.03)
