"""Run a scene with the DEM: frames, checkpoints, resume, a verdict, and a failure-safe last good state.

:func:`run_scene` drives a :class:`~dem.simulation.Simulation` in chunks whose boundaries lie on
global grids (multiples of ``chunk`` and ``dem.checkpoint_interval`` steps, multiples of
``dem.output_interval`` seconds), so a run resumed from a checkpoint takes exactly the same
steps as an uninterrupted one and ends bit-identically (with one numba thread: parallel
reductions are otherwise not deterministic).

Files in ``out_dir``: ``dem_*.vtu`` + ``dem.pvd`` (frames), ``checkpoint.npz``, ``summary.json``
and, after a blow-up, ``last_good.npz``. All are written atomically. A fresh (non-resume) run
first removes what an earlier demfem run left in the folder (:func:`dem.output.clean_outputs`).

Verdict (``summary.json``: ``converged``, ``unbalanced_ratio``, ``equilibrium_tol``, ``failure``):
a run that settles must reach ``dem.equilibrium_tol`` within ``dem.max_settle_time``; otherwise
:class:`EquilibriumError` is raised after every file has been written (the checkpoint stays in
the settle phase, so raising ``dem.max_settle_time`` and resuming continues the settling). A
plastic run whose displacement keeps growing under the held load is reported as plastic
collapse. A run that ends with an element stress intensity above the yield stress
sigma_y(ep) of its hardening curve by more than ``YIELD_RTOL`` fails in the same way.

Signals: SIGINT (Ctrl-C) and SIGTERM make the run stop at the next chunk boundary (on the
global grid, so that resuming is bit-identical), write ``checkpoint.npz``, a frame of the current
state and a ``summary.json`` marked ``finished: false``, and raise :class:`RunInterrupted`
(the CLI exits 130 / 143). A second Ctrl-C interrupts at once (Python's KeyboardInterrupt).
"""
from __future__ import annotations

import hashlib
import math
import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .output import VtuWriter, clean_outputs, write_crack_csv, write_summary_json
from .progress import Progress
from .simulation import Simulation, SimulationError
from .state import State

CHUNK = 2000
# Largest accepted relative excess of an element's stress intensity over sigma_y(ep) in any run that
# exits 0 (issue 11). The element stress is the average of the pair-level corrections; measured on
# the perfectly plastic thick cylinder (examples/lame.toml geometry, aluminium, sigma_y = 250 MPa,
# spacing 0.025 m, 1107 elements) the settled states sit inside the yield surface: max
# intensity / sigma_y(ep) - 1 = -3.2e-3 at 0.8 p_lim and -2.4e-3 at 0.97 p_lim (no element yielding
# in the last step). A run that ends while elements are still yielding (dem.settle = false, or
# until=...) departs further: 21 of 1107 elements up to +2.3e-5 at the end of the 0.97 p_lim ramp,
# the pair-level correction's own departure from the exact return. Such a run fails (exit 1) with
# a message that says so and names the remedy (settle the run); summary.json reports the figure of
# every run (max_yield_excess).
YIELD_RTOL = 1e-6
# a settle window that ends with the maximum displacement still growing by more than this fraction
# over its second half, with elements yielding, is reported as plastic collapse
COLLAPSE_GROWTH = 1e-3


class CheckpointError(ValueError):
    """A checkpoint that does not belong to the scene being run."""


class EquilibriumError(SimulationError):
    """The run ended without the equilibrium (or the yield condition) the scene asks for.
    ``summary`` is the written summary dict; ``sim`` the simulation at the end."""

    def __init__(self, message, sim=None, summary=None):
        super().__init__(message, step=sim.state.step if sim is not None else None)
        self.sim, self.summary = sim, summary


class RunInterrupted(Exception):
    """SIGINT/SIGTERM: the run stopped at a chunk boundary; ``checkpoint`` holds it."""

    def __init__(self, signum, checkpoint, sim):
        self.signum, self.checkpoint, self.sim = signum, Path(checkpoint), sim
        name = signal.Signals(signum).name
        super().__init__(f"interrupted ({name}) at t = {sim.state.t:.6g} s, step {sim.state.step}; "
                         f"checkpoint written to {checkpoint}")

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum)


# Settings that change neither the state nor the step sequence of a run: a checkpoint stays valid
# when they change (e.g. raise max_settle_time and resume).
_HASH_NEUTRAL = {"output_interval": 0.0, "checkpoint_interval": 0, "max_settle_time": 0.0, "equilibrium_tol": 1e-5,
                     "settle": True}


def scene_hash(scene) -> str:
    """A hash of everything in ``scene`` that decides the DEM's trajectory (geometry, materials,
    regions, boundary conditions, loading, physics, DEM settings other than output, checkpoint
    and settling controls; not the name or the FEM settings)."""
    from scene.settings import FemSettings

    neutral = scene.with_(name="(hash)", fem=FemSettings(), dem=replace(scene.dem, **_HASH_NEUTRAL))
    return hashlib.sha256(repr(neutral).encode("utf-8")).hexdigest()[:16]


def _meta(sim, phase, settle_t0, **extra):
    return dict(scene=sim.scene.name, scene_hash=scene_hash(sim.scene), n=sim.n, n_bonds=sim.packing.n_bonds,
                dt=sim.dt, phase=phase, settle_t0=settle_t0, out=sim.report, history=sim.history.as_array(),
                prog_t=sim.prog_t, prog_f=sim.prog_f, prog_E=sim.prog_E, **extra)


def save_checkpoint(sim, path, phase="load", settle_t0=float("nan"), **extra):
    sim.state.save(path, **_meta(sim, phase, settle_t0, **extra))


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
    h = scene_hash(sim.scene)
    if "scene_hash" not in meta:
        raise CheckpointError(f"checkpoint {str(path)!r} has no scene hash (written by an older demfem), so it "
                              "cannot be checked against the scene; run without --resume to start afresh")
    got = str(meta["scene_hash"])
    if got != h:
        raise CheckpointError(f"checkpoint {str(path)!r} was written for a different scene (scene hash {got} in the "
                              f"checkpoint, {h} for scene {sim.scene.name!r}): the geometry, materials, boundary "
                              "conditions, loading or DEM settings changed; run without --resume to start afresh")
    if state.kin.shape != sim.state.kin.shape or state.bst.shape != sim.state.bst.shape:
        raise CheckpointError(f"checkpoint {str(path)!r} has arrays of the wrong shape for this scene")
    sim.state = state
    if "out" in meta:
        sim.report[:len(meta["out"])] = meta["out"]  # (a checkpoint of before the energy columns: fewer)
    if "history" in meta and np.size(meta["history"]):
        sim.history.rows = [list(r) for r in np.atleast_2d(meta["history"])]
    if "prog_t" in meta:
        sim.prog_t = np.asarray(meta["prog_t"], float).copy()
        sim.prog_f = np.asarray(meta["prog_f"], float).copy()
        sim.prog_E = np.asarray(meta["prog_E"], float).reshape(len(sim.prog_t), 3).copy()
    return meta


# ----------------------------------------------------------------------------- yield check
def yield_excess(sim, rtol=YIELD_RTOL) -> dict:
    """How far the final element stresses sit from the yield surface: for every element of a
    plastic material, r = intensity / sigma_y(ep) - 1 (> 0: outside). Returns the worst r over all
    plastic elements and over those that yielded in the last step (return coefficient < 1), the
    number of elements with r > rtol (default YIELD_RTOL), and the element of the worst r."""
    out = {"max_yield_excess": None, "max_yield_excess_yielding": None, "n_above_yield": 0, "worst_element": None,
               "n_yielding": 0}
    mats = sim.scene.materials
    mid = np.asarray(sim.model.mat_id)
    plastic = np.array([m.plastic for m in mats])[mid] if sim.scene.plastic else np.zeros(sim.n, bool)
    if not plastic.any():
        return out
    ep = np.asarray(sim.state.ep, float)
    sy = np.empty(sim.n)
    for k, m in enumerate(mats):
        sel = mid == k
        if m.plastic and sel.any():
            sy[sel] = m.hardening.sigma_y(ep[sel])
    r = np.where(plastic, sim.intensity() / np.where(plastic, sy, 1.0) - 1.0, -np.inf)
    yl = plastic & (np.asarray(sim.state.Mi) < 1.0)
    k = int(np.argmax(r))
    out.update(max_yield_excess=float(r[k]), worst_element=k, n_above_yield=int(np.sum(r > rtol)),
               n_yielding=int(np.sum(yl)),
               max_yield_excess_yielding=float(np.max(r[yl])) if yl.any() else None)
    return out


# ----------------------------------------------------------------------------- signals
class _Signals:
    """SIGINT/SIGTERM set a flag (checked at chunk boundaries) while the run is in progress; a
    second SIGINT raises KeyboardInterrupt at once. Only in the main thread (elsewhere a no-op)."""

    def __init__(self, enabled=True):
        self.got = None
        self.old = {}
        self.enabled = enabled and threading.current_thread() is threading.main_thread()

    def _handler(self, signum, frame):
        if self.got is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.got = signum

    def __enter__(self):
        if self.enabled:
            for s in (signal.SIGINT, signal.SIGTERM):
                self.old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, h in self.old.items():
            signal.signal(s, h)
        return False


# ----------------------------------------------------------------------------- the run
def run_scene(scene, out_dir, progress=True, resume=None, until=None, chunk=CHUNK, handle_signals=True,
              strict=True) -> Simulation:
    """Run ``scene`` with the DEM, writing frames, checkpoints and a summary to ``out_dir``.

    ``resume``: a checkpoint path to continue from. ``until``: stop at this simulated time
    (no settling; a checkpoint is written), e.g. to split a run. On :class:`SimulationError`
    the last good state is written to ``out_dir/last_good.npz`` and the error re-raised.
    ``strict``: raise :class:`EquilibriumError` (after writing every file) when the verdict is
    a failure. ``handle_signals``: SIGINT/SIGTERM stop the run cleanly (:class:`RunInterrupted`)."""
    from scene.constraints import check_supported

    from .memory import check_memory

    check_supported(scene)
    check_memory(scene)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clean_outputs(out, temporaries_only=resume is not None)
    wall0 = time.perf_counter()
    sim = Simulation(scene)
    d = scene.dem
    ckpt_path = out / "checkpoint.npz"
    phase, settle_t0 = "load", math.nan
    interrupted_frame = False
    if resume is not None:
        meta = load_checkpoint(sim, resume)
        phase = str(meta.get("phase", "load"))
        settle_t0 = float(meta.get("settle_t0", math.nan))
        interrupted_frame = bool(meta.get("interrupt_frame", False))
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
            n = min(n, max(1, math.ceil((k * d.output_interval - sim.state.t) / dt - 0.5)))
        return max(1, n)

    sig = _Signals(handle_signals)

    def after_chunk():
        if ck and sim.state.step % ck == 0:
            save_checkpoint(sim, ckpt_path, phase, settle_t0)
        wrote = False
        if d.output_interval and _out_index(sim.state.t) > last_out[0]:
            writer(sim)
            last_out[0] = _out_index(sim.state.t)
            wrote = True
        if sig.got is not None:
            _interrupt(wrote)

    def _interrupt(wrote_regular):
        bar.close()
        extra = {}
        if not wrote_regular:  # a frame of the state at the interruption (dropped again on resume)
            writer(sim)
            extra["interrupt_frame"] = True
        save_checkpoint(sim, ckpt_path, phase, settle_t0, **extra)
        write_summary_json(sim, out / "summary.json", wall_time=time.perf_counter() - wall0,
                           verdict=dict(finished=False, converged=False, equilibrium_tol=d.equilibrium_tol,
                                        failure=f"interrupted by {signal.Signals(sig.got).name}",
                                        **yield_excess(sim)))
        raise RunInterrupted(sig.got, ckpt_path, sim)

    if resume is not None:
        if interrupted_frame:  # the frame written at the interruption is not on the output grid
            writer.entries = [e for e in writer.entries if e[0] < sim.state.t]
        writer.drop_after(sim.state.t)
    verdict = {"finished": True, "settled": None, "equilibrium_tol": d.equilibrium_tol, "failure": None}
    with sig:
        try:
            if not writer.entries:
                writer(sim)
            if phase == "load":
                while sim.state.t < t_end - 0.5 * dt:
                    left = max(1, math.ceil((t_end - sim.state.t) / dt - 0.5))
                    sim.advance(n_next(left))
                    bar.update(sim.state.t)
                    after_chunk()
                if settle:
                    phase, settle_t0 = "settle", sim.state.t
            if phase == "settle":
                ok, info = _settle(sim, settle_t0, n_next, after_chunk, bar)
                verdict["settled"] = ok
                if ok:
                    phase = "done"
                else:
                    verdict["failure"] = _no_equilibrium_message(sim, info)
            elif phase == "done":
                verdict["settled"] = True
        except SimulationError as e:
            bar.close()
            good = e.state if e.state is not None else sim.state
            good.save(out / "last_good.npz", **_meta(sim, phase, settle_t0))
            raise
        bar.close()
        writer(sim)
        save_checkpoint(sim, ckpt_path, phase, settle_t0)
        rtol = YIELD_RTOL
        ye = yield_excess(sim, rtol)
        verdict.update(ye)
        verdict["yield_rtol"] = rtol
        if verdict["failure"] is None and ye["max_yield_excess"] is not None and ye["max_yield_excess"] > rtol:
            mat = scene.materials[int(sim.model.mat_id[ye["worst_element"]])]
            verdict["failure"] = (
                f"the yield condition is violated: {ye['n_above_yield']} of {sim.n} elements end above the yield "
                f"stress sigma_y(ep) of material {mat.name!r}, up to {100 * ye['max_yield_excess']:.3g} % "
                f"(element {ye['worst_element']}, intensity {sim.intensity()[ye['worst_element']]:.4g} Pa); "
                + ("the load is likely above what the body can carry (plastic collapse)" if verdict["settled"] else
                   "the run ended out of equilibrium while elements yield (the pair-level correction departs from "
                   "the exact return there): let it settle (dem.settle = true) before reading its stresses"))
        if settle:
            conv = bool(verdict["settled"]) and verdict["failure"] is None
        else:  # no settling asked for: converged means the state is in equilibrium at the end
            conv = sim.unbalanced_ratio <= d.equilibrium_tol and verdict["failure"] is None
        verdict["converged"] = conv
        summ = write_summary_json(sim, out / "summary.json", wall_time=time.perf_counter() - wall0, verdict=verdict)
        if sim.contacts:  # the crack log (the crack path is in the frames' dem_cracks_*.vtu)
            write_crack_csv(out / "cracks.csv", sim)
    if strict and verdict["failure"] is not None:
        raise EquilibriumError(verdict["failure"], sim, summ)
    return sim


def _no_equilibrium_message(sim, info) -> str:
    d = sim.scene.dem
    tol = d.equilibrium_tol
    ratio = sim.unbalanced_ratio
    t_held = info["t_held"]
    u0, umid, u1 = info["u_start"], info["u_mid"], info["u_end"]
    yielding = int(np.sum(np.asarray(sim.state.Mi) < 1.0)) if sim.scene.plastic else 0
    growth = (u1 - umid) / max(u1, 1e-300)
    if sim.scene.plastic and yielding and growth > COLLAPSE_GROWTH:
        return (f"no equilibrium under the held load: plastic collapse - the displacement keeps growing (max |u| "
                f"{u0:.4g} m at the end of the loading, {u1:.4g} m after {t_held:.4g} s of holding, "
                f"+{100 * growth:.3g} % over the second half of the window) with {yielding} of {sim.n} elements "
                "yielding: the load "
                f"exceeds what the body can carry (unbalanced-force ratio {ratio:.3g}, tolerance {tol:.3g})")
    why = (f"; {yielding} of {sim.n} elements are yielding, so the load may exceed what the body can carry "
           "(plastic collapse): compare it with the limit load, or" if yielding else ";")
    return (f"no equilibrium: the unbalanced-force ratio is {ratio:.3g} after {t_held:.4g} s of settling, above "
            f"dem.equilibrium_tol = {tol:.3g}{why} raise dem.max_settle_time (the settling window) and resume "
            "from the checkpoint, or check the loads")


def _umax(sim):
    u = sim.displacement
    return float(np.max(np.hypot(u[:, 0], u[:, 1]))) if sim.n else 0.0


def _settle(sim, t0, n_next, after_chunk, bar):
    """Hold the load until the unbalanced-force ratio falls below ``dem.equilibrium_tol`` (as
    :meth:`Simulation.settle`, with chunk boundaries on the global grid). Returns (settled, info)
    with the maximum displacement at the start, the middle and the end of the window."""
    d = sim.scene.dem
    tol = d.equilibrium_tol
    max_time = d.max_settle_time or 5.0 * max(sim.scene.loading.duration, 1000 * sim.dt)
    t_stop = t0 + max_time
    sim.extend_programme(t_stop)
    bar.extend(t_stop)
    info = {"u_start": _umax(sim), "u_mid": None, "u_end": None, "t_held": 0.0}
    samples = [(sim.state.t, info["u_start"])]  # max |u| after every chunk of the window

    def _done(ok):
        t_end = sim.state.t
        info.update(u_end=_umax(sim), t_held=t_end - t0)
        # the sample nearest the middle of the window so far (the start when there is only one)
        t_half = 0.5 * (samples[0][0] + t_end)
        info["u_mid"] = min(samples[:-1] or samples, key=lambda p: abs(p[0] - t_half))[1]
        return ok, info

    while sim.state.t < t_stop:
        left = max(1, math.ceil((t_stop - sim.state.t) / sim.dt))
        n = n_next(left)
        done = sim.advance(n, stop_ratio=tol)
        samples.append((sim.state.t, _umax(sim)))
        bar.update(sim.state.t)
        bar.note(f"settling: ratio {sim.unbalanced_ratio:.2e}")
        if done < n or sim.unbalanced_ratio < tol:  # stopped early: the ratio fell below tol
            return _done(True)
        after_chunk()
    return _done(False)
