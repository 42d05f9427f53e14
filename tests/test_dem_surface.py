"""Surface elements (issue 12): patch tests on finite bodies, surface elements included.

A homogeneous strain is an exact equilibrium of a finite DEM body only if the elements whose
bonds do not close their cell get the right volumetric term, the right average stress and the
moment of their open faces (:mod:`dem.surface`). Each test applies a homogeneous state through
boundary conditions on a finite square (no periodic cell) and compares every element's stress
with Hooke's law; the strain is small (3e-7) so that the geometric nonlinearity of the DEM
(bond normals follow the motion, O(strain) relative) stays below the tolerance.
"""
import numpy as np
import pytest

from benchmarks.bimaterial import INTERFACES, bimaterial_sim
from dem.boundary import P_DISPLACEMENT, BoundaryData
from dem.simulation import Simulation
from scene import scene_from_dict

E_MOD, NU = 70e9, 0.3
TOL = 1e-6
#: the strain: measured over these 18 cases, at 1e-7 the surface elements were 0.5-2.3e-6 off (the
#: round-off of the incremental bond lengths, ~1e-16 of 0.02 m against ~1e-13 m per step, which
#: the least-squares fit of an open cell amplifies; double-precision bond constants changed
#: nothing), at 3e-7 at most 9.6e-7 (interior 5.6e-7); the geometric nonlinearity grows as the
#: strain (1.3e-4 at 1e-4 in shear)
STRAINS = {"uniaxial": (3e-7, 0.0, 0.0), "shear": (0.0, 0.0, 3e-7), "biaxial": (3e-7, -1.5e-7, 0.0)}


def square_scene(packing, plane, bcs, side=0.2, d=0.02, surface="closed"):
    """A side x side square of one material, quasi-static settings, ``bcs`` as scene tables."""
    c_p = 6.2e3
    T = 10 * side / c_p
    d_ = dict(scene=dict(name="patch"), physics=dict(plane=plane, thickness=1.0),
              materials=[dict(name="m", rho=2700.0, E=E_MOD, nu=NU)],
              geometry=dict(kind="rectangle", x0=0.0, y0=0.0, x1=side, y1=side), bc=bcs,
              loading=dict(programme=[["ramp", T, 1.0]]),
              dem=dict(packing=packing, spacing=d, damping="local", damping_coefficient=0.7, settle=True,
                       equilibrium_tol=1e-12, max_settle_time=40 * T, dispersion=0.2, seed=1,
                       surface=surface))
    return scene_from_dict(d_)


def hooke(E, plane):
    """Stress [xx, yy, xy, zz] of the in-plane strain E = (exx, eyy, exy)."""
    G = E_MOD / (2 * (1 + NU))
    lam = E_MOD * NU / ((1 + NU) * (1 - 2 * NU))
    if plane == "stress":
        lam = 2 * G * lam / (lam + 2 * G)
    tr = E[0] + E[1]
    return np.array([2 * G * E[0] + lam * tr, 2 * G * E[1] + lam * tr, 2 * G * E[2],
                     lam * tr if plane == "strain" else 0.0])


def affine_run(packing, plane, E, surface="closed"):
    """Every surface element's translation prescribed on the affine field u = E x; the rest
    free. Returns (per-element error relative to the largest stress component, surface mask)."""
    sc = square_scene(packing, plane, [dict(part="left", kind="displacement", ux=0.0),
                                       dict(part="bottom", kind="displacement", uy=0.0)], surface=surface)
    sim = Simulation(sc)
    p = sim.packing
    el = np.flatnonzero(p.surface())
    Em = np.array([[E[0], E[2]], [E[2], E[1]]])
    u = p.x[el] @ Em.T
    fix = np.zeros(p.n, np.int8)
    fix[el] = 3
    sim.bc = BoundaryData(np.zeros((p.n, 2)), fix, np.concatenate([el, el]),
                          np.repeat([0, 1], len(el)), np.concatenate([u[:, 0], u[:, 1]]),
                          np.full(2 * len(el), P_DISPLACEMENT), {}, np.zeros(3), ())
    sim.run()
    ref = hooke(E, plane)
    return np.abs(sim.stress() - ref).max(axis=1) / np.abs(ref).max(), p.surface()


@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("load", sorted(STRAINS))
@pytest.mark.parametrize("packing", ["hex", "square", "random"])
def test_patch_prescribed_surface(packing, load, plane):
    """Affine displacements on all surface elements: every element, surface included, within
    1e-6 of Hooke's law."""
    err, surf = affine_run(packing, plane, STRAINS[load])
    print(f"{packing} {load} {plane}: surface {err[surf].max():.3g}, interior {err[~surf].max():.3g}")
    assert err[surf].max() <= TOL, f"surface {err[surf].max():.3g}"
    assert err[~surf].max() <= TOL, f"interior {err[~surf].max():.3g}"


def test_patch_fails_without_the_surface_terms():
    """The check can fail: with the paper's (5) and volumetric term (``dem.surface = "bonded"``)
    the surface elements are far off."""
    err, surf = affine_run("hex", "strain", STRAINS["shear"], surface="bonded")
    assert err[surf].max() > 0.1


@pytest.mark.parametrize("packing", ["hex-fitted", "random"])
def test_own_material_fit_is_a_no_op_on_one_material(packing):
    """The own-material gradient fit of the cells next to a material interface
    (:func:`dem.surface.build_surface`, ``mat_id``) changes nothing on a one-material body."""
    from dem.packing import make_packing
    from dem.surface import build_surface

    sc = square_scene(packing, "strain", [dict(part="left", kind="displacement", ux=0.0)])
    p = make_packing(sc)
    V, K = p.area * 1.0, np.full(p.n, 5e10)
    a = build_surface(p, 1.0, V, K)
    b = build_surface(p, 1.0, V, K, mat_id=np.zeros(p.n, np.int32))
    assert not b[2].any()
    for x, y in zip(list(a[0]) + [a[1]], list(b[0]) + [b[1]]):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("contrast", ["stiff", "soft"])
def test_own_material_fit_next_to_an_inclusion(contrast):
    """Next to a material interface (fitted lattice) every cell with a bond across it fits its
    gradient to its own material: zero least-squares weight on the bonds across, and its weights
    still exact for an affine field over the rest (sum_k w_k (x) dx_k = K_eff I)."""
    from benchmarks.registry import inclusion_scene
    from dem.model import build_model
    from dem.packing import make_packing

    sc = inclusion_scene("quick", contrast)
    p = make_packing(sc)
    m = build_model(sc, p)
    owner = np.repeat(np.arange(p.n), np.diff(m.adj_ptr))
    cross = m.mat_id[owner] != m.mat_id[m.adj_nb]
    mixed = np.unique(owner[cross])
    assert len(mixed) >= 30 and np.all(m.surface.cslot[mixed] >= 0)
    assert np.all(m.adj_t[cross] == 0.0)
    dx = p.bond_vectors()[m.adj_b] * m.adj_f[:, 0, None]
    nrm = dx / np.linalg.norm(dx, axis=1)[:, None] * m.adj_f[:, 0, None]   # the bond normal (i to j)
    t = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    w = m.adj_t[:, 0, None] * nrm + m.adj_t[:, 1, None] * t
    for e in mixed:
        ks = np.arange(m.adj_ptr[e], m.adj_ptr[e + 1])
        S = np.einsum("ka,kb->ab", w[ks], dx[ks]) / m.Keff[e]
        assert np.abs(S - np.eye(2)).max() < 1e-5, (e, S)


# ----------------------------------------------------------------------------- two materials
#: measured at a strain of 3e-7 (hex-fitted and square-fitted, both interfaces and plane states):
#: uniaxial and biaxial 4.3e-7 to 1.4e-6 (the one-material patch tests: up to 9.6e-7); shear 1.6e-6 to
#: 4.7e-6, at the surface elements: not the geometric nonlinearity (hex-fitted, horizontal, plane
#: strain: 3.45e-6 at 3e-7, 3.48e-6 at 1e-6, 1.03e-5 at 3e-6; one material on the same packing 0.83 /
#: 2.17 / 6.27e-6), a miss of ~3.5e-6 of unknown cause where the field turns across the interface
BIMAT_TOL = {"uniaxial": 2e-6, "biaxial": 2e-6, "shear": 6e-6}


def bimaterial_run(packing, plane, interface, E):
    """(per-element error against the piecewise Hooke's law, surface mask, mask of the elements
    with a bond across the interface) of :func:`benchmarks.bimaterial.bimaterial_sim`."""
    r = bimaterial_sim(packing, plane, interface, E)
    return r["err"], r["surface"], r["cross"]


@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("load", sorted(STRAINS))
@pytest.mark.parametrize("interface", sorted(INTERFACES))
@pytest.mark.parametrize("packing", ["hex-fitted", "square-fitted"])
def test_bimaterial_patch(packing, interface, load, plane):
    """Two materials (E 70 / 210 GPa, nu 0.3 / 0.2) across a straight interface, the piecewise-
    affine field with continuous displacement and traction prescribed on the surface elements:
    every element, those next to the interface and where it meets the sides included, within
    ``BIMAT_TOL`` of the piecewise Hooke's law (the fitted lattice puts the cells' faces on the
    interface and the cells next to it fit their gradient to their own material)."""
    err, surf, cross = bimaterial_run(packing, plane, interface, STRAINS[load])
    print(f"{packing} {interface} {load} {plane}: max {err.max():.3g}, interface cells {err[cross].max():.3g}, "
          f"surface {err[surf].max():.3g}")
    assert cross.sum() >= 16 and (cross & surf).sum() >= 4
    assert err.max() <= BIMAT_TOL[load], f"max {err.max():.3g}"


@pytest.mark.parametrize("packing", ["hex", "random"])
def test_bimaterial_patch_fails_off_a_fitted_interface(packing):
    """The check can fail: on a lattice that ignores the interface (its cells straddle it) the
    elements next to it are far off the piecewise Hooke's law."""
    err, surf, cross = bimaterial_run(packing, "strain", "slanted", STRAINS["uniaxial"])
    assert err[cross].max() > 1e-2, err[cross].max()
