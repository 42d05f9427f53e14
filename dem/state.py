"""Simulation state as a structure of arrays, with checkpoints that resume bit-identically."""
from __future__ import annotations

import os
from dataclasses import dataclass, fields

import numpy as np

from scene.io import atomic_write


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
    def initial(cls, model) -> "State":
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

    def copy(self) -> "State":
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
    def load(cls, path) -> tuple["State", dict]:
        with np.load(path) as z:
            kw, meta = {}, {}
            for key in z.files:
                if key.startswith("meta_"):
                    meta[key[5:]] = z[key][()]
            for f in fields(cls):
                val = z[f.name]
                kw[f.name] = val.copy() if val.ndim else val[()].item()
        return cls(**kw), meta
