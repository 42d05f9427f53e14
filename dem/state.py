"""Simulation state as a structure of arrays, with checkpoints that resume bit-identically.

The kernels read the state as three bundles (numba-compatible named tuples of the same arrays,
no copies; :meth:`State.bundles`): :class:`Motion` (per element and the cell), :class:`BondState`
(per bond) and :class:`Plastic` (per element, plasticity). Columns are addressed by the
module-level constants below (numba freezes globals, so they cost nothing in compiled code).

Room for the next issues, in the same style: the per-bond status of fracture (linked / unlinked /
separated, a pair-state enum as in LIGGGHTS' MCA) goes into :class:`BondState` as a ``status``
(B,) int8 array beside ``bst`` and ``bf``; per-contact history (contact list, friction
displacement) will be a bundle of its own, passed to the drivers as one more argument.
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
# the report the kernels write (Simulation.report)
OUT_T, OUT_RATIO, OUT_EKIN, OUT_WORK, OUT_SXX, OUT_SYY, OUT_SXY, OUT_SZZ = range(8)

#: per-element motion and the periodic cell (``out``: the report of the last step)
Motion = namedtuple("Motion", ["kin", "vel", "s", "f", "m_prev", "dm", "H_prev", "E_free", "out"])
#: per-bond state (fracture will add ``status``, see the module docstring)
BondState = namedtuple("BondState", ["bst", "bf"])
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
    t: float = 0.0
    step: int = 0
    work: float = 0.0   # internal work done on the bonds, J
    dm_ready: bool = False  # dm already holds the next step's volumetric term (one-thread kernel)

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
        return cls(kin, z(n, 4), z(n, 4), z(n, 2), z(n), z(n), bst, bf, model.L0.copy(),
                   z(n), np.ones(n), z(n), z(n), z(n), z(3))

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
                BondState(self.bst, self.bf), Plastic(self.ep, self.Mi, self.mt, self.sint_tr, self.szz_pl))

    def copy_into(self, other: State | None) -> State:
        """A copy of this state written into ``other``'s arrays when it is a buffer of the same
        shapes (no allocation: the per-call copy of the last good state), else a fresh copy."""
        if other is None or other.kin.shape != self.kin.shape or other.bst.shape != self.bst.shape:
            return self.copy()
        for name in _ARRAYS:
            np.copyto(getattr(other, name), getattr(self, name))
        other.t, other.step, other.work, other.dm_ready = self.t, self.step, self.work, self.dm_ready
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
                val = z[f.name]
                kw[f.name] = val.copy() if val.ndim else val[()].item()
        return cls(**kw), meta


_ARRAYS = [f.name for f in fields(State) if f.type in ("np.ndarray", np.ndarray)]
