"""demfem.fem: the finite-element reference solver on scikit-fem.

Public API::

    result = fem.solve(scene, progress=False)   # FemResult
    result = fem.solve_path(scene, times, {(part, "ux"): values, ...})   # independent displacement
                                                # histories per boundary part and component
    fem.write(result, out_dir)                  # fem.vtu, history.json, history.csv
    result = fem.run(scene, out_dir)            # both; on a FemError the last converged state is
                                                # written before the error is re-raised

Scenes the FEM cannot compute (periodic cells) are refused with a :class:`scene.SceneError`
naming the field. Linear scenes take one linear solve; plastic scenes (``scene.plastic``) are loaded incrementally
with Newton's method (J2 plasticity, consistent tangent). This package never imports ``dem``.
"""
from __future__ import annotations

from scene.support import require

from . import solver as _solver
from .errors import FemError
from .output import write
from .result import FemResult


def solve(scene, *args, **kw) -> FemResult:
    """:func:`fem.solver.solve` after refusing what the FEM cannot compute (a periodic cell:
    :func:`scene.support.require` raises a one-line :class:`scene.SceneError`)."""
    require(scene, "fem")
    return _solver.solve(scene, *args, **kw)


def solve_path(scene, *args, **kw) -> FemResult:
    """:func:`fem.solver.solve_path` after the same refusal as :func:`solve`."""
    require(scene, "fem")
    return _solver.solve_path(scene, *args, **kw)


def run(scene, out_dir, progress=False) -> FemResult:
    """Solve and write the result files; a failed increment still writes the last converged state."""
    try:
        res = solve(scene, progress=progress)
    except FemError as e:
        if e.result is not None:
            write(e.result, out_dir)
        raise
    write(res, out_dir)
    return res


__all__ = ["FemError", "FemResult", "solve", "solve_path", "write", "run"]
