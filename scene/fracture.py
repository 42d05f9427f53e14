"""Bond fracture criteria, strength scatter, friction laws and material interfaces (issue 13).

A linked pair of DEM elements breaks when the criterion ratio ``f`` of its pair stress tensor (the
seed paper's (23)) reaches 1. Stresses are in Pa, tension positive; ``szz`` is the out-of-plane
stress (plane strain: from the model; plane stress: 0). Each criterion is a frozen dataclass with a
``code``, a length-4 float64 ``params`` array (its values) and the ``coefficients`` that compiled
kernels evaluate (the same ratio without divisions or trigonometry), a vectorised
``value`` (the ratio ``f``), closed-form plane-stress strengths (``strength``) and the load factor
of a stress state (``load_factor``), which tests and the FEM's failure-initiation prediction use.

All three ratios are positively homogeneous of degree one in the stress (``f(l s) = l f(s)`` for
``l > 0``; for Mohr-Coulomb because the ratio divides the driving term by the cohesion term), so
the load factor is ``1 / f`` wherever ``f > 0`` and infinite elsewhere (e.g. hydrostatic
compression never breaks a Drucker-Prager or Mohr-Coulomb bond).

Scene-file form, per material or interface::

    fracture = {criterion = "hmh", sigma_c = 5e6}
    fracture = {criterion = "drucker-prager", tensile = 3e6, compressive = 30e6}
    fracture = {criterion = "mohr-coulomb", cohesion = 5e6, friction_angle = 30, tension_cutoff = 2e6,
                weibull = {modulus = 10, seed = 1}}
    fracture = {criterion = "hmh", sigma_c = 5e6, fracture_energy = 20.0}   # sigma_c per bond from
                                                                           # G_c (J/m^2): Fracture
    friction = 0.5          # or {law = "coulomb", mu_static = 0.5, mu_kinetic = 0.4}
    friction = {law = "rate-state", mu0 = 0.6, a = 0.01, b = 0.015, Dc = 1e-5, V0 = 1e-6,
                evolution = "aging", theta0 = 10.0}                       # RateStateFriction
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bonding import Bonding, make_bonding
from .errors import SceneError, _fmt, check_choice, check_int, check_number

# Codes shared with compiled kernels.
CRIT_HMH, CRIT_DP, CRIT_MC = 0, 1, 2
FRICTION_COULOMB, FRICTION_RS_AGING, FRICTION_RS_SLIP = 0, 1, 2

PATHS = ("tension", "compression", "shear")
SQRT3 = math.sqrt(3.0)


def stress_intensity(sxx, syy, szz, sxy):
    """The von Mises equivalent stress s_int, Pa (the paper's (7) with its bracket fixed)."""
    sxx, syy, szz, sxy = (np.asarray(v, dtype=float) for v in (sxx, syy, szz, sxy))
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy ** 2)


def principal_extremes(sxx, syy, szz, sxy):
    """(s1, s3): the largest and smallest principal stresses of the 3D tensor, Pa (the in-plane
    principal values and ``szz``)."""
    sxx, syy, szz, sxy = (np.asarray(v, dtype=float) for v in (sxx, syy, szz, sxy))
    c = 0.5 * (sxx + syy)
    r = np.sqrt((0.5 * (sxx - syy)) ** 2 + sxy ** 2)
    return np.maximum(c + r, szz), np.minimum(c - r, szz)


def _out(x):
    """A float for 0-d results, the array otherwise."""
    return float(x) if np.ndim(x) == 0 else x


def _path_stress(path: str):
    """(sxx, syy, szz, sxy) of unit magnitude on a plane-stress loading path."""
    check_choice(path, "path", PATHS)
    return {"tension": (1.0, 0.0, 0.0, 0.0), "compression": (-1.0, 0.0, 0.0, 0.0),
            "shear": (0.0, 0.0, 0.0, 1.0)}[path]


def factor_of_ratio(f):
    """The load factor 1 / f at which a state of criterion ratio ``f`` breaks (inf where f <= 0:
    never), elementwise (the criteria are positively homogeneous of degree one)."""
    f = np.asarray(f, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(f > 0.0, 1.0 / np.where(f > 0.0, f, 1.0), np.inf)


@dataclass(frozen=True)
class Criterion:
    """Base class of the bond fracture criteria (see the module docstring)."""

    code = -1
    name = ""
    keys = ()                 # required scene-file keys (class attributes, not fields)
    optional = ()             # optional scene-file keys

    def value(self, sxx, syy, szz, sxy):
        """The criterion ratio f (dimensionless; the bond breaks when f >= 1)."""
        raise NotImplementedError

    @property
    def params(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def coefficients(self) -> np.ndarray:
        """The ratio in the compiled kernels' form, a length-4 float64 array [c0, c1, c2, 0] (no
        division, no trigonometry per evaluation): codes 0 and 1 (HMH, Drucker-Prager)
        ``f = c0 s_int + c1 (sxx + syy + szz)``; code 2 (Mohr-Coulomb) ``f = c0 (s1 - s3) + c1 (s1 +
        s3)``, and ``max(f, c2 s1)`` where ``c2 > 0`` (the tension cut-off)."""
        raise NotImplementedError

    def describe(self) -> str:
        raise NotImplementedError

    def strength(self, path: str) -> float:
        """The magnitude, Pa, of the in-plane uniaxial ("tension", "compression") or pure-shear
        ("shear") stress at failure in plane stress (szz = 0); closed form."""
        raise NotImplementedError

    def load_factor(self, sxx, syy, szz, sxy):
        """The factor l > 0 with value(l * stress) = 1 (inf where the state never breaks).
        Exact: f is positively homogeneous of degree one (module docstring)."""
        return _out(factor_of_ratio(self.value(sxx, syy, szz, sxy)))

    def load_factor_bisect(self, sxx, syy, szz, sxy, lam_max: float = 1e12, rtol: float = 1e-13) -> float:
        """The same load factor found by bisection on ``value`` alone (scalar stresses; a check of
        :meth:`load_factor` that does not assume homogeneity). inf when f(lam_max s) < 1."""
        def g(lam):
            return float(self.value(lam * sxx, lam * syy, lam * szz, lam * sxy)) - 1.0
        if g(lam_max) < 0.0:
            return math.inf
        lo, hi = 0.0, lam_max
        while hi - lo > rtol * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if g(mid) < 0.0 else (lo, mid)
        return 0.5 * (lo + hi)

    @classmethod
    def check_values(cls, vals: dict, path: str) -> dict:
        """Validate the criterion's parameters (``vals`` by scene key); errors name ``path.key``."""
        raise NotImplementedError


@dataclass(frozen=True)
class HMH(Criterion):
    """Huber-Mises-Hencky: f = s_int / sigma_c (sigma_c in Pa)."""

    sigma_c: float
    code = CRIT_HMH
    name = "hmh"
    keys = ("sigma_c",)

    def __post_init__(self):
        self.check_values({"sigma_c": self.sigma_c}, "fracture")

    @classmethod
    def check_values(cls, vals, path):
        return {"sigma_c": check_number(vals.get("sigma_c"), f"{path}.sigma_c", lo=0.0)}

    def value(self, sxx, syy, szz, sxy):
        return _out(stress_intensity(sxx, syy, szz, sxy) / self.sigma_c)

    @property
    def params(self):
        return np.array([self.sigma_c, 0.0, 0.0, 0.0])

    @property
    def coefficients(self):
        return np.array([1.0 / self.sigma_c, 0.0, 0.0, 0.0])

    def strength(self, path):
        _path_stress(path)
        return self.sigma_c / SQRT3 if path == "shear" else self.sigma_c

    def describe(self):
        return f"HMH, sigma_c {self.sigma_c:.4g} Pa"


@dataclass(frozen=True)
class DruckerPrager(Criterion):
    """Drucker-Prager as in the seed's (24), with a = compressive / tensile and sigma_c = compressive:
    f = (0.5 (a + 1) s_int + 1.5 (a - 1) s_mean) / compressive, s_mean = (sxx + syy + szz) / 3.
    Uniaxial tension breaks at ``tensile``, uniaxial compression at ``compressive`` (Pa); a = 1 is HMH."""

    tensile: float
    compressive: float
    code = CRIT_DP
    name = "drucker-prager"
    keys = ("tensile", "compressive")

    def __post_init__(self):
        self.check_values({"tensile": self.tensile, "compressive": self.compressive}, "fracture")

    @classmethod
    def check_values(cls, vals, path):
        t = check_number(vals.get("tensile"), f"{path}.tensile", lo=0.0)
        c = check_number(vals.get("compressive"), f"{path}.compressive", lo=0.0)
        if c < t:
            raise SceneError(f"value {_fmt(c)} is below the tensile strength {_fmt(t)}; allowed: compressive "
                             ">= tensile (a = compressive / tensile >= 1)", f"{path}.compressive")
        return {"tensile": t, "compressive": c}

    @property
    def a(self) -> float:
        """The strength ratio a = compressive / tensile (>= 1)."""
        return self.compressive / self.tensile

    def value(self, sxx, syy, szz, sxy):
        a = self.a
        s_int = stress_intensity(sxx, syy, szz, sxy)
        s_mean = (np.asarray(sxx, float) + np.asarray(syy, float) + np.asarray(szz, float)) / 3.0
        return _out((0.5 * (a + 1.0) * s_int + 1.5 * (a - 1.0) * s_mean) / self.compressive)

    @property
    def params(self):
        return np.array([self.tensile, self.compressive, 0.0, 0.0])

    @property
    def coefficients(self):
        a = self.a
        return np.array([0.5 * (a + 1.0) / self.compressive, 0.5 * (a - 1.0) / self.compressive, 0.0, 0.0])

    def strength(self, path):
        _path_stress(path)
        if path == "shear":
            return 2.0 * self.compressive * self.tensile / (SQRT3 * (self.compressive + self.tensile))
        return self.tensile if path == "tension" else self.compressive

    def describe(self):
        return (f"Drucker-Prager, tensile {self.tensile:.4g} Pa, compressive {self.compressive:.4g} Pa "
                f"(a = {self.a:.4g})")


@dataclass(frozen=True)
class MohrCoulomb(Criterion):
    """Mohr-Coulomb on the 3D principal stresses s1 >= s3 (Pa), cohesion c (Pa), friction angle phi
    (``friction_angle`` in degrees, 0 <= phi < 90):
    f_shear = ((s1 - s3) / 2 + (s1 + s3) / 2 sin phi) / (c cos phi); with a tension cut-off T > 0
    also f_t = s1 / T and f = max(f_shear, f_t) (T = 0: no cut-off). T may not exceed the apex
    tension c / tan phi, where the cut-off could never act."""

    cohesion: float
    friction_angle: float
    tension_cutoff: float = 0.0
    code = CRIT_MC
    name = "mohr-coulomb"
    keys = ("cohesion", "friction_angle")
    optional = ("tension_cutoff",)

    def __post_init__(self):
        self.check_values({"cohesion": self.cohesion, "friction_angle": self.friction_angle,
                           "tension_cutoff": self.tension_cutoff}, "fracture")

    @classmethod
    def check_values(cls, vals, path):
        c = check_number(vals.get("cohesion"), f"{path}.cohesion", lo=0.0)
        phi = check_number(vals.get("friction_angle"), f"{path}.friction_angle", lo=0.0, hi=90.0,
                           lo_open=False, allowed="0 <= value < 90 (degrees)")
        T = check_number(vals.get("tension_cutoff", 0.0), f"{path}.tension_cutoff", lo=0.0, lo_open=False,
                         allowed=">= 0 (0: no cut-off)")
        apex = cls.apex_of(c, phi)
        if T > apex:
            raise SceneError(f"value {_fmt(T)} is above the Mohr-Coulomb apex tension c / tan(phi) = "
                             f"{_fmt(apex)} (cohesion {_fmt(c)}, friction_angle {_fmt(phi)} deg), where the "
                             f"cut-off could never act; allowed: 0 <= value <= {_fmt(apex)}",
                             f"{path}.tension_cutoff")
        return {"cohesion": c, "friction_angle": phi, "tension_cutoff": T}

    @staticmethod
    def apex_of(cohesion: float, friction_angle: float) -> float:
        """The hydrostatic tension c / tan(phi), Pa, at which f_shear = 1 (inf for phi = 0)."""
        phi = math.radians(friction_angle)
        return math.inf if phi == 0.0 else cohesion / math.tan(phi)

    @property
    def apex(self) -> float:
        return self.apex_of(self.cohesion, self.friction_angle)

    @property
    def phi(self) -> float:
        """The friction angle in radians."""
        return math.radians(self.friction_angle)

    def value(self, sxx, syy, szz, sxy):
        s1, s3 = principal_extremes(sxx, syy, szz, sxy)
        sin, cos = math.sin(self.phi), math.cos(self.phi)
        f = (0.5 * (s1 - s3) + 0.5 * (s1 + s3) * sin) / (self.cohesion * cos)
        if self.tension_cutoff > 0.0:
            f = np.maximum(f, s1 / self.tension_cutoff)
        return _out(f)

    @property
    def params(self):
        return np.array([self.cohesion, self.phi, self.tension_cutoff, 0.0])

    @property
    def coefficients(self):
        cc = self.cohesion * math.cos(self.phi)
        cut = 1.0 / self.tension_cutoff if self.tension_cutoff > 0.0 else 0.0
        return np.array([0.5 / cc, 0.5 * math.sin(self.phi) / cc, cut, 0.0])

    def strength(self, path):
        _path_stress(path)
        c, sin, cos, T = self.cohesion, math.sin(self.phi), math.cos(self.phi), self.tension_cutoff
        if path == "compression":
            return 2.0 * c * cos / (1.0 - sin)
        s = 2.0 * c * cos / (1.0 + sin) if path == "tension" else c * cos
        return min(s, T) if T > 0.0 else s

    def describe(self):
        cut = f", tension cut-off {self.tension_cutoff:.4g} Pa" if self.tension_cutoff > 0 else ""
        return f"Mohr-Coulomb, cohesion {self.cohesion:.4g} Pa, friction angle {self.friction_angle:.4g} deg{cut}"


CRITERIA = {cls.name: cls for cls in (HMH, DruckerPrager, MohrCoulomb)}


@dataclass(frozen=True)
class Weibull:
    """Weibull scatter of bond strength: each bond's criterion strengths are multiplied by a factor
    (-ln U)^(1/m) / Gamma(1 + 1/m) (mean 1; U uniform on (0, 1] from ``numpy.random.default_rng(seed)``),
    m = ``modulus`` > 0 (larger: less scatter; the coefficient of variation is about 1.2 / m)."""

    modulus: float
    seed: int = 0

    def __post_init__(self):
        self.check_values({"modulus": self.modulus, "seed": self.seed}, "fracture.weibull")

    @staticmethod
    def check_values(vals, path):
        return {"modulus": check_number(vals.get("modulus"), f"{path}.modulus", lo=0.0),
                "seed": check_int(vals.get("seed", 0), f"{path}.seed", lo=0)}

    def factors(self, n: int) -> np.ndarray:
        """n strength factors (float64, mean 1), the same for the same seed and n."""
        u = 1.0 - np.random.default_rng(self.seed).random(int(n))        # (0, 1]
        return (-np.log(u)) ** (1.0 / self.modulus) / math.gamma(1.0 + 1.0 / self.modulus)

    def describe(self) -> str:
        return f"Weibull modulus {self.modulus:.4g} (seed {self.seed})"


@dataclass(frozen=True)
class Fracture:
    """A bond fracture law: a criterion, with or without Weibull scatter of its strength.

    ``energy`` (``fracture_energy``, J/m^2, optional): the strength from a fracture energy G_c
    instead of a fixed stress. A criterion of fixed strength gives the DEM a toughness that scales
    like sigma_c sqrt(d) (the first intact pair at a crack tip sits about d / 2 from it), so a
    cracked body's strength falls with the resolution. With ``energy``, each bond's strengths are
    all scaled (at the criterion's own ratios) so that its uniaxial tensile strength is

        sigma_t(L) = sqrt(E' G_c / (pi L))      (E' = E plane stress, E / (1 - nu^2) plane strain),

    L the bond's length: the stress K_I / sqrt(2 pi r) of a crack tip of toughness
    K_I = sqrt(E' G_c) at r = L / 2. The criterion's own strengths then set only its shape."""

    criterion: Criterion
    weibull: Weibull | None = None
    energy: float | None = None

    def __post_init__(self):
        if not isinstance(self.criterion, Criterion):
            raise SceneError(f"expected a fracture criterion, got {_fmt(self.criterion)}", "fracture.criterion")
        if self.weibull is not None and not isinstance(self.weibull, Weibull):
            raise SceneError(f"expected a Weibull scatter or none, got {_fmt(self.weibull)}", "fracture.weibull")

    def strength_factors(self, n: int) -> np.ndarray:
        """n factors on the strength of n bonds: the Weibull factors, or ones without scatter."""
        return self.weibull.factors(n) if self.weibull is not None else np.ones(int(n))

    def energy_factors(self, E_eff, length) -> np.ndarray:
        """Per bond, the factor on the criterion's strengths that makes its uniaxial tensile
        strength sqrt(E' G_c / (pi L)) (class docstring); ones without ``energy``. ``E_eff``: E'
        (Pa, per bond or one), ``length``: the bonds' lengths L (m)."""
        L = np.asarray(length, float)
        if self.energy is None:
            return np.ones(L.shape)
        return np.sqrt(np.asarray(E_eff, float) * self.energy / (math.pi * L)) / self.criterion.strength("tension")

    def describe(self) -> str:
        out = self.criterion.describe() + (f", {self.weibull.describe()}" if self.weibull else "")
        return out + (f", strength from G_c = {self.energy:.4g} J/m^2" if self.energy is not None else "")


def _table(spec, path: str, what: str) -> dict:
    if not isinstance(spec, dict):
        raise SceneError(f"expected a table {what}, got {_fmt(spec)} ({type(spec).__name__})", path)
    return dict(spec)


def _no_unknown(spec: dict, allowed, path: str, what: str = ""):
    for key in spec:
        if key not in allowed:
            raise SceneError(f"unknown key{what}; allowed: {sorted(allowed)}", f"{path}.{key}")


def make_fracture(spec, path: str) -> Fracture:
    """Build a :class:`Fracture` from a scene-file table (module docstring); errors name
    ``path.key``. A :class:`Fracture` passes through."""
    if isinstance(spec, Fracture):
        return spec
    spec = _table(spec, path, '{criterion = "hmh" | "drucker-prager" | "mohr-coulomb", ...}')
    if "criterion" not in spec:
        raise SceneError(f"a fracture table needs a 'criterion'; allowed: {sorted(CRITERIA)}", f"{path}.criterion")
    name = spec.pop("criterion")
    cls = CRITERIA.get(name) if isinstance(name, str) else None
    if cls is None:
        raise SceneError(f"unknown criterion {_fmt(name)}; allowed: {sorted(CRITERIA)}", f"{path}.criterion")
    weibull = spec.pop("weibull", None)
    energy = spec.pop("fracture_energy", None)
    if energy is not None:
        energy = check_number(energy, f"{path}.fracture_energy", lo=0.0)
    _no_unknown(spec, set(cls.keys) | set(cls.optional) | {"criterion", "weibull", "fracture_energy"}, path,
                f" for criterion {name!r}")
    for key in cls.keys:
        if key not in spec:
            raise SceneError(f"required for criterion {name!r} (needs {list(cls.keys)})", f"{path}.{key}")
    crit = cls(**cls.check_values(spec, path))
    if weibull is not None:
        w = _table(weibull, f"{path}.weibull", "{modulus = ..., seed = ...}")
        _no_unknown(w, {"modulus", "seed"}, f"{path}.weibull")
        if "modulus" not in w:
            raise SceneError("required: the Weibull modulus m > 0", f"{path}.weibull.modulus")
        weibull = Weibull(**Weibull.check_values(w, f"{path}.weibull"))
    return Fracture(crit, weibull, energy)


@dataclass(frozen=True)
class Friction:
    """Coulomb friction of contacts (unlinked pairs): the tangential force is capped at mu |normal
    force|, mu_static while sticking and mu_kinetic (<= mu_static) while sliding; dimensionless."""

    law: str = "coulomb"
    mu_static: float = 0.0
    mu_kinetic: float | None = None

    code = FRICTION_COULOMB

    def __post_init__(self):
        vals = self.check_values({"law": self.law, "mu_static": self.mu_static,
                                  **({} if self.mu_kinetic is None else {"mu_kinetic": self.mu_kinetic})},
                                 "friction")
        object.__setattr__(self, "mu_kinetic", vals["mu_kinetic"])

    @staticmethod
    def check_values(vals, path):
        law = check_choice(vals.get("law", "coulomb"), f"{path}.law", {"coulomb"})
        ms = check_number(vals.get("mu_static"), f"{path}.mu_static", lo=0.0, lo_open=False)
        mk = check_number(vals.get("mu_kinetic", ms), f"{path}.mu_kinetic", lo=0.0, lo_open=False)
        if mk > ms:
            raise SceneError(f"value {_fmt(mk)} is above mu_static {_fmt(ms)}; allowed: 0 <= mu_kinetic <= "
                             "mu_static", f"{path}.mu_kinetic")
        return {"law": law, "mu_static": ms, "mu_kinetic": mk}

    @property
    def params(self) -> np.ndarray:
        """[mu_static, mu_kinetic] for compiled kernels."""
        return np.array([self.mu_static, self.mu_kinetic])

    def describe(self) -> str:
        return f"Coulomb friction, mu_static {self.mu_static:.4g}, mu_kinetic {self.mu_kinetic:.4g}"


@dataclass(frozen=True)
class RateStateFriction:
    """Dieterich-Ruina rate-and-state friction of contacts (unlinked pairs): the tangential stress
    of a slipping pair is ``mu |sigma|`` with

        mu = a asinh(V / (2 V0) exp((mu0 + b ln(V0 theta / Dc)) / a))

    (V: the pair's slip rate, m/s; theta: its state, s), the regularised form of
    ``mu0 + a ln(V / V0) + b ln(V0 theta / Dc)`` (Rice and Ben-Zion 1996; Lapusta et al. 2000):
    the two agree within ``exp(-2 mu / a)`` relative (below 1e-50 at mu = 0.6, a = 0.01), and mu
    goes to 0 linearly as V does, so a pair under a tangential load creeps instead of sticking
    (at a rate ``2 V0 exp(-psi / a) sinh(mu / a)``, psi the bracket above: astronomically slow
    below the steady-state friction). The state evolves by the aging law
    ``dtheta/dt = 1 - V theta / Dc`` or the slip law ``dtheta/dt = -(V theta / Dc) ln(V theta / Dc)``
    (``evolution``), integrated exactly over each step at that step's slip rate; ``theta0`` is the
    state pairs start with (default ``Dc / V0``: steady sliding at V0). ``mu_static`` and
    ``mu_kinetic`` read mu0 (the rule that picks the weaker friction of two materials compares
    them). Units: a, b, mu0 dimensionless; Dc in m; V0 in m/s; theta0 in s."""

    mu0: float
    a: float
    b: float
    Dc: float
    V0: float
    evolution: str = "aging"
    theta0: float | None = None
    law: str = "rate-state"

    def __post_init__(self):
        vals = self.check_values({k: getattr(self, k) for k in ("mu0", "a", "b", "Dc", "V0", "evolution", "theta0")
                                  if getattr(self, k) is not None}, "friction")
        object.__setattr__(self, "theta0", vals["theta0"])

    @staticmethod
    def check_values(vals, path):
        out = {"mu0": check_number(vals.get("mu0"), f"{path}.mu0", lo=0.0, allowed="mu0 > 0"),
               "a": check_number(vals.get("a"), f"{path}.a", lo=0.0,
                                 allowed="a > 0 (the direct effect; the regularised law needs it positive)"),
               "b": check_number(vals.get("b"), f"{path}.b", lo=0.0, lo_open=False, allowed="b >= 0"),
               "Dc": check_number(vals.get("Dc"), f"{path}.Dc", lo=0.0, allowed="Dc > 0 (m)"),
               "V0": check_number(vals.get("V0"), f"{path}.V0", lo=0.0, allowed="V0 > 0 (m/s)"),
               "evolution": check_choice(vals.get("evolution", "aging"), f"{path}.evolution", {"aging", "slip"})}
        th = vals.get("theta0")
        out["theta0"] = out["Dc"] / out["V0"] if th is None else check_number(th, f"{path}.theta0", lo=0.0,
                                                                              allowed="theta0 > 0 (s)")
        return out

    @property
    def code(self) -> int:
        return FRICTION_RS_AGING if self.evolution == "aging" else FRICTION_RS_SLIP

    @property
    def mu_static(self) -> float:
        return self.mu0

    @property
    def mu_kinetic(self) -> float:
        return self.mu0

    def steady_mu(self, V):
        """The steady-state friction coefficient at slip rate V (theta = Dc / V), regularised form."""
        V = np.asarray(V, dtype=float)
        return self.a * np.arcsinh(V / (2.0 * self.V0) * np.exp((self.mu0 + self.b * np.log(self.V0 / V)) / self.a))

    def describe(self) -> str:
        return (f"rate-and-state friction ({self.evolution} law), mu0 {self.mu0:.4g}, a {self.a:.4g}, "
                f"b {self.b:.4g}, Dc {self.Dc:.4g} m, V0 {self.V0:.4g} m/s, theta0 {self.theta0:.4g} s")


def make_friction(spec, path: str) -> Friction | RateStateFriction:
    """Build a :class:`Friction` from ``0.5`` (mu_static = mu_kinetic = 0.5) or
    ``{law = "coulomb", mu_static = 0.5, mu_kinetic = 0.4}`` (mu_kinetic defaults to mu_static),
    or a :class:`RateStateFriction` from ``{law = "rate-state", mu0 = ..., a = ..., b = ..., Dc = ...,
    V0 = ...}`` (optional ``evolution``, ``theta0``).
    A plain number's errors name ``path``; a table's name ``path.key``."""
    if isinstance(spec, (Friction, RateStateFriction)):
        return spec
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        mu = check_number(spec, path, lo=0.0, lo_open=False)
        return Friction("coulomb", mu, mu)
    spec = _table(spec, path, '(a number mu, or {law = "coulomb", mu_static = ..., mu_kinetic = ...}, or '
                  '{law = "rate-state", mu0 = ..., a = ..., b = ..., Dc = ..., V0 = ...})')
    if check_choice(spec.get("law", "coulomb"), f"{path}.law", ("coulomb", "rate-state")) == "rate-state":
        _no_unknown(spec, {"law", "mu0", "a", "b", "Dc", "V0", "evolution", "theta0"}, path)
        for key in ("mu0", "a", "b", "Dc", "V0"):
            if key not in spec:
                raise SceneError(f"required for law = \"rate-state\": {key}", f"{path}.{key}")
        return RateStateFriction(**RateStateFriction.check_values(spec, path))
    _no_unknown(spec, {"law", "mu_static", "mu_kinetic"}, path)
    if "mu_static" not in spec:
        raise SceneError("required: the static friction coefficient (>= 0)", f"{path}.mu_static")
    return Friction(**Friction.check_values(spec, path))


STATES = ("linked", "unlinked")


@dataclass(frozen=True)
class Interface:
    """The bond between two named materials: its own fracture law and friction (each None: the
    materials' rule, see :meth:`scene.Scene.pair_fracture`), its initial state: "linked"
    (bonded) or "unlinked" (the pairs across it start broken, as frictional contacts), and the
    criterion by which its unlinked pairs bond again (:class:`scene.bonding.Bonding`; None: they
    never do)."""

    materials: tuple
    fracture: Fracture | None = None
    friction: Friction | None = None
    state: str = "linked"
    bonding: Bonding | None = None

    def __post_init__(self):
        m = self.materials
        if not isinstance(m, (list, tuple)) or len(m) != 2 or not all(isinstance(x, str) and x for x in m):
            raise SceneError(f"expected two material names [\"a\", \"b\"], got {_fmt(m)}", "interfaces.materials")
        object.__setattr__(self, "materials", tuple(m))
        check_choice(self.state, "interfaces.state", STATES)

    @property
    def key(self) -> frozenset:
        return frozenset(self.materials)


def make_interface(spec, path: str) -> Interface:
    """Build an :class:`Interface` from an ``[[interfaces]]`` table; errors name ``path.key``. The
    material names are checked against the scene's by :class:`scene.Scene`."""
    spec = _table(spec, path, "([[interfaces]])")
    _no_unknown(spec, {"materials", "fracture", "friction", "state", "bonding"}, path)
    m = spec.get("materials")
    if not isinstance(m, (list, tuple)) or len(m) != 2:
        raise SceneError(f"expected two material names [\"a\", \"b\"], got {_fmt(m)}", f"{path}.materials")
    for j, name in enumerate(m):
        if not isinstance(name, str) or not name:
            raise SceneError(f"a material name must be a non-empty string, got {_fmt(name)}",
                             f"{path}.materials[{j}]")
    if m[0] == m[1]:
        raise SceneError(f"an interface joins two different materials, got {m[0]!r} twice", f"{path}.materials")
    frac = make_fracture(spec["fracture"], f"{path}.fracture") if "fracture" in spec else None
    fric = make_friction(spec["friction"], f"{path}.friction") if "friction" in spec else None
    state = check_choice(spec.get("state", "linked"), f"{path}.state", STATES)
    bond = make_bonding(spec["bonding"], f"{path}.bonding") if "bonding" in spec else None
    return Interface(tuple(m), frac, fric, state, bond)


def weaker(a: Fracture | None, b: Fracture | None) -> Fracture | None:
    """The weaker of two fracture laws: the smaller plane-stress tensile strength, ties broken by the
    shear strength (a missing law is unbreakable, so the other one is weaker); None if both are."""
    if a is None or b is None:
        return b if a is None else a
    ka = (a.criterion.strength("tension"), a.criterion.strength("shear"))
    kb = (b.criterion.strength("tension"), b.criterion.strength("shear"))
    return b if kb < ka else a
