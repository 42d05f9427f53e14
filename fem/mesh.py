"""Meshing of scene geometries with ``triangle`` and import of Gmsh meshes.

:func:`build_mesh` turns a scene into a :class:`FemMesh`: a straight-sided ``MeshTri1``, the
mesh the solver uses (``MeshTri2`` with curved boundary edges for P2, the ``MeshTri1`` for P1),
the material index of every element and the facets of every named boundary part.

Geometry handling:

* The PSLG is every boundary loop of the shape, sampled part by part (straight parts at the
  mesh size ``h``, arcs at ``h_arc = min(h, 2 pi r / arc_segments)``), plus the outlines of all
  regions, so that material interfaces are meshed conformingly. The mesh is graded towards arcs:
  element size ``min(h, h_arc + 0.25 * distance to the arc)`` (triangle's area refinement).
* Vertices created on arcs by uniform refinement are projected onto the arc, and for P2 the
  mid-side node of every edge lying on an arc (domain boundary or region outline) is snapped
  onto the arc: the geometry error is then O(h^3) and does not limit P2 convergence.
* Boundary facets are tagged with the nearest named part of the shape (at the facet mid-node).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from skfem import MeshTri1, MeshTri2

from scene.geometry import Arc

from .errors import FemError


@dataclass
class FemMesh:
    mesh1: MeshTri1                  # straight P1 mesh (vertices and triangles)
    mesh: object                     # MeshTri2 (order 2, curved edges) or MeshTri1 (order 1)
    mat_ids: np.ndarray              # material index per element
    boundaries: dict = field(default_factory=dict)   # part name -> facet indices

    @property
    def n_elements(self) -> int:
        return self.mesh1.t.shape[1]


# ----------------------------------------------------------------------------- sizes and curves
def mesh_size(scene) -> float:
    h = scene.fem.mesh_size
    return h if h > 0 else scene.length_scale / 20.0


def _part_spacing(part, h: float, arc_segments: int) -> float:
    if isinstance(part, Arc):
        return min(h, 2.0 * math.pi * part.r / arc_segments)
    return h


def _curves(scene) -> list:
    """All arcs the mesh must follow: the domain's curved parts and the regions' curved outlines."""
    out = [p for p in scene.geometry.parts.values() if isinstance(p, Arc)]
    for reg in scene.regions:
        out += [p for p in reg.shape.parts.values() if isinstance(p, Arc)]
    return out


def _project(arc: Arc, x: np.ndarray) -> np.ndarray:
    """Radial projection of points ``x`` (2, n) onto the circle of ``arc``."""
    c = np.asarray(arc.c, float)[:, None]
    d = x - c
    return c + arc.r * d / np.maximum(np.linalg.norm(d, axis=0), 1e-300)


# ----------------------------------------------------------------------------- PSLG
def _graded_segment(p0, p1, size):
    """Points from p0 to p1 (both included) spaced by the size field."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    L = np.linalg.norm(p1 - p0)
    s, pos = 0.0, [0.0]
    while s < L:
        s += float(size((p0 + min(s, L) / L * (p1 - p0))[None])[0])
        pos.append(s)
    n = max(1, len(pos) - 1)
    if n > 1 and pos[-1] - L > 0.5 * (pos[-1] - pos[-2]):
        n -= 1
    pos = np.asarray(pos[:n + 1]) * (L / pos[n])
    return p0 + pos[:, None] / L * (p1 - p0)


def _sample_part(part, h, arc_segments, size):
    if isinstance(part, Arc) or size is None:
        return part.sample(_part_spacing(part, h, arc_segments))
    if hasattr(part, "p0"):
        return _graded_segment(part.p0, part.p1, size)
    if hasattr(part, "_segments"):            # polygonal hole
        pts = [_graded_segment(sg.p0, sg.p1, size)[:-1] for sg in part._segments()]
        return np.vstack(pts + [pts[0][:1]])
    return part.sample(h)


def _shape_loops(shape, h, arc_segments, size=None):
    """Closed loops of ``shape`` sampled with per-part spacing: list of (n, 2) arrays."""
    names_per_loop = shape.loop_parts()
    if not any(names_per_loop):          # periodic cell: plain rectangle loop
        return [lp[0] for lp in shape.loops(h)]
    loops = []
    for names in names_per_loop:
        pts = [_sample_part(shape.parts[n], h, arc_segments, size)[:-1] for n in names]
        loops.append(np.vstack(pts))
    return loops


def _pslg(scene, h):
    na = scene.fem.arc_segments
    scale = math.sqrt(scene.geometry.area)
    tol = 1e-9 * scale
    verts, index = [], {}

    def vid(p):
        key = (round(p[0] / tol), round(p[1] / tol))
        if key not in index:
            index[key] = len(verts)
            verts.append(p)
        return index[key]

    segs = set()
    size = _size_field(scene, h)
    dom = _shape_loops(scene.geometry, h, na, size)
    holes = []
    import shapely

    for k, lp in enumerate(dom):
        ids = [vid(p) for p in lp]
        segs |= {tuple(sorted((ids[i], ids[(i + 1) % len(ids)]))) for i in range(len(ids))}
        if k > 0:
            rp = shapely.Polygon(lp).representative_point()
            holes.append([rp.x, rp.y])
    for reg in scene.regions:
        for lp in _shape_loops(reg.shape, h, na, size):
            ids = [vid(p) for p in lp]
            segs |= {tuple(sorted((ids[i], ids[(i + 1) % len(ids)]))) for i in range(len(ids))
                     if ids[i] != ids[(i + 1) % len(ids)]}
    pslg = dict(vertices=np.asarray(verts, float), segments=np.asarray(sorted(segs), np.int32))
    if holes:
        pslg["holes"] = np.asarray(holes, float)
    return pslg


GRADING = 0.25     # growth of the element size per unit distance from a curved boundary


def _size_field(scene, h):
    """Target element size at points: ``min(h, h_arc + GRADING * distance to the arc)``."""
    na = scene.fem.arc_segments
    arcs = [(a, _part_spacing(a, h, na)) for a in _curves(scene)]
    arcs = [(a, hc) for a, hc in arcs if hc < h]

    def size(xy):
        out = np.full(len(xy), h)
        for a, hc in arcs:
            out = np.minimum(out, hc + GRADING * a.distance(xy))
        return out

    return size if arcs else None


def _triangulate(scene, h) -> MeshTri1:
    import triangle

    pslg = _pslg(scene, h)
    area = math.sqrt(3.0) / 4.0 * h * h
    try:
        out = triangle.triangulate(pslg, f"pq30Ya{area:.20f}")   # no exponent: triangle cannot parse it
        size = _size_field(scene, h)
        for _ in range(8 if size is not None else 0):   # graded refinement towards curved boundaries
            p, t = out["vertices"], out["triangles"]
            target = math.sqrt(3.0) / 4.0 * size(p[t].mean(axis=1)) ** 2
            d1, d2 = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]
            actual = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
            if np.all(actual <= 1.5 * target):
                break
            out = triangle.triangulate(dict(vertices=p, triangles=t, segments=out["segments"],
                                            triangle_max_area=target), "rpq30Ya")
    except Exception as e:  # triangle raises bare RuntimeErrors on broken PSLGs
        raise FemError(f"meshing failed for geometry {scene.geometry.kind!r} (h = {h:g}): {e}") from None
    if "triangles" not in out or len(out["triangles"]) == 0:
        raise FemError(f"meshing produced no triangles for geometry {scene.geometry.kind!r} (h = {h:g})")
    p, t = out["vertices"], out["triangles"]
    # drop unused vertices (e.g. duplicates swallowed by triangle)
    used = np.unique(t)
    remap = -np.ones(len(p), dtype=np.int64)
    remap[used] = np.arange(len(used))
    return MeshTri1(p[used].T.copy(), remap[t].T.copy())


# ----------------------------------------------------------------------------- curved refinement
def _on_curve(arc, x, tol):
    return arc.distance(x.T) < tol


def _refine_on_curves(m: MeshTri1, curves, times: int, scale: float) -> MeshTri1:
    """Uniform refinement; new vertices on edges lying on a curve are projected onto it."""
    tol = 1e-9 * scale
    for _ in range(times):
        nv = m.p.shape[1]
        fac = m.facets
        edge_curve = _edge_curves(m.p, fac, curves, tol)
        m = m.refined(1)
        p = m.p.copy()
        for c, arc in enumerate(curves):
            f = np.nonzero(edge_curve == c)[0]
            if len(f):
                p[:, nv + f] = _project(arc, p[:, nv + f])
        m = MeshTri1(p, m.t)
    return m


def _edge_curves(p, facets, curves, tol):
    """Index of the curve each edge lies on (-1: none): both ends on the arc and short sagitta."""
    out = -np.ones(facets.shape[1], dtype=np.int64)
    a, b = p[:, facets[0]], p[:, facets[1]]
    mid = 0.5 * (a + b)
    L = np.linalg.norm(b - a, axis=0)
    for c, arc in enumerate(curves):
        ok = _on_curve(arc, a, tol) & _on_curve(arc, b, tol) & (out < 0)
        ok &= arc.distance(mid.T) < 0.25 * L
        ok &= L < arc.r
        out[ok] = c
    return out


def curved_p2(m: MeshTri1, curves, scale: float) -> MeshTri2:
    """``MeshTri2`` on ``m`` with the mid-side node of every edge on a curve snapped onto it."""
    m2 = MeshTri2.from_mesh(m)
    if not curves:
        return m2
    nv = m.p.shape[1]
    edge_curve = _edge_curves(m.p, m.facets, curves, 1e-9 * scale)
    doflocs = m2.doflocs.copy()
    for c, arc in enumerate(curves):
        f = np.nonzero(edge_curve == c)[0]
        if len(f):
            doflocs[:, nv + f] = _project(arc, doflocs[:, nv + f])
    return replace(m2, doflocs=doflocs)


# ----------------------------------------------------------------------------- tagging
def _tag_boundaries(mesh, shape) -> dict:
    """Facet indices of every named part: each boundary facet goes to the nearest part."""
    names = list(shape.parts)
    bf = mesh.boundary_facets()
    if not names:
        return {}
    nv = mesh.nvertices
    if mesh.doflocs.shape[1] > nv:
        mid = mesh.doflocs[:, nv + bf]
    else:
        mid = mesh.doflocs[:, mesh.facets[:, bf]].mean(axis=1)
    k, _ = shape.nearest_part(mid.T)
    return {n: bf[k == i] for i, n in enumerate(names)}


def _elements_centroids(m: MeshTri1):
    return m.p[:, m.t].mean(axis=1).T


# ----------------------------------------------------------------------------- public
def build_mesh(scene) -> FemMesh:
    """Mesh the scene (or import ``scene.fem.mesh_file``) for element order ``scene.fem.order``."""
    if scene.fem.mesh_file:
        return read_msh(scene.fem.mesh_file, scene)
    h = mesh_size(scene)
    scale = math.sqrt(scene.geometry.area)
    curves = _curves(scene)
    m1 = _triangulate(scene, h)
    m1 = _refine_on_curves(m1, curves, scene.fem.refine, scale)
    mat = scene.material_ids(_elements_centroids(m1))
    if scene.fem.order == 2:
        m = curved_p2(m1, curves, scale)
    else:
        m = m1
    bnd = _tag_boundaries(m, scene.geometry)
    missing = [bc.part for bc in scene.bcs if bc.part in bnd and len(bnd[bc.part]) == 0]
    if missing:
        raise FemError(f"boundary part(s) {missing} received no mesh facets (mesh size {h:g} too coarse?)")
    return FemMesh(m1, m.with_boundaries(bnd), np.asarray(mat, np.int32), bnd)


def from_triangles(scene, p, t) -> FemMesh:
    """A :class:`FemMesh` of given vertices ``p`` (2, n) and triangles ``t`` (3, m) for ``scene``:
    orientation fixed, P2 mid-side nodes on the scene's arcs snapped onto them, materials by
    element centroid, boundary facets tagged with the nearest part (as for generated meshes).
    For structured meshes, e.g. convergence studies on mapped mesh families."""
    p = np.asarray(p, float)
    t = np.array(t, dtype=np.int64)
    a, b, c = p[:, t[0]], p[:, t[1]], p[:, t[2]]
    det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    t[:, det < 0] = t[:, det < 0][[0, 2, 1]]
    m1 = MeshTri1(np.ascontiguousarray(p), np.ascontiguousarray(t))
    scale = math.sqrt(scene.geometry.area)
    m = curved_p2(m1, _curves(scene), scale) if scene.fem.order == 2 else m1
    bnd = _tag_boundaries(m, scene.geometry)
    missing = [bc.part for bc in scene.bcs if len(bnd.get(bc.part, ())) == 0]
    if missing:
        raise FemError(f"boundary part(s) {missing} received no mesh facets")
    mat = scene.material_ids(_elements_centroids(m1))
    return FemMesh(m1, m.with_boundaries(bnd), np.asarray(mat, np.int32), bnd)


def read_msh(path, scene) -> FemMesh:
    """Import a Gmsh mesh. 2D physical groups name regions or materials (else the scene's regions
    decide by element centroid); 1D physical groups name the boundary parts used by the BCs."""
    import contextlib
    import io
    import os

    import meshio

    if not os.path.isfile(path):
        raise FemError(f"cannot read mesh file {str(path)!r}: no such file")
    sink = io.StringIO()
    try:  # meshio prints and calls sys.exit on unreadable files: silence and catch both
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            mm = meshio.read(path, file_format="gmsh")
    except (Exception, SystemExit) as e:
        why = sink.getvalue().strip().replace("\n", " ") or str(e)
        raise FemError(f"cannot read mesh file {str(path)!r} as Gmsh: {why}") from None
    names = {int(v[0]): (k, int(v[1])) for k, v in (mm.field_data or {}).items()}
    phys = mm.cell_data.get("gmsh:physical")
    tris, tri_tag, lines, line_tag = [], [], [], []
    for b, block in enumerate(mm.cells):
        tag = phys[b] if phys is not None else np.zeros(len(block.data), int)
        if block.type in ("triangle", "triangle6"):
            tris.append(block.data[:, :3])
            tri_tag.append(tag)
        elif block.type in ("line", "line3"):
            lines.append(block.data[:, :2])
            line_tag.append(tag)
    if not tris:
        raise FemError(f"mesh file {str(path)!r} has no triangles")
    t = np.vstack(tris)
    ttag = np.concatenate(tri_tag).astype(int)
    used = np.unique(t)
    remap = -np.ones(len(mm.points), dtype=np.int64)
    remap[used] = np.arange(len(used))
    p = mm.points[used, :2].T.copy()
    t = remap[t]
    # orient counter-clockwise
    a, b, c = p[:, t[:, 0]], p[:, t[:, 1]], p[:, t[:, 2]]
    det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    t[det < 0] = t[det < 0][:, [0, 2, 1]]
    m1 = MeshTri1(p, t.T.copy())
    # materials
    mat_names = [m.name for m in scene.materials]
    reg_names = {r.name: r.material for r in scene.regions}
    tri_names = {names[g][0] for g in np.unique(ttag) if g in names and names[g][1] == 2}
    if tri_names:
        mat = np.full(len(ttag), scene.domain_material, np.int32)
        for g in np.unique(ttag):
            nm = names.get(g, (None,))[0]
            if nm in reg_names:
                mat[ttag == g] = scene.material_index(reg_names[nm])
            elif nm in mat_names:
                mat[ttag == g] = scene.material_index(nm)
            elif nm != "domain":
                raise FemError(f"mesh file {str(path)!r}: surface physical group {nm!r} is neither a region "
                               f"{sorted(reg_names)} nor a material {mat_names}")
        for rn in reg_names:
            if rn not in tri_names:
                raise FemError(f"mesh file {str(path)!r}: region {rn!r} of the scene has no surface "
                               f"physical group of that name (groups: {sorted(tri_names)})")
    else:
        mat = scene.material_ids(_elements_centroids(m1))
    # boundaries
    bnd = {}
    if lines:
        L = remap[np.vstack(lines)]
        ltag = np.concatenate(line_tag).astype(int)
        N = p.shape[1]
        fk = np.sort(m1.facets, axis=0)
        fkey = fk[0] * N + fk[1]
        order = np.argsort(fkey)
        for g in np.unique(ltag):
            if g not in names:
                continue
            sel = L[ltag == g]
            if np.any(sel < 0):
                raise FemError(f"mesh file {str(path)!r}: line group {names[g][0]!r} uses nodes of no triangle")
            sk = np.sort(sel, axis=1)
            key = sk[:, 0] * N + sk[:, 1]
            pos = np.searchsorted(fkey[order], key)
            pos = np.clip(pos, 0, len(order) - 1)
            if np.any(fkey[order][pos] != key):
                raise FemError(f"mesh file {str(path)!r}: line group {names[g][0]!r} has edges that are not "
                               "triangle edges")
            bnd[names[g][0]] = np.unique(order[pos])
    for k, bc in enumerate(scene.bcs):
        if bc.part not in bnd:
            raise FemError(f"mesh file {str(path)!r}: boundary part {bc.part!r} (needed by bc[{k}]) has no "
                           f"line physical group of that name (groups: {sorted(bnd)})")
    m = MeshTri2.from_mesh(m1) if scene.fem.order == 2 else m1
    return FemMesh(m1, m.with_boundaries(bnd), np.asarray(mat, np.int32), bnd)
