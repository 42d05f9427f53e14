"""The ``brazilian`` verification case (issue 13, item 3): a disc split across a loaded diameter.

A disc of diameter D (plane stress) is pressed between two loading strips: a uniform radial
pressure p on the arcs within ``ALPHA`` degrees of the top and bottom, ramped slowly. Four pins of
``BETA`` degrees hold the rigid-body motions where the symmetric solution leaves the boundary still
(ux = 0 at the top and bottom, uy = 0 at the sides), so the field is that of Hondros (1959): at the
centre

    sxx = (2 p / pi) (sin 2a - a),   syy = -(2 p / pi) (sin 2a + a)      (a = ALPHA in radians),

which the FEM must reproduce (``fem_centre_err``). The rock is brittle Mohr-Coulomb with a tension
cut-off: the tension across the loaded diameter breaks the first bond near the centre, and the
crack runs along that diameter.

Measured: the DEM's first-break load against the FEM's prediction at the DEM's bond contact points
(:func:`coupling.initiation_factor`), the peak load P (the load when the crack has split the disc,
or the largest load reached) and the splitting strength 2 P / (pi D t) against the tension cut-off,
the fraction of broken bonds within 0.1 D of the loaded diameter, at D/d = 20, 40 and 80.
"""
from __future__ import annotations

import math

import numpy as np

from . import cases_fracture as _F  # (attributes read at run time: whichever of the two is imported first)
from .registry import Case, phase, register

#: the disc (m), the strip and pin half-angles (deg), the rock (Pa, kg/m^3) and its strength:
#: UCS = 2 c cos(phi) / (1 - sin(phi)) = 69 MPa, 14 x the tension cut-off
DISC = dict(D=0.1, ALPHA=10.0, BETA=6.0, GAMMA=3.5, E=30e9, NU=0.25, RHO=2500.0, cohesion=20e6, friction_angle=30.0,
            tension=5e6)
#: the resolutions D / d run per size, and the FEM mesh size as a fraction of D
SIZES = {"tiny": (20,), "quick": (20, 40), "full": (20, 40, 80)}
MESH = 1.0 / 80.0
#: the load factor multiplies the strip pressure P0 (Pa); f = 1 is far below breaking
P0 = 1e6


def arcs(alpha=DISC["ALPHA"], beta=DISC["BETA"], gamma=DISC["GAMMA"]):
    """The disc's named boundary arcs (``geometry.arcs``, degrees): the side pins (2 beta wide), the
    loading strips (``top_*``, ``bottom_*``, 2 alpha wide, with their pins 2 gamma wide) and the free
    arcs."""
    a, b, g = alpha, beta, gamma
    return [["right_pin", -b, b], ["upper_right", b, 90 - a], ["top_r", 90 - a, 90 - g], ["top_pin", 90 - g, 90 + g],
            ["top_l", 90 + g, 90 + a], ["upper_left", 90 + a, 180 - b], ["left_pin", 180 - b, 180 + b],
            ["lower_left", 180 + b, 270 - a], ["bottom_l", 270 - a, 270 - g], ["bottom_pin", 270 - g, 270 + g],
            ["bottom_r", 270 + g, 270 + a], ["lower_right", 270 + a, 360 - b]]


STRIPS = ("top_r", "top_pin", "top_l", "bottom_l", "bottom_pin", "bottom_r")


def brazilian_scene(D_over_d=40, programme=(("ramp", 1.0, 1.0),), mesh=MESH, pins=None, tension=None):
    """The disc (:data:`DISC`) under strip pressure P0 f(t), plane stress, hex-fitted packing with
    the closed surface, local damping 0.7, no settling. ``pins``: (beta, gamma) to replace the pins'
    half-angles (deg); ``tension``: to replace the tension cut-off (Pa)."""
    from scene.scene import scene_from_dict

    D = DISC["D"]
    b, g = pins or (DISC["BETA"], DISC["GAMMA"])
    bcs = [{"part": n, "kind": "pressure", "p": P0} for n in STRIPS]
    bcs += [{"part": "top_pin", "kind": "displacement", "ux": 0.0},
            {"part": "bottom_pin", "kind": "displacement", "ux": 0.0},
            {"part": "right_pin", "kind": "displacement", "uy": 0.0},
            {"part": "left_pin", "kind": "displacement", "uy": 0.0}]
    return scene_from_dict({
        "scene": {"name": "brazilian"},
        "physics": {"plane": "stress", "fracture": True},
        "materials": [dict(name="rock", rho=DISC["RHO"], E=DISC["E"], nu=DISC["NU"],
                           fracture={"criterion": "mohr-coulomb", "cohesion": DISC["cohesion"],
                                     "friction_angle": DISC["friction_angle"],
                                     "tension_cutoff": tension or DISC["tension"]})],
        "geometry": {"kind": "disc", "radius": 0.5 * D, "arcs": arcs(beta=b, gamma=g)},
        "bc": bcs,
        "loading": {"programme": [list(s) for s in programme]},
        "dem": {"packing": "hex-fitted", "spacing": D / D_over_d, "surface": "closed", "damping": "local",
                "damping_coefficient": 0.7, "settle": False},
        "fem": {"order": 2, "mesh_size": mesh * D},
    })


def hondros_centre(p=P0, alpha=DISC["ALPHA"]):
    """Hondros' stresses (sxx, syy) at the centre under strip pressure p over 2 alpha (deg)."""
    a = math.radians(alpha)
    return 2 * p / math.pi * (math.sin(2 * a) - a), -2 * p / math.pi * (math.sin(2 * a) + a)


def strip_force(f, thickness):
    """The resultant P (N) of one strip's pressure P0 f: 2 p R sin(alpha) t."""
    return 2 * P0 * f * 0.5 * DISC["D"] * math.sin(math.radians(DISC["ALPHA"])) * thickness


def split_fraction(c, D):
    """The fraction of the diameter (in y) that the broken bonds within 0.1 D of it span without a
    gap over 0.1 D: a measure of how far the splitting crack has run."""
    y = np.sort(c["y"][np.abs(c["x"]) <= 0.1 * D])
    if len(y) == 0:
        return 0.0
    runs = np.split(y, np.flatnonzero(np.diff(y) > 0.1 * D) + 1)
    return max(float(r[-1] - r[0]) for r in runs) / D


def brazilian_run(D_over_d=40, res=None, slow_transits=200.0, pre=0.5, top=1.6, split=0.8, chunk=50,
                  dem_tension_scale=1.0):
    """The DEM disc loaded quasi-statically to its split, against the FEM's prediction.

    The FEM (the unbroken disc at f = 1) gives ``lam_fem``, the first-break factor at the DEM's
    bond contact points (every bond: the break is inside). The DEM is ramped to ``pre`` lam_fem over
    10 P-wave transits of D, held 10 transits, then ramped at lam_fem / ``slow_transits`` per transit
    until the crack spans ``split`` D (:func:`split_fraction`) or the factor reaches ``top`` lam_fem.
    ``dem_tension_scale``: scales the DEM's tension cut-off only (a deliberately wrong DEM, for the
    tests: its first break moves by that factor against the FEM's prediction)."""
    import fem
    from coupling import initiation_factor
    from dem.fracture import cracks
    from dem.packing import make_packing
    from dem.simulation import Simulation

    D = DISC["D"]
    sc0 = brazilian_scene(D_over_d)
    if res is None:
        res = fem.solve(sc0)
    pk = make_packing(sc0)
    crit = sc0.materials[0].fracture.criterion
    ini = initiation_factor(res, crit, _F.bond_points(pk))
    lam = ini.factor
    mat = sc0.materials[0]
    transit = D / math.sqrt(mat.p_wave_modulus("stress") / mat.rho)
    sc = brazilian_scene(D_over_d, _F.slow_ramp(transit, lam, pre, slow_transits, top),
                         tension=DISC["tension"] * dem_tension_scale)
    sim = Simulation(sc, packing=pk, kernel=_F.KERNEL)
    lam_dem, snap = _F.load_past_first_break(sim, crit, lam, pre, 20 * transit, chunk,
                                             lambda sim, _: split_fraction(cracks(sim), D) >= split,
                                             f"D/d {D_over_d}")
    c = cracks(sim)
    frac = split_fraction(c, D)
    lam_split = sim.load_factor() if frac >= split else None
    out = dict(sim=sim, res=res, ini=ini, lam_fem=lam, lam_dem=lam_dem, lam_split=lam_split, cracks=c,
               transit=transit, D_over_d=D_over_d, split=frac, lam_end=sim.load_factor())
    if snap is not None:
        out["lam_dem_static"] = float(1.0 / snap.max())
    return out


def brazilian_metrics(o, prefix, thickness):
    """The metrics of one :func:`brazilian_run` under ``prefix`` (``d<D/d>``)."""
    D = DISC["D"]
    m = {f"{prefix}.lam_fem": o["lam_fem"], f"{prefix}.dem_elements": float(o["sim"].n),
         f"{prefix}.fem_depth_over_D": float(np.linalg.norm(o["ini"].point) / D)}
    if o["lam_dem"] is None:
        return m
    c = o["cracks"]
    lam_peak = o["lam_split"] if o["lam_split"] is not None else o["lam_end"]
    P = strip_force(lam_peak, thickness)
    near = np.abs(c["x"]) <= 0.1 * D
    xb = np.array([c["x"][0], c["y"][0]])
    br = _F.crack_branches(o["sim"].packing, c["bond"])
    m.update({
        f"{prefix}.lam_dem": o["lam_dem"],
        f"{prefix}.first_break_err": o["lam_dem"] / o["lam_fem"] - 1.0,
        f"{prefix}.first_break_abs_err": abs(o["lam_dem"] / o["lam_fem"] - 1.0),
        f"{prefix}.quasi_static_err": abs(o["lam_dem"] / o["lam_dem_static"] - 1.0),
        f"{prefix}.first_break_r_over_D": float(np.linalg.norm(xb) / D),
        f"{prefix}.first_break_mode": float(c["mode"][0]),
        f"{prefix}.split": float(o["lam_split"] is not None),
        f"{prefix}.split_fraction": o["split"],
        f"{prefix}.peak_over_first": lam_peak / o["lam_dem"],
        f"{prefix}.peak_load_N": P,
        f"{prefix}.splitting_strength_over_tension": 2 * P / (math.pi * D * thickness) / DISC["tension"],
        f"{prefix}.n_broken": float(len(c["bond"])),
        f"{prefix}.near_diameter_fraction": float(np.mean(near)),
        f"{prefix}.n_cracks": float(len(br)),
        f"{prefix}.n_tension_breaks": float(np.sum(c["mode"] == 0)),
        f"{prefix}.dem_steps": float(o["sim"].state.step),
    })
    return m


def _brazilian(size):
    import time

    import fem

    t0 = time.perf_counter()
    sc = brazilian_scene(SIZES[size][0])
    res = fem.solve(sc)
    t_fem = time.perf_counter() - t0
    centre = np.zeros((1, 2))
    sxx, syy = np.asarray(res.stress_at(centre))[0, :2]
    # the reference's own check: Hondros' field, which pins of 0.3 degrees leave (measured: 1e-4)
    nx, ny = np.asarray(fem.solve(brazilian_scene(SIZES[size][0], pins=(0.3, 0.3))).stress_at(centre))[0, :2]
    hx, hy = hondros_centre()
    thickness = sc.physics.thickness
    # the splitting strength at which the centre's sxx reaches the cut-off (Hondros)
    lam_h = DISC["tension"] / hx
    metrics = {"fem_wall_s": t_fem, "fem_centre_sxx_err": nx / hx - 1.0, "fem_centre_syy_err": ny / hy - 1.0,
               "pins_centre_sxx_effect": sxx / nx - 1.0,
               "hondros_splitting_strength_over_tension":
                   2 * strip_force(lam_h, thickness) / (math.pi * DISC["D"] * thickness) / DISC["tension"]}
    phase(f"FEM in {t_fem:.1f} s: centre sxx {nx:.5g} (Hondros {hx:.5g}), syy {ny:.5g} ({hy:.5g}); the pins "
          f"change sxx by {sxx / nx - 1.0:+.4f}")
    arrays, params = {}, {}
    for rd in SIZES[size]:
        t0 = time.perf_counter()
        o = brazilian_run(rd, res=res)
        pre = f"d{rd}"
        metrics.update(brazilian_metrics(o, pre, thickness))
        metrics[f"{pre}.dem_wall_s"] = time.perf_counter() - t0
        c = o["cracks"]
        arrays.update({f"{pre}_crack_x": c["x"], f"{pre}_crack_y": c["y"], f"{pre}_crack_t": c["time"],
                       f"{pre}_crack_mode": c["mode"]})
        params[pre] = dict(spacing=DISC["D"] / rd, dt=o["sim"].dt, transit_s=o["transit"],
                           programme=list(zip(o["sim"].prog_t.tolist(), o["sim"].prog_f.tolist())))
        phase(f"D/d {rd}: first break {metrics.get(f'{pre}.first_break_err', math.nan):+.4f} against the FEM, "
              f"{metrics.get(f'{pre}.near_diameter_fraction', math.nan):.3f} of the bonds near the diameter, "
              f"splitting strength {metrics.get(f'{pre}.splitting_strength_over_tension', math.nan):.4f} x the cut-off")
    params.update(DISC, P0=P0, mesh_size=MESH * DISC["D"], plane="stress", criterion="mohr-coulomb",
                  thickness=thickness, sizes=list(SIZES[size]))
    return dict(metrics=metrics, arrays=arrays, params=params, notes=[
        "load factor f: the strip pressure over P0 = 1 MPa; lam_fem: the FEM's first-break factor at the DEM's "
        "bond contact points (every bond); lam_dem: the factor at the DEM's first break",
        "peak load: the load when the crack within 0.1 D of the loaded diameter spans 0.8 D without a gap of 0.1 D "
        "(split = 1), or the largest load reached (split = 0); P = 2 p R sin(alpha) t, the strip's resultant",
        "splitting_strength_over_tension: 2 P / (pi D t) over the tension cut-off; the flat strips lower the "
        "centre's tension below 2 P / (pi D t) (Hondros), so a disc that splits when the centre reaches the "
        "cut-off gives hondros_splitting_strength_over_tension",
        "near_diameter_fraction (gated >= 0.7): broken bonds within 0.1 D of the loaded diameter over all broken",
        "fem_centre_*_err: the FEM's centre stress against Hondros with pins of 0.3 degrees (the reference's check); "
        "pins_centre_sxx_effect: what the case's pins (side 6, strip 3.5 degrees, wide enough to hold DEM "
        "elements at D/d = 20) change it by; the DEM is compared with the FEM of the same pins"])


#: the issue's acceptance: the first break within 10 % of the FEM's prediction and >= 70 % of the
#: broken bonds within 0.1 D of the loaded diameter, at every resolution run; the FEM's centre stress
#: within 1 % of Hondros (the reference's own check), the ramp slow enough (the dynamic first break
#: within 1 % of the DEM's static prediction) and the disc split
BRAZ_TOL = {"fem_centre_sxx_err": ("in", (-0.01, 0.01)), "fem_centre_syy_err": ("in", (-0.01, 0.01))}
for _rd in SIZES["full"]:
    BRAZ_TOL.update({f"d{_rd}.first_break_abs_err": ("<=", 0.10), f"d{_rd}.near_diameter_fraction": (">=", 0.70),
                     f"d{_rd}.quasi_static_err": ("<=", 0.01), f"d{_rd}.split": (">=", 1.0)})

register(Case("brazilian", "disc between loading strips, plane stress, brittle Mohr-Coulomb with a tension cut-off: "
              "the DEM's first-break load against the FEM's prediction, the splitting strength and the crack along "
              "the loaded diameter at D/d = 20, 40 (quick) and 80 (full)", _brazilian, BRAZ_TOL,
              dict(tiny=5, quick=20, full=120),
              ungated={size: tuple(k for k in BRAZ_TOL if k.startswith("d") and int(k[1:k.index(".")]) not in rd)
                       for size, rd in SIZES.items()}))
