"""A straight interface between two materials in a finite square: the piecewise-affine field
with continuous displacement and traction, prescribed on the surface elements, against the DEM
(issue 12's bimaterial patch test, ``tests/test_dem_surface.py``), and the pair stress tensor (23)
of the bonds across the interface against the exact piecewise stresses (issue 13, acceptance 1:
the traction components are the pair's own and continuous, the others the lever rule of the two
phases'; ``pair-stress``'s ``bimaterial.*`` metrics).

>>> from benchmarks.bimaterial import STRAIN, bimaterial_sim, interface_pair_tensor_error
>>> run = bimaterial_sim("square-fitted", "strain", "horizontal", STRAIN["uniaxial"])  # doctest: +SKIP
>>> interface_pair_tensor_error(run)["max_rel_diff"] < 1e-6  # doctest: +SKIP
True
"""
from __future__ import annotations

import numpy as np

#: the two materials (Pa, -): below and above the interface
E1, NU1 = 70e9, 0.3
#: the second material (above the interface)
E2, NU_2 = 210e9, 0.2
#: straight interfaces across the 0.2 m square: (y at x = 0, y at x = 0.2), horizontal and slanted
#: (meeting the sides at 68 degrees)
INTERFACES = {"horizontal": (0.1, 0.1), "slanted": (0.06, 0.14)}


def hooke2(H, E, nu, plane):
    """Stress [xx, yy, xy, zz] of the displacement gradient H (2, 2) in a material (E, nu)."""
    G = E / (2 * (1 + nu))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    if plane == "stress":
        lam = 2 * G * lam / (lam + 2 * G)
    e = 0.5 * (H + H.T)
    tr = e[0, 0] + e[1, 1]
    return np.array([2 * G * e[0, 0] + lam * tr, 2 * G * e[1, 1] + lam * tr, 2 * G * e[0, 1],
                     lam * tr if plane == "strain" else 0.0])


def piecewise_gradients(E, n, plane):
    """Gradients (H1, H2) of the piecewise-affine field across a straight interface of normal n:
    H1 the symmetric strain E = (exx, eyy, exy) below, H2 = H1 + a (x) n above (the displacement
    continuous), a such that the traction is continuous (sigma2 n = sigma1 n)."""
    def tn(H, Em, nu):
        s = hooke2(H, Em, nu, plane)
        return np.array([s[0] * n[0] + s[2] * n[1], s[2] * n[0] + s[1] * n[1]])

    H1 = np.array([[E[0], E[2]], [E[2], E[1]]])
    A = np.column_stack([tn(np.outer(e, n), E2, NU_2) for e in np.eye(2)])
    a = np.linalg.solve(A, tn(H1, E1, NU1) - tn(H1, E2, NU_2))
    return H1, H1 + np.outer(a, n)


def bimaterial_sim(packing, plane, interface, E, side=0.2, d=0.02):
    """The square with a second material above a straight interface (a region, ``interface`` a
    key of :data:`INTERFACES`), every surface element's translation prescribed on the
    piecewise-affine field of :func:`piecewise_gradients` (strain ``E`` below), relaxed
    (``dem.surface = "closed"``). Returns a dict: ``sim``, ``up`` (elements above), the exact
    stresses ``stress_below`` and ``stress_above`` ([xx, yy, xy, zz], Pa), ``normal`` (the
    interface's unit normal), and per element ``err`` (its stress against the piecewise Hooke's law,
    relative to the largest component), ``surface`` and ``cross`` (elements with a bond across)."""
    from dem.boundary import P_DISPLACEMENT, BoundaryData
    from dem.simulation import Simulation
    from scene import scene_from_dict

    y0, y1 = INTERFACES[interface]
    T = 10 * side / 6.2e3
    mats = [dict(name="lower", rho=2700.0, E=E1, nu=NU1), dict(name="upper", rho=2700.0, E=E2, nu=NU_2)]
    reg = dict(name="upper", material="upper", kind="polygon",
               vertices=[[0.0, y0], [side, y1], [side, side], [0.0, side]])
    sc = scene_from_dict(dict(
        scene=dict(name="bimaterial-patch"), physics=dict(plane=plane, thickness=1.0), materials=mats,
        geometry=dict(kind="rectangle", x0=0.0, y0=0.0, x1=side, y1=side, material="lower"), regions=[reg],
        bc=[dict(part="left", kind="displacement", ux=0.0)], loading=dict(programme=[["ramp", T, 1.0]]),
        dem=dict(packing=packing, spacing=d, damping="local", damping_coefficient=0.7, settle=True,
                 equilibrium_tol=1e-12, max_settle_time=40 * T, dispersion=0.2, seed=1, surface="closed")))
    t = np.array([side, y1 - y0]) / np.hypot(side, y1 - y0)
    n = np.array([-t[1], t[0]])
    H1, H2 = piecewise_gradients(E, n, plane)
    sim = Simulation(sc)
    p = sim.packing
    up = sim.model.mat_id == 1
    if not np.array_equal(up, (p.x - [0.0, y0]) @ n > 0):
        raise RuntimeError("the region's elements are not those above the interface line")
    x0 = np.array([0.0, y0])
    u = np.where(up[:, None], (p.x - x0) @ H2.T + x0 @ H1.T, p.x @ H1.T)
    el = np.flatnonzero(p.surface())
    fix = np.zeros(p.n, np.int8)
    fix[el] = 3
    sim.bc = BoundaryData(np.zeros((p.n, 2)), fix, np.concatenate([el, el]),
                          np.repeat([0, 1], len(el)), np.concatenate([u[el, 0], u[el, 1]]),
                          np.full(2 * len(el), P_DISPLACEMENT), {}, np.zeros(3), ())
    sim.run()
    s_lo, s_up = hooke2(H1, E1, NU1, plane), hooke2(H2, E2, NU_2, plane)
    ref = np.where(up[:, None], s_up, s_lo)
    cross = np.zeros(p.n, bool)
    k = up[p.bi] != up[p.bj]
    cross[p.bi[k]] = cross[p.bj[k]] = True
    return dict(sim=sim, up=up, stress_below=s_lo, stress_above=s_up, normal=n,
                err=np.abs(sim.stress() - ref).max(axis=1) / np.abs(ref).max(), surface=p.surface(), cross=cross)


#: the homogeneous strains (exx, eyy, exy) below the interface: small (3e-7), so that the DEM's
#: geometric nonlinearity (O(strain) relative) stays below the patch test's tolerance
STRAIN = {"uniaxial": (3e-7, 0.0, 0.0), "shear": (0.0, 0.0, 3e-7), "biaxial": (3e-7, -1.5e-7, 0.0)}


def pair_frame(s, n):
    """Stresses ``s`` (k, 4) [xx, yy, xy, zz] in the frames of unit normals ``n`` (k, 2):
    [x'x', y'y', zz, x'y'] with y' = n, x' = t = (-ny, nx) (:func:`dem.fracture.pair_stress`'s order)."""
    t = np.column_stack([-n[:, 1], n[:, 0]])

    def proj(a, b):
        return (s[:, 0] * a[:, 0] * b[:, 0] + s[:, 1] * a[:, 1] * b[:, 1]
                + s[:, 2] * (a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0]))

    return np.column_stack([proj(t, t), proj(n, n), s[:, 3], proj(t, n)])


def interface_pair_tensor_error(run):
    """The pair stress tensor (23) of every bond across the interface of ``run``
    (:func:`bimaterial_sim`) against the exact one: in the bond's frame, the traction components
    y'y' and x'y' are the piecewise field's (continuous across the interface where the bond is
    normal to it), x'x' and zz the lever rule (23b) of the two phases' exact stresses,
    ``(s_i q_j + s_j q_i) / (q_i + q_j)``. Returns ``max_rel_diff`` (relative to the largest exact
    stress component), per component (``per_component``, 4), the bonds' alignment with the
    interface normal (``min_cos``), the jump of the exact tangential stress t.s.t between the phases
    (``tt_jump``, relative: what a one-sided tensor would miss) and the number of bonds."""
    from dem.fracture import pair_stress

    sim, up, s_lo, s_up, n_if = run["sim"], run["up"], run["stress_below"], run["stress_above"], run["normal"]
    p = sim.packing
    k = np.flatnonzero(up[p.bi] != up[p.bj])
    nb = sim.state.bf[k, :2]
    si = np.where(up[p.bi[k]][:, None], s_up, s_lo)
    sj = np.where(up[p.bj[k]][:, None], s_up, s_lo)
    fi, fj = pair_frame(si, nb), pair_frame(sj, nb)
    qi, qj = p.qi[k][:, None], p.qj[k][:, None]
    exact = (fi * qj + fj * qi) / (qi + qj)
    scale = max(np.abs(s_lo).max(), np.abs(s_up).max())
    err = np.abs(pair_stress(sim, k) - exact).max(axis=0) / scale
    return dict(max_rel_diff=float(err.max()), per_component=err, min_cos=float(np.abs(nb @ n_if).min()),
                tt_jump=float(np.abs(fi[:, 0] - fj[:, 0]).max() / scale), n_bonds=len(k))
