"""Speed of the elastic many-body DEM step: element-steps per second vs N and thread count.

Run: ``python -m benchmarks.dem_speed [--sizes 1e4 1e5 1e6] [--threads 1 2] [--json out.json]``.
A bonded hex monolayer in a rectangle (no boundary conditions, small random velocities, no
damping) is stepped; the first chunk (compilation, first touch) is not timed, then ``--repeats``
chunks of the same number of steps are. Reports element-steps/s of the fastest chunk (as
``timeit`` does: the machine is shared, and noise only ever adds time) and of the median one,
bond-steps/s, memory per element (state + constants) and the fitted cost exponent of time per
step ~ N^p (fastest chunks). This is a script, not a test: timings are noisy.
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np


def bench_scene(n_target: int, mean_stress="stable", model="many-body", plastic="off", surface="bonded",
                fracture=False, granular=False):
    """``plastic``: "off" (elastic material), "idle" (a yield stress the run never reaches: the
    plasticity passes run, nothing yields) or "yielding" (a perfectly plastic material with a
    yield stress of 1 kPa, stretched by :func:`measure`: every element yields every step).
    ``fracture``: a fracture-capable scene (physics.fracture, an HMH criterion of 1e30 Pa: every
    bond evaluates its pair stress tensor and criterion each step, nothing breaks). ``granular``:
    grains with Coulomb friction 0.5 and the broad phase on, stirred by :func:`measure` so that the
    contact list is rebuilt about every 100 steps: "broken" (``dem.contacts = "granular"``: every
    bond of the lattice broken, neighbours touch through the bond pass) or "loose" (the lattice
    without bonds: every contact is the broad phase's)."""
    from scene import DemSettings, Physics, Rectangle, Scene, material

    side = math.sqrt(n_target / (2 / math.sqrt(3)))
    plastic_kw = {"off": {}, "idle": dict(yield_stress=250e6, hardening={"kind": "linear", "H": 1e9}),
                  "yielding": dict(yield_stress=1e3)}[plastic]
    if fracture:
        plastic_kw["fracture"] = {"criterion": "hmh", "sigma_c": 1e30}
    extra = {}
    if granular:
        plastic_kw["friction"] = 0.5
        extra["contacts"] = "granular"
    mat = material("steel", rho=7800.0, E=200e9, nu=0.3, **plastic_kw)
    bcs, grav = (), (0.0, 0.0)
    if granular:  # (a box: fixed bottom and sides, gravity; the grains settle into contact)
        from scene import make_bc

        shape = Rectangle(0, 0, side, side)
        bcs = tuple(make_bc({"part": part, "kind": "fixed"}, set(shape.parts), "bc", False)
                    for part in ("bottom", "left", "right"))
        grav = (0.0, -9.81)
    return Scene(Rectangle(0, 0, side, side), (mat,), bcs=bcs,
                 physics=Physics(plane="strain", fracture=bool(fracture or granular), gravity=grav),
                 dem=DemSettings(spacing=1.0, damping="none", mean_stress=mean_stress, model=model, surface=surface,
                                 **extra))


def measure(n_target: int, threads: int, steps: int = 0, repeats: int = 5, fracture_test: str = "bounded",
            **kw) -> dict:
    """``fracture_test`` (with ``fracture``): "bounded", the kernels' own (a pair whose pair tensor
    cannot reach its strength skips the test, :func:`dem.fracture.bound_factor`: here every pair,
    the criterion being 1e30 Pa), or "every": the bound set to 0, so that every pair is tested
    each step (dem.kernels._break_pass), as in a scene loaded near its strength everywhere."""
    import numba

    from dem.simulation import Simulation

    numba.set_num_threads(threads)
    packing = None
    if kw.get("granular") == "loose":  # (the lattice without its bonds)
        from dem.packing import make_packing
        from dem.packing_base import Packing

        p = make_packing(bench_scene(n_target, **kw))
        e = np.zeros(0)
        packing = Packing(p.x, p.d, p.area, e.astype(np.int32), e.astype(np.int32), e, e, e, np.zeros((0, 2)),
                          None, p.kind)
    sim = Simulation(bench_scene(n_target, **kw), packing=packing)
    if kw.get("fracture") and fracture_test == "every":
        sim.model.fstr[:, 2] = 0.0
    rng = np.random.default_rng(0)
    sim.state.v[:] = 1e-6 * rng.standard_normal(sim.state.v.shape)
    if kw.get("granular"):  # stirred: the largest travel bound passes half the skin about every 100 steps
        sim.state.v[:] = 0.5 * sim.broad.skin / (100 * 6.0 * sim.dt) * rng.standard_normal(sim.state.v.shape)
    if kw.get("plastic") == "yielding":  # stretch along x by 1e-8 per step (~2 kPa of trial stress)
        sim.state.v[:, 0] += 1e-8 / sim.dt * (sim.packing.x[:, 0] - sim.packing.x[:, 0].mean())
    sim.advance(2)  # compile / warm up
    steps = steps or max(20, int(2e7 / sim.n))
    b0 = (sim.broad.builds, sim.broad.build_seconds) if sim.broad is not None else (0, 0.0)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.advance(steps)
        walls.append(time.perf_counter() - t0)
    wall, med = min(walls), float(np.median(walls))
    nbytes = sum(a.nbytes for a in vars(sim.state).values() if isinstance(a, np.ndarray))
    nbytes += sum(a.nbytes for a in vars(sim.model).values() if isinstance(a, np.ndarray))
    nbytes += sum(a.nbytes for a in vars(sim.packing).values() if isinstance(a, np.ndarray))
    yielding = float(np.mean(sim.state.Mi < 1.0)) if sim.state.Mi is not None else 0.0
    extra = {}
    if sim.broad is not None:  # the broad phase: how often and at what cost it rebuilt the list
        nb, tb = sim.broad.builds - b0[0], sim.broad.build_seconds - b0[1]
        extra = dict(rebuilds=nb, steps_per_rebuild=repeats * steps / max(nb, 1), rebuild_s=tb / max(nb, 1),
                     rebuild_share=tb / sum(walls), contacts_listed=len(sim.state.cpair),
                     contacts_touching=int(np.sum(sim.state.cst[:, 2] > 0)))
    return dict(n=sim.n, bonds=sim.packing.n_bonds, threads=threads, steps=steps, wall_s=wall, walls_s=walls, **extra,
                yielding=yielding, element_steps_per_s=sim.n * steps / wall,
                element_steps_per_s_median=sim.n * steps / med, bond_steps_per_s=sim.packing.n_bonds * steps / wall,
                bytes_per_element=nbytes / sim.n)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--mean-stress", default="stable", choices=["stable", "lagged"])
    ap.add_argument("--model", default="many-body", choices=["many-body", "pair-wise"])
    ap.add_argument("--plastic", nargs="?", const="idle", default="off", choices=["off", "idle", "yielding"],
                    help="a material with a yield stress: never reached (idle, the default of a bare "
                         "--plastic) or reached by every element every step (yielding)")
    ap.add_argument("--repeats", type=int, default=5, help="timed chunks per size and thread count")
    ap.add_argument("--surface", default="bonded", choices=["bonded", "closed"],
                    help="dem.surface: the paper's (5) or the closed surface cells (dem.surface)")
    ap.add_argument("--fracture", action="store_true",
                    help="a fracture-capable scene where nothing breaks (criterion evaluated every step)")
    ap.add_argument("--fracture-test", default="bounded", choices=["bounded", "every"],
                    help="with --fracture: every: every pair tested each step (the bound off)")
    ap.add_argument("--granular", choices=["broken", "loose"],
                    help="grains, the broad phase on, stirred: every bond broken, or no bond at all")
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    rows = []
    print(f"{'N':>9} {'bonds':>9} {'thr':>3} {'steps':>6} {'el-steps/s':>11} {'(median)':>10} {'bond-steps/s':>12}"
          f" {'B/elem':>7} {'yielding':>8}")
    for n in a.sizes:
        for th in a.threads:
            kw = dict(surface=a.surface) if a.surface != "bonded" else {}  # (older trees: no such setting)
            if a.fracture:
                kw["fracture"] = True
                if a.fracture_test != "bounded":
                    kw["fracture_test"] = a.fracture_test
            if a.granular:
                kw["granular"] = a.granular
            r = measure(int(n), th, repeats=a.repeats, mean_stress=a.mean_stress, model=a.model, plastic=a.plastic,
                        **kw)
            rows.append(r)
            print(f"{r['n']:>9} {r['bonds']:>9} {th:>3} {r['steps']:>6} {r['element_steps_per_s']:>11.3e} "
                  f"{r['element_steps_per_s_median']:>10.3e} {r['bond_steps_per_s']:>12.3e} "
                  f"{r['bytes_per_element']:>7.0f} {r['yielding']:>8.1%}", flush=True)
            if "rebuilds" in r:
                every = (f"one per {r['steps_per_rebuild']:.0f} steps, {1e3 * r['rebuild_s']:.1f} ms each"
                         if r["rebuilds"] else f"none in {a.repeats * r['steps']} steps")
                print(f"{'':>9} broad phase: {r['rebuilds']} rebuilds, {every}, {r['rebuild_share']:.1%} of the time; "
                      f"{r['contacts_listed']} listed, {r['contacts_touching']} touching", flush=True)
    for th in a.threads:
        sel = [r for r in rows if r["threads"] == th]
        if len(sel) >= 2:
            x = np.log([r["n"] for r in sel])
            y = np.log([r["wall_s"] / r["steps"] for r in sel])
            p = np.polyfit(x, y, 1)[0]
            print(f"threads={th}: time per step ~ N^{p:.3f}")
            for r in sel:
                r["cost_exponent"] = p
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=2)
    return rows


if __name__ == "__main__":
    main()
