"""Surface elements at a hole and at an inclusion's interface, DEM vs FEM (issue 12, acceptance 3 and 5).

``python -m benchmarks.surface_hole [--packing hex,hex-fitted,random] [--surface bonded,closed]
[--rd 12] [--cases uniaxial,shear,stiff,soft]
[--inclusion-size quick] [--json FILE]``

runs, for every (packing, surface) pair given (default: the three pairs hex/bonded, hex-fitted/closed,
random/closed; ``--packing`` and ``--surface`` of equal length pair up, otherwise all combinations):

* **Kirsch** (``benchmarks.cases.kirsch_scene``: quarter plate 10 R wide, hole R = 0.1 m, spacing
  R / ``--rd``, FEM P2 at h = 0.025 m) under a uniaxial far field (traction ``ty = S`` on 'top', as shipped)
  and a pure-shear far field (plus ``tx = -S`` on 'right': sigma_xx = -S, sigma_yy = +S, i.e. pure shear at
  45 degrees). Over the hole's surface elements (layer 0 of ``coupling.surface_layers`` seeded by the
  surface elements with r < R + 0.75 d) it prints the mean and max of |DEM - FEM| / max|FEM| of the hoop
  stress sigma_tt (FEM at the same centres), and the SCF read from those elements: the largest DEM hoop
  stress over them / S (for pure shear also the most compressive one, -min / S), the same for the FEM at
  those centres, the FEM's own SCF at the hole edge (a ring of 91 points at r = R) and the reference:
  Heywood's finite-width value (uniaxial) or 4 (pure shear, infinite plate). ``scf_kx`` is the DEM surface
  reading carried from each element's centre to r = R with the infinite plate's Kirsch profile (the centres
  lie about 0.4-0.5 d off the hole, where the hoop stress is already ~8 % below its edge value at R/d = 12).
* **Inclusion** (``benchmarks.registry.inclusion_scene("quick", stiff|soft)``, R/d = 10): the elements whose
  centre lies within 2 d of the interface r = R, in four bands ``in2`` (R - 2d, R - d], ``in1`` (R - d, R],
  ``out1`` (R, R + d], ``out2`` (R + d, R + 2d]: per band the tensor error vs the FEM at the same centres
  (``coupling.compare(...)["all.tensor.l2"]``) and the worst element (|s - f| / max |f| over the band, xx, yy,
  xy components); the same error with the elements on the symmetry edges (surface layer 0) left out. The
  FEM stress there is the element's own (``FemResult.element_stress_at``): the nodal stress is a continuous
  L2 projection that smears the jump at the interface (``*.projected.tensor_l2``: against it).

The references differ: this square plate's FEM SCF at the hole edge is 3.35 (uniaxial, 6.7 % above
Heywood's long strip, 3.14) and 4.63 (pure shear, 16 % above the infinite plate's 4), measured at
h = 0.05 / 0.025 / 0.0125 m within 0.5 %; so the FEM edge value is the finite-width value of this very plate.

Then a markdown table per case, one column per (packing, surface) (the first one is the "before": hex bonded).
Acceptance 3: hoop error <= 5 % and SCF within 5 %; acceptance 5: every band's error <= 5 %.
"""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

DEFAULT_RUNS = [("hex", "bonded"), ("hex-fitted", "closed"), ("random", "closed")]
BANDS = ("in2", "in1", "out1", "out2")


def _dem_settings(packing, surface):
    out = dict(packing=packing, surface=surface)
    if packing == "random":
        out["seed"] = 0
    return out


def kirsch_far_scene(far="uniaxial", packing="hex", surface="bonded", rd=12, mesh_size=None, plate=None):
    """The verify suite's Kirsch scene at spacing R / rd; ``far="shear"`` adds ``tx = -S`` on 'right';
    ``plate``: the quarter plate's side in hole radii (None: as shipped, 5)."""
    from dataclasses import replace

    from benchmarks.cases import kirsch_scene
    from benchmarks.registry import quasi_static
    from scene.loading import BoundaryCondition

    R = kirsch_scene("quick").geometry.radius
    sc = kirsch_scene("quick", spacing=R / rd, **_dem_settings(packing, surface))
    if plate is not None:
        sc = quasi_static(sc.with_(geometry=replace(sc.geometry, width=2 * plate * R, height=2 * plate * R)))
    if mesh_size is not None:
        sc = sc.with_(fem=dict(mesh_size=mesh_size))
    if far == "shear":
        S = _remote(sc)
        sc = sc.with_(bcs=tuple(sc.bcs) + (BoundaryCondition("right", "traction", {"tx": -S}),))
    elif far != "uniaxial":
        raise ValueError(f"far field {far!r}: 'uniaxial' or 'shear'")
    return sc


def _remote(sc):
    return float([bc for bc in sc.bcs if bc.kind == "traction" and bc.part == "top"][0].values["ty"])


def _kirsch_infinite(xy, R, S, far, nu, plane):
    """Hoop stress of the infinite plate (load S along y, plus -S along x for pure shear) at ``xy``."""
    from coupling import analytic, polar

    xr = np.column_stack([xy[:, 1], -xy[:, 0]])          # Kirsch's x axis = y here
    ek = analytic.kirsch(xr, R, S, nu, plane)
    s = np.column_stack([ek[:, 1], ek[:, 0], -ek[:, 2], ek[:, 3]])
    if far == "shear":
        s = s + analytic.kirsch(xy, R, -S, nu, plane)
    return polar(s, xy)[1]


def kirsch_metrics(far="uniaxial", packing="hex", surface="bonded", rd=12, mesh_size=None, plate=None):
    """DEM vs FEM hoop stress and SCF of the hole's surface elements (see the module docstring)."""
    from benchmarks.registry import run_dem, run_fem
    from coupling import analytic, fem_to_dem, polar, surface_layers

    sc = kirsch_far_scene(far, packing, surface, rd, mesh_size, plate)
    g = sc.geometry
    R, S, d = g.radius, _remote(sc), sc.dem.spacing
    sim, t_dem = run_dem(sc)
    res, t_fem = run_fem(sc)
    x, s = sim.packing.x, sim.stress()
    r = np.hypot(x[:, 0], x[:, 1])
    hole = surface_layers(sim.packing, surface=sim.packing.surface() & (r < R + 0.75 * d)) == 0
    f = fem_to_dem(res, x[hole])["stress"]
    stt = polar(s[hole], x[hole])[1]
    ftt = polar(f, x[hole])[1]
    err = np.abs(stt - ftt) / np.max(np.abs(ftt))
    th = np.linspace(0, math.pi / 2, 91)
    ring = np.column_stack([R * np.cos(th), R * np.sin(th)]) * (1 + 1e-9)
    ring_tt = polar(fem_to_dem(res, ring)["stress"], ring)[1]
    nu, plane = sc.materials[0].nu, sc.physics.plane
    edge = x[hole] * (R / r[hole])[:, None]
    carry = _kirsch_infinite(edge, R, S, far, nu, plane) / _kirsch_infinite(x[hole], R, S, far, nu, plane)
    ref = analytic.heywood_scf(R, 2 * (g.bbox[2] - g.bbox[0])) if far == "uniaxial" else 4.0
    out = dict(case=f"kirsch-{far}", packing=packing, surface=surface, R_over_d=R / d, elements=sim.n,
               dem_steps=int(sim.state.step), plate_over_R=(g.bbox[2] - g.bbox[0]) / R,
               hole_elements=int(hole.sum()), mesh_size=sc.fem.mesh_size, dem_wall_s=t_dem, fem_wall_s=t_fem,
               hoop_mean=float(np.mean(err)), hoop_max=float(np.max(err)),
               scf_dem=float(np.max(stt) / S), scf_fem_centres=float(np.max(ftt) / S),
               scf_fem=float(np.max(ring_tt) / S), scf_ref=float(ref),
               scf_kx=float(np.max(stt * carry) / S), scf_fem_kx=float(np.max(ftt * carry) / S))
    if far == "shear":
        out.update(cscf_dem=float(-np.min(stt) / S), cscf_fem_centres=float(-np.min(ftt) / S),
                   cscf_fem=float(-np.min(ring_tt) / S), cscf_kx=float(-np.min(stt * carry) / S))
    out["scf_err_ref"] = out["scf_dem"] / ref - 1
    out["scf_err_fem_centres"] = out["scf_dem"] / out["scf_fem_centres"] - 1
    out["scf_kx_err_ref"] = out["scf_kx"] / ref - 1
    out["scf_kx_err_fem"] = out["scf_kx"] / out["scf_fem"] - 1
    return out


def interface_bands(r, R, d):
    """Masks of the four bands within 2 d of the interface r = R (module docstring)."""
    return {"in2": (r > R - 2 * d) & (r <= R - d), "in1": (r > R - d) & (r <= R),
            "out1": (r > R) & (r <= R + d), "out2": (r > R + d) & (r <= R + 2 * d)}


def inclusion_metrics(contrast="stiff", packing="hex", surface="bonded", size="quick"):
    """Per band next to the inclusion's interface: tensor error vs the FEM and the worst element."""
    from benchmarks.registry import inclusion_scene, region_radius, run_dem, run_fem
    from coupling import compare, fem_to_dem, surface_layers

    sc = inclusion_scene(size, contrast)
    sc = sc.with_(dem=_dem_settings(packing, surface))
    R, d = region_radius(sc), sc.dem.spacing
    sim, t_dem = run_dem(sc)
    res, t_fem = run_fem(sc)
    x, s, w = sim.packing.x, sim.stress(), sim.packing.area
    r = np.hypot(x[:, 0], x[:, 1])
    f = res.element_stress_at(x)
    f = np.where(np.isfinite(f), f, fem_to_dem(res, x)["stress"])
    fp = fem_to_dem(res, x)["stress"]
    off = surface_layers(sim.packing) >= 1
    out = dict(case=f"inclusion-{contrast}", packing=packing, surface=surface, R_over_d=R / d, elements=sim.n,
               mesh_size=sc.fem.mesh_size, dem_wall_s=t_dem, fem_wall_s=t_fem)
    worst = 0.0
    for name, m in interface_bands(r, R, d).items():
        out[f"{name}.n"] = int(m.sum())
        out[f"{name}.tensor_l2"] = float(compare(s[m], f[m], w[m])["all.tensor.l2"])
        scale = np.sqrt(np.max(np.sum(f[m, :3] ** 2, axis=1)))
        out[f"{name}.worst"] = float(np.max(np.linalg.norm((s - f)[m, :3], axis=1)) / scale)
        worst = max(worst, out[f"{name}.tensor_l2"])
        mo = m & off
        out[f"{name}.off_surface.tensor_l2"] = float(compare(s[mo], f[mo], w[mo])["all.tensor.l2"])
        out[f"{name}.projected.tensor_l2"] = float(compare(s[m], fp[m], w[m])["all.tensor.l2"])
    out["bands_max_tensor_l2"] = worst
    return out


KIRSCH_ROWS = [("hoop_mean", "hoop |DEM-FEM|/max|FEM|, mean", "%"), ("hoop_max", "hoop |DEM-FEM|/max|FEM|, max", "%"),
               ("scf_dem", "SCF, max DEM hoop / S (surface elements)", "f"),
               ("scf_fem_centres", "SCF, max FEM hoop / S at those centres", "f"),
               ("scf_fem", "SCF, FEM at the hole edge", "f"), ("scf_ref", "SCF, reference", "f"),
               ("scf_err_ref", "SCF_dem / reference - 1", "%"),
               ("scf_err_fem_centres", "SCF_dem / SCF_fem(centres) - 1", "%"),
               ("scf_kx", "SCF_dem carried to r = R (Kirsch profile)", "f"),
               ("scf_kx_err_ref", "SCF_kx / reference - 1", "%"), ("scf_kx_err_fem", "SCF_kx / SCF_fem(edge) - 1", "%"),
               ("cscf_dem", "compressive SCF, -min DEM hoop / S", "f"),
               ("cscf_fem_centres", "compressive SCF, FEM at those centres", "f"),
               ("cscf_fem", "compressive SCF, FEM at the hole edge", "f"),
               ("cscf_kx", "compressive SCF_dem carried to r = R", "f"),
               ("hole_elements", "hole surface elements", "d"), ("elements", "elements", "d")]
INCL_ROWS = ([(f"{b}.tensor_l2", f"{b}: tensor error vs FEM", "%") for b in BANDS]
             + [(f"{b}.worst", f"{b}: worst element", "%") for b in BANDS]
             + [(f"{b}.off_surface.tensor_l2", f"{b}: tensor error, symmetry-edge elements left out", "%")
                for b in BANDS]
             + [(f"{b}.projected.tensor_l2", f"{b}: tensor error vs the projected FEM stress", "%") for b in BANDS]
             + [(f"{b}.n", f"{b}: elements", "d") for b in BANDS])


def _fmt(v, kind):
    if v is None:
        return "-"
    return {"%": f"{100 * v:.2f} %", "f": f"{v:.3f}", "d": f"{int(v)}"}[kind]


def table(results, rows):
    """Markdown table: one row per metric, one column per (packing, surface) run."""
    head = "| metric | " + " | ".join(f"{r['packing']} {r['surface']}" for r in results) + " |"
    lines = [head, "|" + "---|" * (len(results) + 1)]
    for key, label, kind in rows:
        if any(key in r for r in results):
            lines.append(f"| {label} | " + " | ".join(_fmt(r.get(key), kind) for r in results) + " |")
    return "\n".join(lines)


def _pairs(packings, surfaces):
    if packings is None and surfaces is None:
        return DEFAULT_RUNS
    pk = (packings or "hex").split(",")
    sf = (surfaces or "closed").split(",")
    if len(pk) == len(sf):
        return list(zip(pk, sf))
    return [(p, s) for p in pk for s in sf]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--packing", default=None, help="comma list (default: hex,hex-fitted,random)")
    ap.add_argument("--surface", default=None, help="comma list (default: bonded,closed,closed)")
    ap.add_argument("--rd", type=float, default=12, help="R / d of the Kirsch runs (default 12)")
    ap.add_argument("--cases", default="uniaxial,shear,stiff,soft")
    ap.add_argument("--inclusion-size", default="quick", choices=["tiny", "quick", "full"],
                    help="inclusion_scene size: R/d = 5, 10, 20 (default quick)")
    ap.add_argument("--json", default=None, help="write all metrics to this file")
    args = ap.parse_args(argv)
    pairs = _pairs(args.packing, args.surface)
    cases = args.cases.split(",")
    allres = {}
    for far in ("uniaxial", "shear"):
        if far in cases:
            allres[f"kirsch-{far}"] = [kirsch_metrics(far, p, s, args.rd) for p, s in pairs]
    for contrast in ("stiff", "soft"):
        if contrast in cases:
            allres[f"inclusion-{contrast}"] = [inclusion_metrics(contrast, p, s, args.inclusion_size) for p, s in pairs]
    for name, res in allres.items():
        print(f"\n### {name} (R/d = {res[0]['R_over_d']:.0f}, FEM h = {res[0]['mesh_size']:g} m)\n")
        print(table(res, KIRSCH_ROWS if name.startswith("kirsch") else INCL_ROWS))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(allres, fh, indent=1)


if __name__ == "__main__":
    main()
