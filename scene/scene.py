"""The :class:`Scene`: geometry, materials, regions, boundary conditions, loading, physics and
solver settings. Both solvers read this object; :func:`load_scene` builds it from TOML."""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import SceneError, check_point
from .fracture import Fracture, Friction, Interface, RateStateFriction, make_interface, weaker
from .geometry import Region, Shape, make_shape
from .loading import LoadingProgramme, make_bc
from .material import material
from .settings import DemSettings, FemSettings, Physics, settings_from_dict

DEFAULT_ELEMENTS_PER_SIDE = 40      # dem.spacing = 0: this many elements across the smaller bbox side


@dataclass(frozen=True)
class Scene:
    """A validated scene. The domain is filled with ``material`` (default the first material); each
    region then overrides the material inside its shape, in the order given, so where two regions
    overlap the later one wins (:meth:`overlapping_regions` finds such pairs and ``demfem check``
    warns about them, see :func:`scene.support.warnings`). ``interfaces`` give the bonds between two
    named materials their own fracture, friction and initial state (:meth:`pair_fracture`,
    :meth:`pair_friction`, :meth:`pair_state` give the rule for any pair of materials)."""

    geometry: Shape
    materials: tuple                 # of Material; index 0 fills the domain unless ``material`` names another
    bcs: tuple = ()                  # of BoundaryCondition
    regions: tuple = ()              # of Region; where regions overlap the LATER one gives the material
    loading: LoadingProgramme = field(default_factory=LoadingProgramme)
    physics: Physics = field(default_factory=Physics)
    dem: DemSettings = field(default_factory=DemSettings)
    fem: FemSettings = field(default_factory=FemSettings)
    name: str = "scene"
    material: str = ""               # name of the domain's material ("" = the first)
    interfaces: tuple = ()           # of Interface: bonds between two named materials
    cracks: tuple = ()               # of ((x0, y0), (x1, y1)): initial cracks (DEM; bonds crossing start apart)

    def __post_init__(self):
        if not self.materials:
            raise SceneError("a scene needs at least one material", "materials")
        names = [m.name for m in self.materials]
        if len(set(names)) != len(names):
            raise SceneError(f"material names must be unique, got {names}", "materials")
        if self.material and self.material not in names:
            raise SceneError(f"unknown material {self.material!r}; defined: {names}", "geometry.material")
        parts = set(self.geometry.parts)
        for k, bc in enumerate(self.bcs):
            if bc.kind != "macro_strain" and bc.part not in parts:
                raise SceneError(f"unknown boundary part {bc.part!r}; this geometry has {sorted(parts)}",
                                 f"bc[{k}].part")
        if not isinstance(self.name, str) or not self.name:
            raise SceneError(f"the scene name must be a non-empty string, got {self.name!r}", "scene.name")
        rnames = []
        for k, reg in enumerate(self.regions):
            if not isinstance(reg.name, str) or not reg.name:
                raise SceneError(f"a region name must be a non-empty string, got {reg.name!r}", f"regions[{k}].name")
            if reg.name in rnames:
                raise SceneError(f"region name {reg.name!r} is used twice; region names must be unique",
                                 f"regions[{k}].name")
            rnames.append(reg.name)
        dom = None
        for k, reg in enumerate(self.regions):
            if reg.material not in names:
                raise SceneError(f"unknown material {reg.material!r}; defined: {names}", f"regions[{k}].material")
            if dom is None:
                dom = self.geometry.to_shapely()
            h = 1e-6 * math.sqrt(self.geometry.area)
            if not dom.buffer(h).contains(reg.shape.to_shapely()):
                raise SceneError(f"region {reg.name!r} extends outside the domain", f"regions[{k}]")
        self._check_interfaces(names)
        self._check_cracks()
        self._check_bonding()
        if self.physics.fracture and not self.can_break and self.dem.contacts == "bonds":
            raise SceneError("fracture is on but nothing can break or touch: no material and no interface "
                             "has a fracture criterion, no interface is unlinked and dem.contacts = \"bonds\"; give a "
                             "material 'fracture' table (or an [[interfaces]] entry), or set physics.fracture = false",
                             "physics.fracture")

    def bondings(self):
        """The bonding criteria the scene gives: (key path, Bonding, (mi, mj)) for each material and
        interface entry that has one."""
        out = [(f"materials[{k}].bonding", m.bonding, (k, k)) for k, m in enumerate(self.materials)
               if m.bonding is not None]
        out += [(f"interfaces[{k}].bonding", i.bonding, tuple(self.material_index(n) for n in i.materials))
                for k, i in enumerate(self.interfaces) if i.bonding is not None]
        return out

    def _check_bonding(self):
        """A friction-work criterion on a pair without friction can never be met."""
        for path, bd, (mi, mj) in self.bondings():
            if bd.key != "w_bond":
                continue
            fr = self.pair_friction(mi, mj)
            if fr is None or fr.mu_kinetic <= 0.0:
                raise SceneError(f"w_bond = {bd.threshold:.6g} J/m^2 can never be met: the pairs' friction "
                                 f"{'is none' if fr is None else 'coefficient is 0'}, so they dissipate no "
                                 "friction work; give them a friction law with mu > 0 or another criterion "
                                 "(sigma_bond, eps_bond)", f"{path}.w_bond")

    def _check_cracks(self):
        object.__setattr__(self, "cracks", tuple(self.cracks))
        for k, (a, b) in enumerate(self.cracks):
            if math.dist(a, b) <= 0.0:
                raise SceneError(f"the crack from {list(a)} to {list(b)} has no length", f"cracks[{k}].to")
            if not self.physics.fracture:
                raise SceneError("initial cracks need physics.fracture = true (the pairs across a crack are "
                                 "unlinked contacts)", f"cracks[{k}]")

    def _check_interfaces(self, names):
        object.__setattr__(self, "interfaces", tuple(self.interfaces))
        seen = {}
        for k, itf in enumerate(self.interfaces):
            p = f"interfaces[{k}]"
            if not isinstance(itf, Interface):
                raise SceneError(f"expected an Interface, got {type(itf).__name__}", p)
            for j, mname in enumerate(itf.materials):
                if mname not in names:
                    raise SceneError(f"unknown material {mname!r}; defined: {names}", f"{p}.materials[{j}]")
            if itf.materials[0] == itf.materials[1]:
                raise SceneError(f"an interface joins two different materials, got {itf.materials[0]!r} twice",
                                 f"{p}.materials")
            if itf.key in seen:
                raise SceneError(f"the pair {list(itf.materials)} already has an interface entry, "
                                 f"interfaces[{seen[itf.key]}]; give each pair once", f"{p}.materials")
            seen[itf.key] = k
            mi, mj = (self.material_index(n) for n in itf.materials)
            if itf.state == "unlinked" and self.pair_friction(mi, mj) is None:
                raise SceneError(f"an unlinked interface needs a friction law: give {p}.friction or a "
                                 f"'friction' for material {itf.materials[0]!r} or {itf.materials[1]!r}",
                                 f"{p}.friction")

    # ------------------------------------------------------------------ queries
    @property
    def plastic(self) -> bool:
        """Whether plasticity is computed: only when asked and some material can yield."""
        return self.physics.plasticity == "auto" and any(m.plastic for m in self.materials)

    def material_index(self, name: str) -> int:
        return [m.name for m in self.materials].index(name)

    @property
    def domain_material(self) -> int:
        return self.material_index(self.material) if self.material else 0

    def material_ids(self, xy) -> np.ndarray:
        """Material index of each point: the domain material, overridden by regions in order."""
        xy = np.atleast_2d(np.asarray(xy, float))
        ids = np.full(len(xy), self.domain_material, dtype=np.int32)
        for reg in self.regions:
            ids[reg.shape.contains(xy)] = self.material_index(reg.material)
        return ids

    def overlapping_regions(self, rel_tol: float = 1e-9) -> list[tuple[str, str, float]]:
        """Pairs of regions whose shapes overlap by more than ``rel_tol`` of the domain area:
        ``(earlier name, later name, overlap area m^2)``; the later region's material wins there."""
        shapes = [r.shape.to_shapely() for r in self.regions]
        out = []
        for i in range(len(shapes)):
            for j in range(i + 1, len(shapes)):
                area = shapes[i].intersection(shapes[j]).area
                if area > rel_tol * self.geometry.area:
                    out.append((self.regions[i].name, self.regions[j].name, float(area)))
        return out

    # ------------------------------------------------------------------ fracture and contact
    @property
    def can_break(self) -> bool:
        """Whether any bond could break or any pair touch: a material or an interface has a fracture
        criterion, or an interface is unlinked."""
        return (any(m.fracture is not None for m in self.materials)
                or any(i.fracture is not None or i.state == "unlinked" for i in self.interfaces))

    def interface(self, mi: int, mj: int):
        """The :class:`~scene.fracture.Interface` entry between materials ``mi`` and ``mj`` (indices),
        or None."""
        key = frozenset((self.materials[mi].name, self.materials[mj].name))
        for itf in self.interfaces:
            if itf.key == key:
                return itf
        return None

    def pair_fracture(self, mi: int, mj: int) -> Fracture | None:
        """The fracture law of a bond between materials ``mi`` and ``mj`` (indices): the material's
        own for ``mi == mj``; the interface entry's if it has one; else the weaker of the two
        materials' (smaller plane-stress tensile strength, ties by shear; a material without a law
        never breaks, so the other's applies). None: the pair never breaks."""
        a, b = self.materials[mi], self.materials[mj]
        if mi == mj:
            return a.fracture
        itf = self.interface(mi, mj)
        if itf is not None and itf.fracture is not None:
            return itf.fracture
        return weaker(a.fracture, b.fracture)

    def pair_friction(self, mi: int, mj: int) -> Friction | RateStateFriction | None:
        """The friction law of a contact between materials ``mi`` and ``mj``: the interface entry's if
        it has one; the material's for ``mi == mj``; else the one with the smaller mu_static (the one
        given, if only one material has friction). None: neither has one."""
        a, b = self.materials[mi], self.materials[mj]
        if mi != mj:
            itf = self.interface(mi, mj)
            if itf is not None and itf.friction is not None:
                return itf.friction
        if mi == mj or b.friction is None:
            return a.friction
        if a.friction is None:
            return b.friction
        return b.friction if b.friction.mu_static < a.friction.mu_static else a.friction

    def pair_bonding(self, mi: int, mj: int):
        """The bonding criterion (:class:`scene.bonding.Bonding`) of unlinked pairs between materials
        ``mi`` and ``mj``: the material's own for ``mi == mj``, the interface entry's between two
        materials (two materials without one never bond). None: the pairs never bond."""
        if mi == mj:
            return self.materials[mi].bonding
        itf = self.interface(mi, mj)
        return itf.bonding if itf is not None else None

    def pair_state(self, mi: int, mj: int) -> str:
        """The initial state of the pairs between materials ``mi`` and ``mj``: "linked" unless an
        interface entry says "unlinked"."""
        itf = self.interface(mi, mj) if mi != mj else None
        return itf.state if itf is not None else "linked"

    def bcs_on(self, part: str):
        return [bc for bc in self.bcs if bc.part == part]

    @property
    def length_scale(self) -> float:
        x0, y0, x1, y1 = self.geometry.bbox
        return min(x1 - x0, y1 - y0)

    @property
    def dem_spacing(self) -> float:
        """The DEM element size d, m: ``dem.spacing``, or 1/40 of the smaller bounding-box side when it
        is 0 (the default). The one place this rule lives (the packing and ``check`` read it)."""
        return default_spacing(self.dem.spacing, self.length_scale)

    def with_(self, **changes) -> "Scene":
        """A copy with some fields replaced; ``dem=dict(...)``/``fem=dict(...)``/``physics=dict(...)``
        update single settings."""
        for key in ("dem", "fem", "physics"):
            if isinstance(changes.get(key), dict):
                changes[key] = replace(getattr(self, key), **changes[key])
        return replace(self, **changes)


def default_spacing(spacing: float, length_scale: float) -> float:
    """``spacing`` if it is set (> 0), else ``length_scale / 40``: the default DEM element size."""
    return spacing if spacing > 0 else length_scale / DEFAULT_ELEMENTS_PER_SIDE


def _table(value, path: str) -> dict:
    """A TOML table (dict) or a SceneError naming the path."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise SceneError(f"expected a table ([{path}]), got {type(value).__name__} {value!r}", path)
    return dict(value)


def _tables(value, path: str) -> list:
    """A list of TOML tables ([[path]]) or a SceneError naming the path."""
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise SceneError(f"expected a list of tables ([[{path}]]), got {type(value).__name__}", path)
    return value


_TOP_KEYS = {"scene", "physics", "materials", "geometry", "regions", "interfaces", "cracks", "bc", "loading", "dem",
             "fem"}


def scene_from_dict(d: dict, base_dir: Path | None = None) -> Scene:
    """Build and validate a :class:`Scene` from the dictionary form of a scene file."""
    if not isinstance(d, dict):
        raise SceneError("a scene must be a table")
    for key in d:
        if key not in _TOP_KEYS:
            raise SceneError(f"unknown top-level table; allowed: {sorted(_TOP_KEYS)}", key)
    meta = _table(d.get("scene"), "scene")
    name = meta.pop("name", "scene")
    meta.pop("description", None)
    units = meta.pop("units", "SI")
    if units != "SI":
        raise SceneError(f"only SI units are supported, got {units!r}", "scene.units")
    if meta:
        raise SceneError("unknown key; allowed: ['description', 'name', 'units']", f"scene.{sorted(meta)[0]}")

    mats_spec = _tables(d.get("materials"), "materials")
    if not mats_spec:
        raise SceneError("at least one [[materials]] table is required", "materials")
    mats = []
    mkeys = {"name", "rho", "E", "nu", "K", "G", "yield_stress", "hardening", "fracture", "friction",
             "bonding"}
    for k, m in enumerate(mats_spec):
        p = f"materials[{k}]"
        if not isinstance(m, dict):
            raise SceneError("expected a table", p)
        for key in m:
            if key not in mkeys:
                raise SceneError(f"unknown key; allowed: {sorted(mkeys)}", f"{p}.{key}")
        m = dict(m)
        mname = m.pop("name", f"material{k}")
        if not isinstance(mname, str) or not mname:
            raise SceneError(f"a material name must be a non-empty string, got {mname!r}", f"{p}.name")
        if "hardening" in m:
            m["hardening"] = _table(m["hardening"], f"{p}.hardening")
        mats.append(material(mname, path=p, **m))

    geo = _table(d.get("geometry"), "geometry")
    if not geo:
        raise SceneError("a [geometry] table is required", "geometry")
    dom_mat = geo.pop("material", "")
    shape = make_shape(geo, "geometry")

    regions = []
    for k, r in enumerate(_tables(d.get("regions"), "regions")):
        p = f"regions[{k}]"
        r = dict(r)
        rname, rmat = r.pop("name", f"region{k}"), r.pop("material", None)
        if rmat is None:
            raise SceneError("a region needs a 'material'", f"{p}.material")
        regions.append(Region(rname, make_shape(r, p), rmat))

    interfaces = tuple(make_interface(t, f"interfaces[{k}]")
                       for k, t in enumerate(_tables(d.get("interfaces"), "interfaces")))

    cracks = []
    for k, c in enumerate(_tables(d.get("cracks"), "cracks")):
        c = dict(c)
        for key in ("from", "to"):
            if key not in c:
                raise SceneError("a crack needs 'from' and 'to' ([x, y], m)", f"cracks[{k}].{key}")
        ends = tuple(check_point(c.pop(key), f"cracks[{k}].{key}") for key in ("from", "to"))
        if c:
            raise SceneError("unknown key; allowed: ['from', 'to']", f"cracks[{k}].{sorted(c)[0]}")
        cracks.append(ends)

    bcs = tuple(make_bc(b, set(shape.parts), f"bc[{k}]", shape.periodic)
                for k, b in enumerate(_tables(d.get("bc"), "bc")))

    load = _table(d.get("loading"), "loading")
    prog = load.pop("programme", [["ramp", 1.0, 1.0]])
    if load:
        raise SceneError("unknown key; allowed: ['programme']", f"loading.{sorted(load)[0]}")
    loading = LoadingProgramme.from_segments(prog)

    physics = settings_from_dict(Physics, _table(d.get("physics"), "physics"), "physics")
    dem = settings_from_dict(DemSettings, _table(d.get("dem"), "dem"), "dem")
    fem = settings_from_dict(FemSettings, _table(d.get("fem"), "fem"), "fem")
    if fem.mesh_file and base_dir is not None and not Path(fem.mesh_file).is_absolute():
        fem = replace(fem, mesh_file=str(Path(base_dir) / fem.mesh_file))
    return Scene(shape, tuple(mats), bcs, tuple(regions), loading, physics, dem, fem, name, dom_mat, interfaces,
                 tuple(cracks))


def load_scene(path, edit=None) -> Scene:
    """Read and validate a TOML scene file. ``edit(d)``, if given, may change the parsed
    dictionary before validation (command-line overrides)."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"scene file {str(path)!r} does not exist")
    try:
        with path.open("rb") as f:
            d = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}") from None
    if edit is not None:
        edit(d)
    try:
        return scene_from_dict(d, base_dir=path.parent)
    except SceneError as e:  # name the file as well as the key path
        err = SceneError(f"{path.name}: {e}")
        err.path = e.path
        raise err from None
