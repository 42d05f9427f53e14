"""What each solver can run, and the scene-level warnings ``check`` shows.

One place for the refusals the solvers share, so that ``demfem check``, the DEM and the FEM say
the same thing: :func:`unsupported` lists, per solver, the scene features it cannot compute (each a
:class:`~scene.SceneError` naming the field); :func:`require` raises the first. Fracture
(``physics.fracture``, ``materials[k].fracture``) is refused for every solver when the scene is
read (not implemented yet), so it never gets this far.
"""
from __future__ import annotations

from .errors import SceneError

SOLVERS = ("dem", "fem")


def unsupported(scene, solver: str) -> list[SceneError]:
    """The reasons ``solver`` ("dem" or "fem") cannot run ``scene`` (empty: it can)."""
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {list(SOLVERS)}, got {solver!r}")
    out = []
    if solver == "fem":     # (a macro_strain outside a periodic cell is refused when the scene is read)
        if scene.geometry.periodic:
            out.append(SceneError("a periodic cell is not supported by the FEM solver (it has no periodic "
                                  "boundary conditions or macroscopic strain); run this scene with the DEM "
                                  "(--solver dem)", "geometry.kind"))
    return out


def require(scene, solver: str) -> None:
    """Raise the first of :func:`unsupported` (a one-line :class:`SceneError`), if any."""
    bad = unsupported(scene, solver)
    if bad:
        raise bad[0]


def warnings(scene) -> list[str]:
    """Things a valid scene does that are easy to get wrong, one line each (``check`` prints them):
    overlapping regions (the later region's material wins where they overlap)."""
    out = []
    for a, b, area in scene.overlapping_regions():
        out.append(f"regions {a!r} and {b!r} overlap ({area:.3g} m^2): the later one, {b!r}, gives the material "
                   "there")
    return out
