"""Memory estimate of a FEM solve, checked before meshing.

Triangles from the area and ``fem.mesh_size`` h: 3.66 area / h^2 (measured with the mesher on a
unit square, h = 0.02 m: 9158 triangles), times 4 per uniform refinement; DOFs 4.0 per triangle
for P2 (37 034 DOFs for those 9158) and 1.0 for P1. Peak memory of assembly plus the sparse
factorization, measured (``ru_maxrss``) for P2 on that square at h = 0.02 / 0.01 / 0.005 m
(37 034 / 146 866 / 586 722 DOFs: 0.22 / 0.77 / 3.3 GiB above the interpreter): about
60 MiB + 0.31 KiB N log2 N for N DOFs. Graded refinement towards arcs adds triangles that the
estimate leaves out, so it is a lower bound there. :func:`check_memory` refuses a scene whose
estimate exceeds ``MemAvailable``.
"""
from __future__ import annotations

import math

from scene.io import available_memory

from .mesh import mesh_size

TRI_PER_H2 = 3.66
DOFS_PER_TRI = {1: 1.0, 2: 4.0}
BASE_BYTES = 60 * 1024 ** 2
BYTES_PER_NLOGN = 0.31 * 1024


def available_bytes():
    """``MemAvailable`` in bytes (:func:`scene.io.available_memory`; None where unknown)."""
    return available_memory()


def estimate(scene) -> dict:
    """{"triangles", "dofs", "bytes", "available"}; None values for an imported mesh file."""
    if scene.fem.mesh_file:
        return {"triangles": None, "dofs": None, "bytes": None, "available": available_bytes()}
    h = mesh_size(scene)
    ntri = TRI_PER_H2 * scene.geometry.area / (h * h) * 4 ** scene.fem.refine
    n = max(DOFS_PER_TRI[scene.fem.order] * ntri, 2.0)
    return {"triangles": round(ntri), "dofs": round(n),
            "bytes": BASE_BYTES + BYTES_PER_NLOGN * n * math.log2(n), "available": available_bytes()}


def _gib(b):
    return f"{b / 1024 ** 3:.3g} GiB"


def describe(scene) -> str:
    e = estimate(scene)
    if e["bytes"] is None:
        return "mesh from file (no estimate)"
    txt = f"~{e['triangles']} triangles, ~{e['dofs']} DOFs, ~{_gib(e['bytes'])}"
    if e["available"] is not None:
        txt += f" of {_gib(e['available'])} available"
    return txt


def check_memory(scene, available=None) -> dict:
    """Raise a :class:`scene.SceneError` on ``fem.mesh_size`` (or ``fem.refine``) when the estimate
    exceeds the available memory; return the estimate."""
    from scene import SceneError

    e = estimate(scene)
    avail = e["available"] if available is None else available
    if e["bytes"] is not None and avail is not None and e["bytes"] > avail:
        key = "fem.refine" if scene.fem.refine else "fem.mesh_size"
        raise SceneError(f"mesh size {mesh_size(scene):g} m (refine {scene.fem.refine}) gives ~{e['dofs']} DOFs, an "
                         f"estimated {_gib(e['bytes'])} of memory for the FEM, more than the {_gib(avail)} available; "
                         f"use a larger fem.mesh_size or fewer refinements", key)
    return e
