"""Packings: element centres, sizes, cell areas and bonded pairs that fill a scene geometry.

A :class:`Packing` is plain data (structure of arrays) checked in its constructor. Elements are
in Morton (Z-curve) order and bonds are sorted by (i, j) with i < j, so that the kernels stream
through memory. For every bond the cell geometry gives the contact (face) length ``S`` (per unit
thickness) and the distances ``qi``/``qj`` from each centre to the face along the centre line
(``qi + qj = r``). Regular lattices use their Voronoi cells in closed form:

* hex, spacing d: 6 neighbours, ``q = d/2``, ``S = d/sqrt(3)``, cell area ``sqrt(3)/2 d^2``;
* square, spacing d: 4 neighbours, ``q = d/2``, ``S = d``, cell area ``d^2``.

Surface elements keep their full lattice cell (the missing neighbours are the free surface).
Random packings (Voronoi tessellation of a random sequential disc packing) are built in
:mod:`dem.packing_random`; the :class:`Packing` class itself lives in :mod:`dem.packing_base`.
"""
from __future__ import annotations

import math

import numpy as np

from scene import SceneError

from .packing_base import Packing, assemble_packing, morton_order
from .packing_random import random_packing, voronoi_packing

__all__ = ["Packing", "assemble_packing", "fitted_lattice", "lattice_packing", "make_packing", "morton_order",
           "periodic_lattice", "random_packing"]


def _lattice_points(kind: str, bbox, d: float):
    x0, y0, x1, y1 = bbox
    if kind == "square":
        nx, ny = int(math.floor((x1 - x0) / d + 1e-9)), int(math.floor((y1 - y0) / d + 1e-9))
        ii, jj = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="xy")
        return np.column_stack([x0 + ii.ravel() * d, y0 + jj.ravel() * d]), ii.ravel(), jj.ravel()
    hy = d * math.sqrt(3) / 2
    nx, ny = int(math.floor((x1 - x0) / d + 1e-9)), int(math.floor((y1 - y0) / hy + 1e-9))
    ii, jj = np.meshgrid(np.arange(-1, nx + 1), np.arange(ny + 1), indexing="xy")
    ii, jj = ii.ravel(), jj.ravel()
    x = x0 + (ii + 0.5 * (jj % 2)) * d
    return np.column_stack([x, y0 + jj * hy]), ii, jj


def _lattice_bonds(kind: str, pts: np.ndarray, d: float):
    """Nearest-neighbour pairs (distance d) among ``pts`` via a KD-tree."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(pts).query_pairs(d * 1.01, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int32)
    r = np.linalg.norm(pts[pairs[:, 1]] - pts[pairs[:, 0]], axis=1)
    return pairs[r > 0.99 * d]


def lattice_packing(shape, kind: str, d: float) -> Packing:
    """Fill ``shape`` with a hex or square lattice of spacing ``d`` (centres inside the shape)."""
    if kind not in ("hex", "square"):
        raise SceneError(f"unknown lattice {kind!r}; allowed: ['hex', 'square']", "dem.packing")
    if not d > 0:
        raise SceneError(f"spacing must be > 0, got {d!r}", "dem.spacing")
    if shape.periodic:
        return periodic_lattice(kind, shape.width, shape.height, d)
    pts, _, _ = _lattice_points(kind, shape.bbox, d)
    keep = shape.contains(pts, tol=1e-9 * d)
    pts = pts[keep]
    if len(pts) == 0:
        raise SceneError(f"spacing {d:g} m is too large: no element fits in the geometry", "dem.spacing")
    pairs = _lattice_bonds(kind, pts, d)
    nb = len(pairs)
    S = np.full(nb, d / math.sqrt(3) if kind == "hex" else d)
    A = math.sqrt(3) / 2 * d * d if kind == "hex" else d * d
    q = np.full((2, nb), d / 2)
    return assemble_packing(pts, np.full(len(pts), d), np.full(len(pts), A), pairs, S, q, kind)


def periodic_lattice(kind: str, width: float, height: float, d: float) -> Packing:
    """A periodic hex or square lattice. The cell is adjusted to a whole number of lattice
    periods (hex: an even number of rows), keeping ``d`` exact."""
    if kind == "square":
        nx, ny = max(2, round(width / d)), max(2, round(height / d))
        hy = d
    else:
        hy = d * math.sqrt(3) / 2
        nx, ny = max(2, round(width / d)), max(2, 2 * round(height / (2 * hy)))
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    ii, jj = ii.ravel(), jj.ravel()
    off = 0.5 * (jj % 2) if kind == "hex" else 0.0 * jj
    x = np.column_stack([(ii + off + 0.25) * d, (jj + 0.5) * hy])
    cell = np.array([nx * d, ny * hy])
    idx = lambda i, j: (j % ny) * nx + (i % nx)  # noqa: E731
    if kind == "square":
        nbrs = [(1, 0, lambda j: 0), (0, 1, lambda j: 0)]
    else:  # hex neighbours to the right, upper-right and upper-left (odd rows shifted right)
        nbrs = [(1, 0, lambda j: 0), (0, 1, lambda j: (j % 2)), (-1, 1, lambda j: (j % 2))]
    pa, pb, sh = [], [], []
    for di, dj, extra in nbrs:
        ex = extra(jj)
        i2, j2 = ii + di + ex, jj + dj
        pa.append(idx(ii, jj)), pb.append(idx(i2, j2))
        sh.append(np.column_stack([np.floor_divide(i2, nx), np.floor_divide(j2, ny)]))
    pairs = np.column_stack([np.concatenate(pa), np.concatenate(pb)])
    shift = np.vstack(sh)
    nb = len(pairs)
    S = np.full(nb, d / math.sqrt(3) if kind == "hex" else d)
    A = math.sqrt(3) / 2 * d * d if kind == "hex" else d * d
    q = np.full((2, nb), d / 2)
    p = assemble_packing(x, np.full(len(x), d), np.full(len(x), A), pairs, S, q, kind, cell=cell, shift=shift)
    r = np.linalg.norm(p.bond_vectors(), axis=1)
    if not np.allclose(r, d, rtol=1e-9):
        raise AssertionError("periodic lattice construction produced a wrong bond length")
    return p


def _row_along(line, d, offset, s0=0.0, s1=0.0):
    """Generators on both sides of a polyline (shapely LineString): ``m = round(L'/d)`` intervals
    equally spaced in arclength over ``[s0, L - s1]`` (``L' = L - s0 - s1``), both ends included,
    each point moved by ``+-offset`` along the line's normal there."""
    L = line.length
    m = max(1, int(round((L - s0 - s1) / d)))
    at = [s0 + k * (L - s0 - s1) / m for k in range(m + 1)]
    pts = np.array([line.interpolate(s).coords[0] for s in at])
    eps = 1e-6 * d
    ahead = np.array([line.interpolate(min(L, s + eps)).coords[0] for s in at])
    behind = np.array([line.interpolate(max(0.0, s - eps)).coords[0] for s in at])
    tang = ahead - behind
    tang /= np.linalg.norm(tang, axis=1)[:, None]
    nrm = np.column_stack([-tang[:, 1], tang[:, 0]])
    return np.vstack([pts + offset * nrm, pts - offset * nrm])


def interface_lines(scene, d):
    """The region boundaries that lie inside the domain (material interfaces), as shapely
    LineStrings (for :func:`fitted_lattice`)."""
    import shapely

    if not scene.regions or scene.geometry.periodic:
        return []
    dom = scene.geometry.to_shapely(d / 8).boundary.buffer(1e-6 * d)
    out = []
    for reg in scene.regions:
        rb = reg.shape.to_shapely(d / 8).boundary.difference(dom)
        rb = shapely.line_merge(rb) if rb.geom_type == "MultiLineString" else rb
        out += [g for g in shapely.get_parts(rb) if g.geom_type == "LineString" and g.length > 0.5 * d]
    return out



def _part_points(part, s):
    """Points at arclengths ``s`` (m) along a boundary part from its start (exact on arcs and on
    straight pieces)."""
    import shapely

    s = np.asarray(s, dtype=float)
    if hasattr(part, "r") and hasattr(part, "a0"):  # Arc
        sgn = 1.0 if part.a1 >= part.a0 else -1.0
        a = part.a0 + sgn * s / part.r
        return np.asarray(part.c) + part.r * np.column_stack([np.cos(a), np.sin(a)])
    line = shapely.LineString(part.sample(2 * part.length))
    return np.array([line.interpolate(v).coords[0] for v in s])


def _junctions(shape, interfaces, d, offset):
    """Where interface lines end on a boundary part (junctions): ``(cuts, starts)``. ``cuts``:
    {part name: sorted arclengths of its junctions}; ``starts``: per interface line the arclengths
    ``(s0, s1)`` from its two ends at which its rows of :func:`fitted_lattice` start (0: the end
    is no junction). At a junction the rows start with a pair mirrored about the interface (their
    face on it), at the arclength where the first of the two interface rows (``+-offset``, m)
    crosses the part's inward offset line: the pair's point on the acute side lies on the part's
    row (as at a corner of two parts), the other one at least as far in. An end counts when it
    lies within ``d / 100`` of a part and at least ``d`` from the part's ends (a junction at a
    corner keeps the corner's generator)."""
    import shapely

    names = list(shape.parts)
    cuts, starts = {}, []
    for line in interfaces:
        c = np.asarray(line.coords)
        se = [0.0, 0.0]
        for e, cc in enumerate((c, c[::-1])):
            end, nxt = cc[0], cc[1]
            k, dist = shape.nearest_part(end[None])
            if dist[0] > 0.01 * d:
                continue
            name = names[k[0]]
            part = shape.parts[name]
            s = float(part.arclength(end[None])[0])
            if s < d or s > part.length - d:
                continue
            # the part's offset line near the junction; the interface (from this end) extended
            # past its end (it stops just inside the domain) before its offset
            loc = s + np.linspace(-3 * d, 3 * d, 97)
            loc = loc[(loc >= 0) & (loc <= part.length)]
            p = _part_points(part, loc)
            off = shapely.LineString(p - offset * part.outward_normal(p))
            t = (end - nxt) / np.linalg.norm(end - nxt)
            ext = 2 * d
            own = shapely.LineString(np.vstack([end + ext * t, cc]))
            at = []
            for side in (offset, -offset):
                hit = [g for g in shapely.get_parts(off.intersection(own.offset_curve(side)))
                       if g.geom_type == "Point"]
                if hit:
                    at.append(min(own.project(g) for g in hit) - ext)
            if len(at) == 2 and 0.0 < max(at) < 0.5 * line.length - d:
                cuts.setdefault(name, []).append(s)
                se[e] = max(at)
        starts.append(tuple(se))
    cuts = {n: np.sort(v) for n, v in cuts.items()}
    return cuts, starts


def fitted_lattice(shape, kind: str, d: float, interfaces=()) -> Packing:
    """A hex or square lattice of spacing ``d`` inside, a boundary-fitted surface layer (issue 12,
    cause (c): the staircase of a lattice on a curved or slanted edge).

    Generators: one row along every boundary part, ``m = round(L/d)`` intervals equally spaced in
    arclength, each point moved inward by half a lattice row (hex ``sqrt(3)/4 d``, square ``d/2``)
    along the part's normal there; where two parts meet, one point on the intersection of the two
    offset lines (so that the layer is the same at every corner of the same angle; sampling over
    the whole loop gave the two corners of a quarter model different phases: Kirsch shear 10.5 %
    against 1.4 % at the mirror angle); kept when inside the shape; then the lattice points inside the
    shape farther than ``0.8 d`` from every surface generator and farther than ``d/4`` from the
    boundary. Cells are the Voronoi cells of these generators clipped to the shape (as for
    random packings, :func:`dem.packing_random.voronoi_packing`): deep inside they are the
    lattice's own cells, and the surface cells follow the true boundary. ``interfaces``
    (:func:`interface_lines`: region boundaries inside the domain) get a row on each side, half a
    row off, so that the cells' faces lie on the material interface. Where an interface meets a
    boundary part (a junction, :func:`_junctions`) the part's row is split there and sampled piece
    by piece, and the interface rows start there with a pair mirrored about the interface, the
    point on the acute side on the part's row (as at a corner of two parts): the surface row then
    has no generator between the two interface rows, whose cell would straddle both materials
    (inclusion at R/d = 10: one at r = 1.0009 R on each symmetry edge). ``kind`` of the result:
    ``"hex-fitted"`` or ``"square-fitted"`` (``surface()`` = the clipped cells)."""
    import shapely
    from scipy.spatial import cKDTree

    from .packing_random import tess_bounded

    if kind not in ("hex", "square"):
        raise SceneError(f"unknown lattice {kind!r}; allowed: ['hex', 'square']", "dem.packing")
    if shape.periodic:
        return periodic_lattice(kind, shape.width, shape.height, d)
    poly = shape.to_shapely(d / 8)
    shapely.prepare(poly)
    boundary = poly.boundary
    shapely.prepare(boundary)
    half_row = (math.sqrt(3) / 4 if kind == "hex" else 0.5) * d
    cuts, starts = _junctions(shape, interfaces, d, half_row)
    layer, ends, end_n = [], [], []
    for names in shape.loop_parts():
        for name in names:
            part = shape.parts[name]
            if name not in cuts:
                m = max(1, int(round(part.length / d)))
                pts = part.sample(part.length / m * (1 + 1e-9))
                nrm = -part.outward_normal(pts)
                layer.append(pts[1:-1] + half_row * nrm[1:-1])
                ends += [pts[0], pts[-1]]
                end_n += [nrm[0], nrm[-1]]
                continue
            # split at its junctions with interfaces: each piece sampled on its own, its ends at
            # a junction get no generator here (the interface's two junction generators stand there)
            s = np.concatenate([[0.0], cuts[name], [part.length]])
            for a, b in zip(s[:-1], s[1:]):
                m = max(1, int(round((b - a) / d)))
                pts = _part_points(part, a + (b - a) * np.arange(m + 1) / m)
                nrm = -part.outward_normal(pts)
                layer.append(pts[1:-1] + half_row * nrm[1:-1])
                for k, at in ((0, a), (-1, b)):
                    if at in (0.0, part.length):
                        ends.append(pts[k])
                        end_n.append(nrm[k])
    # part ends: where two parts meet (or a closed part meets itself), one generator on the
    # intersection of the two offset lines, so that the layer is mirror-symmetric about a corner
    ends, end_n = np.array(ends), np.array(end_n)
    done = np.zeros(len(ends), bool)
    for k in range(len(ends)):
        if done[k]:
            continue
        same = np.flatnonzero(~done & (np.linalg.norm(ends - ends[k], axis=1) <= 1e-9 * d))
        done[same] = True
        na, nb = end_n[same[0]], end_n[same[-1]]
        layer.append((ends[k] + half_row * (na + nb) / (1.0 + float(na @ nb)))[None])
    layer = np.vstack(layer)
    inside = shapely.contains_xy(poly, layer[:, 0], layer[:, 1])
    inside &= ~shapely.dwithin(boundary, shapely.points(layer), 0.25 * half_row)
    layer = layer[inside]
    junction = []
    if len(interfaces):  # a row on each side of every material interface (its faces on the interface)
        rows = []
        for line, (s0, s1) in zip(interfaces, starts):
            rw = _row_along(line, d, half_row, s0, s1)
            # a junction's pair (the row's end there) stands, whatever the filters below
            k = len(rw) // 2
            ends = np.zeros(len(rw), bool)
            ends[[0, k]] = s0 > 0
            ends[[k - 1, 2 * k - 1]] = s1 > 0
            junction.append(rw[ends])
            rows.append(rw[~ends])
        rows = np.vstack(rows)
        ok = shapely.contains_xy(poly, rows[:, 0], rows[:, 1])
        ok &= ~shapely.dwithin(boundary, shapely.points(rows), 0.5 * half_row)
        rows = rows[ok]
        if len(rows):
            rows = rows[cKDTree(layer).query(rows, k=1)[0] > 0.6 * d]
            layer = np.vstack([layer, rows])
    if len(junction):
        layer = np.vstack([layer] + junction)
    lat, _, _ = _lattice_points(kind, shape.bbox, d)
    keep = shapely.contains_xy(poly, lat[:, 0], lat[:, 1])
    lat = lat[keep]
    keep = ~shapely.dwithin(boundary, shapely.points(lat), 0.25 * d)
    keep &= cKDTree(layer).query(lat, k=1)[0] > 0.8 * d
    x = np.vstack([layer, lat[keep]])
    x0, y0, x1, y1 = poly.bounds
    span = max(x1 - x0, y1 - y0)

    def tess(x):
        return tess_bounded(x, poly, boundary, span, 16 * d)

    return voronoi_packing(x, np.full(len(x), d), tess, poly.area, d, None, f"{kind}-fitted")


def make_packing(scene) -> Packing:
    """The packing the scene's ``[dem]`` settings ask for."""
    s = scene.dem
    d = scene.dem_spacing
    if s.packing == "random":
        return random_packing(scene.geometry, d, s.dispersion, s.seed)
    if s.packing.endswith("-fitted"):
        return fitted_lattice(scene.geometry, s.packing[:-len("-fitted")], d, interface_lines(scene, d))
    return lattice_packing(scene.geometry, s.packing, d)


# Unit vectors to the lattice neighbours (hex rows run along x).
LATTICE_DIRECTIONS = {
    "hex": np.array([[math.cos(a), math.sin(a)] for a in np.arange(6) * math.pi / 3]),
    "square": np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
}


def part_elements(packing: Packing, shape, tol: float = 0.6) -> dict:
    """Elements lying on each named boundary part of ``shape``: ``{part name: element indices}``.

    A surface element lies on part P when its centre is within ``tol * d`` of P or, on a hex or
    square lattice, when one of its missing lattice neighbours is cut off by P (the link from the
    centre to the neighbour's site, which lies outside the shape, leaves the shape through P).
    The second rule is what a fixed tolerance misses: a lattice anchored at the bounding box's
    lower-left corner can end up to one hex row spacing ``sqrt(3)/2 d`` below the top edge and a
    row's last element up to ``d`` short of the right edge, so with ``tol = 0.6`` a part could get
    no element at all (``examples/uniaxial.toml``: top row 0.637 d below the top at d = 0.02 m,
    0.849 d at 0.015 m; at 0.015 m only 39 of the 77 rows reached the right edge, the odd rows
    ending 0.833 d short). Elements on a corner
    belong to both parts. Random packings use the distance rule on their clipped cells.
    """
    if shape.periodic:
        return {}
    x, d = packing.x, packing.d
    surface = packing.surface()
    names = list(shape.parts)
    near = np.column_stack([surface & (shape.parts[n].distance(x) <= tol * d) for n in names]) \
        if names else np.zeros((packing.n, 0), bool)
    dirs = LATTICE_DIRECTIONS.get(packing.kind)
    if dirs is not None and names:
        el = np.flatnonzero(surface)
        a = np.repeat(x[el], len(dirs), axis=0)
        step = np.tile(dirs, (len(el), 1)) * np.repeat(d[el], len(dirs))[:, None]
        owner = np.repeat(el, len(dirs))
        cut = ~shape.contains(a + step, tol=1e-9 * np.repeat(d[el], len(dirs)).min())
        a, step, owner = a[cut], step[cut], owner[cut]
        lo, hi = np.zeros(len(a)), np.ones(len(a))
        inside = shape.contains(a, tol=1e-9 * (d.min()))
        a, step, owner, lo, hi = a[inside], step[inside], owner[inside], lo[inside], hi[inside]
        for _ in range(40):                       # bisection for where the link leaves the shape
            mid = 0.5 * (lo + hi)
            ok = shape.contains(a + mid[:, None] * step)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        k, _ = shape.nearest_part(a + hi[:, None] * step)
        near[owner, k] = True
    return {n: np.flatnonzero(near[:, j]) for j, n in enumerate(names)}
