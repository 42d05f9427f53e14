"""Why ``pair-stress`` cannot reach the issue's 1e-9: the pair tensor (23) against the element
stress in homogeneous periodic cells over the strain amplitude.

``python -m benchmarks.pair_stress_scan [--json FILE]`` relaxes the periodic hex and square cells
of :func:`benchmarks.cases_fracture.relaxed_cell` (plane strain, 6 x 6) in tension, shear and the
mixed state of :data:`benchmarks.cases_fracture.STATES` scaled to amplitudes 1e-4 .. 1e-10 and
prints :func:`benchmarks.cases_fracture.pair_vs_element` for each.

What it shows, measured 2026-12-22 (``docs/verification.md``, pair-stress): the difference falls as
the strain (the small-strain model's first-order term: 0.4-2.0 x the strain) down to about 1e-7,
then rises as the strain falls further (the round-off of the incremental bond lengths, about
1e-16 of the spacing per step, against a displacement of strain x spacing): 8e-7 at 1e-8, 7e-5 at
1e-9, 1e-2 at 1e-10 (hex, tension). Its smallest value over the amplitudes is 6e-8 to 3e-7, far
above 1e-9 (square cells in tension, where no bond turns, sit at the 6e-8 floor of the
single-precision bond constants down to 1e-7). ``tests/test_dem_fracture.py`` asserts the V on
three amplitudes.
"""
from __future__ import annotations

import argparse
import json

AMPLITUDES = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)


def scan(kind, state, amplitudes=AMPLITUDES, n_cells=6):
    """The pair-vs-element difference of ``kind`` in ``state`` at each amplitude (a list)."""
    from benchmarks.cases_fracture import AMPLITUDE, STATES, pair_vs_element, relaxed_cell

    return [pair_vs_element(relaxed_cell(kind, "strain", tuple(v * a / AMPLITUDE for v in STATES[state]),
                                         n_cells=n_cells)) for a in amplitudes]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the table here")
    args = ap.parse_args(argv)
    print(f"{'cell':8s} {'state':12s} " + " ".join(f"{a:>9.0e}" for a in AMPLITUDES))
    out = {}
    for kind in ("hex", "square"):
        for state in ("tension", "shear", "mixed"):
            row = scan(kind, state)
            out[f"{kind}/{state}"] = dict(zip([f"{a:g}" for a in AMPLITUDES], row))
            print(f"{kind:8s} {state:12s} " + " ".join(f"{v:9.2e}" for v in row), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return out


if __name__ == "__main__":
    main()
