"""Verification cases of fracture and contact (issue 13): ``pair-stress``, ``strength-homogeneous``,
``no-tension``, ``friction-block`` and ``hole-initiation``. Registered after each case's code
(this module is imported by :mod:`benchmarks.cases`)."""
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
    metrics.update(bimaterial_pair_metrics(size))
    phase(f"bimaterial interface: pair tensor vs the exact piecewise stresses {metrics['bimaterial.max_rel_diff']:.2e}")
    return dict(metrics=metrics, arrays={},
                params=dict(E=E, nu=NU, n_cells=n_cells, states={k: list(v) for k, v in STATES.items()}),
                notes=["the issue's 1e-9 is below what the model can give: the pair tensor and the element stress "
                       "differ by O(strain) (small-strain model, current bond normals) above the single-precision "
                       "round-off of the bond constants (6e-8); see max_rel_diff_at_1e-4",
                       "random: the paper's pair law on a random packing is not affine-exact, so its pair "
                       "tensors differ from the element stresses; recorded, no tolerance",
                       "bimaterial.*: a square of two materials (E 70 / 210 GPa, nu 0.3 / 0.2) across a straight "
                       "interface on a lattice fitted to it (benchmarks/bimaterial.py; dem.surface = closed), the "
                       "piecewise-affine field (continuous displacement and traction) prescribed on the surface at a "
                       "strain of 3e-7: every bond across the interface is normal to it (bimaterial.min_cos) and its "
                       "pair tensor (23) equals the exact one, y'y' and x'y' the continuous traction, x'x' and zz the "
                       "lever rule of the two phases' stresses (bimaterial.max_rel_diff, relative to the largest "
                       "stress), while the phases' tangential stress jumps (bimaterial.tt_jump_min: what a "
                       "one-sided tensor would miss); on a lattice that ignores the interface it is 7-43 % off "
                       "(tests/test_dem_fracture.py)",
                       "rows: " + "; ".join(f"{k}/{s}/{pl} {e:.1e}" for k, s, pl, e in rows)])


#: the bimaterial runs of ``pair-stress`` per size: (packings, interfaces, loads), plane strain
BIMAT_RUNS = {"tiny": (("square-fitted",), ("slanted",), ("uniaxial",)),
              "quick": (("hex-fitted", "square-fitted"), ("horizontal", "slanted"), ("biaxial", "shear", "uniaxial")),
              "full": (("hex-fitted", "square-fitted"), ("horizontal", "slanted"), ("biaxial", "shear", "uniaxial"))}


def bimaterial_pair_metrics(size):
    """``pair-stress``'s ``bimaterial.*`` metrics (:func:`benchmarks.bimaterial.interface_pair_tensor_error`
    over the runs of :data:`BIMAT_RUNS`)."""
    from .bimaterial import STRAIN, bimaterial_sim, interface_pair_tensor_error

    out = []
    packings, interfaces, loads = BIMAT_RUNS[size]
    for packing in packings:
        for interface in interfaces:
            for load in loads:
                out.append(interface_pair_tensor_error(bimaterial_sim(packing, "strain", interface, STRAIN[load])))
    return {"bimaterial.max_rel_diff": max(r["max_rel_diff"] for r in out),
            "bimaterial.min_cos": min(r["min_cos"] for r in out),
            "bimaterial.tt_jump_min": min(r["tt_jump"] for r in out if r["tt_jump"] > 1e-9),  # (horizontal, shear: 0)
            "bimaterial.bonds": float(sum(r["n_bonds"] for r in out))}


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
#: the bimaterial interface (``bimaterial.*``, strain 3e-7): measured at most 1.47e-6 (shear across the horizontal
#: interface, square-fitted: the x'x' component; 2.8e-7 in the other loads), every bond normal to the interface,
#: the phases' tangential stress jumping by 0.59-1.16 of the largest stress; gated at 2e-6 as issue 12's
#: bimaterial patch test, the lattice and normals exact, and the jump at least 1/4 (the lever rule matters)
PAIR_TOL = {"hex.max_rel_diff": ("<=", PAIR_TOL_REL), "square.max_rel_diff": ("<=", PAIR_TOL_REL),
            "bimaterial.max_rel_diff": ("<=", 2e-6), "bimaterial.min_cos": (">=", 1.0 - 2.0 ** -30),
            "bimaterial.tt_jump_min": (">=", 0.25)}

register(Case("pair-stress", "pair stress tensor (23) against the element average stress in homogeneous periodic "
              "states (tension, compression, shear, mixed; both plane states), and across a bimaterial interface "
              "against the exact piecewise stresses (continuous traction, lever rule)", _pair_stress, PAIR_TOL,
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
def incline_scene(theta_deg, mu_s=0.6, mu_k=0.4, g=9.81, W=0.08, H=0.04, d=0.004, contact_damping=0.0,
                  contact_shape="discs"):
    """A block (the upper half of a W x H rectangle) on a base (the lower half, fixed at its
    bottom) across an unlinked interface with Coulomb friction (mu_s, mu_k), under gravity
    tilted by ``theta_deg``: g (sin theta, -cos theta) in the incline's frame. No damping.
    ``contact_shape``: ``dem.contact_shape`` ("cells": the faces of finite extent that do not turn,
    which a block sliding past the lattice spacing needs)."""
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
                "contact_damping": contact_damping, "contact_shape": contact_shape},
    })


def incline_run(theta_deg, t_end=2e-3, ramp=2e-4, chunk=20, dt_factor=1.0, v0=0.0, **kw):
    """Run :func:`incline_scene`: first the block settles on the base under the normal part of
    gravity alone (local damping 0.7, to an unbalanced-force ratio of 1e-6); then, undamped, the
    tangential part is ramped in over ``ramp`` s (a sudden load would overshoot twice its static
    value and slip a block that sticks) and held for ``t_end`` s. Returns the block's
    centre-of-mass x(t) (relative to the start of the second phase), the acceleration fitted by a
    quadratic through the samples after the ramp and a quarter of ``t_end``, its closed form, the
    friction dissipated in the second phase, mu_k N times the block's slip over it, the
    largest number of interface pairs apart at any sample (``apart``), the time
    after the start of the second phase at which a pair was first seen apart (``t_apart``, inf if
    never), and per sample the spread (standard deviation) of sigma_yy over the block's interface
    row (``syy_spread``, Pa) against the weight's mean pressure on it (``preload``, Pa).
    ``dt_factor`` scales the time step (``chunk`` scales by its inverse, so the samples keep their
    times).

    ``v0`` > 0 launches the block: after settling, every block element gets the velocity ``v0``
    (m/s) down the incline, so the interface slips from the start and the closed form is the
    kinetic one, ``g (sin - mu_k cos)``, at any angle (negative: the block decelerates; it must
    not stop within the run, ``v_end`` > 0). From rest (``v0`` = 0) the closed form is that
    acceleration where tan theta > mu_s, else 0. ``friction_shortfall``: over the fit's samples, the
    interface pairs' friction on the block short of mu_k times their normal force, relative to the
    latter (``total``), and the parts of it from pairs that stick (``sticking``) and from pairs
    whose friction points down the incline (``backward``: their local slip reversed). Also
    returned: the block's centre-of-mass velocity at the end (``v_end``) and the root mean square
    of its interface row's spin times the half spacing (``spin_speed``, m/s: the contact point's
    speed from the elements' rotation, which reverses the local slip where it exceeds the
    slide's)."""
    from dem.fracture import energies
    from dem.simulation import Simulation
    from dem.state import BF_FX, BF_FY, SEPARATED, STICK

    sc = incline_scene(theta_deg, **kw)
    sim = Simulation(sc)
    gx, gy = sim.gravity
    sim.gravity, sim.damp_local = (0.0, gy), 0.7
    sim.dt = min(sim.dt, 0.8 * sim.model.critical_dt(0.7)) * dt_factor
    chunk = max(1, int(round(chunk / dt_factor)))
    while sim.state.t < 0.05 and not (sim.state.step > 0 and sim.unbalanced_ratio < 1e-6):
        sim.advance(500)
    settle_ratio = sim.unbalanced_ratio
    sim.damp_local = 0.0
    blk = sim.model.mat_id == sc.material_index("block")
    m = 1.0 / sim.model.inv_m[blk]
    x0 = (m * sim.state.x[blk, 0]).sum() / m.sum()
    sim.state.vel[blk, 0] += v0
    bi, bj = sim.model.topo.bi, sim.model.topo.bj
    across = sim.model.mat_id[bi] != sim.model.mat_id[bj]
    row = np.where(blk[bi[across]], bi[across], bj[across])  # the block's interface row
    on_blk = np.where(blk[bi[across]], 1.0, -1.0)  # (bf is the force on i)
    bx0, _, bx1, _ = sc.geometry.bbox
    preload = float(m.sum()) * abs(gy) / (bx1 - bx0)
    fr = sc.interfaces[0].friction
    t_fit = ramp + 0.25 * t_end  # (the fit's window starts here)
    t0, fric0 = sim.state.t, energies(sim)["friction"]
    ts, xs, apart, t_apart, spread = [0.0], [0.0], 0, math.inf, [float(np.std(sim.state.s[row, 1]))]
    short = np.zeros(4)  # over the fit's samples: the pairs' normal force, friction, sticking and backward shortfall
    while sim.state.t - t0 < ramp + t_end:
        sim.gravity = (gx * min(1.0, (sim.state.t - t0) / ramp) if ramp > 0 else gx, gy)
        sim.advance(chunk)
        if sim.state.t - t0 >= t_fit:
            f_t = -on_blk * sim.state.bf[across, BF_FX]  # friction on the block (up the incline)
            f_n = np.maximum(on_blk * sim.state.bf[across, BF_FY], 0.0)
            back = f_t < 0.0
            stuck = (sim.state.status[across] == STICK) & ~back
            miss = fr.mu_kinetic * f_n - f_t
            short += (f_n.sum(), f_t.sum(), miss[stuck].sum(), miss[back].sum())
        ts.append(sim.state.t - t0)
        xs.append((m * sim.state.x[blk, 0]).sum() / m.sum() - x0)
        spread.append(float(np.std(sim.state.s[row, 1])))
        n_apart = int(np.sum(sim.state.status == SEPARATED))
        if n_apart and t_apart == math.inf:
            t_apart = ts[-1]
        apart = max(apart, n_apart)
    ts, xs = np.array(ts), np.array(xs)
    sel = ts >= t_fit
    a_fit = 2.0 * np.polyfit(ts[sel], xs[sel], 2)[0]
    g = float(np.hypot(gx, gy))
    th = math.radians(theta_deg)
    a_exact = (g * (math.sin(th) - fr.mu_kinetic * math.cos(th)) if v0 > 0.0 or math.tan(th) > fr.mu_static
               else 0.0)
    N = float(m.sum()) * g * math.cos(th)
    cap = fr.mu_kinetic * float(short[0]) or math.nan  # (frictionless: no shortfall to measure)
    v_end = float((m * sim.state.vel[blk, 0]).sum() / m.sum())
    spin_speed = float(np.sqrt(np.mean((sim.state.vel[row, 2] * 0.5 * sim.packing.d[row]) ** 2)))
    return dict(t=ts, x=xs, a_fit=float(a_fit), a_exact=a_exact, sim=sim, v0=v0, v_end=v_end, spin_speed=spin_speed,
                friction=energies(sim)["friction"] - fric0, mu_N_slip=fr.mu_kinetic * N * float(xs[-1]),
                free_slide=0.5 * g * math.sin(th) * t_end ** 2, settle_ratio=settle_ratio, apart=apart,
                t_apart=t_apart, syy_spread=np.array(spread), preload=preload,
                friction_shortfall=dict(total=float(1.0 - short[1] / cap), sticking=float(short[2] / cap),
                                        backward=float(short[3] / cap)))


#: the cyclic tangential loop of ``friction-block`` (:func:`friction_cycle_run`): mu_s = mu_k = mu;
#: a W x (H_base + H_block) square lattice of spacing d (base 3 rows, block 4); the block's own
#: weight under g is the normal force; u0 = ``ratio`` x the stick displacement estimated by
#: :func:`cycle_stiffness_estimate`; the drive's speed V = ``delta`` mu N / Z (Z: the block's
#: shear-wave impedance, see :func:`friction_cycle_run`)
CYCLE = dict(mu=0.4, W=0.08, H_base=0.012, H_block=0.012, d=0.004, g=9.81, ratio=8.0, delta=0.01)


def cycle_block_scene(u0, mu=CYCLE["mu"], g=CYCLE["g"], W=CYCLE["W"], H_base=CYCLE["H_base"],
                      H_block=CYCLE["H_block"], d=CYCLE["d"], quarter=1e-3, cycles=1, hold=2e-4, surface="closed",
                      damping=0.7):
    """A block (``block``, y >= H_base) on a base (``base``, fixed at its bottom) across an unlinked
    Coulomb interface (mu_s = mu_k = ``mu``), pressed by its own weight under gravity (0, -g), its
    top driven tangentially by ux = u0 f(t) (uy free): f holds 0 for ``hold`` s (the block settles
    on the base), ramps to 1 over ``quarter`` s, then cycles 1 -> -1 -> 1 ``cycles`` times (each leg
    2 ``quarter``). Square lattice of spacing ``d``, the interface between two rows; local damping
    ``damping``; ``surface``: dem.surface ("closed": the elements next to the interface get slaved
    rotations, see :func:`friction_cycle_run`)."""
    from scene.scene import scene_from_dict

    mat = dict(rho=RHO, E=E, nu=NU)
    prog = [["hold", hold], ["ramp", quarter, 1.0]]
    for _ in range(cycles):
        prog += [["ramp", 2 * quarter, -1.0], ["ramp", 2 * quarter, 1.0]]
    return scene_from_dict({
        "scene": {"name": "friction-cycle"},
        "physics": {"plane": "strain", "fracture": True, "gravity": [0.0, -g]},
        "materials": [dict(name="base", **mat), dict(name="block", **mat)],
        "interfaces": [{"materials": ["base", "block"], "state": "unlinked",
                        "friction": {"law": "coulomb", "mu_static": mu, "mu_kinetic": mu}}],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": W, "y1": H_base + H_block, "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "rectangle", "x0": 0.0, "y0": H_base,
                     "x1": W, "y1": H_base + H_block}],
        "bc": [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "displacement", "ux": u0}],
        "loading": {"programme": prog},
        "dem": {"packing": "square", "spacing": d, "damping": "local", "damping_coefficient": damping,
                "settle": False, "surface": surface},
    })


def cycle_stiffness_estimate(sim):
    """The block's weight N (the DEM's masses times g) and a series estimate of the stick
    stiffness seen at the driven top (N/m, used only to size u0): the interface pairs' tangential
    springs (sum of S k a, the pair law's) in series with the simple shear of base and block,
    (H_base + H_block) / (G W t)."""
    from dem.model import BC_A, BC_ST
    from dem.state import LINKED

    sc, m = sim.scene, sim.model
    blk = m.mat_id == sc.material_index("block")
    N = float((1.0 / m.inv_m[blk]).sum()) * float(-sim.gravity[1])
    unl = sim.state.status != LINKED
    k_c = float(np.sum(m.bcon[unl, BC_ST].astype(float) * m.shear_scale * m.bcon[unl, BC_A].astype(float)))
    x0, y0, x1, y1 = sc.geometry.bbox
    mat = sc.materials[0]
    return N, 1.0 / (1.0 / k_c + (y1 - y0) / (mat.G * (x1 - x0) * sc.physics.thickness))


def friction_cycle_run(cycles=1, mu=CYCLE["mu"], ratio=CYCLE["ratio"], delta=CYCLE["delta"], chunk=20,
                       surface="closed", **kw):
    """The cyclic tangential loop (acceptance 5): :func:`cycle_block_scene` driven through
    +-u0, u0 = ``ratio`` mu N / k (k: :func:`cycle_stiffness_estimate`), at the speed V = u0 /
    quarter = ``delta`` mu N / Z, Z = rho c_s W t the block's shear-wave impedance: a reversal of
    the drive launches a shear wave of force Z (2V), so ``delta`` bounds the dynamic part of the
    measured force relative to the sliding force. Samples every ``chunk`` steps the driven
    displacement u, the top's tangential reaction F (the force the drive applies), the number of
    interface pairs that slip, the sum of their normal forces, and the running friction
    dissipation, slip, recorded local damping and the energy account's residual
    (``advance(track_work=True)``). Returns the samples as arrays with the scalars (N, u0, the
    estimate k_est, the quarter duration, the reversal times) and ``sim``.

    ``surface`` = "closed" (:mod:`dem.surface`): the elements next to the interface (bonded to the
    other material) get slaved rotations. With the paper's "bonded" surface the square lattice's
    rotations have a zero-energy mode (neighbours counter-rotating like gears: a bond's relative
    shear -q (theta_i + theta_j) vanishes) and, the two bodies' patterns free to shift against
    each other, every other interface pair rolls instead of slipping: measured, the pairs stick and
    slip alternately (121212...), the rotations grow (5e-4 rad, +-7 rad/s) and the block slides at
    0.94-0.97 mu N."""
    from dem.fracture import energies, touching
    from dem.simulation import Simulation
    from dem.state import LINKED, SLIP

    sc0 = cycle_block_scene(1.0, mu=mu, surface=surface, **kw)
    N, k_est = cycle_stiffness_estimate(Simulation(sc0))
    u0 = ratio * mu * N / k_est
    x0, y0, x1, y1 = sc0.geometry.bbox
    mat = sc0.materials[0]
    c_s = math.sqrt(mat.G / mat.rho)
    Z = mat.rho * c_s * (x1 - x0) * sc0.physics.thickness
    quarter = Z * u0 / (delta * mu * N)
    sc = cycle_block_scene(u0, mu=mu, surface=surface, quarter=quarter, cycles=cycles, **kw)
    sim = Simulation(sc)
    unl = sim.state.status != LINKED
    rows = []
    t_end = sc.loading.duration
    while sim.state.t < t_end - 0.5 * sim.dt:
        n = max(1, min(chunk, int(round((t_end - sim.state.t) / sim.dt))))
        sim.advance(n, track_work=True)
        e, b = energies(sim), sim.energy_balance()
        rows.append((sim.state.t, sim.load_factor() * u0, sim.reaction("top")[0],
                     float(np.sum(sim.state.status[unl] == SLIP)), -float(touching(sim)["normal"].sum()),
                     e["friction"], e["slip"], b["damping"], b["residual"]))
    a = np.array(rows)
    return dict(t=a[:, 0], u=a[:, 1], F=a[:, 2], slipping=a[:, 3], normal=a[:, 4], friction=a[:, 5], slip=a[:, 6],
                damping=a[:, 7], residual=a[:, 8], N=N, u0=u0, k_est=k_est, quarter=quarter, mu=mu,
                n_pairs=int(unl.sum()), reversals=np.asarray(sc.loading.times[2:], float),
                transit=kw.get("H_block", CYCLE["H_block"]) / c_s, sim=sim)


def stick_slope(run, k):
    """The stick stiffness (N/m) after the reversal at ``run["reversals"][k]``: the least-squares
    slope dF/du through the samples from the first at which no interface pair slips (the reversal
    reaches the interface as a shear wave, H_block / c_s later) until F has changed by mu N since
    the reversal (half the 2 mu N it changes before sliding the other way: an ideal spring-slider's
    branch is straight over all of it). Also returns the delay from the reversal to that first
    sample over the block's shear-wave transit, and the largest number of pairs slipping at the
    fitted samples (measured 1: the pair at the block's end that the drive's moment unloads slips
    on, 2/3 of the steps of the branch)."""
    t, u, F, sl = run["t"], run["u"], run["F"], run["slipping"]
    i0 = int(np.argmin(np.abs(t - run["reversals"][k])))
    i1 = i0 + 1
    while i1 < len(F) and abs(F[i1] - F[i0]) <= run["mu"] * run["N"]:
        i1 += 1
    i_s = i0 + 1 + int(np.argmax(sl[i0 + 1:i1] == 0))
    return (float(np.polyfit(u[i_s:i1], F[i_s:i1], 1)[0]), (t[i_s] - t[i0]) / run["transit"],
            int(sl[i_s:i1].max()))


def friction_cycle_metrics(run, mu=None):
    """``friction-block``'s ``cycle.*`` metrics of the last full cycle of ``run`` (from the last
    but one reversal, at +u0, back to +u0): the loop area A (the closed integral of F du,
    trapezoids over the samples: the drive's work) against 4 mu N (u0 - mu N / k_t) with k_t the
    mean of the stick slopes after the cycle's two reversals (:func:`stick_slope`; ``mu``: the
    closed form's, default the run's: a wrong one shows that the check can fail); the friction
    dissipation over the cycle (:func:`dem.fracture.energies`) against A and against mu N times
    the cycle's slip (the interface pairs' mean accumulated slip); that slip against the
    spring-slider's 4 (u0 - mu N / k_t); the recorded local-damping dissipation and the energy
    account's residual relative to A; the sum of the pairs' normal forces against N (largest
    deviation); the peak |F| / mu N; the areas of all full cycles (spread)."""
    mu_run, N, u0 = run["mu"], run["N"], run["u0"]
    mu = mu_run if mu is None else mu
    t, u, F = run["t"], run["u"], run["F"]
    rev = run["reversals"]
    n_cyc = (len(rev) - 1) // 2

    def at(x, tt):
        return float(np.interp(tt, t, x))

    areas = []
    for c in range(n_cyc):
        s = (t >= rev[2 * c] - 1e-12) & (t <= rev[2 * c + 2] + 1e-12)
        areas.append(float(np.sum(0.5 * (F[s][1:] + F[s][:-1]) * np.diff(u[s]))))
    ta, tb = rev[-3], rev[-1]
    area = areas[-1]
    (k1, d1, n1), (k2, d2, n2) = stick_slope(run, len(rev) - 3), stick_slope(run, len(rev) - 2)
    k_t = 0.5 * (k1 + k2)
    closed = 4.0 * mu * N * (u0 - mu * N / k_t)
    fric = at(run["friction"], tb) - at(run["friction"], ta)
    slip = (at(run["slip"], tb) - at(run["slip"], ta)) / run["n_pairs"]
    s = (t >= ta - 1e-12) & (t <= tb + 1e-12)
    return {"cycle.loop_area_err": area / closed - 1.0,
            "cycle.dissipation_err": fric / (mu_run * N * slip) - 1.0,
            "cycle.dissipation_vs_area": fric / area - 1.0,
            "cycle.slip_vs_spring_slider": slip / (4.0 * (u0 - mu_run * N / k_t)) - 1.0,
            "cycle.k_t": k_t, "cycle.k_t_branch_diff": abs(k1 / k2 - 1.0), "cycle.k_t_estimate": run["k_est"],
            "cycle.fit_slipping": float(max(n1, n2)), "cycle.stick_delay_transits": max(d1, d2),
            "cycle.u0_over_stick": u0 * k_t / (mu_run * N),
            "cycle.loop_area": area, "cycle.closed_form": closed,
            "cycle.damping_over_area": (at(run["damping"], tb) - at(run["damping"], ta)) / area,
            "cycle.residual_over_area": (at(run["residual"], tb) - at(run["residual"], ta)) / area,
            "cycle.normal_force_err": float(np.abs(run["normal"][s] / N - 1.0).max()),
            "cycle.peak_force_over_muN": float(np.abs(F[s]).max() / (mu_run * N)),
            "cycle.repeat_spread": float((max(areas) - min(areas)) / area), "cycle.cycles": float(n_cyc),
            "cycle.steps": float(run["sim"].state.step)}


def _friction_block(size):
    import time

    t0 = time.perf_counter()
    slide = incline_run(35.0)
    stick = incline_run(20.0)
    launched = {th: incline_run(th, v0=LAUNCH["v0"], contact_shape="cells") for th in LAUNCH["theta"]}
    t_incline = time.perf_counter() - t0
    m = {"slide.accel_err": abs(slide["a_fit"] / slide["a_exact"] - 1.0),
         "slide.dissipation_err": abs(slide["friction"] / slide["mu_N_slip"] - 1.0),
         "slide.spin_over_slide": slide["spin_speed"] / slide["v_end"],
         **{f"slide.shortfall_{k}": v for k, v in slide["friction_shortfall"].items()},
         "stick.motion": abs(stick["x"][-1]) / stick["free_slide"],
         "slide.pairs_apart": float(slide["apart"]), "incline_wall_s": t_incline}
    for th, r in launched.items():
        k = f"launch{th:g}"
        m.update({f"{k}.accel_err": r["a_fit"] / r["a_exact"] - 1.0,
                  f"{k}.dissipation_ratio": r["friction"] / r["mu_N_slip"],
                  f"{k}.spin_over_slide": r["spin_speed"] / r["v_end"], f"{k}.pairs_apart": float(r["apart"]),
                  f"{k}.shortfall_total": r["friction_shortfall"]["total"]})
    errs = ", ".join(f"{m[f'launch{th:g}.accel_err']:+.2e}" for th in launched)
    phase(f"launched block's acceleration error {errs} (35, 50 deg; from rest {m['slide.accel_err']:.2e}), "
          f"stick motion {m['stick.motion']:.1e}")
    t0 = time.perf_counter()
    cyc = friction_cycle_run(cycles={"tiny": 1, "quick": 2, "full": 3}[size])
    m.update(friction_cycle_metrics(cyc))
    m["cycle.wall_s"] = time.perf_counter() - t0
    phase(f"loop area {m['cycle.loop_area_err']:+.2e} against 4 mu N (u0 - mu N / k_t), friction "
          f"{m['cycle.dissipation_err']:+.2e} against mu N slip")
    return dict(metrics=m, arrays=dict(t=slide["t"], x_slide=slide["x"], x_stick=stick["x"], cycle_t=cyc["t"],
                                       cycle_u=cyc["u"], cycle_F=cyc["F"],
                                       **{f"x_launch{th:g}": r["x"] for th, r in launched.items()}),
                params=dict(mu_static=0.6, mu_kinetic=0.4, theta_slide=35.0, theta_stick=20.0, packing="square",
                            launch=dict(LAUNCH, contact_shape="cells"),
                            cycle=dict(CYCLE, u0=cyc["u0"], N=cyc["N"], quarter_s=cyc["quarter"], surface="closed",
                                       damping="local 0.7", dt=cyc["sim"].dt)),
                notes=["launch35.*, launch50.*: the block launched down the incline at v0 = 0.1 m/s after settling "
                       "(dem.contact_shape = cells), so every touching pair slips forward from the start: its "
                       "acceleration against g (sin - mu_k cos) (gated, 1/128). It chatters too (its pairs are apart "
                       "most of the time, *.pairs_apart: all of them at times), but the normal impulse is the weight's "
                       "and each touching pair carries mu_k of it; the friction dissipates less than mu_k N times the "
                       "block's slip (*.dissipation_ratio: the rest feeds the vibration, which grows)",
                       "slide.* (recorded, not gated): the block from rest slides too fast. It slides slowly (mm/s) "
                       "while its interface elements spin and vibrate (slide.spin_over_slide: the contact point's "
                       "speed from the spin, rms, against the block's speed at the end), so pairs stick and slip "
                       "backwards: their friction falls short of mu_k times their normal force "
                       "(slide.shortfall_total, of which _sticking and _backward; launched: 0); the vibration grows "
                       "because steady sliding of the "
                       "undamped elastic block with Coulomb friction is unstable (benchmarks/incline_study.py: the "
                       "pairs come apart at the same time at dt, dt/2, dt/4 and at d = 8, 4, 2 mm, later at smaller "
                       "mu, never without friction)",
                       "stick.motion: the block's displacement over the run relative to a frictionless block's "
                       "(elastic deformation only when it sticks)",
                       "cycle.*: the block's top driven through +-u0 (u0 = 8 mu N / k, k a series estimate) under its "
                       "own weight N, mu_s = mu_k = 0.4, square lattice, dem.surface = closed (the paper's bonded "
                       "surface lets the interface elements counter-rotate like gears: every other pair rolls and the "
                       "block slides at 0.94-0.97 mu N); the last full cycle's loop area (the drive's work) against "
                       "4 mu N (u0 - mu N / k_t), k_t the measured stick slope F/u after each reversal (the series "
                       "stiffness of base, interface pairs and block), fitted from the first sample at which no pair "
                       "slips (cycle.stick_delay_transits after the reversal, in shear-wave transits of the block) "
                       "until F has changed by mu N; one pair, at the block's end, slips on through the branch "
                       "(cycle.fit_slipping = 1: partial slip where the drive's moment unloads the interface); the "
                       "loop's corners are rounded by that progressive slip, so the area is below the closed form by "
                       "about 0.04 u_stick / u0 (measured -1.1 / -0.46 / -0.22 % at u0 = 4 / 8 / 16 u_stick; "
                       "-0.52 / -0.46 / -0.32 % at delta = 0.005 / 0.01 / 0.02)",
                       "cycle.dissipation_err: friction dissipation over the cycle against mu N times the pairs' mean "
                       "slip; cycle.damping_over_area, cycle.residual_over_area: the local damping's dissipation and "
                       "the energy account's residual over the cycle, relative to the loop area (measured 1.9e-4 "
                       "and -9e-6; 1 % and -1 % before the element pass stopped counting damping on rotations that "
                       "dem.surface slaves); the loop area equals the friction dissipation "
                       "(cycle.dissipation_vs_area)"])


#: the launched block of ``friction-block`` (:func:`incline_run` ``v0``): its speed (m/s) and the angles (deg)
LAUNCH = dict(v0=0.1, theta=(35.0, 50.0))


#: the launched block's acceleration is gated (measured: -0.13 % to +0.12 % at 35 degrees and +0.00 / +0.05 % at
#: 50, over dt, dt/2, dt/4, d = 8, 4, 2 mm, v0 = 0.03, 0.1, 0.3 m/s and 2 or 10 ms: python -m
#: benchmarks.incline_study --launched; tests/test_dem_fracture.py runs three of them).
#: The sliding metrics from rest are recorded, not gated (measured: acceleration 27 % high, friction dissipation
#: 0.77 x mu_k N slip, the pairs' friction 15 % short of mu_k times their normal force, 3.6 % from pairs that stick
#: and 11.6 % from pairs that slip backwards, the contacts apart part of the time: up to all 21; not a time-step
#: error: +12.3 / +6.0 / +2.7 / +3.7 / +4.5 % at dt / 1 .. 16 with mu 0.4; tests/test_dem_fracture.py holds it as
#: a strict xfail; the chatter's cause, measured: the undamped elastic problem with Coulomb friction is unstable,
#: benchmarks/incline_study.py). The cyclic loop (the issue's 2 %, the friction's 1 %): measured -0.47 % (loop
#: area), -0.08 % (friction against mu N slip), +1.4e-4 (friction against the loop area), k_t 8.0e10 N/m (the
#: estimate 8.6e10), see the notes
FRICTION_TOL = {"stick.motion": ("<=", 1e-3),
                "launch35.accel_err": ("in", (-1 / 128, 1 / 128)),
                "launch50.accel_err": ("in", (-1 / 128, 1 / 128)),
                "cycle.loop_area_err": ("in", (-0.02, 0.02)),
                "cycle.dissipation_err": ("in", (-0.01, 0.01)),
                "cycle.dissipation_vs_area": ("in", (-0.01, 0.01)),
                "cycle.normal_force_err": ("<=", 0.01)}

register(Case("friction-block", "a block on a base across an unlinked Coulomb interface on an incline: sticks for "
              "tan(theta) < mu_s, slides at g (sin - mu_k cos) above; friction dissipation mu_k N slip; driven "
              "tangentially through +-u0 under its weight N: loop area 4 mu N (u0 - mu N / k_t)",
              _friction_block, FRICTION_TOL, dict(tiny=10, quick=15, full=20)))


# ----------------------------------------------------------------------------- hole-initiation
#: the plate of ``hole-initiation``: a full plate W x H with a central hole of radius R (m), brittle HMH
#: (sigma_c, Pa); the top grip moves by U0 f(t) (U0: the mean stress S0 = E U0 / H at f = 1, plane stress)
HOLE = dict(W=0.6, H=0.6, R=0.1, sigma_c=30e6, S0=10e6)
#: R / d per size and the FEM mesh size (m)
HOLE_SIZES = {"tiny": (5, 0.02), "quick": (10, 0.01), "full": (20, 0.005)}
#: the one-thread kernel at every size: on the shared 2-core machine the two-thread kernel that
#: "auto" picks above 4096 elements ran the full size (15,000 elements) at 2.8e5 element-steps/s
#: (about 5e6 per second of run at quick, R/d = 10, with the one-thread kernel)
KERNEL = "serial"


def hole_scene(packing="hex", R_over_d=10, h=0.01, programme=(("ramp", 1.0, 1.0),), fracture=True,
               surface="bonded"):
    """The ``hole-initiation`` plate (:data:`HOLE`): plane stress, E = 70 GPa, nu = 0.25, HMH
    sigma_c; rollers on 'bottom' (uy = 0) and 'left' (ux = 0), the 'top' grip displaced by uy = U0 f
    (ux free): without the hole the state is exactly uniaxial (syy = S0 f). ``surface``: dem.surface
    ("closed" on the gated hex-fitted run), local damping 0.7, no settling."""
    from scene.scene import scene_from_dict

    W, H, R = HOLE["W"], HOLE["H"], HOLE["R"]
    u0 = HOLE["S0"] * H / E
    return scene_from_dict({
        "scene": {"name": "hole-initiation"},
        "physics": {"plane": "stress", "fracture": fracture},
        "materials": [dict(name="brittle", rho=RHO, E=E, nu=NU,
                           fracture={"criterion": "hmh", "sigma_c": HOLE["sigma_c"]})],
        "geometry": {"kind": "plate_with_hole", "width": W, "height": H, "radius": R},
        "bc": [{"part": "bottom", "kind": "displacement", "uy": 0.0},
               {"part": "left", "kind": "displacement", "ux": 0.0},
               {"part": "top", "kind": "displacement", "uy": u0}],
        "loading": {"programme": [list(s) for s in programme]},
        "dem": {"packing": packing, "spacing": R / R_over_d, "surface": surface, "damping": "local",
                "damping_coefficient": 0.7, "settle": False},
        "fem": {"order": 2, "mesh_size": h},
    })


def first_layer_points(packing):
    """The points where the DEM evaluates its criterion in the first pair layer at a surface: the
    contact points ``x_i + q_i n`` (reference configuration, n the unit bond vector from i to j) of
    the bonds with at least one surface element (:meth:`dem.packing_base.Packing.surface`).
    ``packing``: a packing or a :class:`dem.simulation.Simulation` (its packing). Returns (points
    (k, 2), bond indices (k,))."""
    packing = getattr(packing, "packing", packing)
    surf = packing.surface()
    b = np.flatnonzero(surf[packing.bi] | surf[packing.bj])
    return bond_points(packing)[b], b


def bond_points(packing):
    """The contact points ``x_i + q_i n`` of all bonds (reference configuration), (B, 2)."""
    dx = packing.bond_vectors()
    n = dx / np.linalg.norm(dx, axis=1)[:, None]
    return packing.x[packing.bi] + packing.qi[:, None] * n


def pair_ratio(sim, crit):
    """The criterion ratio of every bond's pair stress tensor (23) now (:func:`dem.fracture.pair_stress`,
    as the kernels evaluate it, with the element stresses of this step), (B,)."""
    from dem.fracture import pair_stress, to_global

    g = to_global(pair_stress(sim), sim.state.bf[:, :2])      # sxx, syy, szz, sxy
    return np.asarray(crit.value(g[:, 0], g[:, 1], g[:, 2], g[:, 3]), float)


def crack_branches(packing, bonds, min_bonds=3):
    """The broken bonds ``bonds`` grouped into cracks: bonds that share an element belong to the
    same crack (connected components of the elements joined by broken bonds). Returns a list of
    bond-index arrays (into ``bonds``' order) of the cracks with at least ``min_bonds`` bonds,
    largest first."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    b = np.asarray(bonds, int)
    if len(b) == 0:
        return []
    i, j = packing.bi[b], packing.bj[b]
    g = sp.coo_matrix((np.ones(len(b)), (i, j)), shape=(packing.n, packing.n))
    _, lab = connected_components(g, directed=False)
    comp = lab[i]
    out = [np.flatnonzero(comp == c) for c in np.unique(comp)]
    return sorted([k for k in out if len(k) >= min_bonds], key=len, reverse=True)


def crack_axis(x, y):
    """The angle (deg, in (-90, 90]) of the principal (major) axis of the points (x, y) against
    the x axis, and the ratio of the minor to the major standard deviation (0: on a line)."""
    p = np.column_stack([x, y]) - np.array([np.mean(x), np.mean(y)])
    w, v = np.linalg.eigh(p.T @ p / max(len(p), 1))
    ax = v[:, 1]
    ang = math.degrees(math.atan2(ax[1], ax[0]))
    ang = (ang + 90.0) % 180.0 - 90.0
    return (90.0 if ang == -90.0 else ang), float(math.sqrt(max(w[0], 0.0) / max(w[1], 1e-300)))


def slow_ramp(transit, lam, pre, slow_transits, top):
    """The loading programme of the first-break cases: a ramp to ``pre`` lam over 10 transits, a
    hold of 10, then lam per ``slow_transits`` transits up to ``top`` lam."""
    return (("ramp", 10 * transit, pre * lam), ("hold", 10 * transit),
            ("ramp", slow_transits * transit * (top - pre), top * lam))


def load_past_first_break(sim, crit, lam, pre, t_hold, chunk, done, label):
    """Run ``sim`` on its :func:`slow_ramp` programme in chunks of ``chunk`` steps (the first
    chunks end exactly at ``t_hold``, the end of the hold at ``pre`` lam) until, after the first
    break, ``done(sim, lam_dem)`` is true, or the programme ends. Returns (lam_dem, the
    programme's factor at the first break (None: nothing broke); snap, the DEM's criterion ratio
    per bond at the end of the hold scaled to unit load (:func:`pair_ratio`), or None)."""
    from dem.state import BR_T

    t_first, lam_dem, snap = None, None, None
    t_end = sim.scene.loading.duration
    while sim.state.t < t_end - 0.5 * sim.dt:
        sim.advance(max(1, min(chunk, int(math.ceil((t_hold - sim.state.t) / sim.dt - 1e-9))))
                    if snap is None else chunk)
        if snap is None and sim.state.t >= t_hold - 0.5 * sim.dt:
            snap = pair_ratio(sim, crit) / (pre * lam)      # the DEM's ratio per bond at unit load
        brk = sim.state.brk[:, BR_T] >= 0.0
        if t_first is None and brk.any():
            t_first = float(sim.state.brk[brk, BR_T].min())
            lam_dem = sim.load_factor(t_first)
            phase(f"{label}: first break at f = {lam_dem:.4g} (FEM {lam:.4g})")
        if t_first is not None and done(sim, lam_dem):
            break
    return lam_dem, snap


def hole_run(packing="hex", R_over_d=10, h=0.01, slow_transits=200.0, pre=0.5, post=0.15, n_crack=None,
             chunk=50, res=None, surface="bonded"):
    """The DEM's first break and crack path against the FEM's prediction.

    The FEM (the unbroken elastic plate at f = 1) predicts the first-break factor ``lam_fem`` at
    the DEM's first-layer contact points (:func:`first_layer_points`, :func:`coupling.initiation_factor`
    with HMH). The DEM is then loaded quasi-statically: a ramp to ``pre`` lam_fem over 10 P-wave
    transits of the plate (H / c_p), a hold of 10 transits, then a slow ramp at lam_fem / ``slow_transits``
    per transit; the first break's time gives the DEM's factor ``lam_dem`` (the programme's factor
    then). Loading goes on to (1 + ``post``) max(lam_dem, lam_fem) (a DEM that breaks early, e.g. a
    surface cell in shear, still reaches the load at which the FEM expects the crack), or until
    ``n_crack`` bonds (default 2 R / d) are broken; each crack's direction is the principal axis of
    its broken bonds' contact points (:func:`crack_branches`)."""
    import fem
    from coupling import initiation_factor
    from dem.fracture import cracks
    from dem.packing import make_packing
    from dem.simulation import Simulation
    from dem.state import BR_T

    sc0 = hole_scene(packing, R_over_d, h, surface=surface)
    if res is None:
        res = fem.solve(sc0)
    pk = make_packing(sc0)
    pts, fb = first_layer_points(pk)
    crit = sc0.materials[0].fracture.criterion
    ini = initiation_factor(res, crit, pts)
    ini_all = initiation_factor(res, crit, bond_points(pk))   # every bond (recorded)
    lam = ini.factor
    mat = sc0.materials[0]
    transit = HOLE["H"] / math.sqrt(mat.p_wave_modulus("stress") / mat.rho)
    sc = hole_scene(packing, R_over_d, h, slow_ramp(transit, lam, pre, slow_transits, 1.6), surface=surface)
    sim = Simulation(sc, packing=pk, kernel=KERNEL)
    n_crack = n_crack or int(round(2 * R_over_d))

    def done(sim, lam_dem):
        return (sim.load_factor() >= (1 + post) * max(lam_dem, lam)
                or np.sum(sim.state.brk[:, BR_T] >= 0.0) >= n_crack)

    lam_dem, snap = load_past_first_break(sim, crit, lam, pre, 20 * transit, chunk, done,
                                          f"{packing} R/d {R_over_d}")
    c = cracks(sim)
    out = dict(sim=sim, res=res, ini=ini, ini_all=ini_all, lam_fem=lam, lam_dem=lam_dem, cracks=c,
               first_layer_bonds=fb, transit=transit, dem_ratio=snap, R_over_d=R_over_d)
    if snap is not None:   # the DEM's own static prediction at the end of the hold (no break yet)
        kb = int(np.argmax(snap))
        out.update(lam_dem_static=float(1.0 / snap[kb]), static_bond=kb, static_point=bond_points(sim.packing)[kb],
                   static_ratio_at_fem_point=float(snap[fb[ini.index]] / ini.ratio[ini.index]))
    if lam_dem is None:
        return out
    k0 = int(c["bond"][0])
    xb = bond_points(sim.packing)[k0]
    out["first_bond_in_layer"] = bool(np.isin(k0, fb))
    out["first_point"] = xb
    out["first_point_fem_factor"] = float(ini_all.factors()[k0])   # (the FEM at bond k0's point, as evaluated)
    ang, flat = crack_axis(c["x"], c["y"])
    out.update(crack_angle=ang, crack_flatness=flat, n_broken=len(c["bond"]))
    # each crack (connected broken bonds, >= 3) on its own: the principal axis of all its bonds, of
    # those farther than 2 d from the hole's edge (where it grows, past the surface cells), and the
    # direction from its point nearest the hole's centre to its farthest (the tip)
    r = np.hypot(c["x"], c["y"])
    far = r > HOLE["R"] + 2.0 * HOLE["R"] / R_over_d
    out["branches"] = []
    for k in crack_branches(sim.packing, c["bond"]):
        kf = k[far[k]]
        a, b = k[np.argmin(r[k])], k[np.argmax(r[k])]
        out["branches"].append(dict(
            n=len(k), n_far=len(kf), angle=crack_axis(c["x"][k], c["y"][k])[0],
            angle_far=crack_axis(c["x"][kf], c["y"][kf])[0] if len(kf) >= 3 else math.nan,
            angle_tip=math.degrees(math.atan2(c["y"][b] - c["y"][a], abs(c["x"][b] - c["x"][a]))),
            length=float(r[b] - r[a]), x=(float(c["x"][k].min()), float(c["x"][k].max())),
            y=float(np.mean(c["y"][k]))))
    tips = {}
    for side, sel in (("right", c["x"] > 0), ("left", c["x"] < 0)):
        if sel.any():
            k = np.flatnonzero(sel)[np.argmax(r[sel])]
            tips[side] = (float(c["x"][k]), float(c["y"][k]))
    out["tips"] = tips
    return out


def hole_metrics(o, prefix):
    """The ``hole-initiation`` metrics of one :func:`hole_run` under ``prefix``."""
    m = {f"{prefix}.lam_fem": o["lam_fem"], f"{prefix}.lam_fem_all_bonds": o["ini_all"].factor}
    if o["lam_dem"] is None:
        return m
    R = HOLE["R"]
    ini = o["ini"]
    br = o["branches"]
    grown = [b for b in br if b["n_far"] >= 3]
    t_ten = o["cracks"]["time"][o["cracks"]["mode"] == 0]     # the tension-mode breaks, in order
    m.update({
        f"{prefix}.lam_dem": o["lam_dem"],
        f"{prefix}.first_break_err": o["lam_dem"] / o["lam_fem"] - 1.0,
        f"{prefix}.first_break_abs_err": abs(o["lam_dem"] / o["lam_fem"] - 1.0),
        f"{prefix}.lam_dem_static": o["lam_dem_static"],
        f"{prefix}.quasi_static_err": abs(o["lam_dem"] / o["lam_dem_static"] - 1.0),
        f"{prefix}.dem_ratio_at_fem_point": o["static_ratio_at_fem_point"],
        f"{prefix}.first_in_layer": float(o["first_bond_in_layer"]),
        f"{prefix}.first_break_depth_over_d": float((np.linalg.norm(o["first_point"]) - R) / (R / o["R_over_d"])),
        f"{prefix}.fem_depth_over_d": float((np.linalg.norm(ini.point) - R) / (R / o["R_over_d"])),
        f"{prefix}.fem_factor_at_dem_first": o["first_point_fem_factor"] / o["lam_fem"],
        f"{prefix}.first_break_angle_deg": math.degrees(math.atan2(o["first_point"][1], abs(o["first_point"][0]))),
        f"{prefix}.fem_angle_deg": math.degrees(math.atan2(ini.point[1], abs(ini.point[0]))),
        f"{prefix}.n_broken": float(o["n_broken"]),
        f"{prefix}.n_cracks": float(len(br)),
        f"{prefix}.crack_angle_all_deg": abs(o["crack_angle"]),
        f"{prefix}.crack_angle_max_deg": max((abs(b["angle_far"]) for b in grown), default=math.inf),
        f"{prefix}.crack_angle_all_bonds_max_deg": max((abs(b["angle"]) for b in br), default=math.inf),
        f"{prefix}.crack_angle_tip_max_deg": max((abs(b["angle_tip"]) for b in br), default=math.inf),
        f"{prefix}.crack_length_max_over_R": max((b["length"] for b in br), default=0.0) / R,
        f"{prefix}.n_tension_breaks": float(np.sum(o["cracks"]["mode"] == 0)),
        f"{prefix}.n_shear_breaks": float(np.sum(o["cracks"]["mode"] == 1)),
        f"{prefix}.first_break_mode": float(o["cracks"]["mode"][0]),
        f"{prefix}.first_tension_break_err": (o["sim"].load_factor(float(t_ten[0])) / o["lam_fem"] - 1.0
                                              if len(t_ten) else math.inf),
        f"{prefix}.load_at_stop": o["sim"].load_factor() / o["lam_dem"],
        f"{prefix}.dem_elements": float(o["sim"].n), f"{prefix}.dem_steps": float(o["sim"].state.step),
    })
    return m


#: the runs of ``hole-initiation``: (packing, dem.surface); the first is gated, the second (the
#: paper's bonded surface on a staircase hole) recorded
HOLE_RUNS = (("hex-fitted", "closed"), ("hex", "bonded"))
HOLE_PACKINGS = tuple(pk for pk, _ in HOLE_RUNS)


def _hole_initiation(size):
    import time

    import fem

    rd, h = HOLE_SIZES[size]
    t0 = time.perf_counter()
    res = fem.solve(hole_scene(R_over_d=rd, h=h))
    t_fem = time.perf_counter() - t0
    phase(f"FEM h = {h:g} m in {t_fem:.1f} s")
    metrics, arrays, params = {"fem_wall_s": t_fem}, {}, {}
    for pk, surf in HOLE_RUNS:
        t0 = time.perf_counter()
        o = hole_run(pk, rd, h, res=res, surface=surf)
        metrics.update(hole_metrics(o, pk))
        metrics[f"{pk}.dem_wall_s"] = time.perf_counter() - t0
        c = o["cracks"]
        arrays.update({f"{pk}_crack_x": c["x"], f"{pk}_crack_y": c["y"], f"{pk}_crack_t": c["time"],
                       f"{pk}_crack_mode": c["mode"], f"{pk}_fem_ratio": o["ini"].ratio,
                       f"{pk}_layer_points": bond_points(o["sim"].packing)[o["first_layer_bonds"]]})
        if o["dem_ratio"] is not None:
            arrays[f"{pk}_dem_ratio"] = o["dem_ratio"][o["first_layer_bonds"]]
        params[pk] = dict(surface=surf, spacing=HOLE["R"] / rd, dt=o["sim"].dt, transit_s=o["transit"],
                          programme=list(zip(o["sim"].prog_t.tolist(), o["sim"].prog_f.tolist())))
        phase(f"{pk} ({surf}): first break {metrics.get(f'{pk}.first_break_err', math.nan):+.4f} against the FEM, "
              f"cracks {metrics.get(f'{pk}.crack_angle_max_deg', math.nan):.2f} deg off x")
    params.update(HOLE, R_over_d=rd, mesh_size=h, E=E, nu=NU, rho=RHO, plane="stress", criterion="hmh",
                  load="top grip uy = U0 f, rollers bottom (uy) and left (ux)")
    return dict(metrics=metrics, arrays=arrays, params=params, notes=[
        "hex-fitted runs dem.surface = closed (gated); hex the paper's bonded surface on a staircase hole "
        "(recorded: its first break is 10-14 % off the FEM at R/d = 10-20, docs/verification.md)",
        "lam: the load factor (top grip displacement over U0 = S0 H / E, S0 = 10 MPa); lam_fem: the FEM's "
        "first-break factor at the DEM's first-layer bond contact points (coupling.initiation_factor, element "
        "stress, HMH); lam_dem: the programme's factor at the DEM's first break (State.brk BR_T)",
        "lam_dem_static: 1 / the largest HMH ratio of the DEM's pair tensors at the end of the hold at 0.5 lam_fem "
        "(linear scaling); quasi_static_err compares it with the dynamic first break (the ramp's lag)",
        "dem_ratio_at_fem_point: the DEM's pair-tensor ratio at the FEM's critical bond over the FEM's ratio "
        "there (1: the DEM's surface stress is right where the FEM says it breaks)",
        "crack_angle_max_deg (gated): the largest angle between the x axis (perpendicular to the load) and the "
        "principal axis of each crack's broken bonds farther than 2 d from the hole's edge (cracks: broken bonds "
        "joined through shared elements, >= 3 bonds there; inf: no crack grew that far); recorded: the same over "
        "all its bonds (crack_angle_all_bonds_max_deg, the surface cells' shear breaks included), from its point "
        "nearest the hole to its tip (crack_angle_tip_max_deg), and over every broken bond (crack_angle_all_deg)",
        "first_break_mode: 0 tension, 1 shear, 2 compression-shear (dem.fracture.MODES); first_tension_break_err: "
        "the factor at the first tension-mode break against lam_fem (after any shear breaks before it)"])


#: the issue's acceptance on the closed-surface run: the first break within 5 % of the FEM's
#: prediction; on both runs the cracks perpendicular to the load within 10 degrees and the run's own
#: check that the ramp was slow enough (the dynamic first break against the DEM's static prediction
#: from the hold). The 5 % is gated at quick and full size (tiny records it); the bonded run's
#: first-break error is recorded only
HOLE_TOL = {"hex-fitted.first_break_abs_err": ("<=", 0.05),
            **{f"{pk}.crack_angle_max_deg": ("<=", 10.0) for pk in HOLE_PACKINGS},
            **{f"{pk}.quasi_static_err": ("<=", 0.005) for pk in HOLE_PACKINGS}}

register(Case("hole-initiation", "plate with a hole in tension, brittle HMH, closed surface on hex-fitted (gated) and "
              "bonded on hex (recorded): the DEM's first-break load against the FEM's prediction at the DEM's "
              "first-layer bonds, and the crack direction", _hole_initiation, HOLE_TOL,
              dict(tiny=5, quick=20, full=300), ungated={"tiny": ("hex-fitted.first_break_abs_err",)}))
