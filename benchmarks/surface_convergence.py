"""Convergence of the Lame cylinder's surface and whole-body stress error (issue 12, acceptance 2).

``python -m benchmarks.surface_convergence [--across 15 30 60] [--nus -0.5 0.3 0.45]
[--planes strain stress] [--packing hex-fitted] [--surface closed] [--baseline-across 30]
[--no-baseline] [--threads 1] [--json FILE]``

runs the verify suite's Lame scene (:func:`benchmarks.cases.lame_scene`: quarter annulus a = 0.5 m,
b = 1 m, internal pressure p = 100 MPa, symmetry rollers) with ``dem.spacing = (b - a) / across``,
the material's Poisson ratio replaced by each ``nu`` and each plane state, DEM only, against the
closed form :func:`coupling.analytic.lame`. Each run is ramped and settled as the verify suite does
(:func:`benchmarks.registry.quasi_static`, rebuilt for the run's material and plane state, so the ramp
spans the same number of P-wave transits for every nu). Unless ``--no-baseline``, the same (nu, plane)
pairs are also run with the present default ``packing = "hex"``, ``surface = "bonded"`` at
``--baseline-across`` elements across (before/after).

It prints one markdown table (one row per run): elements, the tensor error of surface layers 0-3
(0: the surface, :func:`coupling.surface_layers`) and the worst element's relative error per layer
(:func:`benchmarks.registry.layer_metrics`), the whole-body tensor error
(``coupling.compare(...)["all.tensor.l2"]``) and the DEM wall time; then, per (nu, plane), the
observed rates ``log(e_coarse / e_fine) / log(across_fine / across_coarse)`` of the whole-body and
the layer-0 error between consecutive resolutions; then the acceptance check (layer 0 <= 10 %,
layer 1 <= 5 %, whole body <= 4 % at 30 across, whole-body rate >= 1) with every miss named.
``--json FILE`` writes all rows and rates (each row also holds the steps taken and whether the settle
reached ``dem.equilibrium_tol``). ``--threads`` (default 1) sets numba's thread count: on the shared
2-core machine, under a load of ~9, the parallel kernel (scenes of 4096 elements or more,
``dem.simulation.SERIAL_BELOW``) took 111-531 s for the 9640-element 60-across runs, one thread 7.5 s
for the same steps and the same errors. This is a study, not a test (the quick check is
tests/test_surface_convergence.py).
"""
from __future__ import annotations

import argparse
import json
import math

#: acceptance 2 of issue 12: tensor-error ceilings at ACCEPT_ACROSS elements across, and the rate floor
ACCEPT_ACROSS = 30
CEILINGS = {"layer0.tensor_l2": 0.10, "layer1.tensor_l2": 0.05, "whole.tensor_l2": 0.04}
MIN_RATE = 1.0


def lame_run_scene(across, nu=0.3, plane="strain", packing="hex-fitted", surface="closed"):
    """The verify Lame scene with ``across`` elements across the wall, Poisson ratio ``nu`` and
    plane state ``plane``; ramped and settled by :func:`benchmarks.registry.quasi_static`."""
    from benchmarks.cases import lame_scene
    from benchmarks.registry import TRANSITS, quasi_static
    from scene import material

    base = lame_scene("quick")
    g = base.geometry
    spacing = (g.outer_radius - g.inner_radius) / across
    m = base.materials[0]
    mat = material(m.name, rho=m.rho, E=m.E, nu=nu)
    sc = base.with_(materials=(mat,), physics=dict(plane=plane))
    return quasi_static(sc, TRANSITS, spacing=spacing, packing=packing, surface=surface)


def lame_errors(sc):
    """Run the Lame scene ``sc`` (DEM) and compare it with the closed form: (simulation, wall time
    in s, surface layer of each element, errors: per-layer :func:`benchmarks.registry.layer_metrics`
    and ``whole.tensor_l2``)."""
    from benchmarks.registry import layer_metrics, run_dem
    from coupling import analytic, compare, surface_layers

    g = sc.geometry
    p = [bc for bc in sc.bcs if bc.kind == "pressure"][0].values["p"]
    sim, wall = run_dem(sc)
    x, s, w = sim.packing.x, sim.stress(), sim.packing.area
    exact = analytic.lame(x, g.inner_radius, g.outer_radius, p, sc.materials[0].nu, sc.physics.plane)
    layer = surface_layers(sim.packing)
    err = layer_metrics(s, exact, w, layer)
    err["whole.tensor_l2"] = float(compare(s, exact, w)["all.tensor.l2"])
    return sim, wall, layer, err


def run(across, nu=0.3, plane="strain", packing="hex-fitted", surface="closed"):
    """One DEM run against the closed form: a flat dict of settings and errors."""
    sc = lame_run_scene(across, nu, plane, packing, surface)
    sim, wall, _, err = lame_errors(sc)
    out = dict(across=int(across), nu=float(nu), plane=plane, packing=packing, surface=surface,
               spacing=float(sc.dem.spacing), elements=int(sim.n), wall_s=float(wall),
               cpu_s=float(getattr(sim, "cpu_s", float("nan"))), steps=int(sim.state.step),
               unbalanced_ratio=float(sim.unbalanced_ratio),
               settled=bool(sim.unbalanced_ratio < sc.dem.equilibrium_tol))
    out.update(err)
    return out


def rates(rows, key="whole.tensor_l2"):
    """Observed rates of ``key`` between consecutive resolutions of the same (nu, plane, packing,
    surface): ``{(nu, plane, packing, surface): [(across_coarse, across_fine, rate), ...]}``."""
    groups = {}
    for r in rows:
        groups.setdefault((r["nu"], r["plane"], r["packing"], r["surface"]), []).append(r)
    out = {}
    for k, rs in groups.items():
        rs = sorted(rs, key=lambda r: r["across"])
        out[k] = [(c["across"], f["across"], math.log(c[key] / f[key]) / math.log(f["across"] / c["across"]))
                  for c, f in zip(rs, rs[1:]) if c.get(key) and f.get(key)]
    return out


def misses(rows, rate_rows=None):
    """Acceptance 2's misses: ``[(row-or-group, what, measured, limit), ...]`` for the closed/fitted rows
    at ACCEPT_ACROSS and the whole-body rates (``rate_rows``: the rows the rates are taken over)."""
    out = []
    for r in rows:
        if r["across"] != ACCEPT_ACROSS:
            continue
        for key, lim in CEILINGS.items():
            v = r.get(key, float("nan"))
            if not v <= lim:
                out.append((_label(r), key, v, lim))
    for k, rs in rates(rows if rate_rows is None else rate_rows).items():
        for c, f, q in rs:
            if not q >= MIN_RATE:
                out.append((f"nu={k[0]:g} {k[1]} {k[2]}/{k[3]}", f"whole rate {c}->{f}", q, MIN_RATE))
    return out


def _label(r):
    return f"nu={r['nu']:g} {r['plane']} {r['packing']}/{r['surface']} {r['across']} across"


def _pct(v):
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.2f}"


def table(rows):
    """The runs as a markdown table (errors in %)."""
    head = ("| nu | plane | packing / surface | across | elements | L0 % | L1 % | L2 % | L3 % "
            "| worst L0 % | worst L1 % | worst L2 % | worst L3 % | whole % | DEM wall s |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lines.append(f"| {r['nu']:g} | {r['plane']} | {r['packing']} / {r['surface']} | {r['across']} "
                     f"| {r['elements']} | "
                     + " | ".join(_pct(r.get(f"layer{k}.tensor_l2")) for k in range(4)) + " | "
                     + " | ".join(_pct(r.get(f"layer{k}.worst")) for k in range(4))
                     + f" | {_pct(r['whole.tensor_l2'])} | {r['wall_s']:.1f} |")
    return "\n".join(lines)


def rate_table(rows):
    """Observed rates of the whole-body and the layer-0 error per (nu, plane, packing, surface)."""
    whole, l0 = rates(rows), rates(rows, "layer0.tensor_l2")
    pairs = sorted({(c, f) for rs in whole.values() for c, f, _ in rs})
    if not pairs:
        return ""
    head = ("| nu | plane | packing / surface | " + " | ".join(f"whole {c}->{f}" for c, f in pairs) + " | "
            + " | ".join(f"L0 {c}->{f}" for c, f in pairs) + " |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for k in whole:
        w = {(c, f): q for c, f, q in whole[k]}
        z = {(c, f): q for c, f, q in l0.get(k, [])}
        cells = [f"{w[pq]:.2f}" if pq in w else "-" for pq in pairs] + [f"{z[pq]:.2f}" if pq in z else "-"
                                                                       for pq in pairs]
        lines.append(f"| {k[0]:g} | {k[1]} | {k[2]} / {k[3]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across", type=int, nargs="+", default=[15, 30, 60])
    ap.add_argument("--nus", type=float, nargs="+", default=[-0.5, 0.3, 0.45])
    ap.add_argument("--planes", nargs="+", default=["strain", "stress"], choices=["strain", "stress"])
    ap.add_argument("--packing", default="hex-fitted")
    ap.add_argument("--surface", default="closed", choices=["bonded", "closed"])
    ap.add_argument("--baseline-across", type=int, default=ACCEPT_ACROSS)
    ap.add_argument("--no-baseline", action="store_true", help="skip the hex/bonded runs")
    ap.add_argument("--threads", type=int, default=1, help="numba threads (default 1)")
    ap.add_argument("--json", default=None, help="write rows and rates to this file")
    args = ap.parse_args(argv)
    import numba

    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    rows, base = [], []
    for nu in args.nus:
        for plane in args.planes:
            for n in sorted(args.across):
                r = run(n, nu, plane, args.packing, args.surface)
                rows.append(r)
                print(f"# {_label(r)}: N={r['elements']} L0 {_pct(r.get('layer0.tensor_l2'))} % "
                      f"L1 {_pct(r.get('layer1.tensor_l2'))} % whole {_pct(r['whole.tensor_l2'])} % "
                      f"({r['wall_s']:.1f} s)", flush=True)
            if not args.no_baseline:
                r = run(args.baseline_across, nu, plane, "hex", "bonded")
                base.append(r)
                print(f"# {_label(r)}: N={r['elements']} L0 {_pct(r.get('layer0.tensor_l2'))} % "
                      f"whole {_pct(r['whole.tensor_l2'])} % ({r['wall_s']:.1f} s)", flush=True)
    print()
    print(table(rows + base))
    print()
    print(rate_table(rows))
    print()
    miss = misses(rows)
    print(f"acceptance 2 ({args.packing}/{args.surface}): layer 0 <= 10 %, layer 1 <= 5 %, whole <= 4 % at "
          f"{ACCEPT_ACROSS} across; whole-body rate >= {MIN_RATE:g}: "
          + ("all met" if not miss else f"{len(miss)} miss(es)"))
    for lab, what, v, lim in miss:
        print(f"  MISS {lab}: {what} = {v:.4f} (limit {lim:g})")
    if args.json:
        data = dict(rows=rows, baseline=base,
                    rates={"whole": {"|".join(map(str, k)): v for k, v in rates(rows).items()},
                           "layer0": {"|".join(map(str, k)): v for k, v in rates(rows, "layer0.tensor_l2").items()}},
                    misses=[dict(case=lab, what=what, value=v, limit=lim) for lab, what, v, lim in miss])
        with open(args.json, "w") as fh:
            json.dump(data, fh, indent=1)


if __name__ == "__main__":
    main()
