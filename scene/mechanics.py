"""Small stress formulas shared by the solvers, the coupling and the reports."""
from __future__ import annotations

import numpy as np


def von_mises(sxx, syy, sxy, szz):
    """von Mises equivalent stress ``sqrt(((sxx-syy)^2 + (syy-szz)^2 + (szz-sxx)^2)/2 + 3 sxy^2)``
    of the in-plane components and the out-of-plane normal stress, element by element (arrays of
    any broadcastable shapes or scalars)."""
    sxx, syy, sxy, szz = (np.asarray(a, dtype=float) for a in (sxx, syy, sxy, szz))
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy ** 2)


def von_mises_rows(s):
    """von Mises stress of stacked stresses ``s[..., 4]`` = (sxx, syy, sxy, szz) on the last axis."""
    s = np.asarray(s, dtype=float)
    if s.shape[-1:] != (4,):
        raise ValueError(f"stress rows must have 4 components (sxx, syy, sxy, szz) on the last axis, got shape "
                         f"{s.shape}")
    return von_mises(s[..., 0], s[..., 1], s[..., 2], s[..., 3])


def mean_stress_rows(s):
    """Mean stress ``(sxx + syy + szz) / 3`` of stacked stresses ``s[..., 4]``."""
    s = np.asarray(s, dtype=float)
    return (s[..., 0] + s[..., 1] + s[..., 3]) / 3.0
