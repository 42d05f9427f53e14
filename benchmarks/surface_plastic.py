"""Plastic verify cases before and after the closed surface and the fitted packing (issue 12, acceptance 6).

``python -m benchmarks.surface_plastic [--size quick] [--cases hill-cylinder,plastic-hole,plastic-inclusion]
[--variants as-is,closed/hex-fitted] [--out out/surface_plastic.json]``

runs each plastic verify case (:mod:`benchmarks.cases_plastic`) once per variant through
``benchmarks.registry.get(name).run(size=...)``. ``as-is`` is the case as registered (today
``dem.surface = "bonded"``, ``dem.packing = "hex"``); a variant ``SURFACE/PACKING`` (e.g.
``closed/hex-fitted``, ``closed/hex``) switches every DEM scene the case builds to those two
settings. The cases build their scenes internally and call ``dem.simulation.Simulation`` directly
(not ``registry.run_dem``), so the switch wraps ``Simulation.__init__`` for the duration of the
run: the scene it is given is replaced by ``scene.with_(dem=dict(surface=..., packing=...))``;
everything else (spacing, loads, tolerances, the FEM reference) is the case's own. The number of
simulations the wrapper switched is recorded, so a case that builds its DEM some other way shows
up as ``switched 0``.

Prints, per case, a table of every metric that has a tolerance: the value in each variant, the
tolerance, pass/FAIL, and a flag ``WORSE`` where a variant is further from passing than
``as-is`` (``<=``: larger; ``>=``: smaller; ``in``: further from the band's middle, relative to its
half-width; the first variant given is the reference). Wall times are not comparable between
variants (the first run compiles; a scene just above ``dem.simulation.SERIAL_BELOW`` elements steps
with the parallel kernel, one just below with the serial one). A run that
raises (a refused time step, a part with no elements, a blow-up) is reported with its message.
Saves everything (all metrics, tolerances, checks, wall times, errors) as JSON to ``--out``.
This is a study, not a test; it takes several minutes at quick size.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import traceback

CASES = ("hill-cylinder", "plastic-hole", "plastic-inclusion")
VARIANTS = ("as-is", "closed/hex-fitted")


@contextlib.contextmanager
def dem_settings(surface=None, packing=None):
    """Within the block every :class:`dem.simulation.Simulation` is built on its scene with
    ``dem.surface`` / ``dem.packing`` replaced (None: left as is). Yields a counter dict
    (``switched``: simulations built, ``seen``: their (surface, packing))."""
    from dem.simulation import Simulation

    orig = Simulation.__init__
    count = dict(switched=0, seen=[])
    changes = {k: v for k, v in (("surface", surface), ("packing", packing)) if v is not None}

    def init(self, scene, *args, **kwargs):
        if changes:
            scene = scene.with_(dem=changes)
        count["switched"] += 1
        count["seen"].append((scene.dem.surface, scene.dem.packing))
        orig(self, scene, *args, **kwargs)

    Simulation.__init__ = init
    try:
        yield count
    finally:
        Simulation.__init__ = orig


def run_variant(name, variant, size):
    """One case in one variant: dict(variant, passed, metrics, tolerances, checks, wall_s,
    switched, settings) or dict(variant, error, traceback)."""
    import benchmarks.cases  # noqa: F401  (registers the cases, the plastic ones included)
    from benchmarks.registry import get

    surface, packing = (None, None) if variant == "as-is" else variant.split("/")
    with dem_settings(surface, packing) as count:
        try:
            r = get(name).run(size=size)
        except Exception as e:  # noqa: BLE001 (a refusal or a blow-up is a result here)
            return dict(variant=variant, error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(),
                        switched=count["switched"])
    return dict(variant=variant, passed=r["passed"], metrics=r["metrics"], tolerances=r["tolerances"],
                checks=r["checks"], wall_s=r["wall_s"], switched=count["switched"],
                settings=sorted(set(count["seen"])))


def badness(value, op, tol):
    """How far ``value`` is from passing, comparable between variants (larger is worse)."""
    if value is None or not math.isfinite(value):
        return math.inf
    if op == "<=":
        return value
    if op == ">=":
        return -value
    lo, hi = tol
    return abs(value - 0.5 * (lo + hi)) / (0.5 * (hi - lo))


def fmt(v):
    if v is None:
        return "-"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return f"{v:.4g}"


def table(name, runs):
    """Text table of the metrics with a tolerance, one column per variant."""
    base = runs[0]
    lines = [f"== {name}"]
    for r in runs:
        if "error" in r:
            lines.append(f"   {r['variant']}: ERROR {r['error']}")
        else:
            lines.append(f"   {r['variant']}: passed={r['passed']}, wall {r['wall_s']:.0f} s, switched "
                         f"{r['switched']} simulations to {r['settings']}")
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return "\n".join(lines)
    tols = ok[0]["tolerances"]
    head = f"   {'metric':30s} {'tolerance':>22s}" + "".join(f" {r['variant']:>24s}" for r in runs)
    lines.append(head)
    for k, (op, tol) in tols.items():
        row = f"   {k:30s} {op + ' ' + fmt(tol):>22s}"
        for r in runs:
            if "error" in r:
                row += f" {'error':>24s}"
                continue
            v = r["metrics"].get(k)
            cell = f"{fmt(v)} {'pass' if r['checks'][k] else 'FAIL'}"
            if r is not base and "error" not in base and badness(v, op, tol) > badness(base["metrics"].get(k), op, tol):
                cell += " WORSE"
            row += f" {cell:>24s}"
        lines.append(row)
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="quick", choices=["tiny", "quick", "full"])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help="comma list: 'as-is' and/or SURFACE/PACKING, e.g. closed/hex-fitted")
    ap.add_argument("--out", default="out/surface_plastic.json")
    args = ap.parse_args(argv)
    variants = args.variants.split(",")
    result = dict(size=args.size, variants=variants, cases={})
    for name in args.cases.split(","):
        runs = [run_variant(name, v, args.size) for v in variants]
        result["cases"][name] = runs
        if args.out:
            os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
            with open(args.out, "w") as fh:
                json.dump(result, fh, indent=1, default=float)
        print(table(name, runs), flush=True)
    return result


if __name__ == "__main__":
    main()
