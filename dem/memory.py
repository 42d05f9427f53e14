"""Memory estimate of a DEM run, checked before anything is allocated.

The element count follows from the domain area and the packing cell (hex: sqrt(3)/2 d^2, square
and random: d^2 per element, d = ``dem.spacing``). The bytes per element are measured peaks
(``ru_maxrss``, one numba thread, a 1 m x 1 m rectangle, spacings 0.01 to 0.00125 m, 11 658 to
739 662 elements): the set-up (packing, bonds, model, boundary) peaks at 1.21 KiB per element and
set-up plus the first steps at 1.35 KiB (elastic) and 1.39 KiB (plastic) per element, on top of
about 0.2 GiB for the interpreter, numpy and numba. :func:`check_memory` refuses a scene whose
estimate exceeds the memory available now (``MemAvailable`` of /proc/meminfo).
"""
from __future__ import annotations

import math

from scene.io import available_memory

BYTES_PER_ELEMENT = 1.39 * 1024   # measured peak, plastic (elastic: 1.35 KiB)
BASE_BYTES = 0.2 * 1024 ** 3      # interpreter, numpy, numba, compiled kernels


def available_bytes():
    """``MemAvailable`` in bytes (:func:`scene.io.available_memory`; None where unknown)."""
    return available_memory()


def spacing(scene) -> float:
    return scene.dem_spacing


def estimate_elements(scene) -> int:
    d = spacing(scene)
    cell = math.sqrt(3) / 2 * d * d if scene.dem.packing == "hex" else d * d
    return round(scene.geometry.area / cell)


def estimate(scene) -> dict:
    """{"elements", "bytes", "available"} of a DEM run of ``scene``."""
    n = estimate_elements(scene)
    return {"elements": n, "bytes": BASE_BYTES + n * BYTES_PER_ELEMENT, "available": available_bytes()}


def _gib(b):
    return f"{b / 1024 ** 3:.3g} GiB"


def describe(scene) -> str:
    e = estimate(scene)
    txt = f"~{e['elements']} elements, ~{_gib(e['bytes'])}"
    if e["available"] is not None:
        txt += f" of {_gib(e['available'])} available"
    return txt


def check_memory(scene, available=None) -> dict:
    """Raise a :class:`scene.SceneError` on ``dem.spacing`` when the estimate exceeds the available
    memory (``available`` bytes, default MemAvailable); return the estimate."""
    from scene import SceneError

    e = estimate(scene)
    avail = e["available"] if available is None else available
    if avail is not None and e["bytes"] > avail:
        d = spacing(scene)
        d_ok = d * math.sqrt(e["bytes"] / max(avail - BASE_BYTES, 1.0)) if avail > BASE_BYTES else float("inf")
        raise SceneError(f"spacing {d:g} m gives ~{e['elements']} elements, an estimated {_gib(e['bytes'])} of memory "
                         f"for the DEM, more than the {_gib(avail)} available; use dem.spacing >= {d_ok:.3g} m",
                         "dem.spacing")
    return e
