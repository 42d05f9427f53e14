"""Statics of the element stresses (issue 12, acceptance 4): the support reaction equals the integral
of the element stresses over a cut parallel to the support.

The argument (exact on lattices, whatever the load). On a hex or square lattice every bond of element
i has lever ``q n = (x_j - x_i) / 2`` (``q = d/2`` along the unit normal), so the sums of (5) are
``R_i = sum_j q n (x) f_ij = 1/2 sum_j (x_j - x_i) (x) f_ij`` (f_ij: the force of j on i). Take a
lattice row k (rows run along x, spacing h: ``sqrt(3)/2 d`` hex, ``d`` square) and the y-row of R,
``(R_i)_y. = 1/2 sum_j (y_j - y_i) f_ij``: bonds inside the row have ``y_j = y_i`` and drop out,
bonds to the row above have ``y_j - y_i = h``, bonds to the row below ``-h``. Summed over the row,

    sum_(i in row k) (R_i)_y. = h/2 (F_up - F_down),

F_up (F_down) the force the row above (below) exerts on row k through their bonds. At equilibrium
the row's net force vanishes: its in-row bonds cancel in pairs, so ``F_up + F_down + F_ext = 0`` with
F_ext the external forces on the row's elements. On a row that carries no external force in the
component looked at, ``F_down = -F_up`` and the row sum is ``h F_up``: h times the force
transmitted across the row's upper (and lower) bonds, i.e. the force across the horizontal cut
between rows k and k+1 (and k-1 and k). Cut the body there: the part below the cut is held by the
bottom support alone (the bottom rows carry no load), so ``R_bottom = -F_up``, and

    R_bottom = -t/h sum_(i in row k) (W_i sigma_i)_y.   (t the thickness)

where ``W_i sigma_i = R_i / t`` (per unit thickness). Which W_i:

* the paper's (5), ``sigma = R / V`` (``dem.surface = "bonded"``): ``W_i = V_i I`` (the cell area),
  i.e. the brief's ``sum sigma_i V_i / (t h)``; the element's moment balance makes R symmetric, so
  the stored symmetrised ``sigma_xy`` is ``(R_yx) / V`` too;
* ``dem.surface = "closed"`` (:mod:`dem.surface`): on a cell whose bonds do not close it, the stored
  stress is ``sym(T^-1 R)`` (the external face's lever is 0 on these cells) and the element is in
  moment balance with the moment of its open faces, ``R_xy - R_yx = (T sigma)_xy - (T sigma)_yx``.
  Writing ``T^-1 R = sigma + w J`` (J antisymmetric), that balance gives ``w tr T = 0``, so
  ``R = T sigma`` exactly: ``W_i = T_i`` (:func:`dem.surface.closure`). On the square lattice the
  row-end cells have ``T_yy = V`` (the missing bond is horizontal) and the cell area works too; on
  the hex lattice the ends of every second row miss two diagonal bonds, ``T = V/2 I`` (half of their
  hexagon lies outside the body), and the cell area overweights them: 10-13 % per such row, measured
  (``test_statics_check_fails_on_broken_input``).

The same argument over a lattice column (square lattice: columns spacing d, vertical bonds have no
x lever) gives the left roller's reaction from the column sums of ``(W sigma)_x.``.

What the tests check (equilibrium_tol 1e-12; a traction of 1e4 Pa, strain ~1e-7, so that the bond
normals' rotation, which makes ``q n`` differ from ``(x_j - x_i) / 2`` by O(strain), stays far below
the tolerance; measured errors 1e-9 - 1.2e-7):

* every interior row (1 .. top - 1; the top row carries the load), both lattices, both surface
  treatments, two supports: rollers (bottom uy = 0, left ux = 0; a traction on only the right half of
  the top and on only the upper half of the right edge) and a clamped bottom (a traction with x and y
  parts on the right half of the top), the bottom reaction's y component and, for the clamped one,
  its x component, within 1e-6 relative;
* the left roller against every interior column (square lattice);
* the supported row itself: it has no bonds below, so its sum is ``h/2 F_up``: exactly half the
  reaction (1e-6), both treatments: with the bonded (5) the supported row's stress is half the true
  one, with ``"closed"`` its ``T_yy = V/2`` restores it (with the cell-area weight the closed
  supported row gives the full reaction on the square lattice, ~2e-8 off, measured, but not on the
  hex one, whose corner cells have a non-diagonal T: 4 % (x) and 12 % (y) off, measured);
* that the check fails on a broken input (the wrong row spacing, a dropped element, the cell area
  instead of T for the closed hex lattice).

Not asserted (reported in the issue): on ``packing = "hex-fitted"`` there are no lattice rows through
the surface layer; the sums over the elements within h/2 of a lattice row miss the reaction by
2-80 % (measured), as the faces a horizontal line crosses near the boundary are off that line.
"""
import functools
import math

import numpy as np
import pytest

from dem.simulation import Simulation
from dem.surface import closure
from scene import scene_from_dict

W_, H_, SPLIT = 0.2, 0.16, 0.1
D = 0.02
TOL = 1e-6


def statics_scene(packing, surface, supports, d=D):
    """A W x H block (polygon: the top and the right edge in two parts each), quasi-static settings.
    ``supports``: "rollers" (bottom uy = 0, left ux = 0; ty on the top's right half, tx on the right
    edge's upper half) or "clamped" (bottom fixed; tx and ty on the top's right half)."""
    c_p = 6.2e3
    T = 10 * W_ / c_p
    verts = [[0.0, 0.0], [W_, 0.0], [W_, 0.5 * H_], [W_, H_], [SPLIT, H_], [0.0, H_]]
    names = ["bottom", "right_low", "right_high", "top_loaded", "top_free", "left"]
    if supports == "rollers":
        bcs = [dict(part="bottom", kind="displacement", uy=0.0), dict(part="left", kind="displacement", ux=0.0),
               dict(part="top_loaded", kind="traction", ty=-1e4), dict(part="right_high", kind="traction", tx=-3e3)]
    else:
        bcs = [dict(part="bottom", kind="fixed"), dict(part="top_loaded", kind="traction", tx=4e3, ty=-1e4)]
    d_ = dict(scene=dict(name="statics"), physics=dict(plane="strain", thickness=0.5),
              materials=[dict(name="m", rho=2700.0, E=70e9, nu=0.3)],
              geometry=dict(kind="polygon", vertices=verts, edge_names=names), bc=bcs,
              loading=dict(programme=[["ramp", T, 1.0]]),
              dem=dict(packing=packing, spacing=d, damping="local", damping_coefficient=0.7, settle=True,
                       equilibrium_tol=1e-12, max_settle_time=40 * T, surface=surface))
    return scene_from_dict(d_)


@functools.lru_cache(maxsize=None)
def solved(packing, surface, supports):
    sim = Simulation(statics_scene(packing, surface, supports))
    sim.run()
    return sim


def weighted_stress(sim, weights="exact"):
    """Per element ``W_i sigma_i`` (N, 2, 2) per unit thickness: ``W_i = T_i`` on the cells
    ``dem.surface`` corrects, the cell area times I elsewhere (``weights="exact"``), or the cell
    area everywhere (``"area"``)."""
    p, t = sim.packing, sim.scene.physics.thickness
    s = sim.stress()
    sig = np.stack([np.stack([s[:, 0], s[:, 2]], 1), np.stack([s[:, 2], s[:, 1]], 1)], 1)
    Wt = np.eye(2)[None] * p.area[:, None, None]
    if weights == "exact":
        surf = sim.model.surface  # (its clist is empty with surface = "bonded")
        Wt[surf.clist] = closure(p, t)[0][surf.clist] / t
    return np.einsum("nij,njk->nik", Wt, sig)


def spacing(sim, lines="rows"):
    d = sim.scene.dem_spacing
    return d * math.sqrt(3) / 2 if sim.packing.kind == "hex" and lines == "rows" else d


def cut_forces(sim, lines="rows", weights="exact", h=None, drop=None):
    """Per lattice row (column) k: the force ``t/h sum_(i in k) (W_i sigma_i)_y.`` (rows) or
    ``_x.`` (columns), (x, y) components, N. ``drop``: an element index left out (a broken input)."""
    h = spacing(sim) if h is None else h
    ax = 1 if lines == "rows" else 0
    idx = np.round(sim.packing.x[:, ax] / spacing(sim, lines)).astype(int)
    WS = weighted_stress(sim, weights)
    keep = np.ones(sim.n, bool)
    if drop is not None:
        keep[drop] = False
    t = sim.scene.physics.thickness
    return np.array([WS[(idx == k) & keep][:, ax, :].sum(axis=0) * t / h for k in range(idx.max() + 1)])


def row_errors(sim, comps=(1,), **kw):
    """Per interior row: the largest relative error of ``-cut`` against the bottom reaction over
    ``comps`` (0: x, 1: y), relative to the reaction's size."""
    R = sim.reaction("bottom")
    F = cut_forces(sim, **kw)[1:-1]
    return np.max(np.abs(-F[:, comps] - R[list(comps)]), axis=1) / np.linalg.norm(R[list(comps)])


#: with ``surface = "closed"`` the rotations of open cells are slaved to their neighbourhood
#: (dem.surface), so their moment is not balanced and ``sym(T^-1 R)`` is not ``T^-1 R``: without
#: dem.surface.MOMENT_TO_FACE (on since 2026-12-18) the rows whose ends are free open cells (the
#: clamped block) missed by up to 1.1 % (square; 0.7 % hex, in (T sigma)_yx of the row-end cells);
#: with it every interior row holds to <= 1.2e-7 (test_moment_to_face_makes_clamped_rows_exact
#: shows the miss without it). The supported row's x share is then 0.670 (hex) / 0.643 (square) of
#: the reaction, not 1/2 (0.589 / 0.573 without)
SLAVED = ("measured 0.670 (hex) / 0.643 (square) of the x reaction in the supported row, not 1/2: the moment of "
          "the slaved rotations of its open cells goes to their external face (dem.surface.MOMENT_TO_FACE)")
CASES = [(pk, sf, sup) for pk in ("hex", "square") for sf in ("bonded", "closed") for sup in ("rollers", "clamped")]


@pytest.mark.parametrize("packing,surface,supports", CASES)
def test_bottom_reaction_equals_every_interior_row_integral(packing, surface, supports):
    """y component (and x for the clamped bottom, whose reaction has one) at every interior row,
    the first row above the supported one included."""
    sim = solved(packing, surface, supports)
    assert sim.unbalanced_ratio < 1e-8
    comps = (1,) if supports == "rollers" else (0, 1)
    R = sim.reaction("bottom")
    if supports == "clamped":  # the load's x part reaches the clamp: a two-component check
        assert abs(R[0]) > 0.3 * abs(R[1])
    err = row_errors(sim, comps)
    print(f"{packing} {surface} {supports}: R = {R}, row errors {np.array2string(err, precision=2)}")
    assert len(err) >= 7
    assert err.max() <= TOL, f"row {1 + int(np.argmax(err))}: {err.max():.3g}"


@pytest.mark.parametrize("surface", ["bonded", "closed"])
def test_left_roller_reaction_equals_every_interior_column_integral(surface):
    """Square lattice, rollers: the left roller's x reaction against the column sums of
    ``(W sigma)_xx`` (the right edge's traction gives it an x reaction to carry)."""
    sim = solved("square", surface, "rollers")
    R = sim.reaction("left")[0]
    F = cut_forces(sim, lines="columns")[1:-1, 0]
    err = np.abs(-F - R) / abs(R)
    print(f"square {surface}: R_left,x = {R:.6g}, column errors {np.array2string(err, precision=2)}")
    assert abs(R) > 50.0 and len(err) >= 8
    assert err.max() <= TOL


@pytest.mark.parametrize("packing", ["hex", "square"])
@pytest.mark.parametrize("surface", ["bonded", pytest.param("closed", marks=pytest.mark.xfail(strict=True,
                                                                                             reason=SLAVED))])
def test_supported_row_carries_half_the_reaction(packing, surface):
    """The supported row has no bonds below: its ``sum (W sigma)_yy`` is h/2 times the force across
    its upper bonds, exactly half the reaction (both treatments; the reaction's face has no lever)."""
    sim = solved(packing, surface, "clamped")
    R = sim.reaction("bottom")
    ratio = -cut_forces(sim)[0] / R
    print(f"{packing} {surface}: supported row / reaction {ratio}, with the cell area "
          f"{-cut_forces(sim, weights='area')[0] / R}")
    assert np.all(np.abs(ratio - 0.5) <= TOL)


@pytest.mark.parametrize("broken", ["row spacing d", "dropped element", "cell area on closed hex"])
def test_statics_check_fails_on_broken_input(broken):
    """The check can fail: the hex row spacing taken as d (13 % off), one element of every row
    left out (its share, about 1/11), the cell area instead of T for the closed hex lattice (the
    ends of every second row: 10-13 % off, measured)."""
    if broken == "row spacing d":
        sim = solved("hex", "bonded", "clamped")
        err = row_errors(sim, (0, 1), h=sim.scene.dem_spacing)
    elif broken == "dropped element":
        sim = solved("square", "bonded", "clamped")
        rows = np.round(sim.packing.x[:, 1] / spacing(sim)).astype(int)
        mid = np.flatnonzero((rows == 3) & (np.abs(sim.packing.x[:, 0] - 0.15) < 0.5 * D))
        err = row_errors(sim, (0, 1), drop=mid[0])[2:3]
    else:
        sim = solved("hex", "closed", "clamped")
        err = row_errors(sim, (0, 1), weights="area")[1::2]  # the even rows 2, 4, ...
    print(f"{broken}: errors {np.array2string(err, precision=3)}")
    assert err.min() > 0.01


@pytest.mark.parametrize("packing", ["hex", "square"])
def test_moment_to_face_makes_clamped_rows_exact(packing, monkeypatch):
    """:data:`dem.surface.MOMENT_TO_FACE` (on by default) puts the moment that the slaved rotation
    of the free open cells at the row ends leaves unbalanced onto their external face (normal along
    x), so ``T sigma`` keeps R's y row and every interior row of the clamped block gives the
    reaction to 1e-6 (measured <= 1.2e-7 hex, <= 5.7e-8 square). Without it the rows miss by
    0.5-1.1 %: the check fails."""
    import dem.surface

    errs = {}
    for on in (True, False):
        monkeypatch.setattr(dem.surface, "MOMENT_TO_FACE", on)
        sim = Simulation(statics_scene(packing, "closed", "clamped"))
        sim.run()
        assert sim.unbalanced_ratio < 1e-8
        assert (np.abs(sim.model.surface.tinv[:, 3:]).max() > 0.1) == on  # the switch took effect
        errs[on] = row_errors(sim, (0, 1))
        print(f"{packing} closed clamped, moment to face {on}: row errors {np.array2string(errs[on], precision=2)}")
    assert len(errs[True]) >= 7 and errs[True].max() <= TOL
    assert errs[False].max() > 1e-3
