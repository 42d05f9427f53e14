"""The elastic verification cases (issue 4, item 2): ``isotropy``, ``poisson-range``, ``lame``,
``kirsch``, ``inclusion``; registered into :data:`benchmarks.registry.CASES` at the bottom of this
module, which then imports :mod:`benchmarks.cases_plastic` (the plastic cases register there), so
``benchmarks.cases.CASES`` holds every case.

Each :class:`~benchmarks.registry.Case` couples a scene (built here, quasi-static DEM settings), a
reference (closed form and/or the FEM), tolerances and a runner. ``case.run(size="quick")`` returns::

    dict(name, metrics, tolerances, checks, passed, params, wall_s, arrays)

``metrics`` are plain floats; ``tolerances`` map a metric name to ``[op, value]`` with op
``"<="``, ``">="`` or ``"in"`` (a two-sided band ``[lo, hi]``), see :mod:`benchmarks.registry`;
``checks`` holds per-metric pass flags; ``arrays`` (not part of the JSON summary) are the sampled
fields that :mod:`benchmarks.report` plots and :mod:`benchmarks.verify` writes as VTU.
``tolerance_scale`` (argument or the environment variable ``DEMFEM_TOL_SCALE``) scales every
tolerance (0 breaks them on purpose). ``size`` = ``"tiny"`` (test-suite smoke runs, with the
tolerances each case declares for it), ``"quick"`` or ``"full"``.

Run one case on its own with ``python -m benchmarks.cases NAME [--full|--tiny]``.

DEM boundary-value runs are quasi-static: a ramp over ``TRANSITS`` P-wave transits of the
body's largest dimension (c_p = sqrt((K + 4G/3)/rho), plane-stress modulus in plane stress),
local damping 0.7, then ``settle`` to an unbalanced-force ratio of ``EQ_TOL``. Interior metrics
exclude ``K_LAYERS`` layers of surface elements (counted through the bond graph).
"""
from __future__ import annotations

import math

import numpy as np

from coupling import analytic, compare, fem_to_dem, intensity, polar, surface_layers

from .registry import (  # noqa: F401
    CASES,
    EQ_TOL,
    K_LAYERS,
    SCENES,
    SIZES,
    TRANSITS,
    Case,
    _check,
    _fem_arrays,
    _flat,
    _size,
    get,
    inclusion_scene,
    layer_metrics,
    load_values,
    phase,
    quasi_static,
    region_radius,
    register,
    run_dem,
    run_fem,
)


# ----------------------------------------------------------------------------- isotropy
def _isotropy(size):
    from dem.homogeneous import apparent_constants
    from dem.packing_random import random_packing
    from scene import PeriodicCell, material

    n_cells = {"tiny": 6, "quick": 6, "full": 10}[size]
    seeds = {"tiny": [0], "quick": [0, 1], "full": [0, 1, 2, 3, 4]}[size]
    rd = {"tiny": 0.2, "quick": 0.125, "full": 0.0625}[size]
    n_dirs = 36
    m = material("iso", rho=2000.0, E=70e9, nu=0.3)
    metrics, arrays = {}, {}
    for kind in ("hex", "square"):
        for model in ("many-body", "pair-wise"):
            kw = dict(model=model, shear_ratio=0.3) if model == "pair-wise" else {}
            r = apparent_constants(m, kind, "strain", n_dirs=n_dirs, n_cells=n_cells, **kw)
            tag = f"{kind}" if model == "many-body" else f"{kind}_pairwise"
            metrics[f"{tag}.E_err"] = abs(r["E_mean"] / m.E - 1)
            metrics[f"{tag}.nu_err"] = abs(r["nu_mean"] / m.nu - 1)
            metrics[f"{tag}.E_spread"] = r["E_spread"]
            metrics[f"{tag}.nu_spread"] = float(np.ptp(r["nu"]) / m.nu)
            arrays[f"{tag}_E"], arrays[f"{tag}_nu"] = r["E"] / m.E, r["nu"]
    arrays["theta"] = np.linspace(0.0, math.pi, n_dirs, endpoint=False)
    Es, nus, spr = [], [], []
    for seed in seeds:
        p = random_packing(PeriodicCell(1.0, 1.0), rd, 0.2, seed)
        r = apparent_constants(m, "random", "strain", n_dirs=n_dirs, packing=p, n_cells=int(round(1 / rd)))
        Es.append(r["E_mean"] / m.E - 1)
        nus.append(r["nu_mean"] / m.nu - 1)
        spr.append(r["E_spread"])
        arrays[f"random{seed}_E"], arrays[f"random{seed}_nu"] = r["E"] / m.E, r["nu"]
    metrics["random.E_err"] = float(np.max(np.abs(Es)))
    metrics["random.nu_err"] = float(np.max(np.abs(nus)))
    metrics["random.E_spread"] = float(np.max(spr))
    return dict(metrics=metrics, arrays=arrays,
                params=dict(E=m.E, nu=m.nu, plane="strain", n_cells=n_cells, random_d=rd, random_seeds=seeds,
                            dispersion=0.2, n_dirs=n_dirs, pairwise_shear_ratio=0.3),
                notes=["pair-wise rows are the classical baseline (no tolerance): its nu is fixed by ks/kn "
                       "(0.3 -> nu_2D 0.212) and the square lattice is strongly anisotropic"])


REG, RND = 1e-4, None
ISOTROPY_TINY_TOL = {}     # tiny meets the quick/full tolerances (random: 0.0074, 0.0058, 0.0005)
ISOTROPY_TOL = {f"{k}.{m}": ("<=", 1e-4) for k in ("hex", "square")
                for m in ("E_err", "nu_err", "E_spread", "nu_spread")}
ISOTROPY_TOL.update({"random.E_err": ("<=", 0.015), "random.nu_err": ("<=", 0.01), "random.E_spread": ("<=", 0.01)})


# ----------------------------------------------------------------------------- poisson-range
LAGGED_THEORY = {"strain": -0.5, "stress": -1.0 / 3.0}   # model notes section 4: |g| = |2 nu| / |2 nu / (1 + nu)| = 1
BISECT_TOL = 1e-3


def lagged_growth(nu, plane, n_cells=4, steps=101):
    """Per-step amplification |g| of the lagged mean-stress scheme, measured on a periodic hex cell.

    A homogeneous strain ramp keeps every element in the same state, so the only transient is the
    lagged mean-stress recursion dm_n = f + g dm_(n-1) (notes section 4: g = 2 nu in plane strain,
    2 nu / (1 + nu) in plane stress). Once the (5-step) ramp is over (f = 0) the macro stress is
    s_n = s_inf + C g^n; sampled at step 10, ``steps`` and 2 ``steps`` later, its differences D1, D2
    give ``|g| = |D2 / D1|^(1 / steps)`` (three kernel calls). A blow-up reads as ``inf``; a
    transient at round-off level (|D1| < 1e-9 |s|: |g| ~ 0) as 0. Measured (n_cells 4, 101 steps):
    |g| = 1.0200000, 0.9800000, 1.0020000, 0.9980000 at nu = -0.51, -0.49, -0.501, -0.499 plane
    strain; 1.0303030, 0.9850746 at -0.34, -0.33 plane stress (theory |2 nu|, |2 nu / (1 + nu)|)."""
    from dem.homogeneous import periodic_scene
    from dem.packing import periodic_lattice
    from dem.simulation import Simulation, SimulationError
    from scene import LoadingProgramme, material

    m = material(rho=2000.0, E=70e9, nu=nu)
    eps = 1e-6
    sc = periodic_scene(m, plane, (eps, 0, 0), mean_stress="lagged", n_cells=n_cells)
    p = periodic_lattice("hex", sc.geometry.width, sc.geometry.height, sc.dem.spacing)
    dt = Simulation(sc, p).dt
    # a 5-step strain ramp: it excites the transient; the cell stays homogeneous whatever the rate
    sim = Simulation(sc.with_(loading=LoadingProgramme((0.0, 5 * dt), (0.0, 1.0))), p, dt=dt)
    ramp = 10
    try:
        s = []
        for n in (ramp, steps, steps):
            sim.advance(n)
            s.append(sim.macro_stress())
    except SimulationError:
        return math.inf
    s = np.array(s)
    if not np.all(np.isfinite(s)):
        return math.inf
    d1, d2 = s[1] - s[0], s[2] - s[1]
    k = int(np.argmax(np.abs(d1)))
    if abs(d1[k]) <= 1e-9 * np.abs(s).max():     # no transient above round-off (nu = 0, g = 0: |D1| 6e-11 |s|)
        return 0.0
    return float(abs(d2[k] / d1[k]) ** (1.0 / steps))


def lagged_boundary(plane, lo=-0.99, hi=-0.1, tol=BISECT_TOL, **kw):
    """The lowest stable nu of the lagged scheme, by bisection on |g| > 1 (diverges) between ``lo``
    (must diverge) and ``hi`` (must be stable) until the bracket is narrower than ``tol``; returns
    (the bracket's midpoint, the bracket, the number of evaluations)."""
    n = 2
    if not lagged_growth(lo, plane, **kw) > 1.0 or not lagged_growth(hi, plane, **kw) < 1.0:
        raise RuntimeError(f"lagged scheme, plane {plane}: [{lo}, {hi}] does not bracket the stability boundary")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        n += 1
        if lagged_growth(mid, plane, **kw) > 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), (lo, hi), n


def boundary_metrics(found: dict, theory: dict = LAGGED_THEORY) -> dict:
    """``<plane>.lagged_boundary`` (found) and ``<plane>.lagged_boundary_err`` = |found - theory|."""
    out = {}
    for plane, nu in found.items():
        out[f"{plane}.lagged_boundary"] = float(nu)
        out[f"{plane}.lagged_boundary_err"] = float(abs(nu - theory[plane]))
    return out


def _lagged_diverges(nu, plane, n_cells=4, steps=101):
    """The grid's divergence flag: |g| > 1 (see :func:`lagged_growth`)."""
    return lagged_growth(nu, plane, n_cells, steps) > 1.0


def _poisson(size):
    from dem.homogeneous import apparent_constants
    from scene import material

    nus = {"tiny": [-0.9, -0.4, 0.3, 0.499],
           "quick": [-0.99, -0.9, -0.7, -0.55, -0.45, -0.35, -0.3, 0.0, 0.25, 0.45, 0.499],
           "full": [-0.99, -0.95, -0.9, -0.8, -0.7, -0.6, -0.55, -0.51, -0.49, -0.45, -0.4, -0.34, -0.32,
                    -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.49, 0.499]}[size]
    n_cells = {"tiny": 6, "quick": 6, "full": 8}[size]
    metrics, arrays = {}, {"nu": np.array(nus)}
    mismatches = 0
    for plane in ("strain", "stress"):
        bound = LAGGED_THEORY[plane]
        nu_app, E_app, div, nu_pw = [], [], [], []
        for nu in nus:
            m = material(rho=2000.0, E=70e9, nu=nu)
            r = apparent_constants(m, "hex", plane, n_dirs=12, n_cells=n_cells)
            nu_app.append(r["nu_mean"])
            # the classical pair-wise baseline on the same lattice (ks/kn fitted to nu where it can be)
            nu_pw.append(apparent_constants(m, "hex", plane, n_dirs=4, n_cells=n_cells, model="pair-wise")["nu_mean"])
            E_app.append(r["E_mean"] / m.E)
            d = _lagged_diverges(nu, plane)
            div.append(d)
            if nu < 0:   # the claimed (lower) boundary; high-nu divergences are reported separately
                mismatches += int(d != (nu <= bound))
        nu_app, E_app = np.array(nu_app), np.array(E_app)
        rel = np.abs(nu_app - nus) / np.maximum(np.abs(nus), 1e-2)
        metrics[f"{plane}.nu_rel_err_max"] = float(rel.max())
        metrics[f"{plane}.E_rel_err_max"] = float(np.abs(E_app - 1).max())
        div = np.array(div)
        stable_nus = np.array(nus)[~div]
        metrics[f"{plane}.lagged_lowest_stable_nu"] = float(stable_nus.min()) if len(stable_nus) else float("nan")
        hi = np.array(nus)[div & (np.array(nus) > 0)]
        metrics[f"{plane}.lagged_diverged_high_nu_count"] = float(len(hi))
        metrics[f"{plane}.lagged_lowest_diverged_positive_nu"] = float(hi.min()) if len(hi) else float("nan")
        arrays[f"{plane}_nu_app"], arrays[f"{plane}_E_app"], arrays[f"{plane}_lagged_diverged"] = nu_app, E_app, div
        arrays[f"{plane}_nu_pairwise"] = np.array(nu_pw)
        metrics[f"{plane}.pairwise_nu_max"] = float(np.max(nu_pw))
    metrics["lagged_boundary_mismatches"] = float(mismatches)
    found, evals = {}, 0
    for plane in ("strain", "stress"):
        phase(f"bisecting the lagged scheme's stability boundary, plane {plane}")
        found[plane], bracket, n = lagged_boundary(plane)
        evals += n
        arrays[f"{plane}_lagged_bracket"] = np.array(bracket)
    metrics.update(boundary_metrics(found))
    metrics["lagged_bisection_evaluations"] = float(evals)
    return dict(metrics=metrics, arrays=arrays,
                params=dict(nus=nus, packing="hex", n_cells=n_cells, lagged_steps=101, lagged_n_cells=4, E=70e9,
                            bisection_tol=BISECT_TOL, expected_lagged_boundary=LAGGED_THEORY),
                notes=["pair-wise baseline (volume term off, hex): ks/kn fitted to the in-plane nu; it cannot exceed "
                       "nu_2D = 1/3 (plane stress nu 1/3, plane strain nu 1/4): pairwise_nu_max",
                       "apparent constants from the stable mean-stress scheme; the lagged (paper's) scheme's "
                       "per-step amplification |g| of its mean-stress transient is measured on a periodic hex "
                       "cell (4 x 4, after the strain ramp, over 2 x 101 steps); it diverges where |g| > 1",
                       "lagged_boundary: the lowest stable nu found by bisection on |g| > 1 over [-0.99, -0.1] "
                       "to a bracket of 1e-3 in nu; lagged_boundary_err: its distance from the theory "
                       "(-1/2 plane strain, -1/3 plane stress); lagged_boundary_mismatches (informative) counts "
                       "the grid's nu < 0 where the |g| > 1 flag disagrees with the theory"])


POISSON_TINY_TOL = {}      # tiny meets them too (boundary errors 2.4e-4 strain, 3.1e-5 stress)
POISSON_TOL = {"strain.nu_rel_err_max": ("<=", 0.005), "stress.nu_rel_err_max": ("<=", 0.005),
               "strain.E_rel_err_max": ("<=", 0.005), "stress.E_rel_err_max": ("<=", 0.005),
               "strain.lagged_boundary_err": ("<=", BISECT_TOL), "stress.lagged_boundary_err": ("<=", BISECT_TOL)}


# ----------------------------------------------------------------------------- lame
def lame_scene(size, spacing=None, transits=TRANSITS, **dem):
    """The Lame scene at a size; ``spacing``/``transits``/DEM settings override (tradeoff study)."""
    from pathlib import Path

    from scene import load_scene

    base = load_scene(Path(__file__).resolve().parent / "scenes" / "lame.toml")
    d = spacing or {"tiny": 0.05, "quick": 0.0125, "full": 0.00625}[size]
    h = {"tiny": 0.1, "quick": 0.05, "full": 0.025}[size]
    return quasi_static(base.with_(fem=dict(mesh_size=h, order=2)), transits, spacing=d, **dem)


def _profile(r, v, edges):
    k = np.digitize(r, edges) - 1
    out = np.full(len(edges) - 1, np.nan)
    for i in range(len(edges) - 1):
        if (k == i).any():
            out[i] = v[k == i].mean()
    return out


def _lame(size, **over):
    sc = lame_scene(size, **over)
    g = sc.geometry
    a, b = g.inner_radius, g.outer_radius
    p = [bc for bc in sc.bcs if bc.kind == "pressure"][0].values["p"]
    nu = sc.materials[0].nu
    sim, t_dem = run_dem(sc)
    res, t_fem = run_fem(sc)
    x, s, w = sim.packing.x, sim.stress(), sim.packing.area
    layer = surface_layers(sim.packing)
    interior = layer >= K_LAYERS
    exact = analytic.lame(x, a, b, p, nu, sc.physics.plane)
    f = fem_to_dem(res, x)
    metrics = {}
    metrics.update(_flat("dem_vs_exact", compare(s, exact, w, interior)))
    metrics.update(_flat("dem_vs_fem", compare(s, f["stress"], w, interior)))
    metrics.update(_flat("fem_vs_exact", compare(f["stress"], exact, w, interior)))
    # polar components, normalised by the hoop stress norm
    r = np.hypot(x[:, 0], x[:, 1])
    srr, stt, _ = polar(s, x)
    err, ett = analytic.lame_polar(r, a, b, p)
    nrm = np.sqrt(np.sum(w[interior] * ett[interior] ** 2))
    metrics["interior.srr_l2"] = float(np.sqrt(np.sum(w[interior] * (srr - err)[interior] ** 2)) / nrm)
    metrics["interior.stt_l2"] = float(np.sqrt(np.sum(w[interior] * (stt - ett)[interior] ** 2)) / nrm)
    metrics["interior.stress_l2"] = metrics["dem_vs_exact.interior.tensor.l2"]
    # the surface-layer error (staircase surfaces, pressure on them): tensor error per layer
    metrics.update(layer_metrics(s, exact, w, layer))
    metrics["whole.tensor_l2"] = compare(s, exact, w)["all.tensor.l2"]
    inner = surface_layers(sim.packing, surface=sim.packing.surface() & (r < a + 0.75 * sc.dem.spacing))
    for k in range(3):
        mk = (inner == k) & (layer == k)
        if mk.any():
            metrics[f"inner_layer{k}.srr_over_exact"] = float(np.average(srr[mk] / err[mk], weights=w[mk])) \
                if k else float(np.average(srr[mk], weights=w[mk]) / np.average(err[mk], weights=w[mk]))
    # the pressure load on the staircase inner surface: resultant on the symmetry cut = p a
    Ry = sim.reaction("start")[1]
    metrics["load_resultant_err"] = float(abs(abs(Ry) / (p * a * sc.physics.thickness) - 1))
    # inner-surface radial stress extrapolated from the first interior layers vs -p
    edges = np.linspace(a, b, 21)
    prof = dict(r=0.5 * (edges[1:] + edges[:-1]), dem_rr=_profile(r[interior], srr[interior], edges),
                dem_tt=_profile(r[interior], stt[interior], edges))
    rf = np.linspace(a, b, 101)
    ang = math.radians(45.0)
    line = np.column_stack([rf * math.cos(ang), rf * math.sin(ang)])
    fs = fem_to_dem(res, line)["stress"]
    frr, ftt, _ = polar(fs, line)
    err_f, ett_f = analytic.lame_polar(rf, a, b, p)
    metrics["dem_wall_s"], metrics["fem_wall_s"], metrics["dem_cpu_s"] = t_dem, t_fem, sim.cpu_s
    metrics["dem_elements"], metrics["dem_steps"] = float(sim.n), float(sim.state.step)
    metrics["dem_unbalanced_ratio"] = sim.unbalanced_ratio
    arrays = dict(dem_x=x, dem_stress=s, dem_exact=exact, dem_fem=f["stress"], dem_layer=layer,
                  prof_r=prof["r"], prof_dem_rr=prof["dem_rr"], prof_dem_tt=prof["dem_tt"],
                  line_r=rf, line_fem_rr=frr, line_fem_tt=ftt, line_exact_rr=err_f, line_exact_tt=ett_f,
                  dem_r=r, dem_srr=srr, dem_stt=stt, interior=interior, **_fem_arrays(res))
    return dict(metrics=metrics, arrays=arrays,
                params=dict(spacing=sc.dem.spacing, packing=sc.dem.packing, mesh_size=sc.fem.mesh_size,
                            fem_order=sc.fem.order, ramp_s=sc.loading.duration, transits=TRANSITS,
                            equilibrium_tol=sc.dem.equilibrium_tol, damping=0.7, dt=sim.dt,
                            dt_safety=sc.dem.dt_safety, k_layers=K_LAYERS, a=a, b=b, p=p, nu=nu))


# hex-fitted lattice, closed surface (issue 12). tiny (a/d = 10, h = 0.1): measured interior 0.0198,
# layer 0 0.0661, whole 0.0410; quick (a/d = 40): interior 0.0042, layer 0 0.0195, whole 0.0071 (hex
# lattice with the paper's surface, before: interior (two layers left out) 0.0247, layer 0 0.46, whole 0.14)
LAME_TINY_TOL = {"dem_vs_exact.interior.tensor.l2": ("<=", 0.03), "dem_vs_fem.interior.tensor.l2": ("<=", 0.03),
                 "layer0.tensor_l2": ("<=", 0.10), "whole.tensor_l2": ("<=", 0.06)}
LAME_TOL = {"dem_vs_exact.interior.tensor.l2": ("<=", 0.01), "dem_vs_fem.interior.tensor.l2": ("<=", 0.01),
            "fem_vs_exact.interior.tensor.l2": ("<=", 0.005), "load_resultant_err": ("<=", 0.01),
            "layer0.tensor_l2": ("<=", 0.04), "whole.tensor_l2": ("<=", 0.015)}


# ----------------------------------------------------------------------------- kirsch
def kirsch_scene(size, spacing=None, transits=TRANSITS, **dem):
    from pathlib import Path

    from scene import load_scene

    base = load_scene(Path(__file__).resolve().parent / "scenes" / "kirsch.toml")
    R = base.geometry.radius
    # quick = full: at R/d = 12 the hoop stress near the hole misses its 5 % (5.35 %); R/d = 24 passes
    d = spacing or R / {"tiny": 6, "quick": 24, "full": 24}[size]
    h = {"tiny": 0.1, "quick": 0.025, "full": 0.025}[size]
    return quasi_static(base.with_(fem=dict(mesh_size=h, order=2)), transits, spacing=d, **dem)


def kirsch_fit(x, v, R, mask, theta=0.0):
    """Least-squares fit of sigma_tt in the Kirsch form a0 + a1 rho^2 + (b0 + b1 rho^4) cos 2t
    (rho = R/r) over ``mask``; returns (the fit at r = R and angle ``theta``, coefficients)."""
    r = np.hypot(x[:, 0], x[:, 1])
    th = np.arctan2(x[:, 1], x[:, 0])
    rho2 = (R / r) ** 2
    c2 = np.cos(2 * th)
    A = np.column_stack([np.ones_like(r), rho2, c2, rho2 ** 2 * c2])[mask]
    coef, *_ = np.linalg.lstsq(A, v[mask], rcond=None)
    c = math.cos(2 * theta)
    return float(coef[0] + coef[1] + (coef[2] + coef[3]) * c), coef


def _kirsch(size, **over):
    sc = kirsch_scene(size, **over)
    g = sc.geometry
    R, S = g.radius, [bc for bc in sc.bcs if bc.kind == "traction"][0].values["ty"]
    nu = sc.materials[0].nu
    sim, t_dem = run_dem(sc)
    res, t_fem = run_fem(sc)
    x, s, w = sim.packing.x, sim.stress(), sim.packing.area
    layer = surface_layers(sim.packing)
    surf = sim.packing.surface()
    r = np.hypot(x[:, 0], x[:, 1])
    d = sc.dem.spacing
    hole_layer = surface_layers(sim.packing, surface=surf & (r < R + 0.75 * d))
    f = fem_to_dem(res, x)["stress"]
    _, stt, _ = polar(s, x)
    _, ftt, _ = polar(f, x)
    # SCF (load along y: peak hoop stress at (R, 0)): FEM at that point, DEM and FEM-at-DEM-points
    # from the same Kirsch-form fit
    scf_fem = float(fem_to_dem(res, np.array([[R * (1 + 1e-9), 1e-9]]))["stress"][0, 1] / S)
    band = r <= R + 8 * d  # (the surface layer included: dem.surface closes its cells)
    scf_dem, _ = kirsch_fit(x, stt / S, R, band)
    scf_fem_fit, _ = kirsch_fit(x, ftt / S, R, band)
    near = (hole_layer <= 3) & (hole_layer == layer)  # layers 0-3 around the hole, the surface included
    metrics = dict(scf_dem=scf_dem, scf_fem=scf_fem, scf_fem_fit=scf_fem_fit, scf_kirsch=3.0,
                   scf_heywood=analytic.heywood_scf(R, 2 * (g.bbox[3] - g.bbox[1])))
    metrics["scf_err"] = abs(scf_dem / scf_fem - 1)
    metrics["scf_fit_bias"] = abs(scf_fem_fit / scf_fem - 1)
    metrics["hole_hoop_l2"] = float(np.sqrt(np.sum(w[near] * (stt - ftt)[near] ** 2)
                                            / np.sum(w[near] * ftt[near] ** 2)))
    metrics["hole_hoop_max"] = float(np.max(np.abs(stt - ftt)[near]) / np.max(np.abs(ftt[near])))
    interior = layer >= K_LAYERS
    metrics.update(_flat("dem_vs_fem", compare(s, f, w, interior)))
    metrics.update(layer_metrics(s, f, w, layer))
    metrics["hole_surface.hoop_over_fem"] = float(np.average(stt[hole_layer == 0], weights=w[hole_layer == 0])
                                                  / np.average(ftt[hole_layer == 0], weights=w[hole_layer == 0]))
    xr = np.column_stack([x[:, 1], -x[:, 0]])          # Kirsch's x axis = the load axis (y here)
    ek = analytic.kirsch(xr, R, S, nu, sc.physics.plane)
    exact = np.column_stack([ek[:, 1], ek[:, 0], -ek[:, 2], ek[:, 3]])
    metrics.update(_flat("fem_vs_kirsch", compare(f, exact, w, interior & (r < 4 * R))))
    metrics["dem_wall_s"], metrics["fem_wall_s"], metrics["dem_cpu_s"] = t_dem, t_fem, sim.cpu_s
    metrics["dem_elements"], metrics["dem_steps"] = float(sim.n), float(sim.state.step)
    metrics["dem_unbalanced_ratio"] = sim.unbalanced_ratio
    th = np.linspace(0, math.pi / 2, 91)
    ring = np.column_stack([R * np.cos(th), R * np.sin(th)]) * (1 + 1e-9)
    fr = fem_to_dem(res, ring)["stress"]
    _, ring_ftt, _ = polar(fr, ring)
    arrays = dict(dem_x=x, dem_stress=s, dem_fem=f, dem_layer=layer, near=near, dem_stt=stt, fem_stt=ftt,
                  ring_theta=th, ring_fem_tt=ring_ftt, ring_kirsch_tt=S * (1 + 2 * np.cos(2 * th)),
                  **_fem_arrays(res))
    return dict(metrics=metrics, arrays=arrays,
                params=dict(R=R, S=S, spacing=d, R_over_d=R / d, packing=sc.dem.packing, mesh_size=sc.fem.mesh_size,
                            fem_order=sc.fem.order, ramp_s=sc.loading.duration, transits=TRANSITS,
                            equilibrium_tol=sc.dem.equilibrium_tol, dt=sim.dt, k_layers=K_LAYERS),
                notes=["load along y (traction on 'top') so that the peak hoop stress at (R, 0) lies next to the "
                       "flat hex row of the 'bottom' symmetry edge (the hex 'left' edge is a staircase whose "
                       "half-bonded elements disturb the stress next to it)",
                       "SCF_dem: Kirsch-form least-squares fit of the DEM hoop stress (elements within 8 d of the "
                       "hole, its surface layer included) evaluated at (R, 0); scf_fit_bias applies the same fit "
                       "to the FEM sampled at the DEM centres; reference SCF_fem is the FEM at (0, R)",
                       "hole_hoop_*: DEM vs FEM hoop stress over layers 0-3 around the hole (0: its surface)"])


# hex-fitted, closed surface; layers 0-3 around the hole and the surface layer in the fit. tiny (R/d = 6,
# h = 0.1): measured hole_hoop_l2 0.0521, scf_fit_bias 0.0127, scf_err 0.0214, layer 0 vs FEM 0.0771;
# quick (R/d = 24): 0.0120, 0.0063, 0.0190, 0.0286
KIRSCH_TINY_TOL = {"hole_hoop_l2": ("<=", 0.06), "scf_fit_bias": ("<=", 0.025), "layer0.tensor_l2": ("<=", 0.10)}
KIRSCH_TOL = {"scf_err": ("<=", 0.05), "hole_hoop_l2": ("<=", 0.05), "scf_fit_bias": ("<=", 0.02),
              "layer0.tensor_l2": ("<=", 0.05)}


# ----------------------------------------------------------------------------- inclusion
def _inclusion(size):
    metrics, arrays, params = {}, {}, {}
    for contrast in ("stiff", "soft"):
        sc = inclusion_scene(size, contrast)
        R = region_radius(sc)                      # the inclusion's radius and the remote traction: read
        m, i = sc.materials                        # from the scene (0.2 m and 100 MPa as shipped)
        S = float(load_values(sc, "traction")["tx"])
        sim, t_dem = run_dem(sc)
        res, t_fem = run_fem(sc)
        x, s, w = sim.packing.x, sim.stress(), sim.packing.area
        layer = surface_layers(sim.packing)
        d = sc.dem.spacing
        r = np.hypot(x[:, 0], x[:, 1])
        inside = (r < R - 1.5 * d) & (layer >= 1)
        f = fem_to_dem(res, x)["stress"]
        ex = analytic.inclusion_inside(S, 0.0, m.G, m.nu, i.G, i.nu, sc.physics.plane)
        s_in = np.average(s[inside], axis=0, weights=w[inside])
        f_in = np.average(f[inside], axis=0, weights=w[inside])
        scale = float(intensity(f_in[None])[0])
        metrics[f"{contrast}.inside_err_fem"] = float(np.max(np.abs(s_in - f_in)[:3]) / scale)
        metrics[f"{contrast}.inside_err_exact"] = float(np.max(np.abs(s_in - ex)[:3]) / scale)
        metrics[f"{contrast}.fem_vs_exact"] = float(np.max(np.abs(f_in - ex)[:3]) / scale)
        metrics[f"{contrast}.dem_sxx_in"], metrics[f"{contrast}.fem_sxx_in"] = float(s_in[0]), float(f_in[0])
        metrics[f"{contrast}.exact_sxx_in"] = float(ex[0])
        metrics[f"{contrast}.dem_syy_in"], metrics[f"{contrast}.fem_syy_in"] = float(s_in[1]), float(f_in[1])
        metrics[f"{contrast}.exact_syy_in"] = float(ex[1])
        # the traction on the hex staircase edge 'right': DEM/FEM sigma_xx in the 4 d next to it
        L = sc.geometry.bbox[2]
        edge = (x[:, 0] > L - 4 * d) & (layer >= 1) & (x[:, 1] > 2 * d) & (x[:, 1] < L - 2 * d)
        metrics[f"{contrast}.traction_edge_sxx_ratio"] = float(np.average(s[edge, 0], weights=w[edge]) /
                                                             np.average(f[edge, 0], weights=w[edge]))
        # pointwise spread inside
        metrics[f"{contrast}.inside_pointwise_l2"] = compare(s[inside], f[inside], w[inside])["all.tensor.l2"]
        metrics.update(_flat(f"{contrast}.dem_vs_fem", compare(s, f, w, layer >= K_LAYERS)))
        metrics.update(layer_metrics(s, f, w, layer, prefix=f"{contrast}."))
        metrics[f"{contrast}.dem_wall_s"], metrics[f"{contrast}.fem_wall_s"] = t_dem, t_fem
        metrics[f"{contrast}.dem_elements"] = float(sim.n)
        metrics[f"{contrast}.dem_unbalanced_ratio"] = sim.unbalanced_ratio
        arrays.update({f"{contrast}_dem_x": x, f"{contrast}_dem_stress": s, f"{contrast}_dem_fem": f,
                       f"{contrast}_inside": inside, f"{contrast}_exact_in": ex})
        arrays.update(_fem_arrays(res, f"{contrast}_fem"))
        params[contrast] = dict(E_matrix=m.E, nu_matrix=m.nu, E_inclusion=i.E, nu_inclusion=i.nu, R=R, S=S,
                                plate_half_width=sc.geometry.bbox[2], spacing=d, mesh_size=sc.fem.mesh_size,
                                ramp_s=sc.loading.duration, dt=sim.dt)
    return dict(metrics=metrics, arrays=arrays, params=params,
                notes=["inside stress: area-weighted mean over DEM elements with r < R - 1.5 d (off the symmetry "
                       "surfaces); errors are max over xx, yy, xy relative to the FEM inside intensity",
                       "the closed form is for an infinite plate; this plate is 5 R wide (quarter model), so "
                       "fem_vs_exact measures the finite-size effect"])


# hex-fitted (interface rows too), closed surface. tiny (R/d = 5, before the own-material fit of the
# interface cells): inside_err_fem 0.0339 stiff, 0.0186 soft, layer 0 vs FEM 0.0351 / 0.0304; quick (R/d =
# 10): 0.0066 / 0.0084, layer 0 0.0183 / 0.0184 (before the own-material fit 0.0200 / 0.0066, 0.0234 / 0.0193)
INCLUSION_TINY_TOL = {"stiff.inside_err_fem": ("<=", 0.06), "soft.inside_err_fem": ("<=", 0.06),
                      "stiff.layer0.tensor_l2": ("<=", 0.06), "soft.layer0.tensor_l2": ("<=", 0.06)}
INCLUSION_TOL = {"stiff.inside_err_fem": ("<=", 0.05), "soft.inside_err_fem": ("<=", 0.05),
                 "stiff.layer0.tensor_l2": ("<=", 0.04), "soft.layer0.tensor_l2": ("<=", 0.04)}


# ----------------------------------------------------------------------------- registry
register(Case("isotropy", "apparent E(theta), nu(theta) on periodic hex/square/random cells; "
              "many-body vs pair-wise baseline", _isotropy, ISOTROPY_TOL, dict(tiny=3, quick=10, full=40),
              ISOTROPY_TINY_TOL))
register(Case("poisson-range", "apparent vs input nu over [-0.99, 0.499], plane strain and stress; "
              "lagged mean-stress scheme's stability boundary (bisection)", _poisson, POISSON_TOL,
              dict(tiny=3, quick=6, full=25), POISSON_TINY_TOL))
register(Case("lame", "thick cylinder under internal pressure (quarter annulus): DEM vs FEM vs Lame",
              _lame, LAME_TOL, dict(tiny=2, quick=8, full=120), LAME_TINY_TOL))
register(Case("kirsch", "plate with a circular hole in tension (quarter): SCF and hoop stress at the hole",
              _kirsch, KIRSCH_TOL, dict(tiny=2, quick=8, full=170), KIRSCH_TINY_TOL))
register(Case("inclusion", "circular inclusion stiffer / softer than the matrix: inside stress vs FEM and "
              "the Muskhelishvili closed form", _inclusion, INCLUSION_TOL, dict(tiny=3, quick=20, full=220),
              INCLUSION_TINY_TOL))

# isort: off
from . import cases_plastic  # noqa: E402, F401  (registers the plastic cases after the elastic ones)
from . import cases_fracture  # noqa: E402, F401  (and the fracture and contact cases after those)
from . import cases_brazilian  # noqa: E402, F401  (the Brazilian disc)
from . import cases_energy  # noqa: E402, F401  (the fragmenting disc's energy account)
from . import cases_friction  # noqa: E402, F401  (rate-and-state friction)
from . import cases_bonding  # noqa: E402, F401  (bonding of contacts)
from . import cases_friction_pair  # noqa: E402, F401  (the friction pair last)
# isort: on

if __name__ == "__main__":   # python -m benchmarks.cases NAME [--full|--tiny]
    import json
    import sys

    args = sys.argv[1:]
    size = "full" if "--full" in args else "tiny" if "--tiny" in args else "quick"
    for nm in [a for a in args if not a.startswith("--")] or list(CASES):
        out = get(nm).run(size=size)
        out.pop("arrays")
        print(json.dumps(out, indent=1, default=str))

