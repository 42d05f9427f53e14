"""The one shared numba wrapper: cached compilation, the fast-math flags that are safe here, and
the choice of numba's threading layer.

``nnan``/``ninf`` are left out on purpose: the integrator detects blow-ups by testing for
non-finite values, which full fast-math would optimise away.

Threading layer: numba takes the first of tbb, omp, workqueue that loads. Where a TBB library is
installed (Debian's ``libtbb12`` comes with several packages) numba picks it, and many short
``Simulation.advance`` calls then slow down without bound (issue 11: 2000 calls of ``advance(1)``
on a 36-element cell took 10 s, 32 s, 177 s). demfem therefore asks for ``omp`` (GNU OpenMP:
safe for calls from several Python threads, as a threaded dask worker makes; not fork-safe once
its threads run) and falls back to ``workqueue`` (which aborts on concurrent calls from several
threads) where no OpenMP runtime loads. ``NUMBA_THREADING_LAYER`` in the environment, when set,
is kept. Measured per-call times of one-step calls (``benchmarks/dem_overhead.py``, 36
elements, 2 threads, ms): omp 0.054-0.065 with the one-thread kernel that ``auto`` takes there,
workqueue 0.13-0.20; tbb grows (0.48, 1.32, 2.73 over three batches, parallel kernel).
"""
import os

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

#: the layers demfem asks for, in order of preference (see the module docstring)
LAYERS = ("omp", "workqueue")


def choose_threading_layer(environ=os.environ):
    """Set ``numba.config.THREADING_LAYER`` to the first of :data:`LAYERS` that loads, unless
    ``NUMBA_THREADING_LAYER`` is set in ``environ``; returns the layer asked for (the env's
    value when set). Takes effect only before the first parallel function runs."""
    env = environ.get("NUMBA_THREADING_LAYER", "").strip()
    if env:
        return env
    for layer in LAYERS:
        if _loads(layer):
            numba.config.THREADING_LAYER = layer
            return layer
    return numba.config.THREADING_LAYER


def _loads(layer):
    try:
        if layer == "omp":
            from numba.np.ufunc import omppool  # noqa: F401
        elif layer == "workqueue":
            from numba.np.ufunc import workqueue  # noqa: F401
        else:
            return False
    except (ImportError, OSError):
        return False
    return True


THREADING_LAYER = choose_threading_layer()


def njit(*args, parallel=False, **kw):
    opts = dict(cache=True, fastmath=FASTMATH, nogil=True, error_model="numpy", parallel=parallel)
    opts.update(kw)
    if args and callable(args[0]):
        return numba.njit(**opts)(args[0])
    return numba.njit(*args, **opts)


prange = numba.prange
