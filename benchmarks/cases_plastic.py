"""Plastic verification cases (issue 5): ``plastic-homogeneous``, ``nl1``, ``hill-cylinder``,
``plastic-hole`` and ``plastic-inclusion``.

Registered into :data:`benchmarks.registry.CASES` at the bottom of this module (imported by
:mod:`benchmarks.cases`, never the other way round). References: the J2 material point of
:mod:`coupling.analytic` (exact for the strain paths used) and Hill's limit pressure of the
perfectly plastic thick cylinder.
"""
from __future__ import annotations

import math

import numpy as np

from coupling.analytic import j2_path, von_mises

from .registry import SCENES, Case, inclusion_scene, phase, region_radius, register

#: the plastic cases keep the hex lattice and the paper's surface (issue 12): with the elastic
#: cases' hex-fitted lattice and closed surface their bore and edge metrics measure where the
#: fitted surface row sits (half a row inside the edge) and two of their tolerances fail
#: (``python -m benchmarks.surface_plastic`` prints the before/after table)
PAPER_SURFACE = dict(packing="hex", surface="bonded")


def _periodic_path(mat, plane, kind, strain, factors, steps_per_segment, n_cells=6):
    """Drive a periodic cell along factors x strain; return (DEM macro stress, reference, sim)."""
    from dem.homogeneous import periodic_scene
    from dem.packing import periodic_lattice
    from dem.simulation import Simulation
    from scene import LoadingProgramme

    sc = periodic_scene(mat, plane, strain, n_cells=n_cells, damping="none")
    p = periodic_lattice(kind, sc.geometry.width, sc.geometry.height, sc.dem.spacing)
    dt = Simulation(sc, p).dt
    T = steps_per_segment * dt
    sc = sc.with_(loading=LoadingProgramme(tuple(np.arange(len(factors)) * T), tuple(factors)))
    sim = Simulation(sc, p, dt=dt)
    fs, ss = [], []
    while sim.state.t < (len(factors) - 1) * T - 0.5 * dt:
        sim.advance(1)
        fs.append(sim.load_factor(sim.state.t - dt))
        ss.append(sim.macro_stress())
    ref = j2_path(mat, [tuple(f * e for e in strain) for f in fs], plane)
    return np.array(ss), ref, sim


def _homogeneous(size):
    from scene import material

    mat = material("steel", rho=7800.0, E=200e9, nu=0.3, yield_stress=250e6,
                   hardening={"kind": "linear", "H": 20e9})
    eps_y = mat.yield_stress / mat.E
    steps = {"tiny": 100, "quick": 300, "full": 800}[size]
    kinds = ("hex",) if size == "tiny" else ("hex", "square")
    paths = {"uniaxial_strain": (1, 0, 0), "shear": (0, 0, 1), "biaxial": (1, 1, 0)}
    metrics, worst = {}, 0.0
    arrays = {}
    for plane in ("strain", "stress"):
        for kind in kinds:
            for name, d in paths.items():
                strain = tuple(2 * eps_y * c for c in d)
                ss, ref, sim = _periodic_path(mat, plane, kind, strain, (0.0, 1.0, -0.2, 1.0), steps)
                err = float(np.abs(ss - ref).max() / np.abs(ref).max())
                metrics[f"{plane}.{kind}.{name}.err"] = err
                worst = max(worst, err)
                if kind == "hex" and name == "uniaxial_strain":
                    arrays[f"{plane}_dem"], arrays[f"{plane}_ref"] = ss, ref
    metrics["max_err"] = worst
    return dict(metrics=metrics, arrays=arrays,
                params=dict(E=mat.E, nu=mat.nu, yield_stress=mat.yield_stress, H=mat.hardening.H,
                            amplitude_over_yield_strain=2.0, programme=[0, 1, -0.2, 1], steps_per_segment=steps),
                notes=["periodic cells, strain paths loaded to 2 eps_y, unloaded with reverse yielding and "
                       "reloaded; reference: the small-strain J2 material point (coupling.analytic.j2_path)"])


def _nl1(size):
    from dem.homogeneous import periodic_scene
    from dem.packing import periodic_lattice
    from dem.simulation import Simulation
    from scene import material

    ux = [0, 0.25e-4, 0.50e-4, 0.50e-4, 0.50e-4, 0.25e-4, 0, 0, 0]
    uy = [0, 0, 0, 0.25e-4, 0.50e-4, 0.50e-4, 0.50e-4, 0.25e-4, 0]
    seg = {"tiny": 50, "quick": 200, "full": 800}[size]
    metrics, arrays = {}, {}
    for H in (0.0, 62.5e9):
        mat = material("nl1", rho=7800.0, E=250e9, nu=0.25, yield_stress=5e6, hardening={"kind": "linear", "H": H})
        sc = periodic_scene(mat, "strain", (0.0, 0.0, 0.0), n_cells=6, damping="none")
        p = periodic_lattice("hex", sc.geometry.width, sc.geometry.height, sc.dem.spacing)
        sim = Simulation(sc, p)
        times = np.arange(9) * seg * sim.dt
        sim.set_macro_strain_path(times, np.column_stack([ux, uy, np.zeros(9)]))
        dem_eq, path, ends = [], [], []
        for k in range(1, 9):
            while sim.state.t < times[k] - 0.5 * sim.dt:
                sim.advance(1)
                t = sim.state.t - sim.dt
                path.append((np.interp(t, times, ux), np.interp(t, times, uy), 0.0))
            ends.append(len(path) - 1)
            dem_eq.append(float(von_mises(sim.macro_stress())[0]))
        ref_eq = von_mises(j2_path(mat, path, "strain")[ends])
        rel = np.abs(np.array(dem_eq) - ref_eq) / ref_eq
        tag = "H0" if H == 0 else "H62.5GPa"
        metrics[f"{tag}.max_rel_err"] = float(rel.max())
        arrays[f"{tag}_dem_eq"], arrays[f"{tag}_ref_eq"] = np.array(dem_eq), ref_eq
    metrics["max_rel_err"] = max(metrics["H0.max_rel_err"], metrics["H62.5GPa.max_rel_err"])
    return dict(metrics=metrics, arrays=arrays,
                params=dict(E=250e9, nu=0.25, yield_stress=5e6, H=[0.0, 62.5e9], steps_per_unit_time=seg),
                notes=["NAFEMS NL1 strain path (plane strain unit element: eps_x, eps_y piecewise linear over "
                       "t = 0..8) driven through a periodic hex cell; sigma_eq at the 8 load points against the "
                       "exact J2 solution on that path (the published NAFEMS table was not accessible offline)"])


HOLD_WINDOWS = 8
COLLAPSE_RATE_RATIO = 0.1     # rate over the last half of the hold / over the first half: above = not decaying
BLOW_UP_RATE_RATIO = 1e6      # the rate ratio reported for a run that blew up under the held load (finite for JSON)


def hold(sim, ur, budget, tol, windows=HOLD_WINDOWS):
    """Hold the current load for up to ``budget`` seconds in ``windows`` equal windows, stopping
    early at an unbalanced-force ratio below ``tol``; ``ur()`` is the displacement watched.

    Displacement growth decides collapse: under a held load a collapsing body's displacement keeps
    growing at an undecaying (or rising) rate, a settling body's rate decays. Returns ``dict(settled,
    collapsed, rate_ratio, du)``: ``rate_ratio`` is the mean displacement increment per window over
    the last half of the windows over that of the first half (0 when the body reached equilibrium,
    ``BLOW_UP_RATE_RATIO`` when the run blew up: unbounded growth); ``collapsed`` is ``rate_ratio >
    COLLAPSE_RATE_RATIO``; ``settled`` only says whether ``tol`` was reached within the budget.
    Measured at tiny size (d = 0.05, windows of T/10): at 1.03 p_lim the increments stay at
    0.007-0.035 m per window over 2 T, at 0.97 p_lim they fall from 3e-4 m to 2e-8 m in one window;
    at quick size (d = 0.025) the 1.03 p_lim run blew up during the hold."""
    from dem.simulation import SimulationError

    if windows < 2:
        raise ValueError(f"hold windows must be >= 2, got {windows!r}")
    sim.extend_programme(sim.state.t + 2 * budget)
    n_win = max(1, int(round(budget / sim.dt / windows)))
    us = [ur()]
    for _ in range(windows):
        try:
            done = sim.advance(n_win, stop_ratio=tol)
        except SimulationError:
            return dict(settled=False, collapsed=True, rate_ratio=BLOW_UP_RATE_RATIO, du=np.diff(us))
        us.append(ur())
        if done < n_win or sim.unbalanced_ratio < tol:
            return dict(settled=True, collapsed=False, rate_ratio=0.0, du=np.diff(us))
    du = np.abs(np.diff(us))
    h = windows // 2
    first, last = du[:h].mean(), du[-h:].mean() if h else du.mean()
    ratio = float(last / first) if first > 0 else (BLOW_UP_RATE_RATIO if last > 0 else 0.0)
    return dict(settled=False, collapsed=ratio > COLLAPSE_RATE_RATIO, rate_ratio=ratio, du=du)


def hill_setup(size):
    """(base scene, material, p_lim, spacing, ramp time T) of the ``hill-cylinder`` case."""
    from scene import load_scene, material

    base = load_scene(SCENES / "lame.toml").with_(dem=PAPER_SURFACE)
    a, b = base.geometry.inner_radius, base.geometry.outer_radius
    mat = material("al", rho=2700.0, E=70e9, nu=0.3, yield_stress=250e6, hardening={"kind": "perfect"})
    plim = 2 / math.sqrt(3) * mat.yield_stress * math.log(b / a)
    d = {"tiny": 0.05, "quick": 0.025, "full": 0.0125}[size]
    cp = math.sqrt(mat.p_wave_modulus("strain") / mat.rho)
    return base, mat, plim, d, 400 * (b - a) / cp


def hill_run(size, f, budget=None, tol=1e-5):
    """Ramp the Hill cylinder to ``f`` p_lim over T, then :func:`hold` for ``budget`` (default 2 T)
    at an equilibrium tolerance ``tol``. Returns (hold verdict, mean radial bore displacement, sim)."""
    from dem.simulation import Simulation, SimulationError
    from scene import BoundaryCondition, LoadingProgramme

    base, mat, plim, d, T = hill_setup(size)
    bcs = tuple(BoundaryCondition(bc.part, bc.kind, {"p": plim} if bc.kind == "pressure" else bc.values)
                for bc in base.bcs)
    sc = base.with_(materials=(mat,), bcs=bcs, material="", loading=LoadingProgramme((0.0, T), (0.0, f)),
                    dem=dict(spacing=d, damping="local", damping_coefficient=0.7, equilibrium_tol=tol,
                             max_settle_time=2 * T))
    sim = Simulation(sc)
    el = np.flatnonzero(sim.bc.fext.any(axis=1))
    x0 = sim.x0[el]

    def ur():
        return float(np.mean(np.einsum("ij,ij->i", sim.displacement[el], x0) / np.linalg.norm(x0, axis=1)))

    try:
        sim.run(settle=False)
    except SimulationError:           # blew up during the ramp: unbounded growth, collapse
        return dict(settled=False, collapsed=True, rate_ratio=BLOW_UP_RATE_RATIO, du=np.zeros(0)), ur(), sim
    verdict = hold(sim, ur, 2 * T if budget is None else budget, tol)
    return verdict, ur(), sim


def _hill(size):
    import fem

    base, mat, plim, d, T = hill_setup(size)
    a, b = base.geometry.inner_radius, base.geometry.outer_radius
    phase("elastic run at 0.4 p_lim")
    _, ur_e, sim = hill_run(size, 0.4)
    p = 0.4 * plim
    ur_lame = p * a * (1 + mat.nu) / mat.E * ((1 - 2 * mat.nu) * a * a + b * b) / (b * b - a * a)
    phase("0.97 p_lim: ramp, then hold (must settle)")
    below, _, _ = hill_run(size, 0.97)
    phase("1.03 p_lim: ramp, then hold (must collapse)")
    above, _, _ = hill_run(size, 1.03)
    # plastic front at 0.8 p_lim: DEM vs the FEM of the same cylinder (nu = 0.3) and Hill (nu = 1/2)
    f_front = 0.8
    phase(f"{f_front} p_lim: plastic front (DEM)")
    front_hold, _, simf = hill_run(size, f_front)
    r_dem = np.linalg.norm(simf.x0, axis=1)
    c_dem = _front(r_dem, simf.state.ep > 1e-6, a, b)
    phase(f"{f_front} p_lim: plastic front (FEM)")
    res = fem.solve(simf.scene.with_(fem=dict(mesh_size=d, order=2, increments=8)))
    # the FEM front from its quadrature points: the L2-projected nodal ep is smeared outwards by
    # about half an element (measured at d = 0.025: nodal 0.675 -> 0.6625 as h halves, while the
    # quadrature-point front stays at 0.650)
    X = res.basis.mapping.F(res.basis.quadrature[0])
    c_fem = _front(np.hypot(X[0], X[1]).ravel(), res.ep_qp.ravel() > 1e-6, a, b)
    c_fem_nodal = _front(np.linalg.norm(res.nodes, axis=1), res.ep > 1e-6, a, b)
    from scipy.optimize import brentq

    c_hill = brentq(lambda c: 1 - c * c / b / b + 2 * math.log(c / a) - f_front * 2 * math.log(b / a), a, b)
    metrics = dict(elastic_bore_err=abs(ur_e / ur_lame - 1),
                   below_rate_ratio=below["rate_ratio"], above_rate_ratio=above["rate_ratio"],
                   settles_below=float(not below["collapsed"]), collapses_above=float(above["collapsed"]),
                   below_reached_tol=float(below["settled"]), front_run_reached_tol=float(front_hold["settled"]),
                   p_lim=plim, dem_elements=float(sim.n),
                   front_dem=c_dem, front_fem=c_fem, front_fem_nodal=c_fem_nodal, front_hill_nu_half=c_hill,
                   front_err_in_elements=abs(c_dem - c_fem) / d)
    return dict(metrics=metrics, arrays=dict(below_du=below["du"], above_du=above["du"]),
                params=dict(a=a, b=b, E=mat.E, nu=mat.nu, yield_stress=mat.yield_stress, spacing=d,
                            ramp_s=T, hold_s=2 * T, hold_windows=HOLD_WINDOWS, bracket=[0.97, 1.03], front_at=0.8),
                notes=["perfectly plastic thick cylinder, plane strain: the DEM settles at 0.97 p_lim and "
                       "collapses at 1.03 p_lim, i.e. its limit pressure is within 3 % of Hill's "
                       "(2/sqrt3) sigma_y ln(b/a); the elastic bore displacement is checked against Lame",
                       "collapse is decided by displacement growth under the held load (2 T in 8 windows): "
                       "rate_ratio = mean bore-displacement increment per window over the last 4 windows / "
                       "over the first 4 (0 when the run reached its equilibrium tolerance, 1e6 when it blew up: "
                       "unbounded growth); not reaching the tolerance in time is not collapse (below_reached_tol "
                       "reports it)",
                       "plastic front at 0.8 p_lim: the radius where half the elements (FEM: quadrature points) "
                       "of a radial bin (width d/2) have ep > 1e-6, DEM vs the FEM of the same cylinder (nu = 0.3, "
                       "h = d); Hill's radius (exact for nu = 1/2) is reported beside it. The FEM's nodal ep (L2 "
                       "projection) puts the front half an element further out (front_fem_nodal)"])


def _front(r, plastic, a, b, nbins=40):
    """Outer edge of the last radial bin that is at least half plastic (the DEM's surface layer
    at the bore yields late, so the first bin may not be)."""
    edges = np.linspace(a, b, nbins + 1)
    k = np.clip(np.digitize(r, edges) - 1, 0, nbins - 1)
    frac = np.array([plastic[k == j].mean() if np.any(k == j) else 0.0 for j in range(nbins)])
    above = np.flatnonzero(frac >= 0.5)
    return float(edges[above[-1] + 1]) if len(above) else float(a)


def zone_metrics(A, ep_d, ep_f, inner, matrix=None):
    """Plastic-zone agreement of the DEM zone ``ep_d`` with the FEM's ``ep_f`` (boolean per DEM
    element, areas ``A``): the area ratio DEM / FEM (two-sided: a zone too large is as wrong as
    one too small) and the Jaccard index, over all elements, the elements off the surface
    (``inner``) and, given ``matrix``, the matrix elements only."""
    def jaccard(m):
        return float((ep_d & ep_f & m).sum() / max(((ep_d | ep_f) & m).sum(), 1))

    out = dict(plastic_area_ratio=float(A[ep_d].sum() / A[ep_f].sum()),
               plastic_zone_jaccard=jaccard(np.ones(len(A), bool)),
               plastic_zone_jaccard_interior=jaccard(inner))
    if matrix is not None:
        out["matrix_plastic_area_ratio"] = float(A[ep_d & matrix].sum() / A[ep_f & matrix].sum())
        out["matrix_plastic_zone_jaccard"] = jaccard(matrix)
    return out


def _top_edge_curves(sc, T):
    """Load-displacement of the loaded edge 'top' (its top row, y = bbox top): the FEM's
    increments and the DEM's quasi-static ramp (sampled every 200 steps, then settled).
    Returns (FEM result, FEM factors, FEM mean uy, simulation, DEM curve [(factor, uy)],
    DEM settled, FEM wall s, DEM wall s)."""
    import time

    import fem
    from dem.simulation import Simulation

    t0 = time.perf_counter()
    res = fem.solve(sc, keep_increments=True)
    t_fem = time.perf_counter() - t0
    top = np.flatnonzero(np.abs(res.nodes[:, 1] - sc.geometry.bbox[3]) < 1e-9)
    fem_f = np.array([hh["factor"] for hh in res.history])
    fem_u = np.array([np.asarray(u).reshape(-1, 2)[top, 1].mean() for u in res.u_history])
    t0 = time.perf_counter()
    sim = Simulation(sc)
    el_top = np.flatnonzero(sim.bc.fext.any(axis=1))
    curve = []
    while sim.state.t < T:
        sim.advance(200)
        curve.append((sim.load_factor(sim.state.t - sim.dt), float(sim.displacement[el_top, 1].mean())))
    settled = sim.settle()
    curve.append((1.0, float(sim.displacement[el_top, 1].mean())))
    return res, fem_f, fem_u, sim, np.array(curve), settled, t_fem, time.perf_counter() - t0


def _plastic_hole(size):
    from scipy.spatial import cKDTree

    from coupling import surface_layers
    from scene import BoundaryCondition, LoadingProgramme, load_scene, material

    base = load_scene(SCENES / "kirsch.toml").with_(dem=PAPER_SURFACE)
    mat = material("steel", rho=7800.0, E=200e9, nu=0.3, yield_stress=250e6, hardening={"kind": "linear", "H": 2e9})
    S = 0.75 * mat.yield_stress          # past first yield (SCF ~3.3), below the net-section limit
    R = base.geometry.radius
    bcs = tuple(BoundaryCondition(bc.part, bc.kind, {"ty": S} if bc.kind == "traction" else bc.values)
                for bc in base.bcs)
    cp = math.sqrt(mat.p_wave_modulus(base.physics.plane) / mat.rho)
    T = 100 * 0.5 / cp
    d = R / {"tiny": 6, "quick": 12, "full": 24}[size]
    h = {"tiny": 0.05, "quick": 0.025, "full": 0.0125}[size]
    sc = base.with_(materials=(mat,), bcs=bcs, loading=LoadingProgramme((0.0, T), (0.0, 1.0)),
                    dem=dict(spacing=d, damping="local", damping_coefficient=0.7, equilibrium_tol=1e-6),
                    fem=dict(mesh_size=h, order=2, increments=10))
    phase("FEM increments and the DEM ramp")
    res, fem_f, fem_u, sim, c, _, _, _ = _top_edge_curves(sc, T)
    nodes = res.nodes
    dem_at = np.interp(fem_f, c[:, 0], c[:, 1])
    x = sim.packing.x
    _, k = cKDTree(nodes).query(x)
    th = 1e-5
    ep_f, ep_d = res.ep[k] > th, sim.state.ep > th
    A = sim.packing.area
    layer = surface_layers(sim.packing)
    metrics = dict(curve_max_dev=float(np.max(np.abs(dem_at - fem_u)) / np.max(np.abs(fem_u))),
                   final_disp_err=float(abs(c[-1, 1] / fem_u[-1] - 1)),
                   **zone_metrics(A, ep_d, ep_f, layer >= 1),
                   dem_elements=float(sim.n))
    return dict(metrics=metrics,
                arrays=dict(dem_x=x, dem_area=A, dem_inner=layer >= 1, dem_ep=sim.state.ep, fem_ep_at_dem=res.ep[k],
                            curve=c, fem_f=fem_f,
                            fem_u=fem_u, S=np.array([S])),
                params=dict(S=S, yield_stress=mat.yield_stress, H=mat.hardening.H, spacing=d, mesh_size=h,
                            plane=base.physics.plane, ep_threshold=th, ramp_s=T),
                notes=["quarter plate with a hole (R, 5 R), tension 0.75 sigma_y on 'top': the plastic zone at the "
                       "hole; load-displacement of the loaded edge along the quasi-static ramp vs the FEM "
                       "increments; plastic zone = ep > 1e-5 (FEM: nearest node of the nodal field); the DEM "
                       "surface layer (half the neighbours) yields late, a known artefact"])


def _inclusion_materials():
    """Steel matrix (linear hardening) around a soft, weak inclusion (Voce hardening): different
    E, nu, yield stress and hardening law. Under tension the matrix yields first at the pole of
    the inclusion (~0.45 sigma_y of the matrix), the inclusion later (~0.6), and from ~0.78 a
    plastic band grows from the pole diagonally into the matrix."""
    from scene import material

    m = material("matrix", rho=7800.0, E=200e9, nu=0.3, yield_stress=400e6, hardening={"kind": "linear", "H": 2e9})
    i = material("inclusion", rho=2700.0, E=20e9, nu=0.33, yield_stress=60e6,
                 hardening={"kind": "voce", "saturation": 90e6, "b": 300.0, "H": 1e9})
    return m, i


def _plastic_inclusion(size):
    from dataclasses import replace

    from scipy.spatial import cKDTree

    from coupling import fem_to_dem, intensity, surface_layers
    from scene import BoundaryCondition, LoadingProgramme

    base = inclusion_scene(size, "stiff").with_(dem=PAPER_SURFACE)  # the elastic case's plate and rollers
    R = region_radius(base)                    # 0.2 m as shipped
    mat, inc = _inclusion_materials()
    S = 0.85 * mat.yield_stress                # past first yield of both, below the lobe's spread to the edges
    # the traction moves from 'right' to 'top' (the problem is symmetric in x <-> y): the matrix yields
    # at the pole (R, 0), next to the flat hex row of 'bottom', not the staircase edge 'left'; and the
    # DEM's loaded edge is then a flat row too (loaded on the staircase 'right', a homogeneous elastic
    # plate is 1.15 % stiffer than exact, d-independent; on 'top' 0.35 % softer)
    bcs = tuple(BoundaryCondition("top", "traction", {"ty": S}) if bc.kind == "traction" else bc for bc in base.bcs)
    regions = tuple(replace(r, material=inc.name) for r in base.regions)
    L = base.geometry.bbox[3]
    cp = max(math.sqrt(m.p_wave_modulus(base.physics.plane) / m.rho) for m in (mat, inc))
    T = 100 * L / cp
    d = R / {"tiny": 6, "quick": 12, "full": 24}[size]
    h = R / {"tiny": 2, "quick": 4, "full": 8}[size]
    sc = base.with_(materials=(mat, inc), regions=regions, material=mat.name, bcs=bcs,
                    loading=LoadingProgramme((0.0, T), (0.0, 1.0)),
                    dem=dict(spacing=d, damping="local", damping_coefficient=0.7, equilibrium_tol=1e-6,
                             max_settle_time=2 * T),
                    fem=dict(mesh_size=h, order=2, increments=10))
    phase("FEM increments and the DEM ramp")
    res, fem_f, fem_u, sim, c, settled, t_fem, t_dem = _top_edge_curves(sc, T)
    dem_at = np.interp(fem_f, c[:, 0], c[:, 1])
    x, A, ep = sim.packing.x, sim.packing.area, sim.state.ep
    r = np.hypot(x[:, 0], x[:, 1])
    layer = surface_layers(sim.packing)
    matrix = sim.model.mat_id == sc.material_index(mat.name)
    # the FEM's plastic strain at its quadrature points (element by element): the nodal projection
    # res.ep is continuous and smears the inclusion's plastic strain across the interface
    X = res.basis.global_coordinates().value.reshape(2, -1).T
    wq = np.asarray(res.basis.dx).reshape(-1)
    epq = np.asarray(res.ep_qp).reshape(-1)
    mq = np.repeat(res.mat_ids, res.ep_qp.shape[1]) == sc.material_index(mat.name)
    rq = np.hypot(X[:, 0], X[:, 1])
    _, k = cKDTree(X).query(x)
    th = 1e-5
    ep_d, ep_f = ep > th, epq[k] > th
    inner = layer >= 1

    # area-averaged stress inside the inclusion (off the interface and the symmetry edges)
    inside = (r < R - 1.5 * d) & inner
    f = fem_to_dem(res, x)["stress"]
    s_in = np.average(sim.stress()[inside], axis=0, weights=A[inside])
    f_in = np.average(f[inside], axis=0, weights=A[inside])
    scale = float(intensity(f_in[None])[0])
    # per material: mean ep over the material within 3 R (DEM: element areas; FEM: quadrature weights)
    near_d, near_q = r < 3 * R, rq < 3 * R
    ep_m = (np.average(ep[near_d & matrix], weights=A[near_d & matrix]),
            np.average(epq[near_q & mq], weights=wq[near_q & mq]))
    ep_i = (np.average(ep[~matrix], weights=A[~matrix]), np.average(epq[~mq], weights=wq[~mq]))
    metrics = dict(curve_max_dev=float(np.max(np.abs(dem_at - fem_u)) / np.max(np.abs(fem_u))),
                   final_disp_err=float(abs(c[-1, 1] / fem_u[-1] - 1)),
                   fem_curve_nonlinearity=float(fem_u[-1] / (fem_u[1] / fem_f[1]) - 1),
                   **zone_metrics(A, ep_d, ep_f, inner, matrix),
                   inclusion_plastic_fraction_dem=float(A[ep_d & ~matrix].sum() / A[~matrix].sum()),
                   inclusion_plastic_fraction_fem=float(wq[(epq > th) & ~mq].sum() / wq[~mq].sum()),
                   inside_err_fem=float(np.max(np.abs(s_in - f_in)[:3]) / scale),
                   dem_sxx_in=float(s_in[0]), fem_sxx_in=float(f_in[0]),
                   dem_syy_in=float(s_in[1]), fem_syy_in=float(f_in[1]),
                   dem_intensity_in=float(intensity(s_in[None])[0]), fem_intensity_in=scale,
                   matrix_mean_ep_dem=float(ep_m[0]), matrix_mean_ep_fem=float(ep_m[1]),
                   matrix_mean_ep_err=float(abs(ep_m[0] / ep_m[1] - 1)),
                   inclusion_mean_ep_dem=float(ep_i[0]), inclusion_mean_ep_fem=float(ep_i[1]),
                   inclusion_mean_ep_err=float(abs(ep_i[0] / ep_i[1] - 1)),
                   dem_elements=float(sim.n), dem_steps=float(sim.state.step), dem_settled=float(settled),
                   dem_unbalanced_ratio=sim.unbalanced_ratio, dem_wall_s=t_dem, fem_wall_s=t_fem)
    return dict(metrics=metrics,
                arrays=dict(dem_x=x, dem_area=A, dem_inner=inner, dem_ep=ep, fem_ep_at_dem=epq[k], dem_matrix=matrix,
                            dem_inside=inside,
                            curve=c, fem_f=fem_f, fem_u=fem_u, S=np.array([S]), R=np.array([R])),
                params=dict(S=S, S_over_matrix_yield=S / mat.yield_stress, R=R, plate_half_width=L, load="ty on top",
                            matrix=dict(E=mat.E, nu=mat.nu, yield_stress=mat.yield_stress, hardening="linear",
                                        H=mat.hardening.H),
                            inclusion=dict(E=inc.E, nu=inc.nu, yield_stress=inc.yield_stress, hardening="voce",
                                           saturation=inc.hardening.saturation, b=inc.hardening.b,
                                           H=inc.hardening.H),
                            spacing=d, R_over_d=R / d, mesh_size=h, fem_increments=10, plane=base.physics.plane,
                            ep_threshold=th, ramp_s=T, dt=sim.dt),
                notes=["quarter plate 5 R x 5 R with a circular inclusion (the 'inclusion' scene), tension "
                       "0.85 sigma_y(matrix) on 'top' (moved from 'right': the pole (R, 0), where the matrix "
                       "yields, then lies on the flat hex row of 'bottom'); steel matrix (E 200 GPa, yield "
                       "400 MPa, linear H 2 GPa), soft weak inclusion (E 20 GPa, nu 0.33, yield 60 MPa, Voce "
                       "to 90 MPa, b 300, H 1 GPa): the matrix yields first at the pole, the whole inclusion "
                       "later, then a plastic band grows from the pole diagonally into the matrix",
                       "plastic zone = ep > 1e-5 at the DEM centres, the FEM's at the nearest quadrature point "
                       "(not the nodal projection, which smears ep across the interface); the inclusion is "
                       "fully plastic in both, so the matrix-only area ratio and Jaccard index are the "
                       "discriminating ones",
                       "per-material mean ep: the matrix within 3 R, the whole inclusion; ep amplifies a stress "
                       "difference by E/H_t and the zone boundary sits where sigma_eq is flat (FEM, h = R/4: "
                       "S -3 % / +3 % -> matrix plastic area 0.037 / 0.086 m^2 against 0.059), so a 1-2 % stress "
                       "difference reads 10-30 % in the matrix mean ep",
                       "inside stress: area-weighted mean over the DEM elements with r < R - 1.5 d and layer "
                       ">= 1, max error over xx, yy, xy relative to the FEM inside intensity"])


# two-sided: a DEM plastic zone 20 % larger than the FEM's (ratio 1.2) fails, as does one 20 % smaller
ZONE_BAND = (0.8, 1.15)
# tiny (d = 0.05): elastic_bore_err 0.0103, below_rate_ratio 0 (settled), above_rate_ratio 0.69,
# front_err_in_elements 0.5: the quick/full tolerances hold
HILL_TINY_TOL = {}
# tiny (R/d = 6): the coarse DEM's zone is smaller than the FEM's (area ratio 0.667, Jaccard 0.667,
# curve_max_dev 0.0150); the band keeps its upper edge, so a zone 20 % too large still fails
PLASTIC_HOLE_TINY_TOL = {"plastic_area_ratio": ("in", (0.6, 1.15))}
# tiny (R/d = 6, h = R/2): curve_max_dev 0.0148 (0.0088 with the former, smaller automatic time step: local
# damping acts per step, so the larger measured-safe step damps less per wave transit), inside_err_fem 0.0054,
# area ratio 0.852 (matrix 0.892), Jaccard 0.716 (matrix 0.708), inclusion_mean_ep_err 0.060
PLASTIC_INCLUSION_TINY_TOL = {"curve_max_dev": ("<=", 0.018), "plastic_area_ratio": ("in", (0.75, 1.15)),
                              "plastic_zone_jaccard": (">=", 0.65), "matrix_plastic_zone_jaccard": (">=", 0.65),
                              "inclusion_mean_ep_err": ("<=", 0.08)}

register(Case(
    "plastic-hole", "plate with a hole in tension past yield: load-displacement curve and plastic zone vs FEM",
    _plastic_hole,
    {"curve_max_dev": ("<=", 0.02), "plastic_area_ratio": ("in", ZONE_BAND), "plastic_zone_jaccard": (">=", 0.6)},
    dict(tiny=4, quick=15, full=90), PLASTIC_HOLE_TINY_TOL))
register(Case(
    "plastic-homogeneous", "elastic-plastic periodic cells (hex, square; plane strain and stress): loading, "
    "unloading, reloading vs the J2 material point", _homogeneous,
    {"max_err": ("<=", 0.01)}, dict(tiny=3, quick=10, full=30)))
register(Case("nl1", "NAFEMS NL1 strain path through a periodic cell, H = 0 and 62.5 GPa", _nl1,
              {"max_rel_err": ("<=", 0.02)}, dict(tiny=2, quick=4, full=15)))
register(Case(
    "hill-cylinder", "perfectly plastic thick cylinder: Lame elastic slope, Hill's limit pressure "
    "bracketed within 3 % (displacement growth under a held load decides collapse), plastic front within one "
    "element of the FEM's", _hill,
    {"elastic_bore_err": ("<=", 0.02), "below_rate_ratio": ("<=", COLLAPSE_RATE_RATIO),
     "above_rate_ratio": (">=", COLLAPSE_RATE_RATIO), "front_err_in_elements": ("<=", 1.0)},
    dict(tiny=10, quick=40, full=300), HILL_TINY_TOL))
register(Case(
    "plastic-inclusion", "bimaterial plate past yield: soft weak Voce inclusion in a linear-hardening steel "
    "matrix; load-displacement, plastic zones and the inside stress vs FEM", _plastic_inclusion,
    {"curve_max_dev": ("<=", 0.01), "inside_err_fem": ("<=", 0.03), "plastic_area_ratio": ("in", ZONE_BAND),
     "plastic_zone_jaccard": (">=", 0.75), "matrix_plastic_area_ratio": ("in", ZONE_BAND),
     "matrix_plastic_zone_jaccard": (">=", 0.75),
     "inclusion_mean_ep_err": ("<=", 0.05)},
    dict(tiny=5, quick=15, full=130), PLASTIC_INCLUSION_TINY_TOL))
