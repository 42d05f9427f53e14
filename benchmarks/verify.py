"""``demfem verify``: run the verification cases and write a report (issue 4, item 3).

::

    demfem verify [--quick] [--case NAME ...] [--out DIR] [--baseline FILE] [--baseline-tol REL]
                  [--tolerance-scale X] [--size tiny|quick|full] [--list] [--no-vtk]

(``python -m benchmarks.verify`` takes the same options: both entry points build their parser
with :func:`add_arguments`.)

Writes ``DIR/summary.json`` (per case: name, metrics, tolerances, checks, passed, wall time,
parameters; versions of numpy/numba/scikit-fem/demfem), ``DIR/<case>.npz`` (sampled fields),
``DIR/vtk/*.vtu`` + ``DIR/verify.pvd`` (ParaView), ``DIR/report.md`` and a self-contained
``DIR/report.html`` (see :mod:`benchmarks.report`).

Exit codes: 0 all cases pass, 1 a case is outside its tolerances (or failed to run, or a metric
got worse than the baseline beyond ``--baseline-tol``), 2 usage error (also a ``--baseline`` file
that cannot be read, is not a verify ``summary.json`` or holds no cases: one ``error:`` line).

Progress: one line per case on stdout, and inside the long cases one line per phase on stderr
(``      hill-cylinder: 1.03 p_lim: ramp, then hold (must collapse) (+41.2 s)``).

``main(args)`` takes an :class:`argparse.Namespace` (fields ``quick``, ``case``, ``out``,
``baseline``), a list of command-line strings, or None (``sys.argv``).
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import sys
import time
import traceback
from pathlib import Path

import numpy as np

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
SCHEMA = "demfem-verify/1"


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true", help="small sizes (a few minutes)")
    parser.add_argument("--case", action="append", metavar="NAME", help="run only this case (repeatable)")
    parser.add_argument("--out", metavar="DIR", default=None, help="output folder (default verify-out)")
    parser.add_argument("--baseline", metavar="FILE", default=None, help="compare with a stored summary.json")
    parser.add_argument("--baseline-tol", type=float, default=0.1, metavar="REL",
                        help="relative worsening of a toleranced metric flagged against the baseline (0.1)")
    parser.add_argument("--tolerance-scale", type=float, default=None, metavar="X",
                        help="scale every tolerance: ceilings x X, floors / X, bands about their midpoint "
                             "(X > 1 looser, X < 1 tighter, 0 makes every case fail)")
    parser.add_argument("--size", choices=["tiny", "quick", "full"], default=None,
                        help="override the case size (tiny: smoke test)")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    parser.add_argument("--no-vtk", dest="vtk", action="store_false", help="skip VTU/PVD output")
    return parser


def build_parser():
    return add_arguments(_Parser(prog="demfem verify", description="run the DEM/FEM verification cases"))


def versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for mod, dist in (("numpy", "numpy"), ("numba", "numba"), ("scikit-fem", "scikit-fem"), ("scipy", "scipy"),
                      ("demfem", "demfem")):
        try:
            out[mod] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[mod] = None
    return out


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (set, tuple)):
        return list(o)
    return str(o)


def _clean(v):
    """JSON-safe floats (NaN/inf -> None)."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def compare_baseline(summary: dict, baseline: dict, rel: float = 0.1) -> list:
    """Toleranced metrics that got worse than in ``baseline`` by more than ``rel`` (relative, with
    an absolute floor of 1 % of the tolerance; a band's metric is worse further from the band's
    midpoint). Returns a list of dicts."""
    old = {c["name"]: c for c in baseline.get("cases", [])}
    out = []
    for c in summary["cases"]:
        b = old.get(c["name"])
        if b is None:
            continue
        for k, (op, tol) in c.get("tolerances", {}).items():
            tol = b.get("tolerances", {}).get(k, [op, tol])[1]     # the baseline's own tolerance sets the floor
            new_v, old_v = c["metrics"].get(k), b.get("metrics", {}).get(k)
            if new_v is None or old_v is None:
                continue
            if op == "<=":
                worse = new_v > old_v * (1 + rel) + 0.01 * abs(tol)
            elif op == ">=":
                worse = new_v < old_v * (1 - rel) - 0.01 * abs(tol)
            elif op == "in":           # a band: worse = further from its midpoint
                mid, half = 0.5 * (tol[0] + tol[1]), 0.5 * (tol[1] - tol[0])
                worse = abs(new_v - mid) > abs(old_v - mid) * (1 + rel) + 0.01 * half
            else:
                worse = new_v != old_v and old_v == tol
            if worse:
                out.append(dict(case=c["name"], metric=k, baseline=old_v, value=new_v, tolerance=[op, tol]))
    return out


def load_baseline(path) -> dict:
    """A stored ``summary.json`` to compare with; ValueError (one line, naming the file) when it
    cannot be read, is not JSON, is not a verify summary or holds no cases."""
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ValueError(f"cannot read baseline {str(path)!r}: {e.strerror or e}") from None
    try:
        b = json.loads(text)
    except ValueError as e:
        raise ValueError(f"baseline {str(path)!r} is not valid JSON: {e}") from None
    if not isinstance(b, dict) or not isinstance(b.get("cases"), list):
        raise ValueError(f"baseline {str(path)!r} is not a demfem verify summary.json (no 'cases' list)")
    if not b["cases"]:
        raise ValueError(f"baseline {str(path)!r} holds no cases; compare with a summary.json of a verify run")
    bad = [k for k, c in enumerate(b["cases"]) if not (isinstance(c, dict) and isinstance(c.get("name"), str)
                                                        and isinstance(c.get("metrics", {}), dict)
                                                        and isinstance(c.get("tolerances", {}), dict))]
    if bad:
        raise ValueError(f"baseline {str(path)!r}: cases[{bad[0]}] is malformed (needs 'name', 'metrics', "
                         "'tolerances')")
    return b


def _tol_text(op, tol):
    if op == "in":
        return f"in [{tol[0]:.4g}, {tol[1]:.4g}]"
    return f"{op} {tol:.4g}"


def write_vtk(out: Path, results: list):
    """DEM points and FEM meshes of each case as VTU, indexed by ``verify.pvd``."""
    import meshio

    vdir = out / "vtk"
    vdir.mkdir(parents=True, exist_ok=True)
    entries = []
    for r in results:
        a = r.get("arrays") or {}
        for key in [k for k in a if k.endswith("dem_x")]:
            pre = key[: -len("dem_x")]
            x = np.asarray(a[key])
            pts = np.column_stack([x, np.zeros(len(x))])
            pd = {}
            for fld in ("dem_stress", "dem_fem", "dem_exact"):
                if pre + fld in a:
                    name = fld.replace("dem_", "stress_") if fld != "dem_stress" else "stress_dem"
                    pd[name] = np.asarray(a[pre + fld], float)
            if "stress_dem" in pd and "stress_fem" in pd:
                pd["error_vs_fem"] = pd["stress_dem"] - pd["stress_fem"]
            if pre + "dem_layer" in a:
                pd["surface_layer"] = np.asarray(a[pre + "dem_layer"], float)
            name = f"{r['name']}_{pre}dem.vtu".replace("__", "_")
            meshio.write(vdir / name, meshio.Mesh(pts, [("vertex", np.arange(len(x))[:, None])], point_data=pd),
                         file_format="vtu")
            entries.append(name)
        for key in [k for k in a if k.endswith("fem_p")]:
            pre = key[: -len("fem_p")]
            p, t = np.asarray(a[key]), np.asarray(a[pre + "fem_t"])
            pts = np.column_stack([p, np.zeros(len(p))])
            s = np.asarray(a[pre + "fem_stress"], float)
            from coupling import intensity

            name = f"{r['name']}_{pre}fem.vtu".replace("__", "_")
            meshio.write(vdir / name, meshio.Mesh(pts, [("triangle", t.astype(np.int64))],
                                                  point_data={"stress": s, "intensity": intensity(s)}),
                         file_format="vtu")
            entries.append(name)
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
    lines += [f'    <DataSet timestep="0" part="{k}" file="vtk/{n}"/>' for k, n in enumerate(entries)]
    lines += ["  </Collection>", "</VTKFile>"]
    (out / "verify.pvd").write_text("\n".join(lines) + "\n")
    return entries


def _parse(args):
    if args is None:
        args = sys.argv[1:]
    if isinstance(args, (list, tuple)):
        return build_parser().parse_args(list(args))
    ns = argparse.Namespace(quick=False, case=None, out=None, baseline=None, baseline_tol=0.1,
                            tolerance_scale=None, size=None, list=False, vtk=True)
    ns.__dict__.update({k: v for k, v in vars(args).items() if v is not None or k not in ns.__dict__})
    return ns


def main(args=None) -> int:
    try:
        a = _parse(args)
    except SystemExit as e:
        return int(e.code) if isinstance(e.code, int) else EXIT_USAGE
    if a.tolerance_scale is not None and not (math.isfinite(a.tolerance_scale) and a.tolerance_scale >= 0):
        print(f"error: --tolerance-scale must be a finite number >= 0, got {a.tolerance_scale!r}", file=sys.stderr)
        return EXIT_USAGE
    if a.tolerance_scale is None and os.environ.get("DEMFEM_TOL_SCALE") is not None:
        env = os.environ["DEMFEM_TOL_SCALE"]
        try:
            a.tolerance_scale = float(env)
        except ValueError:
            a.tolerance_scale = math.nan
        if not (math.isfinite(a.tolerance_scale) and a.tolerance_scale >= 0):
            print(f"error: DEMFEM_TOL_SCALE must be a finite number >= 0, got {env!r}", file=sys.stderr)
            return EXIT_USAGE
    from . import cases as C
    from . import registry

    if a.list:
        for n, c in C.CASES.items():
            print(f"{n:14s} {c.description}")
        return EXIT_OK
    names = list(a.case) if a.case else list(C.CASES)
    unknown = [n for n in names if n not in C.CASES]
    if unknown:
        print(f"error: unknown case(s) {unknown}; available: {sorted(C.CASES)}", file=sys.stderr)
        return EXIT_USAGE
    baseline = None
    if a.baseline:
        try:
            baseline = load_baseline(a.baseline)
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return EXIT_USAGE
    size = a.size or ("quick" if a.quick else "full")
    out = Path(a.out or "verify-out")
    out.mkdir(parents=True, exist_ok=True)
    expected = sum(C.CASES[n].expected_s.get(size, 0) for n in names)
    print(f"demfem verify: {len(names)} case(s), size {size}, expected about {expected:.0f} s "
          f"(~{expected / 60:.1f} min) on this machine; output in {out}/", flush=True)
    results, t_all = [], time.perf_counter()
    for k, n in enumerate(names, 1):
        print(f"[{k}/{len(names)}] {n} (expected ~{C.CASES[n].expected_s.get(size, 0):.0f} s) ...", flush=True)
        registry.set_progress(True, n)
        try:
            r = C.CASES[n].run(size=size, tolerance_scale=a.tolerance_scale)
        except Exception as e:   # a case that cannot run is a failed case, the others still run
            r = dict(name=n, description=C.CASES[n].description, size=size, metrics={}, tolerances={},
                     checks={}, passed=False, params={}, notes=[], wall_s=float("nan"), arrays={},
                     error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
        finally:
            registry.set_progress(False)
        results.append(r)
        arrays = r.get("arrays") or {}
        if arrays:
            np.savez_compressed(out / f"{n}.npz", **{k2: np.asarray(v) for k2, v in arrays.items()})
        failed = [m for m, ok in r["checks"].items() if not ok]
        status = "PASS" if r["passed"] else "FAIL"
        detail = r.get("error") or (", ".join(f"{m} = {r['metrics'].get(m, float('nan')):.4g} "
                                              f"(tol {_tol_text(*r['tolerances'][m])})" for m in failed))
        print(f"      {status} in {r['wall_s']:.1f} s{(': ' + detail) if detail else ''}", flush=True)
    summary = dict(schema=SCHEMA, created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                   size=size, quick=size != "full", versions=versions(), wall_s=time.perf_counter() - t_all,
                   cases=[{k2: v for k2, v in r.items() if k2 != "arrays"} for r in results])
    summary["passed"] = all(c["passed"] for c in summary["cases"])
    if baseline is not None:
        reg = compare_baseline(summary, baseline, a.baseline_tol)
        summary["baseline"] = dict(file=str(a.baseline), rel_tol=a.baseline_tol, regressions=reg,
                                   baseline_size=baseline.get("size"))
        if baseline.get("size") != size:
            print(f"warning: the baseline was run at size {baseline.get('size')!r}, this run at {size!r}: "
                  "metrics are not strictly comparable", flush=True)
        for g in reg:
            print(f"  regression: {g['case']}.{g['metric']} {g['baseline']:.4g} -> {g['value']:.4g}", flush=True)
    (out / "summary.json").write_text(json.dumps(_clean(summary), indent=1, default=_json_default))
    if a.vtk:
        try:
            write_vtk(out, results)
        except Exception as e:  # output is a convenience; never lose the summary for it
            print(f"warning: VTU output failed: {e}", file=sys.stderr)
    from . import report

    report.render(out)
    n_ok = sum(c["passed"] for c in summary["cases"])
    print(f"{n_ok}/{len(results)} case(s) passed in {summary['wall_s']:.1f} s; report: {out / 'report.html'}")
    if not summary["passed"] or (baseline is not None and summary["baseline"]["regressions"]):
        return EXIT_FAIL
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
