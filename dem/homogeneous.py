"""Homogeneous (periodic-cell) tests: apparent elastic constants and their directional spread.

The cell is driven affinely by a macroscopic strain and relaxed with damping, so regular lattices
measure the model itself (no surfaces, no gradients) and random packings add the non-affine
relaxation. The stiffness ``C`` maps [exx, eyy, exy] (tensor shear) to [Sxx, Syy, Sxy].
"""
from __future__ import annotations

import math

import numpy as np

from scene import DemSettings, LoadingProgramme, PeriodicCell, Physics, Scene, make_bc

from .packing import periodic_lattice
from .simulation import Simulation


def periodic_scene(mat, plane="strain", strain=(1e-6, 0.0, 0.0), free=(), n_cells=10, d=None, **dem):
    """A periodic square cell of ``n_cells`` elements across, loaded by a macroscopic strain ramp."""
    d = d or 1.0 / n_cells
    width = n_cells * d
    c_p = math.sqrt(mat.p_wave_modulus(plane) / mat.rho)
    T = 20.0 * width / c_p
    bc = make_bc({"kind": "macro_strain", "exx": strain[0], "eyy": strain[1], "exy": strain[2],
                  "free": list(free)}, set(), "bc[0]", True)
    settings = dict(spacing=d, damping="local", damping_coefficient=0.7, equilibrium_tol=1e-7,
                    max_settle_time=50 * T)
    settings.update(dem)
    return Scene(PeriodicCell(width, width), (mat,), (bc,), loading=LoadingProgramme((0.0, T), (0.0, 1.0)),
                 physics=Physics(plane=plane), dem=DemSettings(**settings), name="periodic")


def stiffness(mat, kind="hex", plane="strain", eps=1e-6, n_cells=10, packing=None, **dem):
    """Apparent 3x3 stiffness of a periodic packing (three relaxed strain states)."""
    C = np.zeros((3, 3))
    for k in range(3):
        strain = [0.0, 0.0, 0.0]
        strain[k] = eps
        sc = periodic_scene(mat, plane, tuple(strain), n_cells=n_cells, **dem)
        if packing is None:
            p = periodic_lattice(kind, sc.geometry.width, sc.geometry.height, sc.dem.spacing)
        else:
            p = packing
        sim = Simulation(sc, p)
        sim.run()
        C[:, k] = sim.macro_stress()[:3] / eps
    return C


def directional(C, plane, thetas):
    """E(theta), nu(theta) (3D constants for the plane state) from the in-plane stiffness."""
    S = np.linalg.inv(C)
    E, nu = [], []
    for th in thetas:
        c, s = math.cos(th), math.sin(th)
        e = S @ np.array([c * c, s * s, c * s])
        enn = c * c * e[0] + s * s * e[1] + 2 * c * s * e[2]
        ett = s * s * e[0] + c * c * e[1] - 2 * c * s * e[2]
        E2, nu2 = 1.0 / enn, -ett / enn
        if plane == "strain":
            nu3 = nu2 / (1.0 + nu2)
            E.append(E2 * (1.0 - nu3 ** 2))
            nu.append(nu3)
        else:
            E.append(E2)
            nu.append(nu2)
    return np.array(E), np.array(nu)


def apparent_constants(mat, kind="hex", plane="strain", n_dirs=12, **kw):
    """Mean apparent E and nu over ``n_dirs`` directions in [0, 180) degrees and their maximum
    relative deviations from the mean."""
    C = stiffness(mat, kind, plane, **kw)
    th = np.linspace(0.0, math.pi, n_dirs, endpoint=False)
    E, nu = directional(C, plane, th)
    return dict(C=C, theta=th, E=E, nu=nu, E_mean=float(E.mean()), nu_mean=float(nu.mean()),
                E_spread=float(np.ptp(E) / abs(E.mean())),
                nu_spread=float(np.ptp(nu) / max(abs(nu.mean()), 1e-300)))


def hooke_strain(mat, plane, sigma):
    """In-plane strain [exx, eyy, exy] (tensor shear) of the in-plane stress ``sigma`` = [sxx, syy,
    sxy] for the plane state (plane strain: szz = nu (sxx + syy); plane stress: szz = 0), and that
    szz."""
    sxx, syy, sxy = sigma
    E, nu, G = mat.E, mat.nu, mat.G
    if plane == "strain":
        szz = nu * (sxx + syy)
    else:
        szz = 0.0
    exx = (sxx - nu * (syy + szz)) / E
    eyy = (syy - nu * (sxx + szz)) / E
    return np.array([exx, eyy, sxy / (2.0 * G)]), szz


def first_break(mat, sigma, lam_max, kind="hex", plane="strain", n_cells=6, steps=500, packing=None, chunk=50,
                **dem):
    """Drive a periodic cell of ``mat`` (a material with a fracture criterion) along the strain of
    the homogeneous stress path ``lambda * sigma`` (``sigma`` = [sxx, syy, sxy], Pa; lambda from 0
    to ``lam_max`` over ``steps`` steps) until the first bond breaks.

    Returns a dict: ``lam`` (the load factor of the step of the first break, from its recorded
    time: at most ``lam_max / steps`` above the crossing), ``lam_interp`` (``lam`` divided by the
    break's criterion ratio: the crossing itself, the criteria being homogeneous of degree one in
    the stress, up to the one-step lag of the element stresses in the pair tensor), ``stress``
    (the macro stress [Sxx, Syy, Sxy, Szz] at that load factor: the last unbroken chunk's, scaled
    linearly, exact for the elastic path), ``bonds`` (the bonds that broke
    in that step), ``modes`` and ``values`` (their break records), ``sim``. ``lam`` is None if
    nothing broke."""
    from scene import Physics

    from .state import BR_MODE, BR_T, BR_VAL

    sc = periodic_scene(mat, plane, (0.0, 0.0, 0.0), n_cells=n_cells, damping="local",
                        damping_coefficient=0.7, settle=False, **dem)
    sc = sc.with_(physics=Physics(plane=plane, fracture=True))
    if packing is None:
        packing = periodic_lattice(kind, sc.geometry.width, sc.geometry.height, sc.dem.spacing)
    sim = Simulation(sc, packing)
    eps, _ = hooke_strain(mat, plane, sigma)
    T = steps * sim.dt
    sim.set_macro_strain_path([0.0, T], [[0.0, 0.0, 0.0], list(lam_max * eps)])
    last = None  # (time, macro stress) of the last chunk without a break
    brk = sim.state.brk
    while sim.state.step < steps:
        sim.advance(min(chunk, steps - sim.state.step))
        if np.any(brk[:, BR_T] >= 0.0):
            break
        last = (sim.state.t, sim.macro_stress())
    hit = np.flatnonzero(brk[:, BR_T] >= 0.0)
    if not len(hit):
        return dict(lam=None, lam_interp=None, stress=None, bonds=hit, modes=None, values=None, sim=sim)
    tb = float(brk[hit, BR_T].min())
    first = hit[brk[hit, BR_T] <= tb + 0.5 * sim.dt]
    stress = None if last is None else last[1] * (tb / last[0])
    lam = lam_max * tb / T
    return dict(lam=lam, lam_interp=lam / float(brk[first, BR_VAL].max()), stress=stress, bonds=first,
                modes=brk[first, BR_MODE].astype(int), values=brk[first, BR_VAL], sim=sim)
