"""Fracture (issue 13): the pair stress tensor (23) in homogeneous states, and the macro stress
at the first break of a periodic cell against each criterion's closed form (acceptance 1, 2)."""
import math

import numpy as np
import pytest
from scene.fracture import make_fracture

from dem.fracture import pair_stress, to_global
from dem.homogeneous import first_break, hooke_strain, periodic_scene
from dem.packing import periodic_lattice
from dem.simulation import Simulation
from scene import material

E, NU = 70e9, 0.25
STATES = {"tension": (1e-4, 0.0, 0.0), "compression": (-1e-4, 0.0, 0.0), "shear": (0.0, 0.0, 1e-4),
          "mixed": (3e-5, -1e-4, 4e-5)}


def _relaxed(kind, plane, strain, n_cells=6):
    m = material("m", rho=2500.0, E=E, nu=NU)
    sc = periodic_scene(m, plane, strain, n_cells=n_cells)
    sim = Simulation(sc, periodic_lattice(kind, sc.geometry.width, sc.geometry.height, sc.dem.spacing))
    sim.run()
    return sim


def pair_vs_element(sim):
    """Largest difference between each bond's pair stress tensor (global frame) and the average
    stress of either of its elements, relative to the largest stress component."""
    p, s = sim.packing, sim.state
    ps = to_global(pair_stress(sim), s.bf[:, :2])
    el = s.s[:, [0, 1, 3, 2]]  # xx, yy, zz, xy
    scale = np.abs(el).max()
    return max(np.abs(ps - el[p.bi]).max(), np.abs(ps - el[p.bj]).max()) / scale


@pytest.mark.parametrize("kind", ["hex", "square"])
@pytest.mark.parametrize("state", list(STATES))
def test_pair_stress_equals_element_stress_in_homogeneous_states(kind, state):
    sim = _relaxed(kind, "strain", STATES[state])
    assert pair_vs_element(sim) <= 1e-9


def test_pair_stress_check_fails_on_broken_input():
    """The same comparison with the lever rule's weights swapped off a homogeneous state (a
    perturbed element stress) is far from 1e-9: the check can fail."""
    sim = _relaxed("hex", "strain", STATES["mixed"])
    sim.state.s[0, 0] *= 1.01
    assert pair_vs_element(sim) > 1e-4


CRITERIA = {"hmh": {"criterion": "hmh", "sigma_c": 40e6},
            "drucker-prager": {"criterion": "drucker-prager", "tensile": 10e6, "compressive": 80e6},
            "mohr-coulomb": {"criterion": "mohr-coulomb", "cohesion": 20e6, "friction_angle": 30.0,
                             "tension_cutoff": 12e6}}
PATHS = {"tension": lambda c, s: (c * c, s * s, c * s), "compression": lambda c, s: (-c * c, -s * s, -c * s),
         "shear": lambda c, s: (c * c - s * s, s * s - c * c, 2 * c * s), "equibiaxial": lambda c, s: (1.0, 1.0, 0.0)}


def unit_stress(path, theta):
    """The in-plane unit stress [sxx, syy, sxy] of a load path at angle theta."""
    return np.array(PATHS[path](math.cos(theta), math.sin(theta)), float)


def expected_factor(crit, mat, plane, sigma):
    """The closed-form load factor at which the criterion is met on the homogeneous path."""
    _, szz = hooke_strain(mat, plane, sigma)
    return float(crit.load_factor(sigma[0], sigma[1], szz, sigma[2]))


@pytest.mark.parametrize("kind", ["hex", "square"])
@pytest.mark.parametrize("crit_name", list(CRITERIA))
@pytest.mark.parametrize("path", list(PATHS))
def test_first_break_at_the_criterion_closed_form_in_12_directions(kind, crit_name, path):
    """Acceptance 2 on hex and square cells, plane stress: the macro stress at the first break is
    the criterion's closed form within 1 %, and its spread over 12 directions <= 1 %."""
    fr = make_fracture(CRITERIA[crit_name], "fracture")
    mat = material("m", rho=2500.0, E=E, nu=NU, fracture=fr)
    plane = "stress"
    errs = []
    for theta in np.linspace(0.0, math.pi, 12, endpoint=False):
        sig = unit_stress(path, theta)
        lam_exp = expected_factor(fr.criterion, mat, plane, sig)
        r = first_break(mat, sig, 1.6 * lam_exp, kind=kind, plane=plane)
        assert r["lam"] is not None, f"nothing broke at theta = {theta:.3f}"
        errs.append(r["lam"] / lam_exp - 1.0)
        # the macro stress itself (not just the load factor) is the path's
        assert np.allclose(r["stress"][:3], r["lam"] * sig, rtol=0, atol=2e-3 * r["lam"] * np.abs(sig).max())
    errs = np.array(errs)
    assert np.all(np.abs(errs) <= 0.01), errs
    assert np.ptp(errs) <= 0.01
    # and the closed forms of the issue, for the plane-stress uniaxial and pure-shear paths
    if path in ("tension", "compression", "shear") and crit_name != "mohr-coulomb":
        s_theory = fr.criterion.strength(path)
        s_meas = r["lam"] * (1.0 if path != "shear" else 1.0)
        assert abs(s_meas / s_theory - 1.0) <= 0.01
