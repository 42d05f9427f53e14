"""The critical time step, measured (issue 10, acceptance 5).

For every case (hex, square and random packings; nu in {-0.99, 0, 0.3, 0.499}; plane strain and
plane stress; local damping 0 and 0.7) a free 1 m square is given a small random velocity field
(every mode excited, translations and rotations) and run without loads; a step is unstable when
the kinetic energy grows by 1e6 within ``STEPS`` steps (or the kernel's runaway check raises
SimulationError). Bisection on that criterion, bracketed by the estimate and the estimate / 0.75,
narrows the critical step to a relative width of 1 %. The automatic step estimate
``Simulation.dt_critical`` (what dt = 0 scales by dt_safety) must be at most the largest stable
step found and at least 0.75 of it. ``python -m pytest tests/test_dem_stability.py -s`` prints the
measured table (in units of r/c_s, r = min sqrt(d_i d_j) over the bonds, the estimate's r).
The many-body model with the stable mean-stress scheme (the default) is measured; the pair-wise
baseline and the lagged scheme keep the former estimate (see ``Model.critical_dt``).
"""
import math

import numpy as np
import pytest

from dem.homogeneous import periodic_scene
from dem.packing import make_packing
from dem.packing_random import periodic_voronoi_packing
from dem.simulation import Simulation, SimulationError
from scene import DemSettings, Physics, Rectangle, Scene, material

STEPS = 800        # steps per trial: an unstable mode 1 % above the limit grows by far more than 1e6
GROWTH = 1e6       # kinetic-energy growth that marks a trial unstable
WIDTH = 1.01       # bisection stops at hi / lo <= WIDTH
LOWER = 0.75       # estimate / measured must lie in [LOWER, 1]
ACROSS = {"hex": 8, "square": 8, "random": 10, "hex-fitted": 8}  # elements across the 1 m square

TABLE = []  # (packing, nu, plane, alpha, n, measured lo, hi, estimate, r/c_s of the estimate's r)


def stability_scene(kind, nu, plane, alpha, surface="bonded"):
    m = material("m", rho=2000.0, E=1e9, nu=nu)
    dem = DemSettings(packing=kind, spacing=1.0 / ACROSS[kind], damping="local" if alpha else "none",
                      damping_coefficient=alpha, force_dt=True, seed=1, settle=False, surface=surface)
    return Scene(Rectangle(0.0, 0.0, 1.0, 1.0), (m,), physics=Physics(plane=plane), dem=dem, name="stability")


def unstable(scene, packing, dt, steps=STEPS, chunk=100):
    """Whether a seeded random velocity field grows by GROWTH in kinetic energy at step ``dt``."""
    sim = Simulation(scene, packing, dt=dt, kernel="serial")
    m = scene.materials[0]
    c_s = math.sqrt(m.G / m.rho)
    rng = np.random.default_rng(0)
    v = rng.standard_normal((sim.n, 3)) * 1e-9 * c_s
    v[:, 2] /= packing.d  # angular velocities of the same order as the translations
    sim.state.vel[:, :3] = v
    mass, inertia = 1.0 / sim.model.inv_m, 1.0 / sim.model.inv_J

    def kinetic():
        w = sim.state.vel
        return 0.5 * float(np.sum(mass * (w[:, 0] ** 2 + w[:, 1] ** 2) + inertia * w[:, 2] ** 2))

    e0 = kinetic()
    try:
        for _ in range(steps // chunk):
            sim.advance(chunk)
            if not kinetic() < GROWTH * e0:
                return True
    except SimulationError:
        return True
    return False


def measure_critical_dt(scene, packing, guess, is_unstable=unstable):
    """(lo, hi): lo the largest step found stable, hi the smallest found unstable, hi/lo <= WIDTH."""
    lo, hi = guess, guess / LOWER
    if is_unstable(scene, packing, lo):
        hi = lo
        lo = hi * LOWER
        while is_unstable(scene, packing, lo):
            hi, lo = lo, lo * LOWER
    else:
        while not is_unstable(scene, packing, hi):
            lo, hi = hi, hi / LOWER
    while hi / lo > WIDTH:
        mid = math.sqrt(lo * hi)
        if is_unstable(scene, packing, mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


def assert_estimate_safe_and_tight(estimate, measured, label=""):
    """The estimate is never above the measured (stable) step and within 25 % of it."""
    ratio = estimate / measured
    assert ratio <= 1.0, f"{label}: estimate {estimate:.4g} s above the measured critical step {measured:.4g} s"
    assert ratio >= LOWER, (f"{label}: estimate {estimate:.4g} s is {ratio:.3f} of the measured critical step "
                            f"{measured:.4g} s (allowed {LOWER}..1)")
    return ratio


@pytest.fixture(scope="module", autouse=True)
def _print_table():
    yield
    if not TABLE:
        return
    print("\npacking  nu      plane   alpha  N    dt_c/(r/c_s)  estimate/(r/c_s)  estimate/dt_c  surface")
    for kind, nu, plane, alpha, n, lo, hi, est, unit, surface in TABLE:
        print(f"{kind:8s} {nu:6.3f}  {plane:6s}  {alpha:.1f}    {n:<4d} {lo / unit:.4f}-{hi / unit:.4f}  "
              f"{est / unit:.4f}            {est / lo:.3f}          {surface}")


def _r_over_cs(scene, packing):
    """The unit r/c_s of the estimate: r = min sqrt(d_i d_j) over the bonds."""
    r = np.sqrt(packing.d[packing.bi] * packing.d[packing.bj]).min()
    m = scene.materials[0]
    return r / math.sqrt(m.G / m.rho)


_PACKINGS = {}


@pytest.mark.parametrize("surface", ["bonded", "closed"])
@pytest.mark.parametrize("alpha", [0.0, 0.7])
@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("nu", [-0.99, 0.0, 0.3, 0.499])
@pytest.mark.parametrize("kind", ["hex", "square", "random", "hex-fitted"])
def test_estimate_within_25_percent_below_measured(kind, nu, plane, alpha, surface):
    """Both surface treatments (``dem.surface``: "closed" stiffens the surface cells' volumetric
    term, which the estimate accounts for, see ``Model._closed_cp``)."""
    sc = stability_scene(kind, nu, plane, alpha, surface)
    if kind not in _PACKINGS:  # the packing depends only on the geometry and the spacing
        _PACKINGS[kind] = make_packing(sc)
    p = _PACKINGS[kind]
    estimate = Simulation(sc, p).dt_critical
    lo, hi = measure_critical_dt(sc, p, estimate)
    TABLE.append((kind, nu, plane, alpha, p.n, lo, hi, estimate, _r_over_cs(sc, p), surface))
    assert_estimate_safe_and_tight(estimate, lo, f"{kind}, nu = {nu}, plane {plane}, alpha = {alpha}, {surface}")


def test_check_fails_on_a_wrong_estimate():
    """The same measurement and assertion reject an estimate 1.5x too large and one 0.6x too small
    (hex, nu = 0.3, plane strain, undamped), and accept the model's own."""
    sc = stability_scene("hex", 0.3, "strain", 0.0)
    p = make_packing(sc)
    estimate = Simulation(sc, p).dt_critical
    lo, _ = measure_critical_dt(sc, p, estimate)
    assert_estimate_safe_and_tight(estimate, lo, "model")
    with pytest.raises(AssertionError, match="above the measured critical step"):
        assert_estimate_safe_and_tight(1.5 * estimate, lo, "1.5x")
    with pytest.raises(AssertionError, match=r"allowed 0.75..1"):
        assert_estimate_safe_and_tight(0.6 * estimate, lo, "0.6x")
    # and the blow-up criterion itself: 1.5x the estimate is unstable, the estimate is not
    assert unstable(sc, p, 1.5 * estimate) and not unstable(sc, p, estimate)


def _former_estimate(scene, packing, alpha):
    """The estimate before this test existed: min(0.35 r/c_s, 1.4 r/c_p) / (1 + alpha), r the
    shortest of the bond length and both element sizes."""
    m = scene.materials[0]
    r = np.linalg.norm(packing.bond_vectors(), axis=1)
    r = np.minimum(r, np.minimum(packing.d[packing.bi], packing.d[packing.bj])).min()
    c_s, c_p = math.sqrt(m.G / m.rho), math.sqrt(m.p_wave_modulus(scene.physics.plane) / m.rho)
    return min(0.35 * r / c_s, 1.4 * r / c_p) / (1.0 + alpha)


@pytest.mark.parametrize("kind, alpha", [("random", 0.0), ("hex", 0.7)])
def test_check_fails_on_the_former_estimate(kind, alpha):
    """The former estimate is rejected as too small: random packings (0.71 of the measured step,
    its r the shortest bond) and the 1/(1 + alpha) damping factor (0.757 on the lattices at
    alpha = 0.7; here with nu = 0.499 in plane strain, where its P-wave constant adds to it)."""
    nu = 0.3 if kind == "random" else 0.499
    sc = stability_scene(kind, nu, "strain", alpha)
    p = make_packing(sc)
    lo, _ = measure_critical_dt(sc, p, Simulation(sc, p).dt_critical)
    old = _former_estimate(sc, p, alpha)
    print(f"former estimate, {kind}, nu = {nu}, alpha = {alpha}: {old / lo:.3f} of the measured step")
    with pytest.raises(AssertionError, match=r"allowed 0.75..1"):
        assert_estimate_safe_and_tight(old, lo, f"former estimate, {kind}")


def test_voronoi_packing_of_two_square_grids():
    """A periodic Voronoi packing (counted as random) of a coarse and a fine square grid, size
    ratio 5 (the kind of packing of tests/test_dem_extremes.py): the estimate, set by the fine
    grid's element size, stays within [0.75, 1] of the measured step."""
    h, W = 0.04, 1.0
    xs_c, ys_c = np.arange(5 * h / 2, 0.5, 5 * h), np.arange(5 * h / 2, W, 5 * h)
    xs_f, ys_f = np.arange(0.5 + h / 2, W, h), np.arange(h / 2, W, h)
    pts = np.vstack([np.array(np.meshgrid(xs_c, ys_c)).reshape(2, -1).T,
                     np.array(np.meshgrid(xs_f, ys_f)).reshape(2, -1).T])
    p = periodic_voronoi_packing(pts, (W, W))
    p.d = np.where(p.x[:, 0] < 0.5, 5 * h, h)
    m = material(rho=2000.0, E=70e9, nu=0.3)
    sc = periodic_scene(m, "strain", (0.0, 0.0, 0.0), n_cells=25, damping="none", force_dt=True)
    estimate = Simulation(sc, p).dt_critical
    lo, hi = measure_critical_dt(sc, p, estimate)
    TABLE.append(("2 grids", 0.3, "strain", 0.0, p.n, lo, hi, estimate, _r_over_cs(sc, p), "bonded"))
    assert_estimate_safe_and_tight(estimate, lo, "two square grids")


def test_bisection_finds_a_known_threshold():
    """measure_critical_dt brackets a synthetic threshold to WIDTH from either side of the guess."""
    for true, guess in ((1.0, 0.9), (1.0, 1.3), (1.0, 0.5)):
        lo, hi = measure_critical_dt(None, None, guess, is_unstable=lambda s, p, dt, t=true: dt > t)
        assert lo <= true < hi and hi / lo <= WIDTH, (true, guess, lo, hi)
