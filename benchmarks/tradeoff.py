"""Speed/accuracy study of the quasi-static DEM (issue 4, item 4).

::

    python -m benchmarks.tradeoff [--case lame --case kirsch] [--quick] [--out DIR]
                                  [--workers N] [--scheduler ADDRESS]

For ``lame`` and ``kirsch`` it sweeps, one factor at a time around a base setting, the
resolution (elements across the characteristic length: the wall a..b for lame, the hole radius
for kirsch), the time-step factor ``dem.dt_safety``, the local damping coefficient and the
loading time (P-wave transits), and records the DEM wall time and the error (lame: interior
tensor L2 error against the closed form; kirsch: SCF error against the FEM). Points run in
parallel local processes (``concurrent.futures``, ``--workers``, default 2) or on a Dask cluster
with ``--scheduler ADDRESS`` (``dask.distributed``). Writes ``DIR/tradeoff.json``,
``DIR/tradeoff.md`` (table, Pareto set, the cheapest setting reaching 5 / 2 / 1 %) and
``DIR/pareto.png``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ERROR = {"lame": "dem_vs_exact.interior.tensor.l2", "kirsch": "scf_err"}
LENGTH = {"lame": 0.5, "kirsch": 0.1}      # wall thickness b - a; hole radius
BASE = dict(per_length=20, dt_safety=0.8, damping=0.7, transits=10.0)  # the suite defaults
SWEEP = {"per_length": [5, 10, 20, 40, 80], "dt_safety": [0.25, 0.5, 0.8, 0.95], "damping": [0.3, 0.5, 0.7, 0.9],
         "transits": [2.0, 5.0, 10.0, 20.0, 40.0, 80.0]}
QUICK_SWEEP = {"per_length": [5, 10, 20], "dt_safety": [0.5, 0.8, 0.95], "damping": [0.3, 0.7],
               "transits": [5.0, 10.0, 40.0]}
COST = "dem_cpu_s"   # the DEM's CPU time (wall time on shared cores is noisy); wall time is recorded too
KIRSCH_RES = {"per_length": [4, 8, 12]}    # hole radius / d (kirsch elements grow as (5 R / d)^2)


def points(case, quick):
    sweep = dict(QUICK_SWEEP if quick else SWEEP)
    if case == "kirsch":
        sweep.update(KIRSCH_RES if quick else {"per_length": [4, 8, 12, 16, 24]})
    base = dict(BASE, per_length=12 if case == "kirsch" else 40)
    out = [dict(base)]
    for k, vals in sweep.items():
        for v in vals:
            p = dict(base, **{k: v})
            if p not in out:
                out.append(p)
    return out


def evaluate(case, p):
    """Run one setting; returns dict(case, params, error, dem_wall_s, elements, steps)."""
    import numba

    numba.set_num_threads(1)
    from benchmarks import cases as C

    d = LENGTH[case] / p["per_length"]
    over = dict(spacing=d, transits=p["transits"], dt_safety=p["dt_safety"], damping_coefficient=p["damping"])
    t0 = time.perf_counter()
    try:
        out = (C._lame if case == "lame" else C._kirsch)("quick", **over)
        m = out["metrics"]
        return dict(case=case, params=p, error=float(m[ERROR[case]]), dem_wall_s=float(m["dem_wall_s"]),
                    dem_cpu_s=float(m["dem_cpu_s"]),
                    elements=int(m["dem_elements"]), steps=int(m["dem_steps"]), wall_s=time.perf_counter() - t0)
    except Exception as e:   # e.g. a dt_safety above the stable limit blows up: recorded, not fatal
        return dict(case=case, params=p, error=float("nan"), dem_wall_s=float("nan"), dem_cpu_s=float("nan"),
                    elements=0, steps=0,
                    wall_s=time.perf_counter() - t0, failed=f"{type(e).__name__}: {e}"[:300])


def _warm():
    """Worker initialiser: compile/load the DEM kernels once so no timed run pays for the JIT."""
    import numba

    numba.set_num_threads(1)
    from benchmarks import cases as C

    C.run_dem(C.lame_scene("tiny", spacing=0.1, transits=2.0))


def pareto(rows):
    ok = [r for r in rows if np.isfinite(r["error"])]
    ok.sort(key=lambda r: (r[COST], r["error"]))
    front, best = [], np.inf
    for r in ok:
        if r["error"] < best:
            front.append(r)
            best = r["error"]
    return front


def cheapest(rows, target):
    ok = [r for r in rows if np.isfinite(r["error"]) and r["error"] <= target]
    return min(ok, key=lambda r: r[COST]) if ok else None


def run_all(jobs, workers=2, scheduler=None, progress=print):
    rows = []
    if scheduler:
        from dask.distributed import Client
        from dask.distributed import as_completed as das_completed

        client = Client(scheduler)
        client.run(_warm)
        futs = [client.submit(evaluate, c, p, pure=False) for c, p in jobs]
        for k, f in enumerate(das_completed(futs), 1):
            rows.append(f.result())
            progress(f"  [{k}/{len(jobs)}] {rows[-1]['case']} {rows[-1]['params']} -> error {rows[-1]['error']:.4g}")
        client.close()
        return rows
    if workers <= 1:
        _warm()
        for k, (c, p) in enumerate(jobs, 1):
            rows.append(evaluate(c, p))
            progress(f"  [{k}/{len(jobs)}] {c} {p} -> error {rows[-1]['error']:.4g}, {rows[-1]['dem_cpu_s']:.2f} s CPU")
        return rows
    with ProcessPoolExecutor(max_workers=workers, initializer=_warm) as ex:
        futs = {ex.submit(evaluate, c, p): (c, p) for c, p in jobs}
        for k, f in enumerate(as_completed(futs), 1):
            rows.append(f.result())
            r = rows[-1]
            progress(f"  [{k}/{len(jobs)}] {r['case']} {r['params']} -> error {r['error']:.4g}, "
                     f"{r['dem_cpu_s']:.2f} s CPU")
    return rows


def write(out: Path, rows):
    out.mkdir(parents=True, exist_ok=True)
    cases = sorted({r["case"] for r in rows})
    res = {"rows": rows, "pareto": {}, "cheapest": {}}
    md = ["# DEM speed / accuracy trade-off", "",
          "Error: lame = interior tensor L2 error vs the closed form; kirsch = |SCF_dem / SCF_fem - 1|. "
          "Cost: CPU time of the DEM run alone (one numba thread; wall time recorded too, noisy on shared "
          "cores). Base setting (the suite defaults): dt_safety 0.8, local damping 0.7, 10 P-wave transits; "
          "one factor varied at a time.", ""]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4.2), squeeze=False)
    for ax, c in zip(axs[0], cases):
        rc = [r for r in rows if r["case"] == c]
        front = pareto(rc)
        res["pareto"][c] = front
        res["cheapest"][c] = {f"{t:g}": cheapest(rc, t) for t in (0.05, 0.02, 0.01)}
        md += [f"## {c}", "", "| per length | dt_safety | damping | transits | elements | steps | DEM CPU (s) | "
               "DEM wall (s) | error | Pareto |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(rc, key=lambda r: (r["params"]["per_length"], r[COST])):
            p = r["params"]
            md.append(f"| {p['per_length']} | {p['dt_safety']} | {p['damping']} | {p['transits']} | {r['elements']} | "
                      f"{r['steps']} | {r[COST]:.3g} | {r['dem_wall_s']:.3g} | {r['error']:.4g} | "
                      f"{'*' if r in front else ('failed' if r.get('failed') else '')} |")
        md += [""] + [f"- failed {r['params']}: {r['failed']}" for r in rc if r.get("failed")] + [""]
        for t, r in res["cheapest"][c].items():
            md.append(f"- cheapest setting with error <= {float(t) * 100:g} %: " +
                      (f"{r['params']} ({r[COST]:.3g} s CPU, error {r['error']:.4g})" if r else "none reached"))
        md += [""]
        for key, mk in (("per_length", "o"), ("dt_safety", "s"), ("damping", "^"), ("transits", "v")):
            base = [r for r in rc
                    if all(r["params"][k] == BASE[k] or k == key for k in ("dt_safety", "damping", "transits"))
                    and (key == "per_length" or r["params"]["per_length"] == rc[0]["params"]["per_length"])]
            xs = [r[COST] for r in base if np.isfinite(r["error"])]
            ys = [r["error"] for r in base if np.isfinite(r["error"])]
            ax.loglog(xs, ys, mk, mfc="none", label=f"vary {key}")
        ax.loglog([r[COST] for r in front], [r["error"] for r in front], "k-", lw=1, label="Pareto front")
        for t in (0.05, 0.02, 0.01):
            ax.axhline(t, color="grey", ls=":", lw=0.7)
        ax.set_title(c), ax.set_xlabel("DEM CPU time (s)"), ax.set_ylabel("error"), ax.legend(fontsize=7)
    fig.savefig(out / "pareto.png", dpi=90, bbox_inches="tight")
    md += ["![Pareto](pareto.png)"]
    (out / "tradeoff.md").write_text("\n".join(md) + "\n")
    (out / "tradeoff.json").write_text(json.dumps(res, indent=1, default=str))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.tradeoff", description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", action="append", choices=sorted(ERROR))
    ap.add_argument("--quick", action="store_true", help="fewer points")
    ap.add_argument("--out", default="tradeoff-out")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    try:
        a = ap.parse_args(argv)
    except SystemExit as e:
        return int(e.code) if isinstance(e.code, int) else 2
    jobs = [(c, p) for c in (a.case or sorted(ERROR)) for p in points(c, a.quick)]
    print(f"tradeoff: {len(jobs)} runs on {'dask ' + a.scheduler if a.scheduler else f'{a.workers} local process(es)'}",
          flush=True)
    rows = run_all(jobs, a.workers, a.scheduler, progress=lambda s: print(s, flush=True))
    res = write(Path(a.out), rows)
    for c, ch in res["cheapest"].items():
        for t, r in ch.items():
            print(f"{c}: error <= {float(t):.0%}: " + (f"{r['params']} in {r[COST]:.3g} s CPU" if r else "not reached"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
