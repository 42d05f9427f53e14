"""Boundary conditions on named boundary parts and the loading programme.

Every non-``fixed`` boundary value is multiplied by the loading programme's factor f(t), a
piecewise-linear function of time built from segments (``ramp`` to a target factor over a
duration, ``hold`` for a duration, ``unload`` back to zero). Time is seconds: the DEM integrates
it physically; the FEM treats it as pseudo-time and takes increments along it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import SceneError, check_number

BC_KINDS = {
    "fixed": set(),                       # u = 0 (both components), not scaled
    "displacement": {"ux", "uy"},         # prescribed displacement components, m
    "velocity": {"vx", "vy"},             # prescribed velocity components, m/s (DEM)
    "traction": {"tx", "ty"},             # surface traction vector, Pa
    "pressure": {"p"},                    # normal pressure, Pa, positive pushes into the body
    "macro_strain": {"exx", "eyy", "exy"},  # periodic cell: macroscopic strain (tensor exy)
}


@dataclass(frozen=True)
class BoundaryCondition:
    part: str
    kind: str
    values: dict = field(default_factory=dict)
    free: tuple = ()   # macro_strain only: components left stress-free (mixed control)

    def __post_init__(self):
        if self.kind not in BC_KINDS:
            raise SceneError(f"unknown boundary condition kind {self.kind!r}; allowed: {sorted(BC_KINDS)}",
                             "bc.kind")


@dataclass(frozen=True)
class LoadingProgramme:
    """Piecewise-linear load factor through ``times`` and ``factors`` (times increasing, from 0)."""

    times: tuple = (0.0, 1.0)
    factors: tuple = (0.0, 1.0)

    def __post_init__(self):
        t = np.asarray(self.times, float)
        if len(t) < 2 or len(t) != len(self.factors) or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise SceneError("loading programme needs >= 2 points with times starting at 0 and increasing",
                             "loading")

    @classmethod
    def from_segments(cls, segments, path: str = "loading.programme") -> "LoadingProgramme":
        """Segments: ``["ramp", duration, target]``, ``["hold", duration]``, ``["unload", duration]``."""
        if not isinstance(segments, (list, tuple)) or not segments:
            raise SceneError("expected a non-empty list of segments such as [\"ramp\", 1.0, 1.0]", path)
        times, factors = [0.0], [0.0]
        for k, seg in enumerate(segments):
            p = f"{path}[{k}]"
            if not isinstance(seg, (list, tuple)) or not seg or seg[0] not in ("ramp", "hold", "unload"):
                raise SceneError(f"segment {seg!r} must start with 'ramp', 'hold' or 'unload'", p)
            n_args = {"ramp": 3, "hold": 2, "unload": 2}[seg[0]]
            if len(seg) != n_args:
                raise SceneError(f"segment {seg[0]!r} takes {n_args - 1} numbers, got {list(seg[1:])}", p)
            dur = check_number(seg[1], f"{p}[1]", lo=0.0)
            target = {"ramp": None, "hold": factors[-1], "unload": 0.0}[seg[0]]
            if target is None:
                target = check_number(seg[2], f"{p}[2]")
            times.append(times[-1] + dur)
            factors.append(target)
        return cls(tuple(times), tuple(factors))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def factor(self, t):
        return np.interp(t, self.times, self.factors)

    def segments(self):
        """(t_start, t_end, f_start, f_end) of every linear piece."""
        return [(self.times[k], self.times[k + 1], self.factors[k], self.factors[k + 1])
                for k in range(len(self.times) - 1)]


def make_bc(spec: dict, part_names, path: str, periodic: bool) -> BoundaryCondition:
    if not isinstance(spec, dict):
        raise SceneError(f"expected a table, got {spec!r}", path)
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in BC_KINDS:
        raise SceneError(f"unknown or missing kind {kind!r}; allowed: {sorted(BC_KINDS)}", f"{path}.kind")
    if kind == "macro_strain":
        part = spec.pop("part", "cell")
        if not periodic:
            raise SceneError("macro_strain needs a periodic geometry (kind = \"periodic\")", f"{path}.kind")
    else:
        if periodic:
            raise SceneError(f"a periodic cell takes only macro_strain conditions, got {kind!r}", f"{path}.kind")
        part = spec.pop("part", None)
        if part is None:
            raise SceneError(f"missing key 'part'; this geometry has {sorted(part_names)}", f"{path}.part")
        if part not in part_names:
            raise SceneError(f"unknown boundary part {part!r}; this geometry has {sorted(part_names)}",
                             f"{path}.part")
    free = spec.pop("free", ())
    if isinstance(free, str) or not isinstance(free, (list, tuple)):
        raise SceneError(f"expected a list of components such as [\"yy\"], got {free!r}", f"{path}.free")
    free = tuple(free)
    for c in free:
        if kind != "macro_strain" or c not in ("xx", "yy", "xy"):
            raise SceneError(f"'free' takes components among ['xx', 'xy', 'yy'] of a macro_strain, got {c!r}",
                             f"{path}.free")
    values = {}
    for key, val in spec.items():
        if key not in BC_KINDS[kind]:
            allowed = BC_KINDS[kind] | {"kind", "part"} | ({"free"} if kind == "macro_strain" else set())
            raise SceneError(f"unknown key for boundary condition kind {kind!r}; allowed: {sorted(allowed)}",
                             f"{path}.{key}")
        values[key] = check_number(val, f"{path}.{key}")
    if kind in ("displacement", "velocity", "traction", "macro_strain") and not values:
        raise SceneError(f"boundary condition kind {kind!r} needs at least one of {sorted(BC_KINDS[kind])}", path)
    if kind == "pressure" and "p" not in values:
        raise SceneError("pressure needs a value 'p' (Pa, positive pushes into the body)", path)
    return BoundaryCondition(part, kind, values, free)
