"""Bonding criteria: unlinked pairs in contact that become linked again (seed paper section 4,
criteria i-iii; issue 14).

A pair of DEM elements that is unlinked (broken, across an initial crack or an unlinked interface)
and touches becomes a linked pair again when its criterion is met:

* ``sigma_bond`` (Pa), the specific force: the compressive normal stress the pair carries,
  ``|sigma| > sigma_bond`` with ``sigma < 0`` (seed i);
* ``eps_bond`` (dimensionless), the pair strain: the pair's approach since its faces last
  touched, summed step by step as ``dr / r`` (dr the change of the gap along the contact normal,
  r the distance of the centres), ``|eps| > eps_bond`` with ``eps < 0`` (seed ii). It is reset
  while the pair is apart. In the many-body pair law the pair's stress and its strain differ by
  the mean-stress term, so (i) and (ii) are different criteria;
* ``w_bond`` (J/m^2), the friction work: the work the pair's friction dissipates, per unit
  contact face area, summed over the steps in which the pair is compressed by at least
  ``sigma_min`` (Pa, default 0) while it is unlinked (not reset when it comes apart: the worked
  surfaces keep it), ``W >= w_bond`` (seed iii). The compression enters twice: the friction
  work per unit slip is mu |sigma|, so a pair pressed harder bonds after less slip, and a pair
  pressed less than ``sigma_min`` never counts.

The new bond starts (``start``) either from the contact's force, ``"carry"`` (the default: the
pair's normal and tangential stress are continuous, no energy is released), or
``"stress-free"`` (the pair's stresses are set to zero at the end of the step that bonds it: the
elastic energy the contact stored, ``S (sigma^2 / k_n + tau^2 / k_t) / 2``, is recorded as
released, the ``bonding`` term of the energy account). A re-bonded pair is linked: it carries
tension, counts in the elements' volumetric term from the next step, and breaks again by the
pair's fracture law (:meth:`scene.Scene.pair_fracture`; with none it never breaks again).

Scene-file form, per material (pairs within it) or per ``[[interfaces]]`` entry (pairs across
it; two different materials bond only where their interface entry says so)::

    bonding = {sigma_bond = 20e6}                       # seed i, start = "carry"
    bonding = {eps_bond = 1e-3, start = "stress-free"}  # seed ii
    bonding = {w_bond = 50.0, sigma_min = 1e6}          # seed iii, J/m^2 and Pa

Only pairs of the bond list bond (neighbours in the initial packing): the broad phase's contacts
(``dem.contacts = "all"`` or ``"granular"``) between elements that were never bonded do not.
"""
from __future__ import annotations

from dataclasses import dataclass

from .errors import SceneError, _fmt, check_choice, check_number

#: criterion codes shared with the compiled kernels (0: the pair never bonds)
BOND_NONE, BOND_FORCE, BOND_STRAIN, BOND_WORK = 0, 1, 2, 3
#: the criteria, by their scene-file key: (code, name, unit)
KEYS = {"sigma_bond": (BOND_FORCE, "force", "Pa"), "eps_bond": (BOND_STRAIN, "strain", ""),
        "w_bond": (BOND_WORK, "friction-work", "J/m^2")}
STARTS = ("carry", "stress-free")


@dataclass(frozen=True)
class Bonding:
    """A bonding criterion (module docstring): ``key`` one of ``sigma_bond``, ``eps_bond``,
    ``w_bond``, its ``threshold``, the new bond's ``start`` and, for the friction work, the
    compression ``sigma_min`` (Pa) below which the work does not count."""

    key: str
    threshold: float
    start: str = "carry"
    sigma_min: float = 0.0

    def __post_init__(self):
        vals = self.check_values({self.key: self.threshold, "start": self.start,
                                  **({"sigma_min": self.sigma_min} if self.key == "w_bond" else {})}, "bonding")
        object.__setattr__(self, "threshold", vals[self.key])

    @staticmethod
    def check_values(vals: dict, path: str) -> dict:
        """Validate a bonding table's values (errors name ``path.key``)."""
        given = [k for k in KEYS if k in vals]
        if len(given) != 1:
            raise SceneError(f"give exactly one bonding criterion of {list(KEYS)}, got "
                             f"{given or 'none'}", path if not given else f"{path}.{given[1]}")
        key = given[0]
        v = vals[key]
        allowed = {"sigma_bond": "sigma_bond > 0 (Pa; 0 would bond every pair that touches, at rest too)",
                   "eps_bond": "0 < eps_bond < 1 (0 would bond every pair that touches; 1 is a pair pressed "
                               "to zero length, never met)",
                   "w_bond": "w_bond > 0 (J/m^2; 0 would bond every pair that touches, before any slip)"}[key]
        out = {key: check_number(v, f"{path}.{key}", lo=0.0, hi=1.0 if key == "eps_bond" else None,
                                 allowed=allowed)}
        out["start"] = check_choice(vals.get("start", "carry"), f"{path}.start", STARTS)
        if "sigma_min" in vals:
            if key != "w_bond":
                raise SceneError("sigma_min is for the friction-work criterion (w_bond) only", f"{path}.sigma_min")
            out["sigma_min"] = check_number(vals["sigma_min"], f"{path}.sigma_min", lo=0.0, lo_open=False,
                                            allowed="sigma_min >= 0 (Pa)")
        return out

    @property
    def code(self) -> int:
        return KEYS[self.key][0]

    @property
    def criterion(self) -> str:
        return KEYS[self.key][1]

    def describe(self) -> str:
        unit = KEYS[self.key][2]
        extra = f", counted above {self.sigma_min:.4g} Pa" if self.key == "w_bond" and self.sigma_min else ""
        return (f"bonding by {self.criterion}, {self.key} {self.threshold:.4g}{(' ' + unit) if unit else ''}"
                f"{extra}, the new bond starts {self.start}")


def make_bonding(spec, path: str) -> Bonding:
    """Build a :class:`Bonding` from a scene-file table (module docstring); errors name
    ``path.key``. A :class:`Bonding` passes through."""
    if isinstance(spec, Bonding):
        return spec
    if not isinstance(spec, dict):
        raise SceneError(f"expected a table {{sigma_bond = ...}} | {{eps_bond = ...}} | {{w_bond = ...}}, got "
                         f"{_fmt(spec)} ({type(spec).__name__})", path)
    for key in spec:
        if key not in set(KEYS) | {"start", "sigma_min"}:
            raise SceneError(f"unknown key; allowed: {sorted(set(KEYS) | {'start', 'sigma_min'})}", f"{path}.{key}")
    vals = Bonding.check_values(spec, path)
    key = next(k for k in KEYS if k in vals)
    return Bonding(key, vals[key], vals["start"], vals.get("sigma_min", 0.0))
