"""Per-call overhead of ``Simulation.advance(1)``: batches of one-step calls on a small periodic cell.

Run: ``python -m benchmarks.dem_overhead [--calls 2000] [--batches 3] [--kernel auto] [--threads N]``.
A 36-element periodic cell (``dem.homogeneous.periodic_scene``, 6 cells across) under a macroscopic
strain ramp is stepped one step per call, as coupled or step-by-step drivers do; the first call
(compilation) is not timed. Prints the wall time of each batch, the time per call and the ratio of
the last batch to the first (1 when the cost per call does not grow), and the numba threading
layer in use. This is a script, not a test: timings are noisy on a shared machine.

Measured on the shared 2-core machine (6 processes compiling and testing beside it), 36
elements, 2 numba threads, ms per call of the three batches:

==================================  ==================  =====================
                                    5c5933a (before)    this version (after)
==================================  ==================  =====================
auto, no TBB library                1.91, 0.86, 0.96    0.086, 0.084, 0.083
auto, libtbb12 present              3.19, 15.1, 23.7    0.098, 0.083, 0.082
==================================  ==================  =====================

(before: 1000 calls a batch with TBB, numba picked tbb; after: ``dem.jit`` asks for omp and
``auto`` takes the one-thread kernel below ``dem.simulation.SERIAL_BELOW`` elements.) The layer
choice, 1000 calls a batch, after: omp 0.054, 0.060, 0.065 (one-thread kernel) and 0.30, 0.16,
0.45 (parallel kernel); workqueue 0.14, 0.13, 0.20 and 0.13, 0.11, 0.11; tbb (parallel kernel)
0.48, 1.32, 2.73, still growing.
"""
from __future__ import annotations

import argparse
import json
import math
import time


def overhead_sim(kernel="auto"):
    """The benchmark's simulation: a 36-element periodic cell, elastic, locally damped."""
    from dem.homogeneous import periodic_scene
    from dem.simulation import Simulation
    from scene import material

    mat = material("a", rho=2000.0, E=70e9, nu=0.3)
    return Simulation(periodic_scene(mat, "strain", (1e-6, 0.0, 0.0), n_cells=6), kernel=kernel)


def batch_times(call, calls=2000, batches=3, parts=1):
    """Wall time (s) of each of ``batches`` consecutive batches of ``calls`` calls of ``call()``.
    With ``parts`` > 1 a batch is timed in that many equal parts and counts as ``parts`` times its
    fastest part (noise on a shared machine only ever adds time; a cost that grows still shows)."""
    walls = []
    n = max(1, calls // parts)
    for _ in range(batches):
        best = math.inf
        for _ in range(parts):
            t0 = time.perf_counter()
            for _ in range(n):
                call()
            best = min(best, time.perf_counter() - t0)
        walls.append(best * calls / n)
    return walls


def measure(calls=2000, batches=3, kernel="auto", threads=0, parts=1):
    """Wall time (s) of each of ``batches`` batches of ``calls`` calls of ``advance(1)``."""
    import numba

    if threads:
        numba.set_num_threads(threads)
    sim = overhead_sim(kernel)
    sim.advance(1)  # compile / warm up
    walls = batch_times(lambda: sim.advance(1), calls, batches, parts)
    return dict(n=sim.n, calls=calls, kernel=kernel, threads=numba.get_num_threads(),
                layer=numba.threading_layer(), walls_s=walls, ms_per_call=[1e3 * w / calls for w in walls],
                ratio=walls[-1] / walls[0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000, help="calls of advance(1) per batch")
    ap.add_argument("--batches", type=int, default=3)
    ap.add_argument("--kernel", default="auto", choices=["auto", "serial", "parallel"])
    ap.add_argument("--threads", type=int, default=0, help="numba threads (0: numba's default)")
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    r = measure(a.calls, a.batches, a.kernel, a.threads)
    print(f"N = {r['n']}, kernel {r['kernel']}, {r['threads']} thread(s), threading layer {r['layer']}")
    for k, (w, ms) in enumerate(zip(r["walls_s"], r["ms_per_call"]), 1):
        print(f"batch {k}: {a.calls} calls in {w:.3f} s, {ms:.4f} ms per call")
    print(f"last / first batch: {r['ratio']:.3f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(r, f, indent=2)
    return r


if __name__ == "__main__":
    main()
