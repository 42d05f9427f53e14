"""Simulation state as a structure of arrays, with checkpoints that resume bit-identically.

The kernels read the state as three bundles (numba-compatible named tuples of the same arrays,
no copies; :meth:`State.bundles`): :class:`Motion` (per element and the cell), :class:`BondState`
(per bond) and :class:`Plastic` (per element, plasticity). Columns are addressed by the
module-level constants below (numba freezes globals, so they cost nothing in compiled code).

Fracture (:mod:`dem.fracture`) adds to :class:`BondState` the pair state of each bond
(``status``, (B,) int8: linked / unlinked in contact, sticking or slipping / unlinked apart, the
codes ``LINKED``, ``STICK``, ``SLIP``, ``SEPARATED``) and its break record ``brk`` (B, 16); both
are empty in scenes without fracture. Contacts between elements that were never bonded (the broad
phase of ``dem.contacts = "all"``, :mod:`dem.contacts`) keep their pairs ``cpair``, their state
``cst`` (columns ``CS_*``) and the accumulators ``cacc`` (``CA_*``) here, so that checkpoints carry
them; empty in all other scenes.
"""
from __future__ import annotations

import os
from collections import namedtuple
from dataclasses import dataclass, fields

import numpy as np

from scene.io import atomic_write

# kin[i]: position, displacement increment of the last step, rotation increment
K_X, K_Y, K_DUX, K_DUY, K_DTH = 0, 1, 2, 3, 4
# vel[i]: velocity at the half step, angular velocity, rotation
V_X, V_Y, V_W, V_ROT = 0, 1, 2, 3
# s[i]: average stress
S_XX, S_YY, S_XY, S_ZZ = 0, 1, 2, 3
# bst[b]: bond length of the last step, central and tangential pair stress
BS_R, BS_SIG, BS_TAU = 0, 1, 2
# bf[b]: bond normal (from i to j) and force on i
BF_NX, BF_NY, BF_FX, BF_FY = 0, 1, 2, 3
# status[b]: the pair state of bond b (fracture, dem.fracture): linked, an unlinked pair in
# contact that sticks or slips, an unlinked pair apart (carries nothing)
LINKED, STICK, SLIP, SEPARATED = 0, 1, 2, 3
# brk[b]: time of breaking (-1: never broke), mode (dem.fracture.MODES), criterion value at
# breaking, elastic energy released at breaking (J), friction dissipation (J), accumulated slip
# (m), the normal of the contact face of an unlinked pair (from i to j), the dissipation of the
# contact's normal damping (J), the rate-and-state friction state theta (s; scene.fracture.
# RateStateFriction, from its theta0; unused by Coulomb friction); then the bonding record
# (scene.bonding, scenes with a bonding criterion only): the pair strain since its faces last touched
# (negative: approach), the friction work per face area counted toward bonding (J/m^2), the time it
# last bonded (-1: never), how many times it bonded, the elastic energy released by stress-free
# bonding (J), the criterion's value when it last bonded (|sigma| Pa, |eps|, or the work J/m^2)
BR_T, BR_MODE, BR_VAL, BR_E, BR_FRIC, BR_SLIP, BR_NX, BR_NY, BR_DAMP, BR_THETA = range(10)
BR_EPS, BR_WB, BR_TB, BR_NB, BR_EB, BR_BVAL = range(10, 16)
# then 1 / the width of the pair's contact face (1/m; dem.contact_shape = "cells": an unlinked pair
# touches over the overlap of its two faces, which sliding along the face shrinks; 0: a face of no
# finite extent, "discs")
BR_WINV = 16
BR_COLS = 17
# ftab[f] (dem.model.Model.ftab, one row per pair of materials, dem.fracture.bond_tables): the
# criterion code and its four coefficients, mu_s, mu_k, contact damping / dt, then the friction
# law (scene.fracture.FRICTION_*: 0 Coulomb, 1 rate-and-state aging, 2 slip law) and its a, b,
# Dc (m), V0 (m/s), mu0, 1 / dt (1/s; set per call, like the damping column), theta0 (s); then the
# bonding criterion (scene.bonding.BOND_*: 0 never bonds), its threshold, sigma_min (Pa) and the new
# bond's start (0 carry, 1 stress-free)
FT_DAMP, FT_LAW, FT_A, FT_B, FT_DC, FT_V0, FT_MU0, FT_IDT, FT_TH0 = range(7, 16)
FT_BOND, FT_BTH, FT_BMIN, FT_BSTART = range(16, 20)
FT_COLS = 20
# cst[c] of a contact between elements never bonded (dem.contacts): the normal and tangential stress
# it carried last step (Pa), its state (CT_APART, CT_STICK, CT_SLIP), its rate-and-state friction state
# theta (s; from the friction's theta0 when the pair enters the list; unused by Coulomb friction), and
# the fraction of its face that touched last step (1 for discs; dem.contact_shape = "cells": the
# overlap of the two cells' faces over the smaller face; 0 apart)
CS_SIG, CS_TAU, CS_CODE, CS_THETA, CS_PHI = 0, 1, 2, 3, 4
CS_COLS = 5
# ctab[m_i * n_mat + m_j] (dem.contacts.friction_table): the contacts' friction per ordered pair of
# materials: mu_s, mu_k, contact damping / dt (set per call), the friction law (scene.fracture.FRICTION_*)
# and its a, b, Dc (m), V0 (m/s), mu0, 1 / dt (1/s, set per call), theta0 (s)
# and the contact's shape (0 discs, 1 the square cells of dem.contact_shape = "cells")
CF_MUS, CF_MUK, CF_DAMP, CF_LAW, CF_A, CF_B, CF_DC, CF_V0, CF_MU0, CF_IDT, CF_TH0, CF_CELL = range(12)
CF_COLS = 12
CT_APART, CT_STICK, CT_SLIP = 0, 1, 2
# cacc: the contacts' friction and normal-damping dissipation (J), their accumulated slip (m), and the
# largest travel of an element since the list was built (m, a bound: the sum of each step's largest
# increment)
CA_FRIC, CA_DAMP, CA_SLIP, CA_TRAVEL = 0, 1, 2, 3
# the report the kernels write (Simulation.report): ..., and on energy-tracking calls the work of the
# applied forces, gravity and supports and the dissipation of local and viscous damping over the call
OUT_T, OUT_RATIO, OUT_EKIN, OUT_WORK, OUT_SXX, OUT_SYY, OUT_SXY, OUT_SZZ, OUT_WEXT, OUT_WDAMP = range(10)
OUT_COLS = 10

#: per-element motion and the periodic cell (``out``: the report of the last step)
Motion = namedtuple("Motion", ["kin", "vel", "s", "f", "m_prev", "dm", "H_prev", "E_free", "out"])
#: per-bond state: ``status`` and ``brk`` (columns ``BR_*``) have one row per bond only in
#: scenes with fracture (dem.fracture), else none
BondState = namedtuple("BondState", ["bst", "bf", "status", "brk"])
#: per-element plastic state
Plastic = namedtuple("Plastic", ["ep", "Mi", "mt", "sint_tr", "szz_pl"])


@dataclass
class State:
    kin: np.ndarray     # (N, 5) x, y (m), displacement increment of the last step (m), rotation increment
    vel: np.ndarray     # (N, 4) vx, vy (m/s) at the half step, angular velocity (rad/s), rotation (rad)
    s: np.ndarray       # (N, 4) average stress xx, yy, xy, zz, Pa
    f: np.ndarray       # (N, 2) net force on elements with prescribed DOFs (reaction), N
    m_prev: np.ndarray  # (N,) mean stress of the last step (lagged scheme), Pa
    dm: np.ndarray      # (N,) mean-stress increment driving the pair law, Pa
    bst: np.ndarray     # (B, 3) bond length of the last step (m), central and tangential pair stress (Pa)
    bf: np.ndarray      # (B, 4) bond normal (nx, ny, from i to j) and force on i (fx, fy, N)
    H_prev: np.ndarray  # (2, 2) periodic cell matrix of the last step
    ep: np.ndarray = None       # (N,) equivalent plastic strain
    Mi: np.ndarray = None       # (N,) return coefficient M of the last step (1: elastic)
    mt: np.ndarray = None       # (N,) return centre (trial mean stress) of the last yielding step, Pa
    sint_tr: np.ndarray = None  # (N,) trial stress intensity of the last yielding step, Pa
    szz_pl: np.ndarray = None   # (N,) returned sigma_zz of the last yielding step, Pa
    E_free: np.ndarray = None   # (3,) servo strain of the periodic cell's stress-free components
    status: np.ndarray = None   # (B,) int8 pair state (fracture only, else empty): LINKED .. SEPARATED
    brk: np.ndarray = None      # (B, 16) break record, contact normal, friction and bonding state (fracture only): BR_*
    cpair: np.ndarray = None    # (C, 2) int64 contacts between elements never bonded (dem.contacts, else empty)
    cst: np.ndarray = None      # (C, 4) their state: CS_*
    cacc: np.ndarray = None     # (4,) their dissipation, slip and the travel since the list was built: CA_*
    t: float = 0.0
    step: int = 0
    work: float = 0.0   # internal work done on the bonds (and contacts), J
    wext: float = 0.0   # work of applied forces, gravity and supports (energy-tracking calls), J
    wdamp: float = 0.0  # dissipation of local and viscous damping (energy-tracking calls), J
    dm_ready: bool = False  # dm already holds the next step's volumetric term (one-thread kernel)

    def __post_init__(self):
        if self.status is None:  # (a state without fracture: no pair states, no break record)
            self.status = np.zeros(0, np.int8)
        if self.brk is None:
            self.brk = np.zeros((0, BR_COLS))
        if self.cpair is None:  # (no broad phase: no contacts of its own)
            self.cpair = np.zeros((0, 2), np.int64)
        if self.cst is None:
            self.cst = np.zeros((0, CS_COLS))
        if self.cacc is None:
            self.cacc = np.zeros(4)

    @classmethod
    def initial(cls, model) -> State:
        p = model.packing
        n, nb = p.n, p.n_bonds
        z = lambda *s: np.zeros(s)  # noqa: E731
        kin = z(n, 5)
        kin[:, :2] = p.x
        bst = z(nb, 3)
        bst[:, 0] = np.linalg.norm(p.bond_vectors(), axis=1)
        bf = z(nb, 4)
        bf[:, 0:2] = p.bond_vectors() / bst[:, :1]
        status = np.array(model.status0, dtype=np.int8)  # (a copy: the model's stays the initial state)
        brk = np.zeros((len(status), BR_COLS))
        brk[:, BR_T] = -1.0
        brk[:, BR_TB] = -1.0
        if len(status):  # (pairs that start unlinked touch across the face normal to their bond)
            brk[:, BR_NX:BR_NY + 1] = bf[:, 0:2]
            brk[:, BR_THETA] = model.ftab[model.fid, FT_TH0]
            if model.face_winv is not None:
                brk[:, BR_WINV] = model.face_winv
        return cls(kin, z(n, 4), z(n, 4), z(n, 2), z(n), z(n), bst, bf, model.L0.copy(),
                   z(n), np.ones(n), z(n), z(n), z(n), z(3), status, brk)

    @property
    def x(self):
        return self.kin[:, :2]

    @property
    def v(self):
        return self.vel[:, :2]

    @property
    def omega(self):
        return self.vel[:, 2]

    @property
    def rotation(self):
        return self.vel[:, 3]

    @property
    def sig(self):
        return self.bst[:, 1]

    @property
    def tau(self):
        return self.bst[:, 2]

    def bundles(self, out):
        """(Motion, BondState, Plastic) of this state's arrays (views, no copies); ``out`` is the
        report array the kernels write."""
        return (Motion(self.kin, self.vel, self.s, self.f, self.m_prev, self.dm, self.H_prev, self.E_free, out),
                BondState(self.bst, self.bf, self.status, self.brk),
                Plastic(self.ep, self.Mi, self.mt, self.sint_tr, self.szz_pl))

    def copy_into(self, other: State | None) -> State:
        """A copy of this state written into ``other``'s arrays when it is a buffer of the same
        shapes (no allocation: the per-call copy of the last good state), else a fresh copy."""
        if (other is None or other.kin.shape != self.kin.shape or other.bst.shape != self.bst.shape
                or other.status.shape != self.status.shape or other.cpair.shape != self.cpair.shape):
            return self.copy()
        for name in _ARRAYS:
            np.copyto(getattr(other, name), getattr(self, name))
        other.t, other.step, other.work, other.dm_ready = self.t, self.step, self.work, self.dm_ready
        other.wext, other.wdamp = self.wext, self.wdamp
        return other

    def copy(self) -> State:
        kw = {f.name: (getattr(self, f.name).copy() if isinstance(getattr(self, f.name), np.ndarray)
                       else getattr(self, f.name)) for f in fields(self)}
        return State(**kw)

    def save(self, path, **meta) -> None:
        """Write an ``.npz`` checkpoint atomically (:func:`scene.io.atomic_write`: temp file + rename,
        the user's umask, nothing left behind on a failure)."""
        path = os.fspath(path)
        arrays = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}
        arrays.update({f"meta_{k}": np.asarray(v) for k, v in meta.items()})
        atomic_write(path, lambda fh: np.savez(fh, **arrays))

    @classmethod
    def load(cls, path) -> tuple[State, dict]:
        with np.load(path) as z:
            kw, meta = {}, {}
            for key in z.files:
                if key.startswith("meta_"):
                    meta[key[5:]] = z[key][()]
            for f in fields(cls):
                if f.name not in z.files and f.name in ("status", "brk", "cpair", "cst", "cacc"):
                    continue  # (a checkpoint without fracture or broad phase: the defaults)
                val = z[f.name]
                kw[f.name] = val.copy() if val.ndim else val[()].item()
        cst = kw.get("cst")
        if cst is not None and cst.ndim == 2 and cst.shape[1] < CS_COLS:  # (before the friction state: such
            pad = np.zeros((cst.shape[0], CS_COLS - cst.shape[1]))      # scenes were Coulomb; before the face
            pad[:, CS_PHI - cst.shape[1]] = 1.0                          # fraction: discs, a whole face)
            kw["cst"] = np.hstack([cst, pad])
        brk = kw.get("brk")
        if brk is not None and brk.ndim == 2 and brk.shape[1] < BR_COLS:  # (written before a column was
            pad = np.zeros((brk.shape[0], BR_COLS - brk.shape[1]))        # added: zeros, never bonded)
            if brk.shape[1] <= BR_TB:
                pad[:, BR_TB - brk.shape[1]] = -1.0
            kw["brk"] = np.hstack([brk, pad])
        return cls(**kw), meta


_ARRAYS = [f.name for f in fields(State) if f.type in ("np.ndarray", np.ndarray)]
