"""Verification cases of fracture and contact (issue 13): ``pair-stress``, ``strength-homogeneous``
and ``no-tension``. Registered at the bottom (imported by :mod:`benchmarks.cases`)."""
from __future__ import annotations

import math

import numpy as np

from . import cases as _cases  # noqa: F401  (the elastic and plastic cases register first, whoever imports first)
from .registry import Case, phase, register

E, NU, RHO = 70e9, 0.25, 2500.0
#: homogeneous strain states of ``pair-stress`` ([exx, eyy, exy], tensor shear), amplitude 1e-6
STATES = {"tension": (1e-6, 0.0, 0.0), "compression": (-1e-6, 0.0, 0.0), "shear": (0.0, 0.0, 1e-6),
          "mixed": (3e-7, -1e-6, 4e-7)}
#: the pair tensor against the element stress: the model is small-strain (reference q, S, V and
#: the current bond normals, so a bond turned by the strain mixes its tau into the element's
#: normal stresses), so they differ by O(strain): measured 0.4-1.0 x the strain in tension and
#: the mixed state, 1.75 x (hex) and 2.0 x (square) the tensor shear strain in shear, at 1e-5 and
#: 1e-6 alike; above the round-off of the single-precision bond constants (6e-8, measured on square
#: cells in tension, where no bond turns). The ceiling at the amplitude 1e-6: 2.2 x 1e-6 + 1e-7
AMPLITUDE = 1e-6
PAIR_TOL_REL = 2.2 * AMPLITUDE + 1e-7
#: the criteria of ``strength-homogeneous`` (scene-file form), strengths in Pa
CRITERIA = {"hmh": {"criterion": "hmh", "sigma_c": 40e6},
            "drucker-prager": {"criterion": "drucker-prager", "tensile": 10e6, "compressive": 80e6},
            "mohr-coulomb": {"criterion": "mohr-coulomb", "cohesion": 20e6, "friction_angle": 30.0,
                             "tension_cutoff": 12e6}}
#: in-plane unit stresses [sxx, syy, sxy] of the load paths at angle theta (c = cos, s = sin)
PATHS = {"tension": lambda c, s: (c * c, s * s, c * s), "compression": lambda c, s: (-c * c, -s * s, -c * s),
         "shear": lambda c, s: (c * c - s * s, s * s - c * c, 2 * c * s), "equibiaxial": lambda c, s: (1.0, 1.0, 0.0)}


def unit_stress(path, theta):
    """The in-plane unit stress [sxx, syy, sxy] of load path ``path`` at angle ``theta`` (rad)."""
    return np.array(PATHS[path](math.cos(theta), math.sin(theta)), float)


# ----------------------------------------------------------------------------- pair-stress
def relaxed_cell(kind, plane, strain, n_cells=6, packing=None, **dem):
    """A periodic cell of the elastic test material relaxed at a homogeneous strain."""
    from dem.homogeneous import periodic_scene
    from dem.packing import periodic_lattice
    from dem.simulation import Simulation
    from scene import material

    sc = periodic_scene(material("m", rho=RHO, E=E, nu=NU), plane, strain, n_cells=n_cells, **dem)
    if packing is None:
        packing = periodic_lattice(kind, sc.geometry.width, sc.geometry.height, sc.dem.spacing)
    sim = Simulation(sc, packing)
    sim.run()
    return sim


def pair_vs_element(sim):
    """Largest difference between a bond's pair stress tensor (23) (global frame) and the average
    stress of either of its two elements, relative to the largest element stress component."""
    from dem.fracture import pair_stress, to_global

    p, s = sim.packing, sim.state
    ps = to_global(pair_stress(sim), s.bf[:, :2])
    el = s.s[:, [0, 1, 3, 2]]  # xx, yy, zz, xy
    return float(max(np.abs(ps - el[p.bi]).max(), np.abs(ps - el[p.bj]).max()) / np.abs(el).max())


def _pair_stress(size):
    from dem.packing_random import random_packing
    from scene import PeriodicCell

    n_cells = {"tiny": 4, "quick": 6, "full": 10}[size]
    metrics, rows = {}, []
    for kind in ("hex", "square", "random"):
        worst = 0.0
        for state, strain in STATES.items():
            for plane in ("strain", "stress"):
                p = None
                if kind == "random":
                    p = random_packing(PeriodicCell(1.0, 1.0), 1.0 / n_cells, 0.2, 0)
                sim = relaxed_cell(kind, plane, strain, n_cells=n_cells, packing=p)
                e = pair_vs_element(sim)
                rows.append((kind, state, plane, e))
                worst = max(worst, e)
        metrics[f"{kind}.max_rel_diff"] = worst
        phase(f"{kind}: pair tensor vs element stress {worst:.2e}")
    # the O(strain) part: the mixed state at 100x the amplitude (recorded)
    for kind in ("hex", "square"):
        big = tuple(100.0 * v for v in STATES["mixed"])
        metrics[f"{kind}.max_rel_diff_at_1e-4"] = pair_vs_element(relaxed_cell(kind, "strain", big, n_cells=n_cells))
    return dict(metrics=metrics, arrays={},
                params=dict(E=E, nu=NU, n_cells=n_cells, states={k: list(v) for k, v in STATES.items()}),
                notes=["the issue's 1e-9 is below what the model can give: the pair tensor and the element stress "
                       "differ by O(strain) (small-strain model, current bond normals) above the single-precision "
                       "round-off of the bond constants (6e-8); see max_rel_diff_at_1e-4",
                       "random: the paper's pair law on a random packing is not affine-exact, so its pair "
                       "tensors differ from the element stresses; recorded, no tolerance",
                       "rows: " + "; ".join(f"{k}/{s}/{pl} {e:.1e}" for k, s, pl, e in rows)])


# ----------------------------------------------------------------------------- strength-homogeneous
def expected_factor(crit, mat, plane, sigma):
    """The closed-form load factor at which ``crit`` is met on the homogeneous path lambda sigma."""
    from dem.homogeneous import hooke_strain

    _, szz = hooke_strain(mat, plane, sigma)
    return float(crit.load_factor(sigma[0], sigma[1], szz, sigma[2]))


def strength_errors(kind, crit_spec, path, plane="stress", n_dirs=12, n_cells=6, steps=500, packing=None,
                    interp=False):
    """Relative errors of the load factor at the first break against the closed form over
    ``n_dirs`` directions of the path (``interp``: of the crossing interpolated with the break's
    criterion ratio, :func:`dem.homogeneous.first_break`), and the macro stress at the break per
    direction."""
    from dem.homogeneous import first_break
    from scene import material
    from scene.fracture import make_fracture

    fr = make_fracture(crit_spec, "fracture")
    mat = material("m", rho=RHO, E=E, nu=NU, fracture=fr)
    errs, stresses = [], []
    for theta in np.linspace(0.0, math.pi, n_dirs, endpoint=False):
        sig = unit_stress(path, theta)
        lam = expected_factor(fr.criterion, mat, plane, sig)
        r = first_break(mat, sig, 1.6 * lam, kind=kind, plane=plane, n_cells=n_cells, steps=steps, packing=packing)
        key = "lam_interp" if interp else "lam"
        errs.append(np.nan if r["lam"] is None else r[key] / lam - 1.0)
        stresses.append(r["stress"])
    return np.array(errs), stresses


def _strength(size):
    from dem.packing_random import random_packing
    from scene import PeriodicCell

    n_dirs = {"tiny": 4, "quick": 12, "full": 12}[size]
    metrics = {}
    for kind in ("hex", "square", "random"):
        for cname, spec in CRITERIA.items():
            worst, spread = 0.0, 0.0
            for path in PATHS:
                pk = random_packing(PeriodicCell(1.0, 1.0), 1.0 / 6, 0.2, 0) if kind == "random" else None
                errs, _ = strength_errors(kind, spec, path, n_dirs=n_dirs if kind != "random" else 4, packing=pk)
                worst = max(worst, float(np.nanmax(np.abs(errs))) if np.isfinite(errs).any() else math.inf)
                spread = max(spread, float(np.nanmax(errs) - np.nanmin(errs)))
            metrics[f"{kind}.{cname}.max_err"] = worst
            metrics[f"{kind}.{cname}.spread"] = spread
            phase(f"{kind} {cname}: first-break error {worst:.2e}, spread {spread:.2e}")
    return dict(metrics=metrics, arrays={},
                params=dict(E=E, nu=NU, plane="stress", n_dirs=n_dirs, criteria=CRITERIA, paths=list(PATHS)),
                notes=["random packings (4 directions): recorded, no tolerance: their pair tensors are not the "
                       "macro stress"])


STRENGTH_TOL = {f"{k}.{c}.{m}": ("<=", 0.01) for k in ("hex", "square") for c in CRITERIA
                for m in ("max_err", "spread")}
PAIR_TOL = {"hex.max_rel_diff": ("<=", PAIR_TOL_REL), "square.max_rel_diff": ("<=", PAIR_TOL_REL)}

register(Case("pair-stress", "pair stress tensor (23) against the element average stress in homogeneous periodic "
              "states (tension, compression, shear, mixed; both plane states)", _pair_stress, PAIR_TOL,
              dict(tiny=3, quick=6, full=20)))
register(Case("strength-homogeneous", "macro stress at the first break against HMH, Drucker-Prager and "
              "Mohr-Coulomb closed forms, 4 load paths x 12 directions, periodic hex/square/random cells",
              _strength, STRENGTH_TOL, dict(tiny=20, quick=60, full=60)))


# ----------------------------------------------------------------------------- no-tension
def two_blocks_scene(state="unlinked", cycles=10, u0=1e-6, d=0.005, W=0.06, H=0.06, T=5e-4, mu=0.5):
    """Two square-ish blocks, ``lower`` and ``upper`` (the same elastic material, E = 70 GPa,
    nu = 0.25), meeting at y = H/2 across an interface that starts ``state``: the bottom is fixed,
    the top moves by uy = u0 f(t) (ux = 0) with f cycling 0 -> 1 -> -1 -> 0 ``cycles`` times (each
    leg of duration T, a hold of T/2 at the peaks), hex packing of spacing d (the interface lies
    between two rows)."""
    from scene.scene import scene_from_dict

    mat = dict(rho=RHO, E=E, nu=NU)
    prog = []
    for _ in range(cycles):
        prog += [["ramp", T, 1.0], ["hold", 0.5 * T], ["ramp", 2 * T, -1.0], ["hold", 0.5 * T], ["ramp", T, 0.0]]
    return scene_from_dict({
        "scene": {"name": f"two-blocks-{state}"},
        "physics": {"plane": "strain", "fracture": state == "unlinked"},  # (bonded: the plain elastic block)
        "materials": [dict(name="lower", **mat), dict(name="upper", **mat)],
        "interfaces": [{"materials": ["lower", "upper"], "state": state, "friction": mu}],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": W, "y1": H, "material": "lower"},
        "regions": [{"name": "top_block", "material": "upper", "kind": "rectangle", "x0": 0.0, "y0": H / 2,
                     "x1": W, "y1": H}],
        "bc": [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "displacement", "ux": 0.0, "uy": u0}],
        "loading": {"programme": prog},
        "dem": {"packing": "hex", "spacing": d, "damping": "local", "damping_coefficient": 0.7, "settle": False},
    })


def cycle_run(state="unlinked", cycles=10, chunk=20, **kw):
    """Run :func:`two_blocks_scene`; returns dict with per-chunk arrays ``t``, ``f`` (load
    factor), ``Fy`` (the top's reaction, N), ``iface`` (the largest |force| any unlinked pair
    carries, N), ``sim``."""
    from dem.simulation import Simulation
    from dem.state import LINKED

    sc = two_blocks_scene(state, cycles, **kw)
    sim = Simulation(sc)
    unl = sim.state.status != LINKED if state == "unlinked" else np.zeros(sim.packing.n_bonds, bool)
    rows = []
    t_end = sc.loading.duration
    while sim.state.t < t_end - 0.5 * sim.dt:
        sim.advance(chunk)
        f = np.abs(sim.state.bf[unl, 2:4]).max() if unl.any() else 0.0
        rows.append((sim.state.t, sim.load_factor(), sim.reaction("top")[1], f))
    a = np.array(rows)
    return dict(t=a[:, 0], f=a[:, 1], Fy=a[:, 2], iface=a[:, 3], sim=sim, unlinked=unl)


def cycle_metrics(run, ref):
    """``no-tension`` metrics of a cycled unlinked pair of blocks (``run``) against the same blocks
    bonded (``ref``, same programme): the largest force any unlinked pair carries while the blocks
    are pulled apart (f > 0.05, N), the top's reaction at the end of each hold apart (f = 1)
    relative to the bonded blocks' largest,
    the compressive reaction at the peaks (f = -1) against the bonded blocks' (relative), its drift
    from the first cycle to the last, and the net work of each cycle (J) relative to the work of
    compressing the blocks (>= 0: no energy created)."""
    f, Fy = run["f"], run["Fy"]
    scale = np.abs(ref["Fy"]).max()
    pulled = f > 0.05
    peak = np.isclose(f, -1.0)
    # the net work of each cycle done by the top's support (its force on the body is the reaction)
    # over the top's displacement; trapezoids over the per-chunk samples
    u = f  # (in units of u0)
    w = np.concatenate([[0.0], np.cumsum(0.5 * (Fy[1:] + Fy[:-1]) * np.diff(u))])
    t = run["t"]
    T = run["sim"].scene.loading.times
    ends = [T[k] for k in range(5, len(T), 5)]  # the end of each cycle
    wc = np.diff(np.interp([0.0] + ends, t, w))
    w_comp = 0.5 * scale  # (u0 units: the work of compressing the bonded blocks to -u0, F u / 2)
    peaks = _peak_means(f, Fy)
    ref_peaks = _peak_means(ref["f"], ref["Fy"])
    return {"separated_pair_force": float(run["iface"][pulled].max()) if pulled.any() else np.inf,
            "separated_reaction": float(np.abs(_hold_ends(f, Fy, 1.0)).max() / scale),
            "compression_vs_bonded": float(np.max(np.abs(peaks / ref_peaks - 1.0))),
            "compression_drift": float(abs(peaks[-1] / peaks[0] - 1.0)),
            "min_cycle_work": float(wc.min() / w_comp),
            "peak_samples": int(peak.sum())}


def _hold_ends(f, Fy, level):
    """The reaction at the end of each hold at the load factor ``level`` (one value per cycle)."""
    at = np.isclose(f, level)
    edges = np.flatnonzero(np.diff(at.astype(int)) == -1)  # the last sample of each hold
    return Fy[edges]


def _peak_means(f, Fy):
    """The reaction at the end of each hold at f = -1 (one value per cycle)."""
    return _hold_ends(f, Fy, -1.0)


def _no_tension(size):
    cycles = {"tiny": 2, "quick": 10, "full": 10}[size]
    run = cycle_run("unlinked", cycles)
    ref = cycle_run("linked", cycles)
    m = cycle_metrics(run, ref)
    phase(f"no-tension: pair force apart {m['separated_pair_force']:.2e} N, compression vs bonded "
          f"{m['compression_vs_bonded']:.2e}")
    return dict(metrics=m, arrays=dict(t=run["t"], f=run["f"], Fy=run["Fy"], Fy_bonded=ref["Fy"]),
                params=dict(cycles=cycles, u0=1e-6, E=E, nu=NU, mu=0.5),
                notes=["work per cycle relative to the elastic work of compressing the bonded blocks; local "
                       "damping 0.7 dissipates, so it is positive; a negative value would be energy created"])


# separated_pair_force in N: measured exactly 0 (a ceiling must scale, so not 0 itself)
NO_TENSION_TOL = {"separated_pair_force": ("<=", 1e-9), "separated_reaction": ("<=", 1e-6),
                  "compression_vs_bonded": ("<=", 0.01), "compression_drift": ("<=", 0.01),
                  "min_cycle_work": ("in", (0.0, 10.0))}

register(Case("no-tension", "two blocks across an unlinked interface pulled apart and pushed back 10 times: no "
              "force apart, the bonded stiffness in compression, no energy created", _no_tension, NO_TENSION_TOL,
              dict(tiny=5, quick=20, full=20)))


# ----------------------------------------------------------------------------- friction-block
def incline_scene(theta_deg, mu_s=0.6, mu_k=0.4, g=9.81, W=0.08, H=0.04, d=0.004, contact_damping=0.0):
    """A block (the upper half of a W x H rectangle) on a base (the lower half, fixed at its
    bottom) across an unlinked interface with Coulomb friction (mu_s, mu_k), under gravity
    tilted by ``theta_deg``: g (sin theta, -cos theta) in the incline's frame. No damping."""
    from scene.scene import scene_from_dict

    th = math.radians(theta_deg)
    mat = dict(rho=RHO, E=E, nu=NU)
    return scene_from_dict({
        "scene": {"name": f"incline-{theta_deg:g}"},
        "physics": {"plane": "strain", "fracture": True, "gravity": [g * math.sin(th), -g * math.cos(th)]},
        "materials": [dict(name="base", **mat), dict(name="block", **mat)],
        "interfaces": [{"materials": ["base", "block"], "state": "unlinked",
                        "friction": {"law": "coulomb", "mu_static": mu_s, "mu_kinetic": mu_k}}],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": W, "y1": H, "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "rectangle", "x0": 0.0, "y0": H / 2,
                     "x1": W, "y1": H}],
        "bc": [{"part": "bottom", "kind": "fixed"}],
        "loading": {"programme": [["hold", 1.0]]},
        "dem": {"packing": "square", "spacing": d, "damping": "none", "settle": False,
                "contact_damping": contact_damping},
    })


def incline_run(theta_deg, t_end=2e-3, ramp=2e-4, chunk=20, **kw):
    """Run :func:`incline_scene`: first the block settles on the base under the normal part of
    gravity alone (local damping 0.7, to an unbalanced-force ratio of 1e-6); then, undamped, the
    tangential part is ramped in over ``ramp`` s (a sudden load would overshoot twice its static
    value and slip a block that sticks) and held for ``t_end`` s. Returns the block's
    centre-of-mass x(t) (relative to the start of the second phase), the acceleration fitted by a
    quadratic through the samples after the ramp and a quarter of ``t_end``, its closed form, the
    friction dissipated in the second phase, mu_k N times the block's slip over it, and the
    largest number of interface pairs apart at any sample."""
    from dem.fracture import energies
    from dem.simulation import Simulation
    from dem.state import SEPARATED

    sc = incline_scene(theta_deg, **kw)
    sim = Simulation(sc)
    gx, gy = sim.gravity
    sim.gravity, sim.damp_local = (0.0, gy), 0.7
    sim.dt = min(sim.dt, 0.8 * sim.model.critical_dt(0.7))
    while sim.state.t < 0.05 and not (sim.state.step > 0 and sim.unbalanced_ratio < 1e-6):
        sim.advance(500)
    settle_ratio = sim.unbalanced_ratio
    sim.damp_local = 0.0
    blk = sim.model.mat_id == sc.material_index("block")
    m = 1.0 / sim.model.inv_m[blk]
    x0 = (m * sim.state.x[blk, 0]).sum() / m.sum()
    t0, fric0 = sim.state.t, energies(sim)["friction"]
    ts, xs, apart = [0.0], [0.0], 0
    while sim.state.t - t0 < ramp + t_end:
        sim.gravity = (gx * min(1.0, (sim.state.t - t0) / ramp) if ramp > 0 else gx, gy)
        sim.advance(chunk)
        ts.append(sim.state.t - t0)
        xs.append((m * sim.state.x[blk, 0]).sum() / m.sum() - x0)
        apart = max(apart, int(np.sum(sim.state.status == SEPARATED)))
    ts, xs = np.array(ts), np.array(xs)
    sel = ts >= ramp + 0.25 * t_end
    a_fit = 2.0 * np.polyfit(ts[sel], xs[sel], 2)[0]
    fr = sc.interfaces[0].friction
    g = float(np.hypot(gx, gy))
    th = math.radians(theta_deg)
    a_exact = g * (math.sin(th) - fr.mu_kinetic * math.cos(th)) if math.tan(th) > fr.mu_static else 0.0
    N = float(m.sum()) * g * math.cos(th)
    return dict(t=ts, x=xs, a_fit=float(a_fit), a_exact=a_exact, sim=sim,
                friction=energies(sim)["friction"] - fric0, mu_N_slip=fr.mu_kinetic * N * float(xs[-1]),
                free_slide=0.5 * g * math.sin(th) * t_end ** 2, settle_ratio=settle_ratio, apart=apart)


def _friction_block(size):
    slide = incline_run(35.0)
    stick = incline_run(20.0)
    m = {"slide.accel_err": abs(slide["a_fit"] / slide["a_exact"] - 1.0),
         "slide.dissipation_err": abs(slide["friction"] / slide["mu_N_slip"] - 1.0),
         "stick.motion": abs(stick["x"][-1]) / stick["free_slide"],
         "slide.pairs_apart": float(slide["apart"])}
    phase(f"friction-block: slide acceleration error {m['slide.accel_err']:.2e}, stick motion {m['stick.motion']:.1e}")
    return dict(metrics=m, arrays=dict(t=slide["t"], x_slide=slide["x"], x_stick=stick["x"]),
                params=dict(mu_static=0.6, mu_kinetic=0.4, theta_slide=35.0, theta_stick=20.0, packing="square"),
                notes=["NOT MET: the sliding block (slide.*) chatters, its contacts separate and it slides too fast; "
                       "steady sliding of the undamped elastic blocks is unstable, with or without contact damping",
                       "stick.motion: the block's displacement over the run relative to a frictionless block's "
                       "(elastic deformation only when it sticks)",
                       "not yet built: the cyclic tangential loading at constant normal force (loop area)"])


#: the sliding metrics are recorded, not gated: steady sliding chatters (measured: acceleration 24 %
#: high, dissipation 6.2 x mu_k N slip; with dem.contact_damping 0.05 / 0.2 / 0.5: 9.0 / 1.02 / 1.8 %
#: and 4.2 / 5.7 / 9.2 x; tests/test_dem_fracture.py holds them as a strict xfail)
FRICTION_TOL = {"stick.motion": ("<=", 1e-3)}

register(Case("friction-block", "a block on a base across an unlinked Coulomb interface on an incline: sticks for "
              "tan(theta) < mu_s, slides at g (sin - mu_k cos) above; friction dissipation mu_k N slip",
              _friction_block, FRICTION_TOL, dict(tiny=10, quick=10, full=10)))
