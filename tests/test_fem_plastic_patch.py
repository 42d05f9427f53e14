"""J2 plasticity, homogeneous states: FE patch tests and material-point tests against closed forms.

Material: E = 200 GPa, nu = 0.3, sigma_y = 250 MPa, linear hardening H = 2 GPa. Each programme
loads to a peak strain (plastic) and unloads elastically to zero; closed forms per case:

* uniaxial stress (plane stress):  s = E e;  plastic s = sy + E H/(E+H) (e - sy/E); unload slope E.
* uniaxial strain (plane strain):  deviatoric part q = 2 G e (elastic) or q = sy + H ep with
  ep = (2 G e - sy)/(3 G + H); sxx = K e + 2 q / 3; unload slope K + 4 G / 3.
* pure shear exx = -eyy = e (plane strain, = simple shear gamma = 2 e rotated by 45 deg):
  s = sxx = -syy, q = sqrt3 s = sy + H ep with ep = (2 sqrt3 G e - sy)/(3 G + H); unload slope 2 G.
* equibiaxial plane stress exx = eyy = e: s = E e/(1-nu); plastic s = sy + H ep with
  ep = (E e/(1-nu) - sy)/(H + E/(2(1-nu))); unload slope E/(1-nu).
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import fem
from fem.plasticity import State, make_law
from scene import Physics, Rectangle, Scene, material, scene_from_dict

E, NU, SY, H = 200e9, 0.3, 250e6, 2e9
G, K = E / (2 * (1 + NU)), E / (3 * (1 - 2 * NU))


def closed_form(case, e):
    """(stress, ep) on the monotone loading branch at strain e."""
    if case == "uniaxial_stress":
        if E * e <= SY:
            return E * e, 0.0
        ep = (E * e - SY) / (E + H)
        return SY + H * ep, ep
    if case == "uniaxial_strain":
        ep = max(0.0, (2 * G * e - SY) / (3 * G + H))
        q = 2 * G * e if ep == 0 else SY + H * ep
        return K * e + 2 * q / 3, ep
    if case == "pure_shear":
        ep = max(0.0, (2 * math.sqrt(3) * G * e - SY) / (3 * G + H))
        return (2 * G * e if ep == 0 else (SY + H * ep) / math.sqrt(3)), ep
    if case == "equibiaxial":
        ep = max(0.0, (E * e / (1 - NU) - SY) / (H + E / (2 * (1 - NU))))
        return (E * e / (1 - NU) if ep == 0 else SY + H * ep), ep
    raise KeyError(case)


UNLOAD_SLOPE = {"uniaxial_stress": E, "uniaxial_strain": K + 4 * G / 3, "pure_shear": 2 * G,
                "equibiaxial": E / (1 - NU)}
CASES = {  # plane, peak strain, boundary conditions (unit square)
    "uniaxial_stress": ("stress", 2.5e-3, [("left", "ux", 0.0), ("bottom", "uy", 0.0), ("right", "ux", 1.0)]),
    "uniaxial_strain": ("strain", 2.0e-3, [("left", "ux", 0.0), ("bottom", "uy", 0.0), ("top", "uy", 0.0),
                                           ("right", "ux", 1.0)]),
    "pure_shear": ("strain", 1.5e-3, [("left", "ux", 0.0), ("bottom", "uy", 0.0), ("right", "ux", 1.0),
                                      ("top", "uy", -1.0)]),
    "equibiaxial": ("stress", 1.5e-3, [("left", "ux", 0.0), ("bottom", "uy", 0.0), ("right", "ux", 1.0),
                                       ("top", "uy", 1.0)]),
}


def patch_scene(case, order=2):
    plane, e_pk, bcs = CASES[case]
    return scene_from_dict(dict(
        materials=[dict(name="steel", rho=7800.0, E=E, nu=NU, yield_stress=SY, hardening=dict(kind="linear", H=H))],
        geometry=dict(kind="rectangle", x0=0.0, y0=0.0, x1=1.0, y1=1.0),
        bc=[dict(part=p, kind="displacement", **{c: v * e_pk}) for p, c, v in bcs],
        loading=dict(programme=[["ramp", 1.0, 1.0], ["unload", 1.0]]),
        physics=dict(plane=plane), fem=dict(order=order, mesh_size=0.5, increments=4)))


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("order", [1, 2])
def test_patch_stress_strain_curve(case, order):
    plane, e_pk, _ = CASES[case]
    res = fem.solve(patch_scene(case, order))
    s_pk, _ = closed_form(case, e_pk)
    n_plastic = 0
    for h in res.history[1:]:
        f = h["factor"]
        e = f * e_pk
        unloading = h["time"] > 1.0
        ref = s_pk - UNLOAD_SLOPE[case] * (e_pk - e) if unloading else closed_form(case, e)[0]
        fx = h["reactions"]["right"][0]          # reaction = sxx * height * thickness
        assert fx == pytest.approx(ref, rel=1e-8, abs=1e-8 * s_pk), (case, f, fx, ref)
        n_plastic += h["max_ep"] > 0
    assert n_plastic > 0
    # final state: homogeneous residual stress and plastic strain at every quadrature point
    sig = res.stress_qp[0]
    s_end = s_pk - UNLOAD_SLOPE[case] * e_pk
    assert np.allclose(sig, s_end, rtol=0, atol=1e-8 * s_pk)
    assert np.allclose(res.ep_qp, closed_form(case, e_pk)[1], rtol=1e-8)


def _scene(hardening, plane="strain"):
    mt = material("m", rho=1.0, E=E, nu=NU, yield_stress=SY, hardening=hardening)
    return Scene(Rectangle(0.0, 0.0, 1.0, 1.0), (mt,), physics=Physics(plane=plane)), mt


HARDENINGS = [dict(kind="linear", H=H), dict(kind="perfect"), dict(kind="power", k=400e6, n=0.3),
              dict(kind="voce", saturation=400e6, b=300.0, H=1e8),
              dict(kind="table", ep=[0.0, 0.002, 0.01, 0.05], sy=[250e6, 300e6, 320e6, 330e6])]


@pytest.mark.parametrize("hd", HARDENINGS, ids=[h["kind"] for h in HARDENINGS])
def test_simple_shear_material_point_all_hardenings(hd):
    """Simple shear gamma (exy = gamma/2): sqrt3 G (gamma - sqrt3 ep) = sigma_y(ep), sxy = sigma_y/sqrt3.
    Radial return is exact on this proportional path, for any step size and hardening law."""
    sc, mt = _scene(hd)
    law = make_law(sc, np.zeros(1, dtype=int))
    st = State.zeros(1)
    for g in np.linspace(0.0, 0.04, 17)[1:]:
        sig, D, st, ok = law(np.array([[0.0], [0.0], [g]]), st)
        assert ok
        if math.sqrt(3) * G * g <= SY:
            ep, ref = 0.0, G * g
        else:
            ep = brentq(lambda x: math.sqrt(3) * G * (g - math.sqrt(3) * x) - float(mt.hardening.sigma_y(x)),
                        0.0, g / math.sqrt(3), xtol=1e-16, rtol=1e-15)
            ref = float(mt.hardening.sigma_y(ep)) / math.sqrt(3)
        assert sig[2, 0] == pytest.approx(ref, rel=1e-10)
        assert st.ep[0] == pytest.approx(ep, rel=1e-9, abs=1e-15)
        assert abs(sig[0, 0]) + abs(sig[1, 0]) + abs(sig[3, 0]) < 1e-6


@pytest.mark.parametrize("hd", HARDENINGS, ids=[h["kind"] for h in HARDENINGS])
def test_plane_stress_uniaxial_material_point_all_hardenings(hd):
    """Plane-stress return (Simo-Taylor), uniaxial stress driven by exx with eyy free:
    e = s/E + ep and s = sigma_y(ep) on the plastic branch."""
    sc, mt = _scene(hd, "stress")
    law = make_law(sc, np.zeros(1, dtype=int))
    st = State.zeros(1)
    eyy = 0.0
    for e in np.linspace(0.0, 0.03, 13)[1:]:
        for _ in range(50):       # local Newton on eyy for syy = 0 with the consistent tangent
            sig, D, new, ok = law(np.array([[e], [eyy], [0.0]]), st)
            if abs(sig[1, 0]) < 1e-11 * SY:
                break
            eyy -= sig[1, 0] / D[1, 1, 0]
        st = new
        ep = brentq(lambda x: E * (e - x) - float(mt.hardening.sigma_y(x)), 0.0, e, xtol=1e-16, rtol=1e-15) \
            if E * e > SY else 0.0
        assert sig[0, 0] == pytest.approx(E * (e - ep), rel=1e-8)
        assert st.ep[0] == pytest.approx(ep, rel=1e-8, abs=1e-15)


def test_consistent_tangent_matches_finite_differences():
    for plane in ("strain", "stress"):
        sc, mt = _scene(dict(kind="voce", saturation=400e6, b=300.0, H=1e8), plane)
        law = make_law(sc, np.zeros(1, dtype=int))
        st = State.zeros(1)
        _, _, st, _ = law(np.array([[2e-3], [-1e-3], [1e-3]]), st)
        eps = np.array([[4e-3], [-0.5e-3], [3e-3]])
        _, D, _, _ = law(eps, st)
        h = 1e-9
        Dfd = np.zeros((3, 3))
        for j in range(3):
            de = np.zeros((3, 1))
            de[j] = h
            sp = law(eps + de, st)[0][:3, 0]
            sm = law(eps - de, st)[0][:3, 0]
            Dfd[:, j] = (sp - sm) / (2 * h)
        assert np.allclose(D[:, :, 0], Dfd, rtol=1e-5, atol=1e-5 * np.abs(Dfd).max()), plane


def test_two_materials_in_series():
    """Bar of two halves in series (plane stress, top and bottom on rollers, traction t = 1.3 sigma_y):
    the left half is elastic-plastic (linear hardening), the right half elastic with other constants.
    Across the vertical interface the state is piecewise homogeneous (eyy = 0, sxx = t on both sides);
    the left half must match a material-point run of the same law and load increments, the right
    half the elastic closed form exx = t (1 - nu2^2)/E2."""
    t, E2, NU2 = 1.3 * SY, 70e9, 0.2
    sc = scene_from_dict(dict(
        materials=[dict(name="steel", rho=7800.0, E=E, nu=NU, yield_stress=SY, hardening=dict(kind="linear", H=H)),
                   dict(name="glass", rho=2500.0, E=E2, nu=NU2)],
        geometry=dict(kind="rectangle", x0=0.0, y0=0.0, x1=2.0, y1=1.0),
        regions=[dict(name="right_half", kind="rectangle", x0=1.0, y0=0.0, x1=2.0, y1=1.0, material="glass")],
        bc=[dict(part="left", kind="displacement", ux=0.0), dict(part="bottom", kind="displacement", uy=0.0),
            dict(part="top", kind="displacement", uy=0.0), dict(part="right", kind="traction", tx=t)],
        physics=dict(plane="stress"), fem=dict(mesh_size=0.5, increments=4)))
    res = fem.solve(sc)
    assert np.allclose(res.stress_qp[0], t, rtol=1e-9)
    # material point, same increments: find exx with sxx = t at eyy = 0
    law = make_law(sc, np.zeros(1, dtype=int))
    st, exx = State.zeros(1), 0.0
    for k in range(1, 5):
        for _ in range(50):
            sig, D, new, ok = law(np.array([[exx], [0.0], [0.0]]), st)
            if abs(sig[0, 0] - k * t / 4) < 1e-12 * SY:
                break
            exx -= (sig[0, 0] - k * t / 4) / D[0, 0, 0]
        st = new
    left = res.mat_ids == 0
    assert new.ep[0] > 1e-4
    assert np.allclose(res.ep_qp[left], new.ep[0], rtol=1e-8) and np.all(res.ep_qp[~left] == 0)
    assert np.allclose(res.stress_qp[1][left], sig[1, 0], rtol=1e-8)
    ux = res.displacement_at([[2.0, 0.5]])[0, 0]
    assert ux == pytest.approx(exx + t * (1 - NU2 ** 2) / E2, rel=1e-8)
