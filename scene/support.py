"""What each solver can run, and the scene-level warnings ``check`` shows.

One place for the refusals the solvers share, so that ``demfem check``, the DEM and the FEM say
the same thing: :func:`unsupported` lists, per solver, the scene features it cannot compute (each a
:class:`~scene.SceneError` naming the field); :func:`require` raises the first. Fracture,
friction, interfaces and gravity are DEM features: the FEM ignores them and :func:`warnings` says
so, as it does for fracture criteria given while ``physics.fracture`` is false.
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
        for k, bc in enumerate(scene.bcs):
            if bc.kind == "velocity":
                out.append(SceneError("a velocity drive is not supported by the FEM solver (it has no time); use "
                                      "'displacement' with the loading programme, or run this scene with the DEM "
                                      "(--solver dem)", f"bc[{k}].kind"))
        if scene.geometry.periodic:
            out.append(SceneError("a periodic cell is not supported by the FEM solver (it has no periodic "
                                  "boundary conditions or macroscopic strain); run this scene with the DEM "
                                  "(--solver dem)", "geometry.kind"))
    if solver == "dem" and scene.dem.contacts != "bonds":
        if not scene.physics.fracture:
            out.append(SceneError("contacts between elements never bonded need physics.fracture = true (the contact "
                                  "laws run in fracture scenes only); got dem.contacts = {scene.dem.contacts!r}: use "
                                  "\"bonds\" or switch fracture on", "dem.contacts"))
        if scene.geometry.periodic:
            out.append(SceneError(f"the broad phase of dem.contacts = {scene.dem.contacts!r} does not support a "
                                  "periodic cell yet; use dem.contacts = \"bonds\"", "dem.contacts"))
    if solver == "dem" and scene.dem.contact_shape == "cells":
        if not scene.physics.fracture:
            out.append(SceneError("dem.contact_shape = \"cells\" shapes the contacts of unlinked pairs, which need "
                                  "physics.fracture = true; use \"discs\" or switch fracture on", "dem.contact_shape"))
        if scene.dem.packing != "square":
            out.append(SceneError(f"dem.contact_shape = \"cells\" needs the square cells of dem.packing = \"square\", "
                                  f"got packing {scene.dem.packing!r}; use contact_shape = \"discs\"",
                                  "dem.contact_shape"))
        if scene.geometry.periodic:
            out.append(SceneError("dem.contact_shape = \"cells\" does not support a periodic cell yet; use "
                                  "\"discs\"", "dem.contact_shape"))
    return out


def require(scene, solver: str) -> None:
    """Raise the first of :func:`unsupported` (a one-line :class:`SceneError`), if any."""
    bad = unsupported(scene, solver)
    if bad:
        raise bad[0]


def warnings(scene, solver: str | None = None) -> list[str]:
    """Things a valid scene does that are easy to get wrong, one line each (``check`` prints them, a
    FEM run those for ``solver="fem"``): overlapping regions (the later region's material wins where
    they overlap); fracture criteria or unlinked interfaces while ``physics.fracture`` is false
    (ignored); and, unless ``solver`` is "dem", the DEM-only features the FEM ignores (fracture,
    friction, interfaces, gravity)."""
    if solver is not None and solver not in SOLVERS:
        raise ValueError(f"solver must be one of {list(SOLVERS)}, got {solver!r}")
    out = []
    for a, b, area in scene.overlapping_regions():
        out.append(f"regions {a!r} and {b!r} overlap ({area:.3g} m^2): the later one, {b!r}, gives the material "
                   "there")
    ph = scene.physics
    if not ph.fracture:
        given = [f"materials[{k}].fracture" for k, m in enumerate(scene.materials) if m.fracture is not None]
        given += [f"interfaces[{k}].fracture" for k, i in enumerate(scene.interfaces) if i.fracture is not None]
        if given:
            out.append(f"fracture criteria given but physics.fracture is false: they are ignored ({', '.join(given)})")
        unl = [f"interfaces[{k}]" for k, i in enumerate(scene.interfaces) if i.state == "unlinked"]
        if unl:
            out.append(f"unlinked interfaces given but physics.fracture is false: they stay linked ({', '.join(unl)})")
        bnd = [path for path, _, _ in scene.bondings()]
        if bnd:
            out.append(f"bonding criteria given but physics.fracture is false: they are ignored ({', '.join(bnd)})")
    else:
        out += bonding_warnings(scene)
    if solver != "dem":
        out += ignored(scene, "fem")
    return out


def bonding_warnings(scene) -> list[str]:
    """Bonding criteria (:mod:`scene.bonding`) that are never used or hardly useful: on pairs that
    can never become unlinked (no fracture law, not an unlinked interface, no initial crack, the
    bond list only); a force threshold at or above the new bond's strength in uniaxial compression
    with ``start = "carry"`` (the new bond would break at once); the broad phase's contacts, which
    never bond."""
    out, bondings = [], scene.bondings()
    for path, bd, (mi, mj) in bondings:
        fr = scene.pair_fracture(mi, mj)
        if (fr is None and scene.pair_state(mi, mj) == "linked" and not scene.cracks
                and scene.dem.contacts != "granular"):
            out.append(f"{path}: these pairs never become unlinked (no fracture law, a linked interface, no "
                       "initial crack), so they never bond again")
        if bd.key == "sigma_bond" and bd.start == "carry" and fr is not None:
            sc = fr.criterion.strength("compression")
            if bd.threshold >= sc:
                out.append(f"{path}.sigma_bond: {bd.threshold:.6g} Pa is at or above the pairs' strength in "
                           f"uniaxial compression ({sc:.6g} Pa): a bond that starts from the contact's force "
                           "(start = \"carry\") breaks at once; lower sigma_bond or set start = \"stress-free\"")
    if bondings and scene.dem.contacts != "bonds":
        out.append(f"dem.contacts = {scene.dem.contacts!r}: only pairs of the bond list (neighbours in the "
                   "initial packing) bond again; the broad phase's contacts between elements never bonded do not")
    return out


def ignored(scene, solver: str) -> list[str]:
    """The scene features ``solver`` runs without (one line each; a FEM run prints them): the FEM
    ignores fracture, friction, interfaces and gravity. The DEM ignores nothing."""
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {list(SOLVERS)}, got {solver!r}")
    out, ph = [], scene.physics
    if solver == "fem":
        if ph.fracture:
            out.append("physics.fracture is true: the FEM ignores fracture, friction, interfaces and cracks (it "
                       "solves the unbroken elastic(-plastic) body)")
        if ph.gravity != (0.0, 0.0):
            out.append(f"physics.gravity = [{ph.gravity[0]:g}, {ph.gravity[1]:g}] m/s^2: the FEM ignores gravity "
                       "(no body force); the DEM applies it")
    return out
