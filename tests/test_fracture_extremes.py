"""Fracture at an extreme (issue 13, item 9, in part): a strength contrast of 1e3 between two phases.

A bar, its left half a weak phase (HMH 0.1 MPa), its right half a strong one (100 MPa), the same
elasticity, pulled along x slowly far past the weak phase's strength. It must break at the weak
strength (uniaxial tension: HMH's s_int = S), only in the weak phase and at the interface (whose
pairs take the weaker law), with no contact ever in tension and the strong phase far from its own
criterion."""
import math

import numpy as np
import pytest

from dem.simulation import Simulation
from dem.state import BF_FX, BF_FY, BF_NX, BF_NY, BR_T, LINKED, SEPARATED
from scene import scene_from_dict

E, NU, RHO, W, H, D = 70e9, 0.25, 2500.0, 0.1, 0.05, 0.0025
WEAK, STRONG, S0 = 1e5, 1e8, 1e5


def contrast_scene(t_end):
    return scene_from_dict({
        "physics": {"plane": "stress", "fracture": True},
        "materials": [dict(name="weak", rho=RHO, E=E, nu=NU, fracture={"criterion": "hmh", "sigma_c": WEAK}),
                      dict(name="strong", rho=RHO, E=E, nu=NU, fracture={"criterion": "hmh", "sigma_c": STRONG})],
        "geometry": {"kind": "rectangle", "x1": W, "y1": H},
        "regions": [{"name": "right", "material": "strong", "kind": "rectangle", "x0": W / 2, "y0": 0.0,
                     "x1": W, "y1": H}],
        "bc": [{"part": "left", "kind": "displacement", "ux": 0.0},
               {"part": "bottom", "kind": "displacement", "uy": 0.0},
               {"part": "right", "kind": "displacement", "ux": S0 * W / E}],
        "loading": {"programme": [["ramp", t_end, 3.0]]},
        "dem": {"packing": "hex-fitted", "spacing": D, "surface": "closed", "damping": "local",
                "damping_coefficient": 0.7, "settle": False}})


@pytest.fixture(scope="module")
def pulled():
    transit = W / math.sqrt(E / (1 - NU ** 2) / RHO)
    sim = Simulation(contrast_scene(150 * transit), kernel="serial")
    first, worst_tension = None, 0.0
    while sim.state.t < sim.scene.loading.duration - 0.5 * sim.dt:
        sim.advance(50)
        s = sim.state
        brk = s.brk[:, BR_T] >= 0.0
        if first is None and brk.any():
            first = sim.load_factor(float(s.brk[brk, BR_T].min()))
        touching = (s.status != LINKED) & (s.status != SEPARATED)
        fn = s.bf[:, BF_FX] * s.bf[:, BF_NX] + s.bf[:, BF_FY] * s.bf[:, BF_NY]   # on i, along n: > 0 pulls
        worst_tension = max(worst_tension, float(fn[touching].max(initial=0.0)),
                            float(np.abs(s.bf[s.status == SEPARATED, BF_FX:BF_FY + 1]).max(initial=0.0)))
    return sim, first, worst_tension


def test_breaks_at_the_weak_strength_in_the_weak_phase_only(pulled):
    sim, first, _ = pulled
    # measured 0.978: the first break is in the corner cell of the two rollers (bottom left), where
    # the closed surface's corner cells carry 2 % more than the uniform stress
    assert first == pytest.approx(WEAK / S0, rel=0.03)
    s, p = sim.state, sim.packing
    broken = np.flatnonzero(s.brk[:, BR_T] >= 0.0)
    weak = sim.model.mat_id == 0
    assert len(broken) >= 10
    assert np.all(weak[p.bi[broken]] | weak[p.bj[broken]])       # every break touches the weak phase
    assert np.all(np.isfinite(s.kin)) and np.all(np.isfinite(s.s))


def test_no_contact_carries_tension_and_the_strong_phase_stays_far_from_its_criterion(pulled):
    sim, _, worst_tension = pulled
    assert worst_tension == 0.0
    strong = sim.model.mat_id == 1
    s = sim.state.s[strong]
    s_int = np.sqrt(s[:, 0] ** 2 + s[:, 1] ** 2 - s[:, 0] * s[:, 1] + 3 * s[:, 2] ** 2)
    assert s_int.max() < 0.01 * STRONG
