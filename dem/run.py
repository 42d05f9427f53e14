"""Run a scene with the DEM: frames, checkpoints, resume and a failure-safe last good state.

:func:`run_scene` drives a :class:`~dem.simulation.Simulation` in chunks whose boundaries lie on
global grids (multiples of ``chunk`` and ``dem.checkpoint_interval`` steps, multiples of
``dem.output_interval`` seconds), so a run resumed from a checkpoint takes exactly the same
steps as an uninterrupted one and ends bit-identically (with one numba thread: parallel
reductions are otherwise not deterministic).

Files in ``out_dir``: ``dem_*.vtu`` + ``dem.pvd`` (frames), ``checkpoint.npz``, ``summary.json``
and, after a blow-up, ``last_good.npz``. All are written atomically.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from .output import VtuWriter, write_summary_json
from .progress import Progress
from .simulation import Simulation, SimulationError
from .state import State

CHUNK = 2000


class CheckpointError(ValueError):
    """A checkpoint that does not belong to the scene being run."""


def _meta(sim, phase, settle_t0):
    return dict(scene=sim.scene.name, n=sim.n, n_bonds=sim.packing.n_bonds, dt=sim.dt,
                phase=phase, settle_t0=settle_t0, out=sim.report, history=sim.history.as_array(),
                prog_t=sim.prog_t, prog_f=sim.prog_f, prog_E=sim.prog_E)


def save_checkpoint(sim, path, phase="load", settle_t0=float("nan")):
    sim.state.save(path, **_meta(sim, phase, settle_t0))


def load_checkpoint(sim, path) -> dict:
    """Load ``path`` into ``sim`` (state, history, last outputs) after checking it fits."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        state, meta = State.load(path)
    except Exception as e:  # noqa: BLE001 - any unreadable file is a user error here
        raise CheckpointError(f"checkpoint {str(path)!r} cannot be read: {e}") from None
    want = {"n": sim.n, "n_bonds": sim.packing.n_bonds, "dt": sim.dt}
    for key, val in want.items():
        if key not in meta:
            raise CheckpointError(f"checkpoint {str(path)!r} has no '{key}' record")
        got = meta[key].item() if hasattr(meta[key], "item") else meta[key]
        if got != val:
            raise CheckpointError(f"checkpoint {str(path)!r} does not match the scene: {key} = {got!r} in the "
                                  f"checkpoint, {val!r} for scene {sim.scene.name!r}")
    if state.kin.shape != sim.state.kin.shape or state.bst.shape != sim.state.bst.shape:
        raise CheckpointError(f"checkpoint {str(path)!r} has arrays of the wrong shape for this scene")
    sim.state = state
    if "out" in meta:
        sim.report[:] = meta["out"]
    if "history" in meta and np.size(meta["history"]):
        sim.history.rows = [list(r) for r in np.atleast_2d(meta["history"])]
    if "prog_t" in meta:
        sim.prog_t = np.asarray(meta["prog_t"], float).copy()
        sim.prog_f = np.asarray(meta["prog_f"], float).copy()
        sim.prog_E = np.asarray(meta["prog_E"], float).reshape(len(sim.prog_t), 3).copy()
    return meta


def run_scene(scene, out_dir, progress=True, resume=None, until=None, chunk=CHUNK) -> Simulation:
    """Run ``scene`` with the DEM, writing frames, checkpoints and a summary to ``out_dir``.

    ``resume``: a checkpoint path to continue from. ``until``: stop at this simulated time
    (no settling; a checkpoint is written), e.g. to split a run. On :class:`SimulationError`
    the last good state is written to ``out_dir/last_good.npz`` and the error re-raised."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    sim = Simulation(scene)
    d = scene.dem
    ckpt_path = out / "checkpoint.npz"
    phase, settle_t0 = "load", math.nan
    if resume is not None:
        meta = load_checkpoint(sim, resume)
        phase = str(meta.get("phase", "load"))
        settle_t0 = float(meta.get("settle_t0", math.nan))
    writer = VtuWriter(out, resume=resume is not None)
    t_end = scene.loading.duration if until is None else float(until)
    settle = d.settle and until is None
    ck = d.checkpoint_interval
    dt = sim.dt
    bar = Progress(progress, t_end)

    def _out_index(t):
        """Number of output times k * output_interval reached by time t (within dt/2)."""
        return math.floor((t + 0.5 * dt) / d.output_interval) if d.output_interval else 0

    last_out = [_out_index(sim.state.t)]

    def n_next(limit_steps):
        """Steps to the next chunk/checkpoint/output boundary (at most ``limit_steps``)."""
        s = sim.state.step
        n = min(limit_steps, chunk - s % chunk)
        if ck:
            n = min(n, ck - s % ck)
        if d.output_interval:
            k = _out_index(sim.state.t) + 1
            n = min(n, max(1, int(math.ceil((k * d.output_interval - sim.state.t) / dt - 0.5))))
        return max(1, n)

    def after_chunk():
        if ck and sim.state.step % ck == 0:
            save_checkpoint(sim, ckpt_path, phase, settle_t0)
        if d.output_interval and _out_index(sim.state.t) > last_out[0]:
            writer(sim)
            last_out[0] = _out_index(sim.state.t)

    if resume is not None:
        writer.drop_after(sim.state.t)
    try:
        if not writer.entries:
            writer(sim)
        if phase == "load":
            while sim.state.t < t_end - 0.5 * dt:
                left = max(1, int(math.ceil((t_end - sim.state.t) / dt - 0.5)))
                sim.advance(n_next(left))
                bar.update(sim.state.t)
                after_chunk()
            if settle:
                phase, settle_t0 = "settle", sim.state.t
        if phase == "settle":
            _settle(sim, settle_t0, n_next, after_chunk, bar)
            phase = "done"
    except SimulationError as e:
        bar.close()
        good = e.state if e.state is not None else sim.state
        good.save(out / "last_good.npz", **_meta(sim, phase, settle_t0))
        raise
    bar.close()
    writer(sim)
    save_checkpoint(sim, ckpt_path, phase, settle_t0)
    write_summary_json(sim, out / "summary.json", wall_time=time.perf_counter() - wall0)
    return sim


def _settle(sim, t0, n_next, after_chunk, bar):
    """Hold the load until the unbalanced-force ratio falls below ``dem.equilibrium_tol`` (as
    :meth:`Simulation.settle`, with chunk boundaries on the global grid)."""
    d = sim.scene.dem
    tol = d.equilibrium_tol
    max_time = d.max_settle_time or 5.0 * max(sim.scene.loading.duration, 1000 * sim.dt)
    t_stop = t0 + max_time
    sim._extend_programme(t_stop)
    while sim.state.t < t_stop:
        left = max(1, int(math.ceil((t_stop - sim.state.t) / sim.dt)))
        n = n_next(left)
        done = sim.advance(n, stop_ratio=tol)
        bar.note(f"settling: ratio {sim.unbalanced_ratio:.2e}")
        if done < n or sim.unbalanced_ratio < tol:  # stopped early: the ratio fell below tol
            return True
        after_chunk()
    return False
