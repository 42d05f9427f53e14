"""Initial cracks, the strength from a fracture energy, and the resolution trend of a cracked plate's
failure stress (issue 13, item 8; benchmarks/fracture_resolution.py)."""
import math

import numpy as np
import pytest

from benchmarks import fracture_resolution as R
from dem.fracture import crossing
from dem.packing import make_packing
from scene import SceneError, scene_from_dict
from scene.fracture import make_fracture


def test_crossing_bonds_are_those_cut_by_the_segment():
    sc = R.plate_scene(4)
    pk = make_packing(sc)
    yc = R.midway_row(pk)
    a = R.PLATE["a"]
    cut = crossing(pk, [((-a, yc), (a, yc))])
    # brute force: a bond crosses when its ends lie on both sides of y = yc and it meets y = yc in |x| <= a
    xi, xj = pk.x[pk.bi], pk.x[pk.bi] + pk.bond_vectors()
    both = (xi[:, 1] - yc) * (xj[:, 1] - yc) < 0
    t = (yc - xi[:, 1]) / np.where(both, xj[:, 1] - xi[:, 1], 1.0)
    xc = xi[:, 0] + t * (xj[:, 0] - xi[:, 0])
    ref = both & (np.abs(xc) <= a)
    assert cut.sum() > 0 and np.array_equal(cut, ref)
    assert not crossing(pk, []).any()


def test_initial_crack_starts_apart_and_needs_fracture():
    from dem.simulation import Simulation
    from dem.state import SEPARATED

    sc = R.plate_scene(4, crack_y=0.0)
    pk = make_packing(sc)
    yc = R.midway_row(pk)
    sim = Simulation(R.plate_scene(4, crack_y=yc), packing=pk)
    assert np.array_equal(sim.state.status == SEPARATED, crossing(pk, [((-R.PLATE["a"], yc), (R.PLATE["a"], yc))]))
    d = {"materials": [{"name": "m", "rho": 1.0, "E": 1e9, "nu": 0.3}],
         "geometry": {"kind": "rectangle", "x1": 1.0, "y1": 1.0}, "bc": [{"part": "bottom", "kind": "fixed"}],
         "cracks": [{"from": [0.2, 0.5], "to": [0.4, 0.5]}]}
    with pytest.raises(SceneError) as e:
        scene_from_dict(d)
    assert e.value.path == "cracks[0]" and "physics.fracture" in str(e.value)
    d["cracks"] = [{"from": [0.2, 0.5], "to": [0.2, 0.5]}]
    d["physics"] = {"fracture": True}
    d["materials"][0]["fracture"] = {"criterion": "hmh", "sigma_c": 1e6}
    with pytest.raises(SceneError) as e:
        scene_from_dict(d)
    assert e.value.path == "cracks[0].to" and "no length" in str(e.value)
    d["cracks"] = [{"from": [0.2, 0.5], "end": [0.3, 0.5]}]
    with pytest.raises(SceneError) as e:
        scene_from_dict(d)
    assert e.value.path == "cracks[0].to"


@pytest.mark.parametrize("spec", [{"criterion": "hmh", "sigma_c": 7e6},
                                  {"criterion": "drucker-prager", "tensile": 3e6, "compressive": 30e6},
                                  {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30,
                                   "tension_cutoff": 2e6}])
def test_energy_factor_gives_the_tensile_strength_of_a_tip_at_half_the_bond(spec):
    """factor x the criterion's tensile strength = sqrt(E' G_c / (pi L)), whatever the criterion."""
    fr = make_fracture(dict(spec, fracture_energy=50.0), "f")
    L = np.array([1e-3, 4e-3])
    t = fr.criterion.strength("tension")
    assert np.allclose(fr.energy_factors(70e9, L) * t, np.sqrt(70e9 * 50.0 / (math.pi * L)), rtol=1e-14)
    assert np.all(make_fracture(spec, "f").energy_factors(70e9, L) == 1.0)
    with pytest.raises(SceneError) as e:
        make_fracture(dict(spec, fracture_energy=-1.0), "materials[0].fracture")
    assert e.value.path == "materials[0].fracture.fracture_energy"


@pytest.fixture(scope="module")
def trend():
    return {(e, rd): R.failure_run(rd, e) for e in (False, True) for rd in (4, 8)}


def test_fixed_strength_failure_stress_falls_like_the_square_root_of_d(trend):
    """Halving d at a fixed sigma_c lowers the failure stress by about 1/sqrt(2) (measured 0.743;
    0.728 from a/d = 8 to 16)."""
    r = trend[(False, 8)]["failure_stress"] / trend[(False, 4)]["failure_stress"]
    assert 0.62 <= r <= 0.80
    assert trend[(False, 4)]["first_break_mode"] == 0


def test_strength_from_fracture_energy_makes_the_failure_stress_converge(trend):
    """With the strength from G_c the same halving moves it by +5 % (measured 1.050; 1.031 from
    8 to 16), at 0.74-0.81 x Griffith's (docs/verification.md)."""
    r = trend[(True, 8)]["failure_stress"] / trend[(True, 4)]["failure_stress"]
    assert 0.97 <= r <= 1.10
    assert 0.65 <= trend[(True, 8)]["failure_stress"] / R.lefm_failure_stress() <= 1.0
