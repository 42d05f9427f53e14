"""Per-call overhead of one-step ``Simulation.advance`` calls (issue 11, finding 1), the threading
layer choice of dem.jit, and the kernel interface's bundles (no compiled entry point takes more
than 12 arguments)."""
import inspect
import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest

from benchmarks.dem_overhead import batch_times, overhead_sim

ROOT = Path(__file__).resolve().parents[1]
MAX_ARGS = 12


@pytest.mark.parametrize("kernel", ["serial", "parallel"])
def test_advance_one_step_cost_does_not_grow(kernel):
    """3 batches of 1500 calls of advance(1) on the 36-element periodic cell: the third batch
    costs less than 1.3x the first (each batch timed as 3x its fastest third) in at least one of
    three tries. Under numba's TBB layer the cost grew without bound (issue 11: 10 s, 32 s, 177 s
    for 2000 calls), in every try (a cost that grows keeps growing); a load spike on this shared
    host once gave one try 1.54 (stop 18), which the next tries do not repeat."""
    sim = overhead_sim(kernel)
    sim.advance(1)
    ratios = []
    for _ in range(3):
        walls = batch_times(lambda: sim.advance(1), calls=1500, batches=3, parts=3)
        ratios.append(walls[2] / walls[0])
        if ratios[-1] < 1.3:
            break
    assert sim.state.step == 1 + len(ratios) * 3 * 1500
    assert min(ratios) < 1.3, ratios


def test_growth_check_detects_a_growing_cost():
    """The batch ratio catches a per-call cost that grows with the number of calls."""
    hist = []

    def growing():
        hist.append(1.0)
        sum(hist)

    walls = batch_times(growing, calls=1500, batches=3, parts=3)
    assert walls[2] / walls[0] > 1.3, walls


def test_history_and_last_good_state_cost_no_allocation_per_call():
    """The last good state is kept in one buffer, reused by every call (no State copy per call)."""
    sim = overhead_sim("serial")
    sim.advance(1)
    buf = sim._good
    sim.advance(1)
    assert sim._good is buf and buf is not sim.state
    assert buf.step == 1 and sim.state.step == 2  # the state before the last call


def _layer_in_subprocess(env_layer):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    if env_layer:
        env["NUMBA_THREADING_LAYER"] = env_layer
    code = ("import numba, numpy as np, dem.jit\n"
            "@numba.njit(parallel=True, cache=False)\n"
            "def f(a):\n"
            "    for i in numba.prange(a.shape[0]):\n"
            "        a[i] = i\n"
            "f(np.zeros(4))\n"
            "print(dem.jit.THREADING_LAYER, numba.threading_layer())\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
                       check=False)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


def test_threading_layer_is_chosen_and_env_override_kept():
    """demfem asks for omp (workqueue where no OpenMP runtime loads), whatever TBB library is
    installed; NUMBA_THREADING_LAYER, when set, wins."""
    asked, used = _layer_in_subprocess("")
    assert asked in ("omp", "workqueue") and used == asked
    assert _layer_in_subprocess("workqueue") == ["workqueue", "workqueue"]


def _too_many_args(module):
    """The compiled entry points of ``module`` (numba functions that are called, not inlined)
    that take more than MAX_ARGS arguments, as 'name (count)'."""
    out = []
    for name, obj in vars(module).items():
        if (isinstance(obj, numba.core.registry.CPUDispatcher) and obj.py_func.__module__ == module.__name__
                and obj.targetoptions.get("inline", "never") != "always"):
            n = len(inspect.signature(obj.py_func).parameters)
            if n > MAX_ARGS:
                out.append(f"{name} ({n})")
    return out


def test_no_compiled_entry_point_takes_more_than_12_arguments():
    """Every compiled entry point of the kernels (the drivers, the passes, the helpers they call)
    takes at most 12 arguments: the kernels read bundles (dem.kernels docstring)."""
    from dem import gather, kernels, plastic

    for mod in (kernels, plastic, gather):
        assert _too_many_args(mod) == [], mod.__name__
    for driver in (kernels.run_steps, kernels.run_steps_serial):
        assert len(inspect.signature(driver.py_func).parameters) == 11  # (the ten bundles and the contacts')
    from dem import contacts

    assert _too_many_args(contacts) == []


def test_argument_count_check_flags_a_long_signature():
    import types

    from dem.jit import njit

    mod = types.ModuleType("fake_kernels")

    def wide(a, b, c, d, e, f, g, h, i, j, k, m, n):
        return a

    def inlined(a, b, c, d, e, f, g, h, i, j, k, m, n):
        return a

    wide.__module__ = inlined.__module__ = mod.__name__
    mod.wide = njit(wide, cache=False)
    mod.inlined = njit(inlined, inline="always", cache=False)
    assert _too_many_args(mod) == ["wide (13)"]


def test_dem_public_face_and_its_example(monkeypatch):
    """``import dem`` gives Simulation, SimulationError, make_packing and run_scene, and the
    package docstring's example runs as written (from the repository root)."""
    import doctest

    import dem
    from dem.run import run_scene
    from dem.simulation import Simulation

    assert sorted(dem.__all__) == ["Simulation", "SimulationError", "make_packing", "run_scene"]
    assert dem.Simulation is Simulation and dem.run_scene is run_scene
    monkeypatch.chdir(ROOT)
    res = doctest.testmod(dem)
    assert res.attempted >= 5 and res.failed == 0
