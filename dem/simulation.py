"""The DEM simulation: scene -> packing -> model -> time integration, with output and checkpoints.

A :class:`Simulation` owns a :class:`~dem.state.State` and advances it in compiled chunks of
steps (:func:`dem.kernels.run_steps`). Between chunks it reports progress, writes VTU frames
every ``dem.output_interval`` simulated seconds and checkpoints every
``dem.checkpoint_interval`` steps. A blow-up stops the run with :class:`SimulationError` naming
the step, the element and the likely cause; the last good state is kept (and written).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from scene import SceneError
from scene.mechanics import von_mises
from scene.support import require

from . import contacts as _contacts
from . import kernels
from .boundary import build_boundary
from .model import build_model
from .packing import make_packing
from .progress import Progress
from .state import CA_TRAVEL, FT_DAMP, FT_IDT, OUT_COLS, OUT_WDAMP, OUT_WEXT, State

#: ``kernel="auto"`` steps scenes of fewer elements with the one-thread kernel whatever the thread
#: count: there the parallel passes' thread launches (three or four per step) cost more than the
#: work (36 elements, 2 threads: see benchmarks/dem_overhead.py; the threshold itself is a choice,
#: not a measured crossover)
SERIAL_BELOW = 4096


class SimulationError(RuntimeError):
    """A run that cannot continue (blow-up); ``state`` holds the last good state."""

    def __init__(self, message, step=None, element=None, state=None):
        super().__init__(message)
        self.step, self.element, self.state = step, element, state


@dataclass
class History:
    rows: list = field(default_factory=list)
    # (work: the internal work of the call; internal_work, external_work, damping: the running totals of
    # State.work, wext, wdamp, the last two counted on energy-tracking calls only)
    columns = ("t", "load", "unbalanced_ratio", "kinetic", "work", "Sxx", "Syy", "Sxy", "Szz", "internal_work",
               "external_work", "damping")

    def as_array(self):
        return np.array(self.rows) if self.rows else np.zeros((0, len(self.columns)))


class Simulation:
    """Build with a :class:`scene.Scene`; optional ``packing`` overrides the scene's one."""

    def __init__(self, scene, packing=None, dt=None, kernel="auto"):
        """``kernel``: "auto" (``serial`` on one numba thread or below ``SERIAL_BELOW`` elements,
        else ``parallel``), "serial" (one thread, volumetric term scattered, see
        ``kernels.run_steps_serial``; it runs on one numba thread whatever the thread count) or
        "parallel"."""
        if kernel not in ("auto", "serial", "parallel"):
            raise ValueError(f"kernel must be 'auto', 'serial' or 'parallel', got {kernel!r}")
        require(scene, "dem")  # (what the DEM cannot run: scene.support)
        self.scene = scene
        self.kernel = kernel
        self.packing = packing if packing is not None else make_packing(scene)
        self.bc = build_boundary(scene, self.packing)
        self.model = build_model(scene, self.packing, supported=self.bc.fixmask != 0)
        self.state = State.initial(self.model)
        self.x0 = self.packing.x.copy()
        d = scene.dem
        self.damp_local = d.damping_coefficient if d.damping == "local" else 0.0
        # critical step estimate, local (Cundall) damping included (1/sqrt(1 + alpha), measured by
        # tests/test_dem_stability.py; see Model.critical_dt)
        self.dt_critical = self.model.critical_dt(self.damp_local)
        self.dt = self._choose_dt(dt)
        self.history = History()
        self.damp_visc = 0.0
        if d.damping == "viscous":
            x0, y0, x1, y1 = scene.geometry.bbox
            omega1 = math.pi * float(np.min(self.model.wave_speeds()[1])) / (2.0 * max(x1 - x0, y1 - y0))
            self.damp_visc = 2.0 * d.damping_coefficient * omega1
        self.max_step = 0.05 * float(np.min(self.packing.d))
        self._out = np.zeros(OUT_COLS)
        self._prog = None
        self.prog_t = np.asarray(scene.loading.times, float)
        self.prog_f = np.asarray(scene.loading.factors, float)
        self.prog_E = self.prog_f[:, None] * self.bc.E_macro[None, :]
        # what the scene asks for decides what is computed
        self.plastic = scene.plastic          # plasticity passes only when a material can yield
        self.contacts = scene.physics.fracture  # breaking and contact laws only where bonds can break
        self.gravity = tuple(float(g) for g in scene.physics.gravity)
        if self.plastic and not self.model.many_body:
            raise SceneError("plasticity needs the many-body model (the pair-wise baseline is elastic)",
                             "dem.model")
        self.trial_steps = 0  # steps that ran the plastic trial (the others provably had no yield)
        self.pstress = scene.physics.plane == "stress"
        self._mat = self.model.tables  # hardening and skip tables, built by the model
        self._good = None  # the buffer of the last good state (State.copy_into)
        self.free_C = _mixed_control(scene, self.bc.free)
        # contacts between elements never bonded: the broad phase (dem.contacts = "all")
        self.broad = _contacts.ContactList(self) if scene.dem.contacts != "bonds" else None
        self._no_contacts = _contacts.empty()

    # ------------------------------------------------------------------ set-up
    def _choose_dt(self, dt):
        d = self.scene.dem
        dt = dt if dt is not None else d.dt
        if not dt:
            return d.dt_safety * self.dt_critical
        if dt > self.dt_critical and not d.force_dt:
            raise SceneError(f"time step {dt:.4g} s exceeds the critical step estimate {self.dt_critical:.4g} s "
                             "(see Model.critical_dt); use a smaller dt, dt = 0 for the "
                             "automatic step, or force_dt = true to run anyway", "dem.dt")
        return float(dt)

    # the loading programme: assigning any part rebuilds the kernels' bundle at the next call
    prog_t = property(lambda self: self._prog_t, lambda self, v: self._set_prog("_prog_t", v))
    prog_f = property(lambda self: self._prog_f, lambda self, v: self._set_prog("_prog_f", v))
    prog_E = property(lambda self: self._prog_E, lambda self, v: self._set_prog("_prog_E", v))

    def _set_prog(self, name, value):
        setattr(self, name, value)
        self._prog = None

    def _programme(self):
        if self._prog is None:
            c_ = np.ascontiguousarray
            self._prog = kernels.Programme(c_(self._prog_t, dtype=float), c_(self._prog_f, dtype=float),
                                           c_(self._prog_E, dtype=float), self.free_C, self.model.L0)
        return self._prog

    @property
    def tables(self):
        """The model's material, hardening and skip tables (:class:`dem.model.Material`)."""
        return self._mat

    @property
    def kskip(self):
        """Per-element constants of the trial-skipping bound (empty: no skipping)."""
        return self._mat.kskip

    @kskip.setter
    def kskip(self, value):
        self._mat = self._mat._replace(kskip=np.ascontiguousarray(value, dtype=float))

    @property
    def n(self):
        return self.packing.n

    @property
    def displacement(self):
        return self.state.x - self.x0

    def load_factor(self, t=None):
        return float(np.interp(self.state.t if t is None else t, self.prog_t, self.prog_f))

    # ------------------------------------------------------------------ stepping
    def advance(self, nsteps: int, stop_ratio: float = 0.0, track_work: bool = False) -> int:
        """Run up to ``nsteps`` steps; return the number done. Raises SimulationError on blow-up."""
        if nsteps <= 0:
            return 0
        m, s = self.model, self.state
        self._good = good = s.copy_into(self._good)  # (into the buffer of the last call: no allocation)
        if self.contacts:  # contact damping per step (the kernels read zeta / dt, rate-and-state friction
            m.ftab[:, FT_DAMP] = self.scene.dem.contact_damping / self.dt  # 1 / dt; dt may change)
            m.ftab[:, FT_IDT] = 1.0 / self.dt
        if self.broad is not None:
            ct = self.broad.rebuild() if s.cacc[CA_TRAVEL] > self.broad.skin / 2 else self.broad.refresh()
        else:
            ct = self._no_contacts
        threads = numba.get_num_threads()
        serial = self.kernel == "serial" or (self.kernel == "auto" and (threads == 1 or self.n < SERIAL_BELOW))
        run = kernels.run_steps_serial if serial else kernels.run_steps
        par = kernels.Params(int(nsteps), float(s.t), self.dt, m.shear_scale, self.damp_local, self.damp_visc,
                             self.max_step, float(stop_ratio), *self.gravity)
        sw = kernels.Switches(m.lagged, m.many_body, m.periodic, self.plastic, self.pstress, bool(track_work),
                              bool(s.dm_ready), bool(self.contacts))
        if serial and threads > 1:  # (one thread launches no pool: its one-iteration regions wake nobody)
            numba.set_num_threads(1)
        done = ntrial = 0
        status = kernels.REBUILD
        try:
            while status == kernels.REBUILD and done < nsteps:  # (the broad phase stops a call to rebuild)
                if done:
                    ct = self.broad.rebuild()
                    par = par._replace(nsteps=int(nsteps - done), t0=float(s.t))
                    sw = sw._replace(dm_ready=bool(s.dm_ready))
                status, _, nd, nt = run(par, sw, m.topo, m.elem, self._mat, self.bc.loads, self._programme(),
                                        *s.bundles(self._out), ct)
                done += int(nd)
                ntrial += int(nt)
                s.dm_ready = serial and m.many_body and not m.lagged
                s.t = float(self._out[0])
                s.step += int(nd)
                s.work += float(self._out[3])
                if track_work:
                    s.wext += float(self._out[OUT_WEXT])
                    s.wdamp += float(self._out[OUT_WDAMP])
        finally:
            if serial and threads > 1:
                numba.set_num_threads(threads)
        self.trial_steps += int(ntrial)
        if status == kernels.REBUILD:  # (the last step passed half the skin: built before the next call)
            status = kernels.OK
        if status != kernels.OK:
            self._good = None
            self._blow_up(status, good, s.step)
        self.history.rows.append([s.t, self.load_factor(), *self._out[1:8], s.work, s.wext, s.wdamp])
        return int(done)

    def _blow_up(self, status, good, step):
        s = self.state
        speed = np.hypot(s.v[:, 0], s.v[:, 1])
        bad = np.flatnonzero(~np.isfinite(speed))
        el = int(bad[0]) if len(bad) else int(np.nanargmax(speed))
        causes = []
        if self.dt > self.dt_critical:
            causes.append(f"dt = {self.dt:.3g} s is above the critical estimate {self.dt_critical:.3g} s")
        if self.model.lagged:
            causes.append("the lagged (paper's) mean-stress scheme, unstable for nu <= -1/2 (plane strain) "
                          "and nu <= -1/3 (plane stress): use mean_stress = \"stable\"")
        if self.plastic and np.mean(s.Mi < 1.0) > 0.2:
            causes.insert(0, f"a load above the limit load (plastic collapse): {100 * np.mean(s.Mi < 1.0):.0f} % "
                             "of the elements are yielding")
        mats = self.scene.materials
        if len(mats) > 1:
            E = [m.E for m in mats]
            causes.append(f"a stiffness contrast of {max(E) / min(E):.3g}: the step may need a smaller dt_safety")
        if not causes:
            causes.append("a load or prescribed velocity too large for the packing (element moved more "
                          "than 5% of its size in one step), or a too large dt_safety")
        self.state = good
        mat = self.scene.materials[self.model.mat_id[el]].name
        raise SimulationError(
            f"the DEM run blew up at step {step} (t = {s.t:.6g} s): element {el} at "
            f"({self.x0[el, 0]:.4g}, {self.x0[el, 1]:.4g}) m, material {mat!r}, "
            f"{'non-finite state' if len(bad) else f'speed {speed[el]:.3g} m/s'}. Likely cause: "
            + "; or ".join(causes) + ". The last good state is kept.", step, el, good)

    def run(self, until=None, *, settle=None, progress=False, writer=None, checkpoint=None,
            chunk=2000, track_work=False):
        """Run the loading programme to ``until`` (default: its end), then, if ``settle``, hold
        until the unbalanced-force ratio is below ``dem.equilibrium_tol``. ``writer(sim)`` is
        called every ``dem.output_interval`` simulated seconds (and at the start and the end);
        ``checkpoint(sim)`` every ``dem.checkpoint_interval`` steps."""
        d = self.scene.dem
        t_end = self.scene.loading.duration if until is None else until
        settle = d.settle if settle is None else settle
        bar = Progress(progress, t_end)
        next_out = self.state.t + (d.output_interval or math.inf)
        next_ckpt = self.state.step + (d.checkpoint_interval or 10 ** 18)
        if writer:
            writer(self)
        while self.state.t < t_end - 0.5 * self.dt:
            n = min(chunk, max(1, int(math.ceil((t_end - self.state.t) / self.dt - 0.5))))
            if d.output_interval:
                n = min(n, max(1, int(math.ceil((next_out - self.state.t) / self.dt - 1e-9))))
            n = min(n, next_ckpt - self.state.step)
            self.advance(n, track_work=track_work)
            bar.update(self.state.t)
            if writer and self.state.t >= next_out - 0.5 * self.dt:
                writer(self)
                next_out += d.output_interval
            if checkpoint and self.state.step >= next_ckpt:
                checkpoint(self)
                next_ckpt += d.checkpoint_interval
        if settle:
            self.settle(progress=bar)
        bar.close()
        if writer:
            writer(self)
        if checkpoint:
            checkpoint(self)
        return self

    def settle(self, tol=None, max_time=None, progress=None, chunk=2000):
        """Hold the current load until the unbalanced-force ratio is below ``tol``."""
        d = self.scene.dem
        tol = tol or d.equilibrium_tol
        max_time = max_time or d.max_settle_time or 5.0 * max(self.scene.loading.duration, 1000 * self.dt)
        t_stop = self.state.t + max_time
        # hold the load: extend the programme with a flat tail
        while self.state.t < t_stop:
            self.extend_programme(t_stop)
            n = min(chunk, int(math.ceil((t_stop - self.state.t) / self.dt)))
            done = self.advance(n, stop_ratio=tol)
            if progress is not None:
                progress.note(f"settling: ratio {self.unbalanced_ratio:.2e}")
            if done < n or self.unbalanced_ratio < tol:  # stopped early: the ratio fell below tol
                return True
        return False

    def extend_programme(self, t_stop):
        """Hold the last load until ``t_stop``: extend the programme with a flat tail."""
        if self.prog_t[-1] < t_stop:
            self.prog_t = np.append(self.prog_t, t_stop + 1.0)
            self.prog_f = np.append(self.prog_f, self.prog_f[-1])
            self.prog_E = np.vstack([self.prog_E, self.prog_E[-1:]])


    def set_macro_strain_path(self, times, strains):
        """Drive a periodic cell along an arbitrary macroscopic strain path: ``strains[k]`` =
        [exx, eyy, exy] at ``times[k]`` (s, from 0, increasing), each component piecewise
        linear (e.g. NAFEMS NL1). Boundary loads keep following the scene's programme."""
        times = np.asarray(times, float)
        strains = np.asarray(strains, float).reshape(len(times), 3)
        if times[0] != 0.0 or np.any(np.diff(times) <= 0):
            raise ValueError("times must start at 0 and increase")
        t_all = np.union1d(times, self.prog_t)
        self.prog_f = np.interp(t_all, self.prog_t, self.prog_f)
        self.prog_E = np.column_stack([np.interp(t_all, times, strains[:, c]) for c in range(3)])
        self.prog_t = t_all

    # ------------------------------------------------------------------ results
    @property
    def report(self) -> np.ndarray:
        """The last step's report, written in place by the kernels: [time, unbalanced-force
        ratio, kinetic energy, internal work increment of the last call, Sxx, Syy, Sxy, Szz
        (volume averages)]. Checkpoints save and restore it."""
        return self._out

    @property
    def unbalanced_ratio(self):
        return float(self._out[1])

    @property
    def kinetic_energy(self):
        return float(self._out[2])

    def macro_stress(self):
        """Volume-averaged stress [Sxx, Syy, Sxy, Szz] of the last step, Pa."""
        return self._out[4:8].copy()

    def stress(self):
        """Element average stress (N, 4): xx, yy, xy, zz, Pa."""
        return self.state.s.copy()

    def mean_stress(self):
        s = self.state.s
        return (s[:, 0] + s[:, 1] + s[:, 3]) / 3.0

    def intensity(self):
        """Stress intensity (von Mises equivalent stress), the corrected form of (7)."""
        sxx, syy, sxy, szz = self.state.s.T
        return von_mises(sxx, syy, sxy, szz)

    def reaction(self, part):
        """Support force on a part (N): minus the net force of its elements, summed over the
        prescribed components only (a roller's free direction contributes nothing)."""
        el = self.bc.parts[part]
        mask = np.column_stack([(self.bc.fixmask[el] & 1) > 0, (self.bc.fixmask[el] & 2) > 0])
        return -(self.state.f[el] * mask).sum(axis=0)

    def wilkins_deviation(self):
        """How far the pair-level correction departs from the exact return, per yielding element
        of the last step: (mean-stress error / trial intensity, relative intensity error). Plane
        strain: the Wilkins conditions m = m_trial and sigma_int = M sigma_int_trial; plane stress:
        the mean-stress entry compares with the return centre (informative only) and the
        intensity with the exact plane-stress return."""
        s = self.state
        yl = s.Mi < 1.0
        m = self.mean_stress()[yl]
        target = (s.Mi * s.sint_tr)[yl]
        return (np.abs(m - s.mt[yl]) / s.sint_tr[yl], np.abs(self.intensity()[yl] - target) / target)

    def energy(self):
        """(kinetic, internal work) in J; their sum is conserved without damping and loads."""
        return self.kinetic_energy, self.state.work

    def elastic_energy(self) -> float:
        """The elastic energy the pairs store now (J): ``S (sigma^2 / a + tau^2 / (k a)) / 2`` per bond
        of the stresses it carries (an unlinked one its compressive part), a = 1 / (q_i hG_i + q_j
        hG_j), k the shear scale, plus the broad phase's contacts'."""
        from .model import BC_A, BC_ST
        from .state import LINKED

        s, m = self.state, self.model
        sig = s.bst[:, 1]
        if self.contacts:
            sig = np.where(s.status != LINKED, np.minimum(sig, 0.0), sig)
        a, St = m.bcon[:, BC_A].astype(float), m.bcon[:, BC_ST].astype(float)
        if self.contacts and m.face_winv is not None:  # (dem.contact_shape = "cells": the faces' overlap)
            from .fracture import face_fraction

            St = St * face_fraction(self)
        e = 0.5 * float(np.sum(St * (sig ** 2 / a + s.bst[:, 2] ** 2 / (m.shear_scale * a))))
        return e + (self.broad.energy() if self.broad is not None else 0.0)

    def energy_balance(self, kinetic0=0.0) -> dict:
        """The energy account so far (J), from the running totals of energy-tracking calls
        (``advance(..., track_work=True)``; ``kinetic0``: the kinetic energy given at the start):
        ``external`` (applied forces, gravity, supports, and the moments that slave the rotations of
        :mod:`dem.surface`'s open cells), ``kinetic`` (now), ``internal`` (the
        work of bonds and contacts: their elastic energy plus what friction, breaking and plastic
        flow took), ``damping`` (local and viscous), ``contact_damping`` (of touching pairs' normal
        motion: not in the internal work), the parts of the internal work that
        :func:`dem.fracture.energies` records (``fracture``, ``friction``, ``bonding``: released
        where pairs bonded stress-free), ``stored`` (internal less those: the elastic energy,
        and in plastic scenes with the plastic dissipation) and
        ``residual`` = kinetic0 + external - kinetic - internal - damping - contact_damping (the
        integrator's error: first order in the step where contacts start and end, measured in
        tests/test_contacts.py and tests/test_fragmentation.py), and ``elastic``, the elastic energy
        the pairs store now computed from their stresses (bonds ``S (sigma^2 / a + tau^2 / (k a)) /
        2`` of what they carry, and the contacts'): ``stored`` exceeds it by what the incremental
        pair law does not store (its work at a contact's start and end within a step, the turning of
        unlinked faces)."""
        from .fracture import energies

        s = self.state
        e = energies(self)
        out = dict(external=s.wext, kinetic=self.kinetic_energy, internal=s.work, damping=s.wdamp,
                   fracture=e["fracture"], friction=e["friction"], contact_damping=e["contact_damping"],
                   bonding=e["bonding"])
        out["stored"] = s.work - e["fracture"] - e["friction"] - e["bonding"]
        out["elastic"] = self.elastic_energy()
        out["residual"] = kinetic0 + s.wext - self.kinetic_energy - s.work - s.wdamp - e["contact_damping"]
        return out


def _mixed_control(scene, free):
    """Servo matrix of a periodic cell's stress-free components (see kernels._step_cell): the
    diagonal holds the elastic stiffness C_cc of each free component (0: prescribed), the
    off-diagonal -C_cp / C_cc for prescribed p. Stiffest material's elastic constants."""
    m = max(scene.materials, key=lambda m_: m_.p_wave_modulus(scene.physics.plane))
    M = m.p_wave_modulus(scene.physics.plane)
    L = m.lam if scene.physics.plane == "strain" else 2 * m.G * m.lam / (m.lam + 2 * m.G)
    C = np.array([[M, L, 0.0], [L, M, 0.0], [0.0, 0.0, 2.0 * m.G]])
    out = np.zeros((3, 3))
    for c, name in enumerate(("xx", "yy", "xy")):
        if name in free:
            out[c, c] = C[c, c]
            for p, pname in enumerate(("xx", "yy", "xy")):
                if pname not in free and p != c:
                    out[c, p] = -C[c, p] / C[c, c]
    return out
