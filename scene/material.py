"""Materials: density, isotropic elasticity, plasticity (yield stress + isotropic hardening).

Elasticity is given by any two of ``E`` (Young's modulus), ``nu`` (Poisson's ratio), ``K`` (the
true bulk modulus, ``K = E / (3 (1 - 2 nu))``; note the seed paper's K is three times this) and
``G`` (shear modulus). All quantities are SI: Pa, kg/m^3, dimensionless strains.

Hardening curves give the current yield stress ``sigma_y(ep)`` as a function of the equivalent
plastic strain ``ep``; each is a small class with a vectorised ``sigma_y`` and ``slope`` and a
``code``/``params`` pair that compiled kernels evaluate (see ``hardening_eval`` in ``dem``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bonding import Bonding, make_bonding
from .errors import SceneError, check_number
from .fracture import Fracture, Friction, RateStateFriction, make_fracture, make_friction

# Codes shared with compiled kernels.
HARDENING_LINEAR, HARDENING_POWER, HARDENING_VOCE, HARDENING_TABLE = 0, 1, 2, 3


@dataclass(frozen=True)
class Hardening:
    """Base class: ``sigma_y(ep)`` with ``sigma_y(0) = yield_stress``."""

    yield_stress: float

    code = -1

    def sigma_y(self, ep):
        raise NotImplementedError

    def slope(self, ep):
        raise NotImplementedError

    @property
    def params(self) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True)
class LinearHardening(Hardening):
    """sigma_y = yield_stress + H ep (H = 0: perfectly plastic)."""

    H: float = 0.0
    code = HARDENING_LINEAR

    def sigma_y(self, ep):
        return self.yield_stress + self.H * np.asarray(ep, dtype=float)

    def slope(self, ep):
        return np.full_like(np.asarray(ep, dtype=float), self.H)

    @property
    def params(self):
        return np.array([self.yield_stress, self.H])


@dataclass(frozen=True)
class PowerHardening(Hardening):
    """Ludwik: sigma_y = yield_stress + k ep^n, 0 < n <= 1."""

    k: float = 0.0
    n: float = 1.0
    code = HARDENING_POWER

    def sigma_y(self, ep):
        ep = np.maximum(np.asarray(ep, dtype=float), 0.0)
        return self.yield_stress + self.k * ep ** self.n

    def slope(self, ep):
        ep = np.maximum(np.asarray(ep, dtype=float), 1e-12)
        return self.k * self.n * ep ** (self.n - 1.0)

    @property
    def params(self):
        return np.array([self.yield_stress, self.k, self.n])


@dataclass(frozen=True)
class VoceHardening(Hardening):
    """sigma_y = yield_stress + (saturation - yield_stress)(1 - exp(-b ep)) + H ep."""

    saturation: float = 0.0
    b: float = 1.0
    H: float = 0.0
    code = HARDENING_VOCE

    def sigma_y(self, ep):
        ep = np.asarray(ep, dtype=float)
        return (self.yield_stress + (self.saturation - self.yield_stress) * (1.0 - np.exp(-self.b * ep))
                + self.H * ep)

    def slope(self, ep):
        ep = np.asarray(ep, dtype=float)
        return (self.saturation - self.yield_stress) * self.b * np.exp(-self.b * ep) + self.H

    @property
    def params(self):
        return np.array([self.yield_stress, self.saturation, self.b, self.H])


@dataclass(frozen=True)
class TableHardening(Hardening):
    """Piecewise-linear sigma_y through (ep[k], sy[k]); ep[0] = 0, sy[0] = yield_stress.

    Beyond the last point the last segment's slope is continued. ``ep`` must increase strictly
    and ``sy`` must not decrease (no softening).
    """

    ep: tuple = ()
    sy: tuple = ()
    code = HARDENING_TABLE

    def sigma_y(self, ep):
        ep = np.asarray(ep, dtype=float)
        e, s = np.asarray(self.ep), np.asarray(self.sy)
        out = np.interp(ep, e, s)
        k = (s[-1] - s[-2]) / (e[-1] - e[-2])
        return np.where(ep > e[-1], s[-1] + k * (ep - e[-1]), out)

    def slope(self, ep):
        ep = np.asarray(ep, dtype=float)
        e, s = np.asarray(self.ep), np.asarray(self.sy)
        seg = np.clip(np.searchsorted(e, ep, side="right") - 1, 0, len(e) - 2)
        return (s[seg + 1] - s[seg]) / (e[seg + 1] - e[seg])

    @property
    def params(self):
        return np.concatenate([[len(self.ep)], self.ep, self.sy]).astype(float)


def make_hardening(spec: dict | None, yield_stress: float, path: str) -> Hardening:
    """Build a hardening curve from a scene-file table such as ``{kind = "linear", H = 1e9}``."""
    if spec is None:
        return LinearHardening(yield_stress, 0.0)
    spec = dict(spec)
    kind = spec.pop("kind", "linear")
    allowed = {"linear": {"H"}, "perfect": set(), "power": {"k", "n"},
               "voce": {"saturation", "b", "H"}, "table": {"ep", "sy"}}
    if kind not in allowed:
        raise SceneError(f"unknown hardening kind {kind!r}; allowed: {sorted(allowed)}", f"{path}.kind")
    for key in spec:
        if key not in allowed[kind]:
            raise SceneError(f"unknown key for hardening kind {kind!r}; allowed: {sorted(allowed[kind])}",
                             f"{path}.{key}")
    if kind == "perfect":
        return LinearHardening(yield_stress, 0.0)
    if kind == "linear":
        return LinearHardening(yield_stress, check_number(spec.get("H", 0.0), f"{path}.H", lo=0.0,
                                                          lo_open=False))
    if kind == "power":
        return PowerHardening(yield_stress, check_number(spec.get("k", 0.0), f"{path}.k", lo=0.0, lo_open=False),
                              check_number(spec.get("n", 1.0), f"{path}.n", lo=0.0, hi=1.0, hi_open=False))
    if kind == "voce":
        sat = check_number(spec.get("saturation", yield_stress), f"{path}.saturation",
                           lo=yield_stress, lo_open=False, allowed=f">= yield_stress ({yield_stress:g})")
        return VoceHardening(yield_stress, sat, check_number(spec.get("b", 1.0), f"{path}.b", lo=0.0),
                             check_number(spec.get("H", 0.0), f"{path}.H", lo=0.0, lo_open=False))
    ep, sy = spec.get("ep"), spec.get("sy")
    if not isinstance(ep, (list, tuple)) or not isinstance(sy, (list, tuple)) or len(ep) != len(sy) or len(ep) < 2:
        raise SceneError("hardening table needs lists 'ep' and 'sy' of equal length >= 2", path)
    ep = tuple(check_number(v, f"{path}.ep[{k}]", lo=0.0, lo_open=False) for k, v in enumerate(ep))
    sy = tuple(check_number(v, f"{path}.sy[{k}]", lo=0.0) for k, v in enumerate(sy))
    if ep[0] != 0.0:
        raise SceneError(f"first plastic strain must be 0, got {ep[0]:g}", f"{path}.ep[0]")
    if abs(sy[0] - yield_stress) > 1e-12 * abs(yield_stress):
        raise SceneError(f"first stress {sy[0]:g} must equal yield_stress {yield_stress:g}", f"{path}.sy[0]")
    for k in range(1, len(ep)):
        if ep[k] <= ep[k - 1]:
            raise SceneError(f"plastic strains must increase strictly: ep[{k}] = {ep[k]:g} <= ep[{k-1}] = "
                             f"{ep[k-1]:g}", f"{path}.ep[{k}]")
        if sy[k] < sy[k - 1]:
            raise SceneError(f"hardening table is not monotone: sy[{k}] = {sy[k]:g} < sy[{k-1}] = {sy[k-1]:g} "
                             "(softening is not supported)", f"{path}.sy[{k}]")
    return TableHardening(yield_stress, ep, sy)


@dataclass(frozen=True)
class Material:
    """An isotropic elastic(-plastic) material. Construct with :func:`material`."""

    name: str
    rho: float
    E: float
    nu: float
    yield_stress: float | None = None
    hardening: Hardening | None = None
    fracture: Fracture | None = None    # bond breaking law (scene.fracture); None: never breaks
    friction: Friction | RateStateFriction | None = None  # friction of its contacts; None: none given
    bonding: Bonding | None = None      # re-bonding of its unlinked pairs (scene.bonding); None: never

    @property
    def G(self) -> float:
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def K(self) -> float:
        """True bulk modulus."""
        return self.E / (3.0 * (1.0 - 2.0 * self.nu))

    @property
    def lam(self) -> float:
        return self.K - 2.0 * self.G / 3.0

    @property
    def plastic(self) -> bool:
        return self.yield_stress is not None

    def p_wave_modulus(self, plane: str) -> float:
        """Stiffest longitudinal modulus: K + 4G/3 (plane strain) or E/(1-nu^2) (plane stress)."""
        if plane == "stress":
            return self.E / (1.0 - self.nu ** 2)
        return self.K + 4.0 * self.G / 3.0


def material(name: str = "material", *, rho, E=None, nu=None, K=None, G=None, yield_stress=None,
             hardening: dict | Hardening | None = None, fracture=None, friction=None,
             bonding=None, path: str = "material") -> Material:
    """Validate and build a :class:`Material` from density and any two elastic constants;
    ``fracture``, ``friction`` and ``bonding`` are scene-file tables (or a number for friction), see
    :func:`scene.fracture.make_fracture`, :func:`scene.fracture.make_friction` and
    :func:`scene.bonding.make_bonding`."""
    rho = check_number(rho, f"{path}.rho", lo=0.0)
    given = {k: v for k, v in dict(E=E, nu=nu, K=K, G=G).items() if v is not None}
    if len(given) != 2:
        raise SceneError(f"give exactly two of E, nu, K, G (got {sorted(given) or 'none'})", path)
    for key in ("E", "K", "G"):
        if key in given:
            given[key] = check_number(given[key], f"{path}.{key}", lo=0.0)
    if "nu" in given:
        given["nu"] = check_number(given["nu"], f"{path}.nu", lo=-1.0, hi=0.5)
    E_, nu_ = _to_E_nu(given, path)
    if yield_stress is not None:
        yield_stress = check_number(yield_stress, f"{path}.yield_stress", lo=0.0)
        if not isinstance(hardening, Hardening):
            hardening = make_hardening(hardening, yield_stress, f"{path}.hardening")
    elif hardening is not None:
        raise SceneError("a hardening curve needs a yield_stress", f"{path}.hardening")
    if fracture is not None:
        fracture = make_fracture(fracture, f"{path}.fracture")
    if friction is not None:
        friction = make_friction(friction, f"{path}.friction")
    if bonding is not None:
        bonding = make_bonding(bonding, f"{path}.bonding")
    return Material(name, rho, E_, nu_, yield_stress, hardening, fracture, friction, bonding)


def _to_E_nu(g: dict, path: str) -> tuple[float, float]:
    if "E" in g and "nu" in g:
        E, nu = g["E"], g["nu"]
    elif "E" in g and "G" in g:
        E, nu = g["E"], g["E"] / (2 * g["G"]) - 1.0
    elif "E" in g and "K" in g:
        E, nu = g["E"], 0.5 - g["E"] / (6 * g["K"])
    elif "nu" in g and "G" in g:
        nu = g["nu"]
        E = 2 * g["G"] * (1 + nu)
    elif "nu" in g and "K" in g:
        nu = g["nu"]
        E = 3 * g["K"] * (1 - 2 * nu)
    else:  # K and G
        K, G = g["K"], g["G"]
        E, nu = 9 * K * G / (3 * K + G), (3 * K - 2 * G) / (2 * (3 * K + G))
    if not (-1.0 < nu < 0.5) or not math.isfinite(nu):
        raise SceneError(f"the elastic constants {g} give nu = {nu:.6g}, outside -1 < nu < 0.5", path)
    return float(E), float(nu)
