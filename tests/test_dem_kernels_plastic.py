"""Plastic scenes stepped by the one-thread kernel (``run_steps_serial``: trial fused into the bond
loop, volumetric term scattered) and by the parallel passes (``run_steps``) give the same state to
round-off: plane strain and plane stress through first yield with trial skipping, and a
bimaterial plate (an auxetic plastic disc in a stiff plate) shaken until its disc yields. One
comparison runs the parallel kernel on two numba threads (CI runs it by name)."""
import math

import numba
import numpy as np
import pytest

from dem.simulation import Simulation
from scene import (
    BoundaryCondition,
    DemSettings,
    Disc,
    LoadingProgramme,
    Physics,
    Rectangle,
    Region,
    Scene,
    load_scene,
    material,
)

EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"
RTOL = 1e-9  # round-off: the two kernels sum the volumetric and trial stresses in another order
FIELDS = ("kin", "vel", "s", "bst", "ep", "Mi")


def cylinder(plane, H=2e9, spacing=0.08):
    """The quarter Lame cylinder of examples/lame.toml, linear hardening, ramped quickly to 0.9
    of Hill's limit pressure (the dynamic overshoot yields a ring at the bore: 17 and 21 of the
    elements, plane strain and stress, measured), viscous damping. (Not local damping: its
    ``sign(v)`` turns round-off into O(alpha |F|) force differences wherever a velocity crosses
    zero; measured on this scene with local damping 0.7, the two kernels end 0.24 apart
    (relative), and a 1e-15 perturbation of the positions moves one kernel's run by 0.12.)"""
    sc = load_scene(EXAMPLES / "lame.toml")
    a, b = sc.geometry.inner_radius, sc.geometry.outer_radius
    mat = material("al", rho=2700.0, E=70e9, nu=0.3, yield_stress=250e6, hardening={"kind": "linear", "H": H})
    plim = 2 / math.sqrt(3) * mat.yield_stress * math.log(b / a)
    bcs = tuple(BoundaryCondition(bc.part, bc.kind, {"p": plim} if bc.kind == "pressure" else bc.values)
                for bc in sc.bcs)
    T = 60 * (b - a) / math.sqrt(mat.p_wave_modulus(plane) / mat.rho)
    return sc.with_(materials=(mat,), bcs=bcs, material="", physics=Physics(plane=plane),
                    loading=LoadingProgramme((0.0, T), (0.0, 0.9)),
                    dem=dict(spacing=spacing, damping="viscous", damping_coefficient=0.7))


def bimaterial():
    hard = material("steel", rho=7800.0, E=200e9, nu=0.3, yield_stress=400e6)
    soft = material("soft", rho=2000.0, E=2e9, nu=-0.5, yield_stress=1e5)
    return Scene(Rectangle(0, 0, 1.0, 1.0), (hard, soft), material="steel",
                 regions=(Region("disc", Disc((0.5, 0.5), 0.25), "soft"),), physics=Physics(plane="stress"),
                 dem=DemSettings(packing="random", spacing=0.08, dispersion=0.3, damping="none"))


def run(sc, kernel):
    sim = Simulation(sc, kernel=kernel)
    if sc.name == "lame":
        sim.run(settle=False)
    else:  # the bimaterial plate: shaken, free, undamped, in one-step and longer calls
        rng = np.random.default_rng(1)
        sim.state.v[:, :2] = 1e-1 * rng.standard_normal((sim.n, 2))
        sim.state.vel[:, 2] = 1e-1 * rng.standard_normal(sim.n)
        for k in range(30):
            sim.advance(1 if k % 3 else 17)
    return sim


def max_rel_diff(a, b):
    """The largest difference of the state fields, each relative to the field's largest value."""
    return max(np.abs(getattr(a.state, f) - getattr(b.state, f)).max() / np.abs(getattr(b.state, f)).max()
               for f in FIELDS)


def assert_same_plastic_run(a, b):
    assert a.state.step == b.state.step
    assert np.any(b.state.ep > 0) and np.any(b.state.Mi < 1.0)  # the scene exercises plasticity
    assert np.array_equal(a.state.Mi < 1.0, b.state.Mi < 1.0)
    assert a.trial_steps == b.trial_steps
    assert max_rel_diff(a, b) < RTOL


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_plastic_serial_vs_parallel_cylinder(plane):
    """Through first yield with trial skipping: both kernels skip the same steps (measured: 228 of
    716 and 306 of 792) and end in the same state (measured: 1e-10 relative at most, velocities)."""
    sc = cylinder(plane)
    a, b = run(sc, "serial"), run(sc, "parallel")
    assert 0 < b.trial_steps < b.state.step  # the skip path is taken
    assert_same_plastic_run(a, b)


def test_plastic_serial_vs_parallel_bimaterial():
    sc = bimaterial()
    a, b = run(sc, "serial"), run(sc, "parallel")
    assert a.trial_steps == a.state.step  # (random packing, shaken: the trial runs every step)
    assert np.any(b.state.Mi[b.model.mat_id == 1] < 1.0)  # the soft disc yields
    assert_same_plastic_run(a, b)


def test_plastic_serial_vs_parallel_two_threads():
    """The parallel passes on two numba threads (reductions split across threads) against the
    one-thread kernel, plane strain cylinder with skipping."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip(f"needs 2 numba threads, NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}")
    sc = cylinder("strain")
    a = run(sc, "serial")
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        b = run(sc, "parallel")
        assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(before)
    assert_same_plastic_run(a, b)


def test_comparison_detects_a_different_material():
    """The comparison is sharp: a hardening modulus 1e-4 relative off moves the state by far more
    than the round-off the kernels are allowed."""
    a, b = run(cylinder("strain"), "serial"), run(cylinder("strain", H=2e9 * (1 + 1e-4)), "serial")
    assert max_rel_diff(a, b) > 100 * RTOL
    with pytest.raises(AssertionError):
        assert_same_plastic_run(a, b)
