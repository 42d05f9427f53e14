"""The scene language of issue 13: fracture criteria (values against hand-computed numbers, closed-form
strengths against load factors, limiting cases), Weibull scatter, friction, interfaces, gravity,
``physics.fracture``, the pair rules the DEM reads, and bad input naming the key path."""
import math

import numpy as np
import pytest
from test_bad_input import BASE, assert_one_line_error, check_refuses, edit, to_toml

from benchmarks import cli
from scene import (
    CRIT_DP,
    CRIT_HMH,
    CRIT_MC,
    HMH,
    DruckerPrager,
    Fracture,
    Friction,
    Interface,
    MohrCoulomb,
    Physics,
    SceneError,
    Weibull,
    load_scene,
    make_fracture,
    make_friction,
    scene_from_dict,
)
from scene.fracture import principal_extremes, stress_intensity
from scene.support import warnings

MPA = 1e6
RNG_STATES = np.random.default_rng(7).normal(0.0, 10 * MPA, size=(4, 200))   # sxx, syy, szz, sxy
CRITERIA = [HMH(5 * MPA), DruckerPrager(3 * MPA, 30 * MPA), MohrCoulomb(5 * MPA, 30.0),
            MohrCoulomb(5 * MPA, 30.0, 2 * MPA), MohrCoulomb(4 * MPA, 0.0)]
IDS = ["hmh", "dp", "mc", "mc_cutoff", "mc_phi0"]


# --------------------------------------------------------------------------- criterion values by hand
# (criterion, (sxx, syy, szz, sxy) in MPa, f worked out by hand)
HAND = [
    (HMH(5 * MPA), (4, 0, 0, 0), 0.8),                                   # s_int = 4
    (HMH(5 * MPA), (0, 0, 0, 3), math.sqrt(27) / 5),                     # s_int = sqrt(3) 3
    (HMH(5 * MPA), (3, -1, 0.5, 2), math.sqrt(24.25) / 5),               # 0.5 (16 + 2.25 + 6.25) + 12
    (HMH(5 * MPA), (2, 2, 2, 0), 0.0),                                   # hydrostatic: no s_int
    (DruckerPrager(3 * MPA, 30 * MPA), (1.5, 0, 0, 0), 0.5),             # (5.5 1.5 + 13.5 0.5) / 30
    (DruckerPrager(3 * MPA, 30 * MPA), (-15, 0, 0, 0), 0.5),             # (5.5 15 - 13.5 5) / 30
    (DruckerPrager(3 * MPA, 30 * MPA), (2, -4, 0, 1), (5.5 * math.sqrt(31) - 9) / 30),   # s_int^2 = 31
    (DruckerPrager(3 * MPA, 30 * MPA), (-6, -6, -6, 0), -13.5 * 6 / 30),   # hydrostatic compression
    (MohrCoulomb(5 * MPA, 30.0, 2 * MPA), (1, 0, 0, 0), 0.5),            # the cut-off: 1 / 2 > 0.75 / 4.33
    (MohrCoulomb(5 * MPA, 30.0), (1, 0, 0, 0), 0.75 / (5 * math.cos(math.pi / 6))),
    (MohrCoulomb(5 * MPA, 30.0, 2 * MPA), (-10, 0, 0, 0), 2.5 / (5 * math.cos(math.pi / 6))),
    (MohrCoulomb(5 * MPA, 30.0), (-10, -2, -3, 0), 1.0 / (5 * math.cos(math.pi / 6))),   # s1 -2, s3 -10
    (MohrCoulomb(5 * MPA, 30.0), (-10, -2, 1, 0), 3.25 / (5 * math.cos(math.pi / 6))),   # szz = s1 = 1
    (MohrCoulomb(5 * MPA, 30.0, 2 * MPA), (0, 0, 0, 3), 1.5),            # s1 = 3: cut-off 3 / 2
    (MohrCoulomb(4 * MPA, 0.0), (3, -1, 0, 0), 0.5),                     # Tresca: (3 + 1) / (2 4)
]


@pytest.mark.parametrize("crit, s, f", HAND, ids=[f"{type(c).__name__}-{k}" for k, (c, _, _) in enumerate(HAND)])
def test_value_against_hand_computed(crit, s, f):
    got = crit.value(*(MPA * x for x in s))
    assert isinstance(got, float)
    assert got == pytest.approx(f, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("crit", CRITERIA, ids=IDS)
def test_value_is_vectorised_and_matches_scalars(crit):
    f = crit.value(*RNG_STATES)
    assert f.shape == (200,)
    assert np.array_equal(f, [crit.value(*RNG_STATES[:, k]) for k in range(200)])


def test_codes_and_params():
    assert (CRIT_HMH, CRIT_DP, CRIT_MC) == (0, 1, 2)
    assert (HMH.code, DruckerPrager.code, MohrCoulomb.code) == (0, 1, 2)
    cases = [(HMH(5e6), [5e6, 0, 0, 0]), (DruckerPrager(3e6, 30e6), [3e6, 30e6, 0, 0]),
             (MohrCoulomb(5e6, 30.0, 2e6), [5e6, math.pi / 6, 2e6, 0])]
    for crit, want in cases:
        p = crit.params
        assert p.dtype == np.float64 and p.shape == (4,)
        assert np.allclose(p, want, rtol=1e-15, atol=0)
    assert "30 deg" in MohrCoulomb(5e6, 30.0).describe() and "a = 10" in DruckerPrager(3e6, 30e6).describe()


# --------------------------------------------------------------------------- strengths and load factors
PATH_STATE = {"tension": (1.0, 0.0, 0.0, 0.0), "compression": (-1.0, 0.0, 0.0, 0.0), "shear": (0.0, 0.0, 0.0, 1.0)}


def rotated(state, theta):
    """The in-plane stress (sxx, syy, szz, sxy) turned by theta."""
    sxx, syy, szz, sxy = state
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s], [s, c]])
    S = R @ np.array([[sxx, sxy], [sxy, syy]]) @ R.T
    return S[0, 0], S[1, 1], szz, S[0, 1]


@pytest.mark.parametrize("crit", CRITERIA, ids=IDS)
@pytest.mark.parametrize("path", ["tension", "compression", "shear"])
def test_strength_equals_load_factor_in_12_directions(crit, path):
    want = crit.strength(path)
    for k in range(12):
        st = rotated(PATH_STATE[path], k * math.pi / 12)
        assert crit.load_factor(*st) == pytest.approx(want, rel=1e-12)
        assert crit.value(*(want * x for x in st)) == pytest.approx(1.0, rel=1e-12)


def test_closed_forms_by_hand():
    s3 = math.sqrt(3.0)
    h = HMH(5 * MPA)
    assert [h.strength(p) for p in ("tension", "compression", "shear")] == pytest.approx([5e6, 5e6, 5e6 / s3])
    dp = DruckerPrager(3 * MPA, 30 * MPA)
    assert [dp.strength(p) for p in ("tension", "compression", "shear")] == pytest.approx(
        [3e6, 30e6, 2 * 30e6 * 3e6 / (s3 * 33e6)])
    c, phi = 5 * MPA, math.radians(30.0)
    mc = MohrCoulomb(c, 30.0)
    assert [mc.strength(p) for p in ("tension", "compression", "shear")] == pytest.approx(
        [2 * c * math.cos(phi) / 1.5, 2 * c * math.cos(phi) / 0.5, c * math.cos(phi)])
    mct = MohrCoulomb(c, 30.0, 2 * MPA)
    assert [mct.strength(p) for p in ("tension", "compression", "shear")] == pytest.approx(
        [2e6, 2 * c * math.cos(phi) / 0.5, 2e6])
    assert mc.apex == pytest.approx(c / math.tan(phi)) and MohrCoulomb(c, 0.0).apex == math.inf
    with pytest.raises(SceneError, match="path: value 'bending'"):
        h.strength("bending")


@pytest.mark.parametrize("crit", CRITERIA, ids=IDS)
def test_load_factor_agrees_with_bisection(crit):
    """The closed form 1/f against a bisection on value() alone, on random states (inf where f <= 0)."""
    lam = crit.load_factor(*RNG_STATES)
    for k in range(0, 200, 7):
        want = crit.load_factor_bisect(*RNG_STATES[:, k])
        assert (lam[k] == want == math.inf) or lam[k] == pytest.approx(want, rel=1e-10)
    assert np.all(lam > 0)


def test_load_factor_is_infinite_where_nothing_breaks():
    hydro = (-5 * MPA, -5 * MPA, -5 * MPA, 0.0)
    assert DruckerPrager(3e6, 30e6).load_factor(*hydro) == math.inf
    assert MohrCoulomb(5e6, 30.0).load_factor(*hydro) == math.inf
    assert HMH(5e6).load_factor(*hydro) == math.inf        # no deviatoric stress
    assert HMH(5e6).load_factor(0.0, 0.0, 0.0, 0.0) == math.inf
    assert MohrCoulomb(5e6, 30.0).load_factor(1e6, 1e6, 1e6, 0.0) == pytest.approx(5e6 / math.tan(math.pi / 6) / 1e6)


def test_drucker_prager_with_a_equal_1_is_hmh():
    dp, h = DruckerPrager(5 * MPA, 5 * MPA), HMH(5 * MPA)
    assert dp.a == 1.0
    assert np.allclose(dp.value(*RNG_STATES), h.value(*RNG_STATES), rtol=1e-14, atol=0)
    # ... and a != 1 is not: compression strengthens, so the two differ on the same states
    assert not np.allclose(DruckerPrager(5 * MPA, 6 * MPA).value(*RNG_STATES), h.value(*RNG_STATES), rtol=1e-3)


def test_mohr_coulomb_at_phi_0_is_tresca():
    c = 4 * MPA
    mc = MohrCoulomb(c, 0.0)
    lam = mc.load_factor(*RNG_STATES)
    sxx, syy, szz, sxy = RNG_STATES
    p = np.stack([0.5 * (sxx + syy) + np.hypot(0.5 * (sxx - syy), sxy),
                  0.5 * (sxx + syy) - np.hypot(0.5 * (sxx - syy), sxy), szz])
    tresca = p.max(axis=0) - p.min(axis=0)
    assert np.allclose(lam * tresca, 2 * c, rtol=1e-12, atol=0)


def test_mohr_coulomb_friction_strengthens_under_compression():
    """Two-sided: at phi = 30 deg a confining stress raises the shear strength, at phi = 0 it does not."""
    mc30, mc0 = MohrCoulomb(5 * MPA, 30.0), MohrCoulomb(5 * MPA, 0.0)
    shear, confined = (0.0, 0.0, 0.0, MPA), (-2 * MPA, -2 * MPA, -2 * MPA, MPA)
    assert mc30.value(*confined) == pytest.approx((1 - 2 * 0.5) / (5 * math.cos(math.pi / 6)), abs=1e-15)  # 0
    assert mc30.value(*shear) == pytest.approx(1 / (5 * math.cos(math.pi / 6)), rel=1e-14)
    assert mc0.value(*confined) == pytest.approx(mc0.value(*shear), rel=1e-14) == 0.2


# --------------------------------------------------------------------------- Weibull
def weibull_shape_mle(x):
    """The maximum-likelihood Weibull modulus of samples x (bisection on the score equation)."""
    lx = np.log(x)

    def score(m):
        w = x ** m
        return np.sum(w * lx) / np.sum(w) - 1.0 / m - lx.mean()
    lo, hi = 0.05, 200.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if score(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("m", [2.0, 5.0, 10.0, 20.0])
def test_weibull_mean_and_modulus_from_1e5_samples(m):
    f = Weibull(m, seed=3).factors(100_000)
    assert f.shape == (100_000,) and f.dtype == np.float64 and np.all(f >= 0)
    assert abs(f.mean() - 1.0) < 0.01
    assert weibull_shape_mle(f) == pytest.approx(m, rel=0.03)
    cv = math.sqrt(math.gamma(1 + 2 / m) / math.gamma(1 + 1 / m) ** 2 - 1)
    assert f.std() / f.mean() == pytest.approx(cv, rel=0.03)


def test_weibull_is_reproducible_per_seed():
    a, b, c = Weibull(10, 1).factors(1000), Weibull(10, 1).factors(1000), Weibull(10, 2).factors(1000)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    fr = make_fracture({"criterion": "hmh", "sigma_c": 5e6, "weibull": {"modulus": 10, "seed": 1}}, "f")
    assert np.array_equal(fr.strength_factors(1000), a)
    assert np.array_equal(make_fracture({"criterion": "hmh", "sigma_c": 5e6}, "f").strength_factors(3), [1, 1, 1])


# --------------------------------------------------------------------------- scene-file forms
def test_make_fracture_and_friction_forms():
    assert make_fracture({"criterion": "hmh", "sigma_c": 5e6}, "p") == Fracture(HMH(5e6))
    assert make_fracture({"criterion": "drucker-prager", "tensile": 3e6, "compressive": 30e6}, "p") == \
        Fracture(DruckerPrager(3e6, 30e6))
    fr = make_fracture({"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30,
                        "tension_cutoff": 2e6, "weibull": {"modulus": 10, "seed": 1}}, "p")
    assert fr == Fracture(MohrCoulomb(5e6, 30.0, 2e6), Weibull(10.0, 1))
    assert make_fracture({"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30}, "p").criterion \
        .tension_cutoff == 0.0
    assert make_friction(0.5, "p") == Friction("coulomb", 0.5, 0.5)
    assert make_friction({"mu_static": 0.5}, "p") == Friction("coulomb", 0.5, 0.5)
    assert make_friction({"law": "coulomb", "mu_static": 0.5, "mu_kinetic": 0.4}, "p") == Friction("coulomb", 0.5, 0.4)
    assert Friction(mu_static=0.3).mu_kinetic == 0.3


def three_materials(**extra):
    """al (HMH 5 MPa, mu 0.6), steel (DP 3/30 MPa, mu 0.4/0.3), rubber (neither), in regions."""
    d = edit({})
    d["materials"] = [
        {"name": "al", "rho": 2700.0, "E": 70e9, "nu": 0.3, "fracture": {"criterion": "hmh", "sigma_c": 5e6},
         "friction": 0.6},
        {"name": "steel", "rho": 7800.0, "E": 200e9, "nu": 0.3,
         "fracture": {"criterion": "drucker-prager", "tensile": 3e6, "compressive": 30e6},
         "friction": {"law": "coulomb", "mu_static": 0.4, "mu_kinetic": 0.3}},
        {"name": "rubber", "rho": 1000.0, "E": 1e7, "nu": 0.45}]
    d["regions"] = [{"name": n, "material": m, "kind": "rectangle", "x0": 0.0, "y0": y0, "x1": 0.1, "y1": y0 + 0.05}
                    for n, m, y0 in (("s", "steel", 0.1), ("r", "rubber", 0.15))]
    d.update(extra)
    return d


def test_pair_rules_without_interfaces():
    sc = scene_from_dict(three_materials(physics={"fracture": True}))
    al, st, ru = (sc.material_index(n) for n in ("al", "steel", "rubber"))
    m = sc.materials
    assert isinstance(m[al].fracture.criterion, HMH) and m[st].friction == Friction("coulomb", 0.4, 0.3)
    assert sc.pair_fracture(al, al) is m[al].fracture and sc.pair_fracture(st, st) is m[st].fracture
    assert sc.pair_fracture(al, st) is m[st].fracture and sc.pair_fracture(st, al) is m[st].fracture   # 3 < 5 MPa
    assert sc.pair_fracture(al, ru) is m[al].fracture and sc.pair_fracture(ru, st) is m[st].fracture
    assert sc.pair_fracture(ru, ru) is None
    assert sc.pair_friction(al, al).mu_static == 0.6 and sc.pair_friction(st, al).mu_static == 0.4
    assert sc.pair_friction(al, ru).mu_static == 0.6 and sc.pair_friction(ru, ru) is None
    assert {sc.pair_state(i, j) for i in range(3) for j in range(3)} == {"linked"}
    assert sc.interfaces == ()


def test_weaker_ties_are_broken_by_shear():
    """HMH 3 MPa and DP 3/30 MPa have the same tensile strength; HMH is weaker in shear (1.73 < 3.15 MPa)."""
    d = three_materials()
    d["materials"][0]["fracture"] = {"criterion": "hmh", "sigma_c": 3e6}
    sc = scene_from_dict(d)
    assert sc.pair_fracture(0, 1) is sc.materials[0].fracture and sc.pair_fracture(1, 0) is sc.materials[0].fracture
    d["materials"][0]["fracture"] = {"criterion": "hmh", "sigma_c": 3.2e6}       # now stronger in both
    sc = scene_from_dict(d)
    assert sc.pair_fracture(0, 1) is sc.materials[1].fracture


def test_pair_rules_with_interfaces():
    itf = [{"materials": ["steel", "al"], "fracture": {"criterion": "hmh", "sigma_c": 1e6}},
           {"materials": ["rubber", "al"], "friction": {"mu_static": 0.9, "mu_kinetic": 0.8}, "state": "unlinked"},
           {"materials": ["steel", "rubber"], "state": "linked"}]
    sc = scene_from_dict(three_materials(interfaces=itf, physics={"fracture": True}))
    al, st, ru = 0, 1, 2
    assert sc.interfaces[0] == Interface(("steel", "al"), Fracture(HMH(1e6)), None, "linked")
    assert sc.pair_fracture(al, st) is sc.interfaces[0].fracture is sc.pair_fracture(st, al)
    assert sc.pair_friction(al, st).mu_static == 0.4                                # interface has none
    assert sc.pair_fracture(al, ru) is sc.materials[al].fracture                    # entry without fracture
    assert sc.pair_friction(ru, al) == Friction("coulomb", 0.9, 0.8)
    assert sc.pair_state(al, ru) == sc.pair_state(ru, al) == "unlinked"
    assert sc.pair_state(st, ru) == "linked" and sc.pair_state(al, al) == "linked"
    assert sc.pair_fracture(st, ru) is sc.materials[st].fracture


def test_unlinked_interface_takes_friction_from_the_materials():
    itf = [{"materials": ["al", "steel"], "state": "unlinked"}]
    sc = scene_from_dict(three_materials(interfaces=itf))
    assert sc.pair_state(0, 1) == "unlinked" and sc.pair_friction(0, 1).mu_static == 0.4


def test_physics_fracture_true_is_accepted_when_something_can_break():
    assert Physics(fracture=True).fracture is True
    sc = scene_from_dict(edit({"materials[0].fracture": {"criterion": "hmh", "sigma_c": 5e6},
                               "physics": {"fracture": True}}))
    assert sc.physics.fracture and sc.can_break
    only_contact = three_materials(interfaces=[{"materials": ["rubber", "al"], "friction": 0.5, "state": "unlinked"}],
                                   physics={"fracture": True})
    for m in only_contact["materials"]:
        m.pop("fracture", None)
    assert scene_from_dict(only_contact).can_break            # an unlinked interface: contacts, nothing breaks


def test_gravity():
    assert Physics().gravity == (0.0, 0.0)
    sc = scene_from_dict(edit({"physics": {"gravity": [0, -9.81]}}))
    assert sc.physics.gravity == (0.0, -9.81) and all(isinstance(g, float) for g in sc.physics.gravity)
    assert Physics(gravity=[1, 2]).gravity == (1.0, 2.0)


def test_warnings_fracture_off_and_fem_ignores():
    sc = scene_from_dict(three_materials(interfaces=[{"materials": ["al", "steel"], "state": "unlinked"}]))
    w = warnings(sc)
    assert any(x.startswith("fracture criteria given but physics.fracture is false: they are ignored")
               and "materials[0].fracture" in x and "materials[1].fracture" in x for x in w), w
    assert any("unlinked interfaces" in x and "interfaces[0]" in x for x in w), w
    sc = scene_from_dict(three_materials(physics={"fracture": True, "gravity": [0.0, -9.81]}))
    w = warnings(sc, "fem")
    assert len(w) == 2 and "the FEM ignores fracture" in w[0] and "[0, -9.81] m/s^2: the FEM ignores gravity" in w[1]
    assert warnings(sc, "dem") == []
    assert warnings(scene_from_dict(edit({}))) == []
    with pytest.raises(ValueError):
        warnings(sc, "bem")


def test_fem_ignores_fracture_friction_interfaces_and_gravity():
    import fem

    d = three_materials(physics={"fracture": True, "gravity": [0.0, -9.81]},
                        interfaces=[{"materials": ["al", "steel"], "friction": 0.3, "state": "unlinked"}])
    d["fem"] = {"mesh_size": 0.05, "order": 1}
    full = scene_from_dict(d)
    for m in d["materials"]:
        m.pop("fracture", None)
        m.pop("friction", None)
    d.pop("interfaces")
    d["physics"] = {}
    bare = scene_from_dict(d)
    assert full != bare and bare.physics == Physics()
    a, b = fem.solve(full), fem.solve(bare)
    pts = np.array([[0.05, 0.05], [0.05, 0.12], [0.05, 0.18]])
    assert np.array_equal(a.stress_at(pts), b.stress_at(pts))


def test_check_and_toml_round_trip(tmp_path, capsys):
    d = three_materials(physics={"fracture": True, "gravity": [0.0, -9.81]},
                        interfaces=[{"materials": ["al", "steel"], "fracture": {"criterion": "mohr-coulomb",
                                     "cohesion": 2e6, "friction_angle": 35.0, "tension_cutoff": 1e6,
                                     "weibull": {"modulus": 8, "seed": 4}},
                                     "friction": {"law": "coulomb", "mu_static": 0.5, "mu_kinetic": 0.45},
                                     "state": "linked"}])
    f = tmp_path / "s.toml"
    f.write_text(to_toml(d))
    assert load_scene(f) == scene_from_dict(d)
    assert cli.main(["check", str(f)]) == 0
    out = capsys.readouterr().out
    assert "is valid" in out and "warning: physics.gravity = [0, -9.81] m/s^2: the FEM ignores gravity" in out
    assert "fracture: HMH, sigma_c 5e+06 Pa; Coulomb friction, mu_static 0.6" in out
    assert "al - steel: linked; Mohr-Coulomb, cohesion 2e+06 Pa, friction angle 35 deg" in out


# --------------------------------------------------------------------------- bad input
HMHF = {"criterion": "hmh", "sigma_c": 5e6}
F0 = "materials[0].fracture"
I0 = "interfaces[0]"
TWO = [BASE["materials"][0], {"name": "steel", "rho": 7800.0, "E": 200e9, "nu": 0.3, "friction": 0.4}]


def itf(*entries):
    return {"materials": TWO, "interfaces": list(entries)}


# (id, dict edits, expected key path, expected text in the message)
BAD = [
    ("fracture_not_table", {F0: "banana"}, F0, "'banana'"),
    ("fracture_no_criterion", {F0: {"sigma_c": 5e6}}, f"{F0}.criterion", "needs a 'criterion'"),
    ("fracture_unknown_criterion", {F0: {"criterion": "rankine"}}, f"{F0}.criterion", "'rankine'"),
    ("hmh_negative", {F0: {"criterion": "hmh", "sigma_c": -5e6}}, f"{F0}.sigma_c", "-5e+06"),
    ("hmh_zero", {F0: {"criterion": "hmh", "sigma_c": 0}}, f"{F0}.sigma_c", "> 0"),
    ("hmh_missing", {F0: {"criterion": "hmh"}}, f"{F0}.sigma_c", "required"),
    ("hmh_string", {F0: {"criterion": "hmh", "sigma_c": "strong"}}, f"{F0}.sigma_c", "strong"),
    ("hmh_unknown_key", {F0: {"criterion": "hmh", "sigma_c": 5e6, "tensile": 1e6}}, f"{F0}.tensile", "'hmh'"),
    ("dp_negative_tensile", {F0: {"criterion": "drucker-prager", "tensile": -3e6, "compressive": 30e6}},
     f"{F0}.tensile", "-3e+06"),
    ("dp_compressive_below_tensile", {F0: {"criterion": "drucker-prager", "tensile": 30e6, "compressive": 3e6}},
     f"{F0}.compressive", "compressive >= tensile"),
    ("dp_missing_compressive", {F0: {"criterion": "drucker-prager", "tensile": 3e6}}, f"{F0}.compressive",
     "required"),
    ("dp_unknown_key", {F0: {"criterion": "drucker-prager", "tensile": 3e6, "compressive": 3e7, "a": 10}},
     f"{F0}.a", None),
    ("mc_phi_90", {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 90}},
     f"{F0}.friction_angle", "0 <= value < 90"),
    ("mc_phi_negative", {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": -5}},
     f"{F0}.friction_angle", "-5"),
    ("mc_cohesion_negative", {F0: {"criterion": "mohr-coulomb", "cohesion": -1.0, "friction_angle": 30}},
     f"{F0}.cohesion", "-1"),
    ("mc_cutoff_above_apex", {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30,
                                   "tension_cutoff": 1e7}}, f"{F0}.tension_cutoff", "apex tension"),
    ("mc_cutoff_negative", {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30,
                                 "tension_cutoff": -1e6}}, f"{F0}.tension_cutoff", "-1e+06"),
    ("mc_unknown_key", {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30, "phi": 30}},
     f"{F0}.phi", None),
    ("weibull_not_table", {F0: dict(HMHF, weibull=10)}, f"{F0}.weibull", "10"),
    ("weibull_modulus_zero", {F0: dict(HMHF, weibull={"modulus": 0})}, f"{F0}.weibull.modulus", "> 0"),
    ("weibull_no_modulus", {F0: dict(HMHF, weibull={"seed": 1})}, f"{F0}.weibull.modulus", "required"),
    ("weibull_seed_negative", {F0: dict(HMHF, weibull={"modulus": 10, "seed": -1})}, f"{F0}.weibull.seed", "-1"),
    ("weibull_unknown_key", {F0: dict(HMHF, weibull={"modulus": 10, "shape": 2})}, f"{F0}.weibull.shape", None),
    ("friction_negative", {"materials[0].friction": -0.1}, "materials[0].friction", "-0.1"),
    ("friction_string", {"materials[0].friction": "rough"}, "materials[0].friction", "'rough'"),
    ("friction_table_negative", {"materials[0].friction": {"mu_static": -0.5}}, "materials[0].friction.mu_static",
     "-0.5"),
    ("friction_kinetic_above_static", {"materials[0].friction": {"mu_static": 0.4, "mu_kinetic": 0.5}},
     "materials[0].friction.mu_kinetic", "mu_kinetic <= mu_static"),
    ("friction_kinetic_negative", {"materials[0].friction": {"mu_static": 0.4, "mu_kinetic": -0.1}},
     "materials[0].friction.mu_kinetic", "-0.1"),
    ("friction_bad_law", {"materials[0].friction": {"law": "viscous", "mu_static": 0.4}},
     "materials[0].friction.law", "'viscous'"),
    ("friction_no_mu", {"materials[0].friction": {"law": "coulomb"}}, "materials[0].friction.mu_static", "required"),
    ("friction_unknown_key", {"materials[0].friction": {"mu_static": 0.4, "mu_rolling": 0.1}},
     "materials[0].friction.mu_rolling", None),
    ("interface_unknown_material", itf({"materials": ["al", "fibre"]}), f"{I0}.materials[1]", "['al', 'steel']"),
    ("interface_same_material", itf({"materials": ["al", "al"]}), f"{I0}.materials", "'al' twice"),
    ("interface_duplicate_pair", itf({"materials": ["al", "steel"]}, {"materials": ["steel", "al"]}),
     "interfaces[1].materials", "interfaces[0]"),
    ("interface_one_material", itf({"materials": ["al"]}), f"{I0}.materials", "two material names"),
    ("interface_name_number", itf({"materials": ["al", 3]}), f"{I0}.materials[1]", "3"),
    ("interface_unknown_key", itf({"materials": ["al", "steel"], "strength": 1e6}), f"{I0}.strength", None),
    ("interface_bad_state", itf({"materials": ["al", "steel"], "state": "glued"}), f"{I0}.state", "'glued'"),
    ("interface_bad_fracture", itf({"materials": ["al", "steel"], "fracture": {"criterion": "hmh", "sigma_c": -1}}),
     f"{I0}.fracture.sigma_c", "-1"),
    ("interface_bad_friction", itf({"materials": ["al", "steel"], "friction": {"mu_static": 0.2, "mu_kinetic": 0.3}}),
     f"{I0}.friction.mu_kinetic", "0.3"),
    ("interface_unlinked_no_friction", {"materials": [BASE["materials"][0], dict(TWO[1], friction=None)],
                                        "interfaces": [{"materials": ["al", "steel"], "state": "unlinked"}]},
     f"{I0}.friction", "needs a friction law"),
    ("interfaces_not_tables", {"interfaces": ["al", "steel"]}, "interfaces", "list of tables"),
    ("gravity_scalar", {"physics": {"gravity": 9.81}}, "physics.gravity", "9.81"),
    ("gravity_three", {"physics": {"gravity": [0.0, -9.81, 0.0]}}, "physics.gravity", "two numbers"),
    ("gravity_string", {"physics": {"gravity": "down"}}, "physics.gravity", "'down'"),
    ("gravity_component_string", {"physics": {"gravity": [0.0, "down"]}}, "physics.gravity[1]", "'down'"),
    ("gravity_component_inf", {"physics": {"gravity": [0.0, float("inf")]}}, "physics.gravity[1]", "not finite"),
    ("fracture_nothing_to_break", {"physics": {"fracture": True}}, "physics.fracture", "nothing can break"),
    ("fracture_only_friction", {"physics": {"fracture": True}, "materials[0].friction": 0.5}, "physics.fracture",
     "nothing can break"),
    ("fracture_linked_interface_only", dict(itf({"materials": ["al", "steel"], "friction": 0.3}),
                                            physics={"fracture": True}), "physics.fracture",
     "no interface is unlinked"),
]


def _clean(d):
    """Drop ``friction = None`` (a test shorthand for "no key")."""
    for m in d.get("materials", []):
        if m.get("friction", 0) is None:
            m.pop("friction")
    return d


@pytest.mark.parametrize("edits, path, value", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_input_names_the_key_path(edits, path, value):
    with pytest.raises(SceneError) as e:
        scene_from_dict(_clean(edit(edits)))
    msg = str(e.value)
    assert e.value.path == path and msg.startswith(path + ":"), msg
    assert value is None or value in msg, msg
    assert "\n" not in msg


CLI_BAD = [c for c in BAD if c[0] in ("dp_compressive_below_tensile", "mc_cutoff_above_apex", "friction_negative",
                                      "interface_unknown_material", "interface_duplicate_pair", "gravity_scalar",
                                      "fracture_nothing_to_break", "weibull_modulus_zero")]


@pytest.mark.parametrize("edits, path, value", [c[1:] for c in CLI_BAD], ids=[c[0] for c in CLI_BAD])
def test_cli_check_refuses(edits, path, value, tmp_path, capsys):
    check_refuses(edits, path, value, tmp_path, capsys)


def test_each_bad_case_is_valid_once_fixed():
    """The cases fail for the reason named: the same scene with the reported field fixed is valid."""
    fixed = [
        {F0: {"criterion": "drucker-prager", "tensile": 3e6, "compressive": 3e6}},
        {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 30,
              "tension_cutoff": 5e6 / math.tan(math.pi / 6)}},                         # T exactly at the apex
        {F0: {"criterion": "mohr-coulomb", "cohesion": 5e6, "friction_angle": 89.9}},
        {"materials[0].friction": {"mu_static": 0.4, "mu_kinetic": 0.4}},
        {"materials[0].friction": 0.0},
        itf({"materials": ["al", "steel"]}),
        {"physics": {"fracture": True, "gravity": [0.0, -9.81]}, F0: HMHF},
    ]
    for edits in fixed:
        scene_from_dict(edit(edits))


def test_direct_construction_is_validated():
    with pytest.raises(SceneError, match=r"^fracture.compressive: "):
        DruckerPrager(3e6, 1e6)
    with pytest.raises(SceneError, match=r"^fracture.tension_cutoff: .*apex"):
        MohrCoulomb(1e6, 45.0, 2e6)
    with pytest.raises(SceneError, match=r"^fracture.sigma_c: "):
        HMH(-1.0)
    with pytest.raises(SceneError, match=r"^friction.mu_kinetic: "):
        Friction("coulomb", 0.3, 0.4)
    with pytest.raises(SceneError, match=r"^fracture.weibull.modulus: "):
        Weibull(0.0)
    with pytest.raises(SceneError, match=r"^interfaces.state: "):
        Interface(("a", "b"), state="broken")


def test_cli_run_refuses_fracture_with_nothing_to_break(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(to_toml(edit({"physics": {"fracture": True}})))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "physics.fracture", "nothing can break")
    assert not (tmp_path / "o").exists()


def test_cli_fem_run_says_what_it_ignores(tmp_path, capsys):
    from scene.support import ignored

    d = edit({"physics": {"fracture": True, "gravity": [0.0, -9.81]}, F0: HMHF})
    d["fem"] = {"mesh_size": 0.05, "order": 1}
    f = tmp_path / "s.toml"
    f.write_text(to_toml(d))
    assert cli.main(["run", str(f), "--solver", "fem", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "warning: physics.fracture is true: the FEM ignores fracture" in out
    assert "warning: physics.gravity = [0, -9.81] m/s^2: the FEM ignores gravity" in out
    sc = load_scene(f)
    assert ignored(sc, "dem") == [] and len(ignored(sc, "fem")) == 2
    assert ignored(scene_from_dict(edit({})), "fem") == []


def kernel_form(crit, sxx, syy, szz, sxy):
    """The slow numpy reference of the kernels' form of the ratio (``Criterion.coefficients``)."""
    c = crit.coefficients
    if crit.code in (CRIT_HMH, CRIT_DP):
        return c[0] * stress_intensity(sxx, syy, szz, sxy) + c[1] * (sxx + syy + szz)
    s1, s3 = principal_extremes(sxx, syy, szz, sxy)
    f = c[0] * (s1 - s3) + c[1] * (s1 + s3)
    return np.maximum(f, c[2] * s1) if c[2] > 0.0 else f


@pytest.mark.parametrize("crit", CRITERIA, ids=IDS)
def test_kernel_coefficients_give_the_ratio(crit):
    """The division-free coefficients the kernels evaluate give ``value`` to round-off, on 200
    random states of both signs."""
    c = crit.coefficients
    assert c.dtype == np.float64 and c.shape == (4,)
    f = crit.value(*RNG_STATES)
    assert np.allclose(kernel_form(crit, *RNG_STATES), f, rtol=1e-13, atol=1e-13 * np.abs(f).max())


def test_kernel_coefficients_check_fails_on_a_wrong_coefficient():
    crit = DruckerPrager(3e6, 30e6)

    class Wrong(DruckerPrager):
        @property
        def coefficients(self):
            c = super().coefficients
            c[1] *= 1.001
            return c
    w = Wrong(3e6, 30e6)
    assert not np.allclose(kernel_form(w, *RNG_STATES), crit.value(*RNG_STATES), rtol=1e-6, atol=0)


def test_dem_refuses_a_broad_phase_it_cannot_run_and_accepts_plastic_fracture():
    """Acceptance 10: fracture with a scheme the DEM cannot run it with (the broad phase in a
    periodic cell, or without physics.fracture) is refused, naming dem.contacts, before anything is
    built; fracture of an elastic-plastic material (tests/test_plastic_fracture.py) and the closed
    surface are accepted."""
    from benchmarks.dem_speed import bench_scene
    from dem.simulation import Simulation
    from scene.support import unsupported

    with pytest.raises(SceneError) as e:
        Simulation(bench_scene(100, fracture=False).with_(dem={"contacts": "all"}))
    assert e.value.path == "dem.contacts" and "physics.fracture" in str(e.value)
    assert unsupported(bench_scene(100, plastic="idle", fracture=True), "dem") == []
    assert unsupported(bench_scene(100, surface="closed", fracture=True), "dem") == []
