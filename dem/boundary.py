"""Scene boundary conditions turned into DEM element data.

* ``fixed``/``displacement``/``velocity`` prescribe components of the elements lying on the part
  (:func:`dem.packing.part_elements`: surface elements within 0.6 d of the part curve, and on
  lattices those whose missing neighbour is cut off by the part);
* ``traction``/``pressure`` become forces on the surface elements whose nearest boundary part is
  this part (with ``dem.surface = "closed"`` also on those :func:`dem.packing.part_elements` puts
  on it: corner elements, nearest to the other part): each element carries the traction times the boundary length it
  represents (its share of the part's arclength, split half-way to the neighbouring surface
  elements) times the thickness. Pressure acts along the inward normal of the part at the
  element's projection. (Measured, issue 12: loading the cells' open faces instead, ``-p A_e``
  with :func:`dem.surface.closure`, makes a traction patch test on a square lattice exact, but
  the DEM body is then the union of its lattice cells, which reach half a cell beyond the
  geometry: the Lame cylinder's symmetry reactions grew by 3.9 % at d = a/10 and its layer-1
  and layer-2 errors by a quarter, loads on the staircase teeth of the bore.)
* ``macro_strain`` drives the periodic cell.
"""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np

from scene import SceneError

from .packing import part_elements

COMP = {"ux": 0, "uy": 1, "vx": 0, "vy": 1}
# fixmask bits and prescribed kinds
FIX_X, FIX_Y, FIX_ROT = 1, 2, 4
P_DISPLACEMENT, P_VELOCITY, P_FIXED = 0, 1, 2

#: what the kernels read of the boundary conditions (built once, :attr:`BoundaryData.loads`)
Loads = namedtuple("Loads", ["fext", "fixmask", "p_elem", "p_comp", "p_val", "p_kind"])


@dataclass
class BoundaryData:
    fext: np.ndarray        # (N, 2) external force per unit load factor, N
    fixmask: np.ndarray     # (N,) int8 bit0: x prescribed, bit1: y, bit2: rotation
    p_elem: np.ndarray      # prescribed DOFs: element, component, value per unit factor, kind
    p_comp: np.ndarray
    p_val: np.ndarray
    p_kind: np.ndarray      # 0 displacement, 1 velocity, 2 fixed
    parts: dict             # part name -> element indices on it
    E_macro: np.ndarray     # (3,) exx, eyy, exy of the periodic cell per unit factor
    free: tuple             # macro components left free (mixed control)
    loads: Loads = field(default=None, repr=False)  # the kernels' bundle of the arrays above

    def __post_init__(self):
        self.loads = Loads(self.fext, self.fixmask, self.p_elem, self.p_comp, self.p_val, self.p_kind)


def _represented_length(part, xy):
    """Share of the part's arclength represented by each of the points (sums to its length)."""
    s = part.arclength(xy)
    order = np.argsort(s)
    ss = s[order]
    mid = 0.5 * (ss[1:] + ss[:-1])
    edges = np.concatenate([[0.0], mid, [part.length]])
    L = np.empty_like(s)
    L[order] = np.diff(edges)
    return L


def build_boundary(scene, packing) -> BoundaryData:
    n = packing.n
    fext = np.zeros((n, 2))
    fixmask = np.zeros(n, dtype=np.int8)
    pe, pc, pv, pk = [], [], [], []
    E = np.zeros(3)
    free = ()
    shape = scene.geometry
    surface = packing.surface()
    parts = part_elements(packing, shape) if not shape.periodic else {}
    if not shape.periodic and shape.parts:
        names = list(shape.parts)
        k_near, dist = shape.nearest_part(packing.x)
    t = scene.physics.thickness
    for k, bc in enumerate(scene.bcs):
        if bc.kind == "macro_strain":
            for key, val in bc.values.items():
                E[{"exx": 0, "eyy": 1, "exy": 2}[key]] = val
            free = bc.free
            continue
        part = shape.parts[bc.part]
        if bc.kind in ("traction", "pressure"):
            el = np.flatnonzero(surface & (k_near == names.index(bc.part)) & (dist <= 1.0 * packing.d))
            if scene.dem.surface == "closed":  # also the corner elements, nearest to the other part
                el = np.union1d(el, parts[bc.part])
            if len(el) == 0:
                raise SceneError(f"no DEM surface element lies on part {bc.part!r}: refine dem.spacing",
                                 f"bc[{k}].part")
            L = _represented_length(part, packing.x[el]) * t
            if bc.kind == "pressure":
                fext[el] += -bc.values["p"] * part.outward_normal(packing.x[el]) * L[:, None]
            else:
                fext[el, 0] += bc.values.get("tx", 0.0) * L
                fext[el, 1] += bc.values.get("ty", 0.0) * L
            continue
        el = parts[bc.part]
        if len(el) == 0:
            raise SceneError(f"no DEM element lies on part {bc.part!r}: refine dem.spacing", f"bc[{k}].part")
        comps = {"fixed": {"ux": 0.0, "uy": 0.0}}.get(bc.kind, bc.values)
        kind = {"fixed": P_FIXED, "displacement": P_DISPLACEMENT, "velocity": P_VELOCITY}[bc.kind]
        for key, val in comps.items():
            c = COMP[key]
            fixmask[el] |= np.int8(1 << c)
            pe.append(el), pc.append(np.full(len(el), c)), pv.append(np.full(len(el), val))
            pk.append(np.full(len(el), kind if val != 0.0 or kind != P_DISPLACEMENT else P_FIXED))
    cat = lambda a, dt: np.concatenate(a).astype(dt) if a else np.zeros(0, dt)  # noqa: E731
    return BoundaryData(fext, fixmask, cat(pe, np.int64), cat(pc, np.int64), cat(pv, np.float64),
                        cat(pk, np.int64), parts, E, tuple(free))
