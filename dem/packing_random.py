"""Random packings: Voronoi tessellation of a dense random disc packing.

:func:`random_packing` builds a :class:`~dem.packing_base.Packing` (``kind="random"``) in four steps.

1. **Points.** Random sequential addition (RSA) of non-overlapping discs (a numba kernel on a
   bucket grid, O(1) per trial) with diameters drawn uniformly in ``d*[1-dispersion,
   1+dispersion]`` from ``np.random.default_rng(seed)``. The discs are added with their
   diameters scaled by ``ALPHA = 0.7425`` until the discs "claim" the domain, i.e. until
   ``sum sqrt(3)/2 d_k^2`` reaches the generation area: the number density is then that of hex
   lattices of the drawn sizes (mean cell area ``sqrt(3)/2 <d_k^2>``) and the scaled discs cover
   50 % of the area, safely below the RSA jamming limit (~54.7 %) so the addition ends after a
   bounded number of trials. For bounded shapes the discs are added in the bounding box and the
   centres kept that lie inside the (polygonised) domain at least ``ALPHA*d_k/4`` from its edge.
2. **Relaxation.** ``lloyd`` (default 2) Lloyd passes move every centre to the centroid of its
   (clipped) Voronoi cell (a centroid outside a non-convex domain keeps the old centre). Raw
   RSA cells have centres as close as 0.74 d (scaled contact) or closer (small discs), many
   short faces and a wide area spread. Measured on a 30 d x 30 d periodic cell, dispersion 0.2,
   seed 0, passes 0 -> 2: smallest centre distance 0.62 -> 0.69 d, mean nearest-neighbour
   distance 0.80 -> 0.87 d, faces shorter than 0.05 d 2.5 % -> 1.6 %, cell-area CV 0.16 ->
   0.11, mean ``geometric_identity_error`` 0.134 -> 0.089; bounded shapes: the surface layer
   moves ~d/2 inside the boundary. Two passes keep the packing disordered and the size
   dispersion visible (more passes drive the cells towards a uniform hexagonal CVT); each pass
   costs one tessellation. ``lloyd=0`` gives the raw RSA tessellation.
3. **Tessellation** with :class:`scipy.spatial.Voronoi`. Bounded shapes: a far ring of dummy
   generators makes every real cell finite; cells are clipped to ``shape.to_shapely(d/8)``
   (only cells whose circumscribed disc about the centre reaches the boundary go through
   shapely, against the piece of the polygon near them); faces are clipped likewise and
   ``S`` is the length inside the domain. Periodic cells: the images of the points in the 3x3
   tiling that lie within a margin of the cell are tessellated together with the points and
   the central cells kept (margin grown to the full 3x3 tiling if the cell areas do not add
   up to ``width*height``). A bond across the boundary
   gets the integer image ``shift`` of j relative to i (``x[j] + shift*cell - x[i]``).
4. **Bonds**: every pair of Voronoi neighbours whose shared face has length ``S > 1e-6 d``
   inside the domain; ``qi = qj = r/2`` (the face is the perpendicular bisector). Cell area is
   the clipped cell area and ``d_i = sqrt(4 area/pi)``. Elements left with fewer than 3 bonds
   (a centre in a sharp corner) are removed and the tessellation redone, so their area goes to
   their neighbours.

Of the :class:`Packing` fields, random packings also fill (after the Morton permutation)

* ``clipped`` (N,) bool: cells clipped by the domain boundary (``Packing.surface()``);
* ``face_offset`` (B, 2): face midpoint (length-weighted centroid of the clipped face) minus
  ``x[bi]``, so that ``sum_j S (c - x_i) (x) n = A_i I`` can be checked for interior cells;
* ``source_d`` (N,) the RSA disc diameter (unscaled) each element was grown from.

Checks (raise ``AssertionError``): the cell areas add up to the clipping polygon's area
(periodic: ``width*height``) to 1e-9 (periodic 1e-10) relative, every element has >= 3 bonds,
no duplicate bonds.
"""
from __future__ import annotations

import math

import numpy as np

from scene import SceneError

from .packing_base import Packing, assemble_packing

ALPHA = 0.7425          # RSA exclusion diameter / drawn diameter (50 % coverage at hex density)
HEX = math.sqrt(3) / 2  # hex cell area / spacing^2
_MIN_FACE = 1e-6        # faces shorter than this times d make no bond
_MAX_ROUNDS = 20        # rounds of removing elements with < 3 bonds before giving up

try:  # numba kernel for the addition; pure-Python fallback keeps the module importable
    from numba import njit
except ImportError:  # pragma: no cover
    def njit(*a, **k):
        return (lambda f: f) if not (a and callable(a[0])) else a[0]


# --------------------------------------------------------------------------- 1. RSA points
@njit(cache=True)
def _rsa_chunk(ux, uy, dia, x0, y0, W, H, periodic, nx, ny, head, nxt, px, py, pd, state,
               target, alpha, max_tries):
    """Place the discs ``dia`` in turn at the candidate positions (x0 + ux*W, y0 + uy*H): a
    position is taken when the scaled disc overlaps no placed disc; a disc that fails
    ``max_tries`` positions is dropped. ``state`` = [n placed, next position, next disc, tries
    of the current disc, dropped discs] (updated in place); returns the claimed area."""
    cap = px.shape[0]
    n, ip, idisc, tries, dropped = state[0], state[1], state[2], state[3], state[4]
    claimed = 0.0
    for k in range(n):
        claimed += 0.8660254037844386 * pd[k] * pd[k]
    while claimed < target and n < cap and ip < ux.shape[0] and idisc < dia.shape[0]:
        cx, cy, dt = x0 + ux[ip] * W, y0 + uy[ip] * H, dia[idisc]
        ci = min(int(ux[ip] * nx), nx - 1)
        cj = min(int(uy[ip] * ny), ny - 1)
        ip += 1
        ok = True
        for di in range(-1, 2):
            if not ok:
                break
            ii = ci + di
            if periodic:
                ii = ii % nx
            elif ii < 0 or ii >= nx:
                continue
            for dj in range(-1, 2):
                jj = cj + dj
                if periodic:
                    jj = jj % ny
                elif jj < 0 or jj >= ny:
                    continue
                k = head[jj * nx + ii]
                while k >= 0:
                    dx, dy = cx - px[k], cy - py[k]
                    if periodic:
                        dx -= W * np.floor(dx / W + 0.5)
                        dy -= H * np.floor(dy / H + 0.5)
                    rr = 0.5 * alpha * (dt + pd[k])
                    if dx * dx + dy * dy < rr * rr:
                        ok = False
                        break
                    k = nxt[k]
                if not ok:
                    break
        if ok:
            px[n], py[n], pd[n] = cx, cy, dt
            c = cj * nx + ci
            nxt[n] = head[c]
            head[c] = n
            n += 1
            claimed += 0.8660254037844386 * dt * dt
            idisc += 1
            tries = 0
        else:
            tries += 1
            if tries >= max_tries:
                idisc += 1
                tries = 0
                dropped += 1
    state[0], state[1], state[2], state[3], state[4] = n, ip, idisc, tries, dropped
    return claimed


def _rsa(rng, bbox, d, dispersion, periodic, max_tries=2000):
    """Random sequential addition in the box ``bbox`` until the discs claim its area. The
    diameters are drawn one per disc and each disc is retried at fresh random positions until
    it fits, so the placed sizes follow the drawn (uniform) distribution."""
    x0, y0, x1, y1 = bbox
    W, H = x1 - x0, y1 - y0
    target = W * H
    n_exp = target / (HEX * d * d * (1 + dispersion ** 2 / 3))
    cap = int(1.5 * n_exp) + 64
    dmax = d * (1 + dispersion)
    g = ALPHA * dmax  # bucket size >= the largest exclusion distance
    nx, ny = max(1, int(W / g)), max(1, int(H / g))
    head = np.full(nx * ny, -1, np.int64)
    nxt = np.full(cap, -1, np.int64)
    px, py, pd = np.empty(cap), np.empty(cap), np.empty(cap)
    state = np.zeros(5, np.int64)
    chunk = max(1024, int(2 * n_exp))
    claimed = 0.0
    for _ in range(10000):
        dia = d * (1 - dispersion + 2 * dispersion * rng.random(chunk))
        u = rng.random((2, 4 * chunk))
        state[1] = state[2] = 0
        claimed = _rsa_chunk(u[0], u[1], dia, float(x0), float(y0), float(W), float(H),
                             bool(periodic), nx, ny, head, nxt, px, py, pd, state, float(target),
                             ALPHA, int(max_tries))
        if claimed >= target or state[0] >= cap or state[4] > 0.01 * n_exp + 10:
            break
    n = int(state[0])
    return np.column_stack([px[:n], py[:n]]), pd[:n].copy()


# --------------------------------------------------------------------------- 3. tessellation
def _ridge_geometry(vor, real_cells):
    """Area and first moment of every generator's cell from the ridge triangles (the cell is
    convex and contains its generator). Only rows of ``real_cells`` are meaningful."""
    P = vor.points
    rp, rv = vor.ridge_points, np.asarray(vor.ridge_vertices)
    fin = np.all(rv >= 0, axis=1)
    rp, rv = rp[fin], rv[fin]
    v1, v2 = vor.vertices[rv[:, 0]], vor.vertices[rv[:, 1]]
    n = len(P)
    area = np.zeros(n)
    mom = np.zeros((n, 2))
    rmax = np.zeros(n)
    for side in (0, 1):
        g = rp[:, side]
        xg = P[g]
        a = 0.5 * np.abs((v1[:, 0] - xg[:, 0]) * (v2[:, 1] - xg[:, 1])
                         - (v1[:, 1] - xg[:, 1]) * (v2[:, 0] - xg[:, 0]))
        area += np.bincount(g, a, minlength=n)
        c = (xg + v1 + v2) / 3.0
        mom[:, 0] += np.bincount(g, a * c[:, 0], minlength=n)
        mom[:, 1] += np.bincount(g, a * c[:, 1], minlength=n)
        rr = np.maximum(np.linalg.norm(v1 - xg, axis=1), np.linalg.norm(v2 - xg, axis=1))
        np.maximum.at(rmax, g, rr)
    return area[real_cells], mom[real_cells], rmax[real_cells], rp, v1, v2


def _tess_periodic(x, cell, margin):
    from scipy.spatial import Voronoi

    n = len(x)
    W, H = cell
    shifts = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if (a, b) != (0, 0)])
    pts, orig, sh = [x], [np.arange(n)], [np.zeros((n, 2), int)]
    for s in shifts:
        y = x + s * cell
        keep = ((y[:, 0] > -margin) & (y[:, 0] < W + margin)
                & (y[:, 1] > -margin) & (y[:, 1] < H + margin))
        pts.append(y[keep]), orig.append(np.nonzero(keep)[0]), sh.append(np.tile(s, (keep.sum(), 1)))
    P, orig, sh = np.vstack(pts), np.concatenate(orig), np.vstack(sh)
    vor = Voronoi(P)
    area, mom, _, rp, v1, v2 = _ridge_geometry(vor, np.arange(n))
    # bonds: ridges with a central end a; the other end b may be an image
    a, b = rp[:, 0], rp[:, 1]
    flip = a >= n  # put the central end first
    a, b = np.where(flip, b, a), np.where(flip, a, b)
    ok = a < n
    a, b, v1, v2 = a[ok], b[ok], v1[ok], v2[ok]
    i, j, s = a, orig[b], sh[b]
    keep = (b < n) | (i < j)  # a boundary face appears twice: (i, j + s) and (j, i - s)
    if np.any((b >= n) & (i == j)):
        raise SceneError("the periodic cell is too small for the spacing: an element touches its "
                         "own image", "dem.spacing")
    i, j, s, v1, v2 = i[keep], j[keep], s[keep], v1[keep], v2[keep]
    S = np.linalg.norm(v2 - v1, axis=1)
    off = 0.5 * (v1 + v2) - x[i]
    return dict(area=area, centroid=mom / area[:, None], clipped=np.zeros(n, bool),
                i=i, j=j, shift=s, S=S, off=off)


def _clip(geoms, poly, tile):
    """``geoms & poly`` element-wise, exactly, but fast for a finely polygonised ``poly``: the
    geometries are first cut to the domain's bounding box, then grouped by tiles of size
    ``tile`` and each group intersected with the piece of ``poly`` inside the group's bounds."""
    import shapely

    x0, y0, x1, y1 = poly.bounds
    pad = 1e-6 * max(x1 - x0, y1 - y0)
    geoms = shapely.intersection(geoms, shapely.box(x0 - pad, y0 - pad, x1 + pad, y1 + pad))
    out = np.empty(len(geoms), dtype=object)
    out[:] = shapely.intersection(geoms, shapely.Polygon())  # empty of the right kind
    b = shapely.bounds(geoms)
    ok = np.isfinite(b).all(axis=1)
    if not np.any(ok):
        return out
    idx = np.nonzero(ok)[0]
    key = np.floor(np.column_stack([(b[idx, 0] + b[idx, 2]) / 2 - x0,
                                    (b[idx, 1] + b[idx, 3]) / 2 - y0]) / tile).astype(np.int64)
    _, grp = np.unique(key, axis=0, return_inverse=True)
    grp = grp.ravel()
    order = np.argsort(grp, kind="stable")
    cuts = np.flatnonzero(np.diff(grp[order])) + 1
    for g in np.split(idx[order], cuts):
        bb = b[g]
        box = shapely.box(bb[:, 0].min() - pad, bb[:, 1].min() - pad,
                          bb[:, 2].max() + pad, bb[:, 3].max() + pad)
        out[g] = shapely.intersection(geoms[g], shapely.intersection(poly, box))
    return out


def tess_bounded(x, poly, prep_boundary, span, tile):
    import shapely
    from scipy.spatial import Voronoi

    n = len(x)
    c = 0.5 * (x.min(axis=0) + x.max(axis=0))
    ang = np.arange(8) * (np.pi / 4)
    dummies = c + 4.0 * span * np.column_stack([np.cos(ang), np.sin(ang)])
    vor = Voronoi(np.vstack([x, dummies]))
    area, mom, rmax, rp, v1, v2 = _ridge_geometry(vor, np.arange(n))
    # cells whose circumscribed disc (about the centre) reaches the boundary may be clipped
    cand = np.nonzero(shapely.dwithin(prep_boundary, shapely.points(x), rmax * (1 + 1e-9)))[0]
    clipped = np.zeros(n, bool)
    cand_set = np.zeros(n, bool)
    cand_set[cand] = True
    if len(cand):
        polys = []
        for k in cand:
            reg = vor.regions[vor.point_region[k]]
            if -1 in reg or len(reg) < 3:
                raise AssertionError("random packing: a real Voronoi cell is unbounded")
            v = vor.vertices[reg]
            o = np.argsort(np.arctan2(v[:, 1] - x[k, 1], v[:, 0] - x[k, 0]))
            polys.append(shapely.Polygon(v[o]))
        cl = _clip(np.array(polys, dtype=object), poly, tile)
        ca = shapely.area(cl)
        was = area[cand]
        clipped[cand] = ca < was * (1 - 1e-12)
        area[cand] = ca
        mom[cand] = 0.0
        good = ca > 0
        if np.any(good):
            mom[cand[good]] = shapely.get_coordinates(shapely.centroid(cl[good])) * ca[good, None]
    # bonds: ridges between real points
    a, b = rp[:, 0], rp[:, 1]
    ok = (a < n) & (b < n)
    a, b, v1, v2 = a[ok], b[ok], v1[ok], v2[ok]
    S = np.linalg.norm(v2 - v1, axis=1)
    mid = 0.5 * (v1 + v2)
    cut = cand_set[a] | cand_set[b]
    if np.any(cut):
        segs = shapely.linestrings(np.stack([v1[cut], v2[cut]], axis=1))
        inter = _clip(segs, poly, tile)
        L = shapely.length(inter)
        m = np.zeros((len(L), 2))
        nz = L > 0
        if np.any(nz):
            m[nz] = shapely.get_coordinates(shapely.centroid(inter[nz]))
        S[cut], mid[cut] = L, m
    i, j = np.minimum(a, b), np.maximum(a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        cen = mom / area[:, None]
    return dict(area=area, centroid=cen, clipped=clipped, i=i, j=j,
                shift=np.zeros((len(i), 2), int), S=S, off=mid - x[i])


# --------------------------------------------------------------------------- API
def random_packing(shape, d: float, dispersion: float = 0.2, seed: int = 0, *, lloyd: int = 2) -> Packing:
    """A Voronoi packing of a dense random disc packing filling ``shape`` (see module doc).

    ``d``: mean disc diameter (spacing), ``dispersion`` in [0, 0.9]: the drawn diameters are
    uniform in ``d*[1-dispersion, 1+dispersion]``; ``seed``: seed of ``np.random.default_rng``;
    ``lloyd``: number of Lloyd relaxation passes (0 keeps the raw RSA centres).
    """
    if isinstance(d, bool) or not isinstance(d, (int, float, np.floating)) \
            or not (d > 0 and math.isfinite(d)):
        raise SceneError(f"spacing must be a finite number > 0, got {d!r}", "dem.spacing")
    if isinstance(dispersion, bool) or not isinstance(dispersion, (int, float, np.floating)) \
            or not (0.0 <= dispersion <= 0.9):
        raise SceneError(f"dispersion must be in [0, 0.9], got {dispersion!r}", "dem.dispersion")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SceneError(f"seed must be an integer >= 0, got {seed!r}", "dem.seed")
    if isinstance(lloyd, bool) or not isinstance(lloyd, (int, np.integer)) or lloyd < 0:
        raise ValueError(f"lloyd must be an integer >= 0, got {lloyd!r}")
    d, dispersion = float(d), float(dispersion)
    rng = np.random.default_rng(seed)
    dmax = d * (1 + dispersion)

    if shape.periodic:
        W, H = float(shape.width), float(shape.height)
        if min(W, H) < 3 * dmax:
            raise SceneError(f"the periodic cell {W:g} x {H:g} m is too small for spacing {d:g} m "
                             f"(needs at least 3*d*(1+dispersion) = {3 * dmax:g} m)", "dem.spacing")
        cell = np.array([W, H])
        x, src = _rsa(rng, (0.0, 0.0, W, H), d, dispersion, True)
        margin = [min(4 * dmax, max(W, H))]

        def tess(x):
            t = _tess_periodic(x, cell, margin[0])
            if abs(t["area"].sum() - W * H) > 1e-10 * W * H and margin[0] < max(W, H):
                margin[0] = max(W, H)  # full 3x3 tiling
                t = _tess_periodic(x, cell, margin[0])
            return t

        def relax(x, t):
            return np.mod(t["centroid"], cell)

        ref_area = W * H
    else:
        import shapely

        if shape.area <= 0:
            raise SceneError("the geometry has no area", "geometry")
        poly = shape.to_shapely(d / 8)
        shapely.prepare(poly)
        boundary = poly.boundary
        shapely.prepare(boundary)
        x0, y0, x1, y1 = poly.bounds
        pad = 0.5 * dmax
        x, src = _rsa(rng, (x0 - pad, y0 - pad, x1 + pad, y1 + pad), d, dispersion, False)
        inside = shapely.contains_xy(poly, x[:, 0], x[:, 1])
        inside &= ~shapely.dwithin(boundary, shapely.points(x), 0.25 * ALPHA * src)
        x, src = x[inside], src[inside]
        if len(x) < 3:
            raise SceneError(f"spacing {d:g} m is too large: fewer than 3 elements fit in the geometry",
                             "dem.spacing")
        span = max(x1 - x0, y1 - y0)

        def tess(x):
            return tess_bounded(x, poly, boundary, span, 16 * dmax)

        def relax(x, t):
            c = t["centroid"]
            ok = np.isfinite(c).all(axis=1)
            ok[ok] = shapely.contains_xy(poly, c[ok, 0], c[ok, 1])
            return np.where(ok[:, None], c, x)

        ref_area = poly.area

    for _ in range(int(lloyd)):
        x = relax(x, tess(x))

    return voronoi_packing(x, src, tess, ref_area, d, cell if shape.periodic else None, "random")


def voronoi_packing(x, src, tess, ref_area, d, cell=None, kind="random") -> Packing:
    """The :class:`Packing` of the Voronoi cells of the generators ``x`` (``tess(x)``: the
    tessellation, clipped or periodic; ``ref_area`` what the cell areas must add up to): drops
    the elements left with fewer than 3 bonds (re-tessellating), checks the areas, assembles and
    fills the random-packing extras (``clipped``, ``face_offset``, ``source_d`` = ``src``)."""
    periodic = cell is not None
    for rnd in range(_MAX_ROUNDS + 1):  # drop under-coordinated elements (corners) and re-tessellate
        t = tess(x)
        good = t["S"] > _MIN_FACE * d
        coord = np.bincount(t["i"][good], minlength=len(x)) + np.bincount(t["j"][good], minlength=len(x))
        bad = (coord < 3) | (t["area"] <= 0)
        if not np.any(bad):
            break
        if rnd == _MAX_ROUNDS or len(x) - bad.sum() < 3:
            k = int(np.argmax(bad))
            raise SceneError(f"spacing {d:g} m is too large for the thin parts or sharp corners of the "
                             f"geometry: the element at ({x[k, 0]:.4g}, {x[k, 1]:.4g}) keeps only "
                             f"{coord[k]} bonds (at least 3 elements must fit across every part)",
                             "dem.spacing")
        x, src = x[~bad], src[~bad]
    area = t["area"]
    if abs(area.sum() - ref_area) > (1e-10 if periodic else 1e-9) * ref_area:
        raise AssertionError(f"random packing: cell areas add up to {area.sum():.15g}, "
                             f"domain area {ref_area:.15g}")
    i, j, s, S, off = t["i"][good], t["j"][good], t["shift"][good], t["S"][good], t["off"][good]
    dx = x[j] - x[i] + (s * cell if cell is not None else 0.0)
    r = np.linalg.norm(dx, axis=1)
    q = np.vstack([0.5 * r, 0.5 * r])
    dd = np.sqrt(4 * area / math.pi)

    p = assemble_packing(x, dd, area, np.column_stack([i, j]), S, q, kind, cell=cell, shift=s)

    # carry the per-element / per-bond extras through assemble_packing's permutations
    perm = _match_rows(x, p.x)                       # p.x = x[perm]
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    a, b = inv[i], inv[j]
    swap = a > b
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    s2 = np.where(swap[:, None], -s, s)
    off2 = np.where(swap[:, None], off - dx, off)    # c - x_b = (c - x_a) - (x_b' - x_a)
    bperm = _match_rows(np.column_stack([a, b, s2]), np.column_stack([p.bi, p.bj, p.shift]))
    p.clipped = t["clipped"][perm].copy()
    p.face_offset = off2[bperm]
    p.source_d = src[perm].copy()

    key = np.column_stack([p.bi, p.bj, p.shift]).astype(np.int64)
    if len(np.unique(key, axis=0)) != len(key):
        raise AssertionError("random packing: duplicate bonds")
    if p.coordination().min() < 3:
        raise AssertionError("random packing: an element has fewer than 3 bonds")
    return p


def _match_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Index ``k`` with ``b == a[k]`` row by row (rows of ``a`` unique, ``b`` a permutation)."""
    a = np.asarray(a).reshape(len(a), -1)
    b = np.asarray(b).reshape(len(b), -1)
    oa = np.lexsort(a.T[::-1])
    ob = np.lexsort(b.T[::-1])
    k = np.empty(len(b), np.int64)
    k[ob] = oa
    if not np.array_equal(a[k], b):
        raise AssertionError("random packing: lost track of the element/bond order")
    return k


def periodic_voronoi_packing(x, cell) -> Packing:
    """The Voronoi packing of given centres ``x`` in a periodic cell ``cell = (W, H)``
    (for hand-made configurations, e.g. a size contrast between neighbours)."""
    x = np.mod(np.asarray(x, float), cell)
    cell = np.asarray(cell, float)
    t = _tess_periodic(x, cell, float(max(cell)))
    good = t["S"] > _MIN_FACE * float(np.sqrt(np.mean(t["area"])))
    i, j, s, S = t["i"][good], t["j"][good], t["shift"][good], t["S"][good]
    r = np.linalg.norm(x[j] - x[i] + s * cell, axis=1)
    q = np.vstack([0.5 * r, 0.5 * r])
    area = t["area"]
    return assemble_packing(x, np.sqrt(4 * area / math.pi), area, np.column_stack([i, j]), S, q, "random",
                   cell=cell, shift=s)
