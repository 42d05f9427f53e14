"""Resolution of fracture (issue 13, item 8): a centre-cracked plate's failure stress against LEFM.

With a stress criterion the DEM's toughness scales like sigma_c sqrt(d) (Potyondy and Cundall
2004): the first intact pair at a crack tip sits about d / 2 from it and breaks when the tip field
K / sqrt(2 pi r) reaches sigma_c there, so K_DEM ~ sigma_c sqrt(pi d) and the failure stress of a
cracked body falls like sqrt(d) as the packing is refined. The strength-from-fracture-energy
option (``fracture_energy = G_c``, :class:`scene.fracture.Fracture`) sets each bond's strength to
sqrt(E' G_c / (pi L)) instead, so K_DEM -> sqrt(E' G_c) and the failure stress should converge to
Griffith's.

The plate: W x H = 0.12 m x 0.12 m, plane stress, E = 70 GPa, nu = 0.25, HMH; a central crack of
length 2a = 0.04 m along x (``[[cracks]]``: the bonds crossing it start apart), placed midway
between two element rows; rollers on 'bottom' (uy = 0) and 'left' (ux = 0), the 'top' grip
displaced (without the crack the state is uniaxial, syy = S). Under load control of the grip the
first break at a tip is the failure (the crack then grows at a rising K), so the failure stress
is the mean stress at the first break. LEFM: sigma_f = sqrt(E' G_c) / (sqrt(pi a) F), F = sqrt(sec(pi a
/ W)) (Feddersen's width correction, 1.075 here; the plate's finite height is not corrected).

Run: ``python -m benchmarks.fracture_resolution [--res 4 8 16] [--out FILE.json]``; the figures are
in docs/verification.md. ``tests/test_fracture_resolution.py`` checks the two trends at a/d = 4, 8.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

PLATE = dict(W=0.12, H=0.12, a=0.02, E=70e9, nu=0.25, rho=2500.0, G_c=100.0)
#: the fixed strength: the G_c strength of a bond of length a / 4 (so both agree at a/d = 4)
SIGMA_C = math.sqrt(PLATE["E"] * PLATE["G_c"] / (math.pi * PLATE["a"] / 4))


def lefm_failure_stress(a=PLATE["a"], W=PLATE["W"], E=PLATE["E"], G_c=PLATE["G_c"]):
    """Griffith's failure stress of a centre crack 2a in a plate of width W (plane stress), Pa."""
    return math.sqrt(E * G_c) / (math.sqrt(math.pi * a) * math.sqrt(1.0 / math.cos(math.pi * a / W)))


def plate_scene(a_over_d, energy=True, programme=(("ramp", 1.0, 1.0),), crack_y=None):
    """The plate (:data:`PLATE`) at d = a / ``a_over_d``; the grip displacement U0 f gives the mean
    stress S0 = 1 MPa f; ``energy``: the strength from G_c, else the fixed :data:`SIGMA_C`."""
    from scene.scene import scene_from_dict

    W, H, a = PLATE["W"], PLATE["H"], PLATE["a"]
    frac = {"criterion": "hmh", "sigma_c": SIGMA_C}
    if energy:
        frac["fracture_energy"] = PLATE["G_c"]
    d = {"scene": {"name": "centre-crack"}, "physics": {"plane": "stress", "fracture": True},
         "materials": [dict(name="glass", rho=PLATE["rho"], E=PLATE["E"], nu=PLATE["nu"], fracture=frac)],
         "geometry": {"kind": "rectangle", "x0": -W / 2, "y0": -H / 2, "x1": W / 2, "y1": H / 2},
         "bc": [{"part": "bottom", "kind": "displacement", "uy": 0.0},
                {"part": "left", "kind": "displacement", "ux": 0.0},
                {"part": "top", "kind": "displacement", "uy": 1e6 * H / PLATE["E"]}],
         "loading": {"programme": [list(s) for s in programme]},
         "dem": {"packing": "hex-fitted", "spacing": a / a_over_d, "surface": "closed", "damping": "local",
                 "damping_coefficient": 0.7, "settle": False}}
    if crack_y is not None:
        d["cracks"] = [{"from": [-a, crack_y], "to": [a, crack_y]}]
    return scene_from_dict(d)


def midway_row(packing):
    """The y midway between the two element rows nearest y = 0."""
    rows = np.unique(np.round(packing.x[:, 1], 12))
    k = int(np.argmin(np.abs(rows)))
    other = k + 1 if rows[k] <= 0 else k - 1
    return 0.5 * (rows[k] + rows[other])


def failure_run(a_over_d, energy=True, pre=0.3, slow_transits=100.0, top=2.5, chunk=50):
    """The mean stress at the plate's first break (Pa) and the run's record. Ramp to ``pre``
    sigma_LEFM over 10 P-wave transits of H, hold 5, then sigma_LEFM per ``slow_transits`` transits."""
    from dem.fracture import cracks
    from dem.packing import make_packing
    from dem.simulation import Simulation
    from dem.state import BR_T

    sc0 = plate_scene(a_over_d, energy)
    pk = make_packing(sc0)
    yc = midway_row(pk)
    lam = lefm_failure_stress() / 1e6         # the load factor of the LEFM failure stress
    mat = sc0.materials[0]
    transit = PLATE["H"] / math.sqrt(mat.p_wave_modulus("stress") / mat.rho)
    prog = (("ramp", 10 * transit, pre * lam), ("hold", 5 * transit),
            ("ramp", slow_transits * transit * (top - pre), top * lam))
    sc = plate_scene(a_over_d, energy, prog, crack_y=yc)
    sim = Simulation(sc, packing=pk, kernel="serial")
    n_crack = int((sim.state.status != 0).sum())
    t0 = time.perf_counter()
    t_end = sc.loading.duration
    lam_f = None
    while sim.state.t < t_end - 0.5 * sim.dt:
        sim.advance(chunk)
        brk = sim.state.brk[:, BR_T] >= 0.0
        if brk.any():
            lam_f = sim.load_factor(float(sim.state.brk[brk, BR_T].min()))
            break
    c = cracks(sim)
    r = np.hypot(np.abs(c["x"]) - PLATE["a"], c["y"] - yc) if len(c["x"]) else np.zeros(0)
    return dict(a_over_d=a_over_d, energy=energy, elements=sim.n, initial_crack_bonds=n_crack,
                failure_stress=None if lam_f is None else lam_f * 1e6, crack_y=yc,
                first_break_from_tip_over_d=float(r[0] / (PLATE["a"] / a_over_d)) if len(r) else None,
                first_break_mode=int(c["mode"][0]) if len(c["mode"]) else None,
                steps=int(sim.state.step), wall_s=time.perf_counter() - t0)


def study(resolutions=(4, 8, 16), progress=True):
    """Both strength options at each a/d: failure stress, its ratio to LEFM and to the coarsest run."""
    out = dict(plate=PLATE, sigma_c_fixed=SIGMA_C, lefm_failure_stress=lefm_failure_stress(), runs=[])
    for energy in (False, True):
        for rd in resolutions:
            r = failure_run(rd, energy)
            r["over_lefm"] = r["failure_stress"] / out["lefm_failure_stress"] if r["failure_stress"] else None
            out["runs"].append(r)
            if progress:
                print(f"{'G_c' if energy else 'sigma_c'} a/d {rd}: {r['elements']} elements, failure "
                      f"{(r['failure_stress'] or math.nan) / 1e6:.4g} MPa = {r['over_lefm'] or math.nan:.4f} x LEFM, "
                      f"first break {r['first_break_from_tip_over_d']} d from the tip ({r['wall_s']:.1f} s)",
                      file=sys.stderr, flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, nargs="+", default=[4, 8, 16], help="a / d values")
    ap.add_argument("--out", help="JSON file for the results")
    args = ap.parse_args(argv)
    res = study(tuple(args.res))
    text = json.dumps(res, indent=1)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
