"""Per-layer stress errors of the Lame cylinder for the two surface treatments (issue 12).

``python -m benchmarks.surface_layers [--size quick] [--packings hex,hex-fitted,random] [--qe-scale 0]
[--out FILE.json]``
runs the verify suite's Lame scene (quarter annulus a = 0.5 m, b = 1 m, p = 100 MPa, plane
strain, nu = 0.3) with ``dem.surface = "bonded"`` (the paper's (5) and volumetric term over the
bonds) and ``"closed"`` (:mod:`dem.surface`), and prints, against the closed form, the tensor
error of surface layers 0-3 (0: the surface), of the whole body, the worst element of layers 0
and 1, and the bore's mean sigma_rr / -p and sigma_tt / exact over its surface elements. This is
a study, not a test: docs/model.md#surface-elements quotes its output (``--qe-scale`` sets
:data:`dem.surface.QE_SCALE`, the external face's lever, for the measurement quoted there).
"""
from __future__ import annotations

import argparse
import json

import numpy as np


def run(size="quick", packing="hex", surface="bonded"):
    from benchmarks.cases import lame_scene
    from benchmarks.surface_convergence import lame_errors
    from coupling import analytic, polar

    sc = lame_scene(size)
    sc = sc.with_(dem=dict(packing=packing, surface=surface, dispersion=0.2, seed=0))
    sim, wall, layer, err = lame_errors(sc)
    g = sc.geometry
    a, b = g.inner_radius, g.outer_radius
    p = [bc for bc in sc.bcs if bc.kind == "pressure"][0].values["p"]
    x, s = sim.packing.x, sim.stress()
    out = dict(packing=packing, surface=surface, size=size, elements=sim.n, wall_s=wall, **err)
    r = np.hypot(x[:, 0], x[:, 1])
    bore = (layer == 0) & (r < a + 0.5 * sc.dem.spacing)
    srr, stt, _ = polar(s, x)
    _, ett = analytic.lame_polar(r, a, b, p)
    out["bore.srr_over_minus_p"] = float(np.mean(srr[bore]) / -p)
    out["bore.stt_over_exact"] = float(np.mean(stt[bore] / ett[bore]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="quick", choices=["tiny", "quick", "full"])
    ap.add_argument("--packings", default="hex,hex-fitted,random")
    ap.add_argument("--qe-scale", type=float, default=None, help="dem.surface.QE_SCALE (default: as shipped)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    if args.qe_scale is not None:
        import dem.surface

        dem.surface.QE_SCALE = args.qe_scale
    rows = [run(args.size, pk, sf) for pk in args.packings.split(",") for sf in ("bonded", "closed")]
    for r in rows:
        print(f"{r['packing']:7s} {r['surface']:7s} N={r['elements']:6d} layers 0-3 "
              + " ".join(f"{r.get(f'layer{k}.tensor_l2', float('nan')):.4f}" for k in range(4))
              + f"  whole {r['whole.tensor_l2']:.4f}  worst l0 {r['layer0.worst']:.3f} l1 {r['layer1.worst']:.3f}"
              f"  bore srr/-p {r['bore.srr_over_minus_p']:.3f} stt/exact {r['bore.stt_over_exact']:.3f}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
