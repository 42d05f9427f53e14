"""Geometry: shapes, their named boundary parts and the regions that carry materials.

Shapes: :class:`Rectangle`, :class:`Disc`, :class:`Annulus` (optionally a sector),
:class:`PlateWithHole` (optionally the quarter model), :class:`Polygon` (with holes) and
:class:`PeriodicCell` (for homogeneous tests). Each shape knows

* ``contains(xy)``: a vectorised inside test (boundary points count as inside);
* ``parts``: named boundary curves (:class:`Segment` or :class:`Arc`), each with ``distance``,
  ``outward_normal`` (outward from the body) and ``sample`` for meshing;
* ``loops(h)``: closed boundary loops (outer first, then holes) as point arrays with the part
  name of every segment, which the FEM mesher consumes;
* ``area`` and ``bbox``.

Lengths are metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import SceneError, check_number, check_point


# --------------------------------------------------------------------------- boundary curves
@dataclass(frozen=True)
class Segment:
    """Straight boundary piece from ``p0`` to ``p1``; the body lies to its left."""

    p0: tuple
    p1: tuple

    @property
    def length(self):
        return math.dist(self.p0, self.p1)

    def _proj(self, xy):
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        a, b = np.asarray(self.p0), np.asarray(self.p1)
        ab = b - a
        t = np.clip(((xy - a) @ ab) / (ab @ ab), 0.0, 1.0)
        return a + t[:, None] * ab

    def distance(self, xy):
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        return np.linalg.norm(xy - self._proj(xy), axis=1)

    def arclength(self, xy):
        """Distance along the segment from p0 of each point's projection."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        return np.linalg.norm(self._proj(xy) - np.asarray(self.p0), axis=1)

    def outward_normal(self, xy):
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        a, b = np.asarray(self.p0), np.asarray(self.p1)
        t = (b - a) / np.linalg.norm(b - a)
        n = np.array([t[1], -t[0]])  # right of the direction of travel = outside
        return np.tile(n, (len(xy), 1))

    def sample(self, h):
        n = max(1, int(math.ceil(self.length / h)))
        s = np.linspace(0.0, 1.0, n + 1)
        return np.asarray(self.p0) + s[:, None] * (np.asarray(self.p1) - np.asarray(self.p0))


@dataclass(frozen=True)
class Arc:
    """Circular boundary piece, centre ``c``, radius ``r``, from angle ``a0`` to ``a1`` (radians,
    counter-clockwise when a1 > a0). ``hole=True`` means the body lies outside the circle."""

    c: tuple
    r: float
    a0: float
    a1: float
    hole: bool = False

    @property
    def full(self):
        return abs(abs(self.a1 - self.a0) - 2 * math.pi) < 1e-12

    @property
    def length(self):
        return self.r * abs(self.a1 - self.a0)

    def distance(self, xy):
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        d = xy - np.asarray(self.c)
        rr = np.linalg.norm(d, axis=1)
        if self.full:
            return np.abs(rr - self.r)
        ang = np.arctan2(d[:, 1], d[:, 0])
        lo, hi = min(self.a0, self.a1), max(self.a0, self.a1)
        ang = lo + np.mod(ang - lo, 2 * math.pi)
        on = ang <= hi + 1e-12
        e0 = np.asarray(self.c) + self.r * np.array([math.cos(lo), math.sin(lo)])
        e1 = np.asarray(self.c) + self.r * np.array([math.cos(hi), math.sin(hi)])
        dend = np.minimum(np.linalg.norm(xy - e0, axis=1), np.linalg.norm(xy - e1, axis=1))
        return np.where(on, np.abs(rr - self.r), dend)

    def arclength(self, xy):
        """Distance along the arc from angle a0 of each point's angular projection (clipped)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        d = xy - np.asarray(self.c)
        ang = np.arctan2(d[:, 1], d[:, 0])
        sgn = 1.0 if self.a1 >= self.a0 else -1.0
        off = np.mod(sgn * (ang - self.a0), 2 * math.pi)
        span = abs(self.a1 - self.a0)
        if not self.full:  # points beyond the end snap to the nearer end
            off = np.where(off > 0.5 * (span + 2 * math.pi), 0.0, np.minimum(off, span))
        return self.r * off

    def outward_normal(self, xy):
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        d = xy - np.asarray(self.c)
        n = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
        return -n if self.hole else n

    def sample(self, h):
        n = max(3 if not self.full else 8, int(math.ceil(self.length / h)))
        a = np.linspace(self.a0, self.a1, n + 1)
        return np.asarray(self.c) + self.r * np.column_stack([np.cos(a), np.sin(a)])


# --------------------------------------------------------------------------- shapes
class Shape:
    """Base class of the shapes."""

    kind = "shape"
    periodic = False

    @property
    def parts(self) -> dict:
        raise NotImplementedError

    def contains(self, xy, tol: float = 0.0):
        raise NotImplementedError

    @property
    def area(self) -> float:
        raise NotImplementedError

    @property
    def bbox(self) -> tuple:
        raise NotImplementedError

    def loop_parts(self) -> list[list[str]]:
        """Part names of each closed loop, in order (outer loop first, then holes)."""
        raise NotImplementedError

    def loops(self, h: float) -> list[tuple[np.ndarray, list[str]]]:
        """Closed boundary loops sampled at spacing ``h``: (points, part name of each segment)."""
        out = []
        for names in self.loop_parts():
            pts, tags = [], []
            for name in names:
                s = self.parts[name].sample(h)
                pts.append(s[:-1])
                tags += [name] * (len(s) - 1)
            out.append((np.vstack(pts), tags))
        return out

    def nearest_part(self, xy):
        """Index into ``list(parts)`` of the nearest part and the distance to it, per point."""
        names = list(self.parts)
        d = np.column_stack([self.parts[n].distance(xy) for n in names])
        k = np.argmin(d, axis=1)
        return k, d[np.arange(len(k)), k]

    def to_shapely(self, h: float | None = None):
        import shapely

        h = h or 1e-3 * math.sqrt(self.area)
        loops = self.loops(h)
        return shapely.Polygon(loops[0][0], [lp[0] for lp in loops[1:]])


@dataclass(frozen=True)
class Rectangle(Shape):
    x0: float
    y0: float
    x1: float
    y1: float
    kind = "rectangle"

    def __post_init__(self):
        if not (self.x1 > self.x0 and self.y1 > self.y0):
            raise SceneError(f"rectangle needs x1 > x0 and y1 > y0, got {self.x0:g}..{self.x1:g}, "
                             f"{self.y0:g}..{self.y1:g}", "geometry")

    @property
    def parts(self):
        a, b, c, d = (self.x0, self.y0), (self.x1, self.y0), (self.x1, self.y1), (self.x0, self.y1)
        return {"bottom": Segment(a, b), "right": Segment(b, c), "top": Segment(c, d), "left": Segment(d, a)}

    def loop_parts(self):
        return [["bottom", "right", "top", "left"]]

    def contains(self, xy, tol=0.0):
        xy = np.atleast_2d(xy)
        return ((xy[:, 0] >= self.x0 - tol) & (xy[:, 0] <= self.x1 + tol)
                & (xy[:, 1] >= self.y0 - tol) & (xy[:, 1] <= self.y1 + tol))

    @property
    def area(self):
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    @property
    def bbox(self):
        return (self.x0, self.y0, self.x1, self.y1)


@dataclass(frozen=True)
class Disc(Shape):
    """A disc. Its boundary is one part, ``outer``, unless ``arcs`` names its pieces: a list of
    ``(name, t0, t1)`` (degrees, counter-clockwise) that follow each other (each starts where the
    one before ends) and go once round (the last ends at the first's t0 + 360), e.g. loading strips
    and free arcs for a Brazilian test."""

    center: tuple
    radius: float
    arcs: tuple = ()
    kind = "disc"

    def __post_init__(self):
        check_number(self.radius, "geometry.radius", lo=0.0)
        if not self.arcs:
            return
        names = [a[0] for a in self.arcs]
        for k, (name, t0, t1) in enumerate(self.arcs):
            if name in names[:k]:
                raise SceneError(f"arc name {name!r} is used twice", f"geometry.arcs[{k}][0]")
            if not t1 > t0:
                raise SceneError(f"arc {name!r} goes from {t0:g} to {t1:g} degrees: t1 must exceed t0",
                                 f"geometry.arcs[{k}][2]")
            if k and abs(t0 - self.arcs[k - 1][2]) > 1e-9:
                raise SceneError(f"arc {name!r} starts at {t0:g} degrees, where the one before ends at "
                                 f"{self.arcs[k - 1][2]:g}: the arcs must follow each other", f"geometry.arcs[{k}][1]")
        end, start = self.arcs[-1][2], self.arcs[0][1]
        if abs(end - start - 360.0) > 1e-9:
            raise SceneError(f"the arcs end at {end:g} degrees: they must go once round, to {start + 360.0:g} "
                             f"(the first's start + 360)", f"geometry.arcs[{len(self.arcs) - 1}][2]")

    @property
    def parts(self):
        if not self.arcs:
            return {"outer": Arc(self.center, self.radius, 0.0, 2 * math.pi)}
        return {name: Arc(self.center, self.radius, math.radians(t0), math.radians(t1))
                for name, t0, t1 in self.arcs}

    def loop_parts(self):
        return [[a[0] for a in self.arcs] or ["outer"]]

    def contains(self, xy, tol=0.0):
        xy = np.atleast_2d(xy)
        return np.linalg.norm(xy - np.asarray(self.center), axis=1) <= self.radius + tol

    @property
    def area(self):
        return math.pi * self.radius ** 2

    @property
    def bbox(self):
        cx, cy = self.center
        return (cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius)


@dataclass(frozen=True)
class Annulus(Shape):
    """Ring a <= r <= b; with ``theta = (t0, t1)`` in degrees, the sector t0 <= angle <= t1 whose
    straight edges are the parts ``start`` (angle t0) and ``end`` (angle t1)."""

    center: tuple
    inner_radius: float
    outer_radius: float
    theta: tuple = (0.0, 360.0)
    kind = "annulus"

    def __post_init__(self):
        a = check_number(self.inner_radius, "geometry.inner_radius", lo=0.0)
        check_number(self.outer_radius, "geometry.outer_radius", lo=a,
                     allowed=f"> inner_radius ({a:g})")
        t0, t1 = self.theta
        if not (0.0 < t1 - t0 <= 360.0):
            raise SceneError(f"theta = {list(self.theta)} must satisfy 0 < t1 - t0 <= 360", "geometry.theta")

    @property
    def sector(self):
        return self.theta[1] - self.theta[0] < 360.0

    @property
    def parts(self):
        t0, t1 = (math.radians(t) for t in self.theta)
        a, b, c = self.inner_radius, self.outer_radius, np.asarray(self.center)
        p = {"outer": Arc(tuple(c), b, t0, t1), "inner": Arc(tuple(c), a, t1, t0, hole=True)}
        if self.sector:
            u0, u1 = np.array([math.cos(t0), math.sin(t0)]), np.array([math.cos(t1), math.sin(t1)])
            p["end"] = Segment(tuple(c + b * u1), tuple(c + a * u1))
            p["start"] = Segment(tuple(c + a * u0), tuple(c + b * u0))
        return p

    def loop_parts(self):
        if self.sector:
            return [["start", "outer", "end", "inner"]]
        return [["outer"], ["inner"]]

    def contains(self, xy, tol=0.0):
        xy = np.atleast_2d(xy)
        d = xy - np.asarray(self.center)
        r = np.linalg.norm(d, axis=1)
        ok = (r >= self.inner_radius - tol) & (r <= self.outer_radius + tol)
        if self.sector:
            t0, t1 = (math.radians(t) for t in self.theta)
            ang = t0 + np.mod(np.arctan2(d[:, 1], d[:, 0]) - t0, 2 * math.pi)
            # distance to the straight edges, to accept points within tol of them
            ang_tol = tol / np.maximum(r, 1e-300)
            ok &= (ang <= t1 + ang_tol) | (ang >= t0 + 2 * math.pi - ang_tol)
        return ok

    @property
    def area(self):
        return math.pi * (self.outer_radius ** 2 - self.inner_radius ** 2) * (self.theta[1] - self.theta[0]) / 360.0

    @property
    def bbox(self):
        pts = np.vstack([p.sample(self.outer_radius / 64) for p in self.parts.values()])
        return (*pts.min(axis=0), *pts.max(axis=0))


@dataclass(frozen=True)
class PlateWithHole(Shape):
    """Rectangle ``width`` x ``height`` centred on ``center`` with a circular hole of ``radius``.

    ``quarter=True`` keeps the quadrant x >= cx, y >= cy (symmetry edges ``left`` and ``bottom``).
    """

    width: float
    height: float
    radius: float
    center: tuple = (0.0, 0.0)
    quarter: bool = False
    kind = "plate_with_hole"

    def __post_init__(self):
        w = check_number(self.width, "geometry.width", lo=0.0)
        h = check_number(self.height, "geometry.height", lo=0.0)
        check_number(self.radius, "geometry.radius", lo=0.0, hi=min(w, h) / 2,
                     allowed=f"0 < radius < min(width, height)/2 = {min(w, h) / 2:g}")

    @property
    def parts(self):
        cx, cy = self.center
        w2, h2, r = self.width / 2, self.height / 2, self.radius
        if self.quarter:
            return {"bottom": Segment((cx + r, cy), (cx + w2, cy)),
                    "right": Segment((cx + w2, cy), (cx + w2, cy + h2)),
                    "top": Segment((cx + w2, cy + h2), (cx, cy + h2)),
                    "left": Segment((cx, cy + h2), (cx, cy + r)),
                    "hole": Arc((cx, cy), r, math.pi / 2, 0.0, hole=True)}
        return {"bottom": Segment((cx - w2, cy - h2), (cx + w2, cy - h2)),
                "right": Segment((cx + w2, cy - h2), (cx + w2, cy + h2)),
                "top": Segment((cx + w2, cy + h2), (cx - w2, cy + h2)),
                "left": Segment((cx - w2, cy + h2), (cx - w2, cy - h2)),
                "hole": Arc((cx, cy), r, 2 * math.pi, 0.0, hole=True)}

    def loop_parts(self):
        if self.quarter:
            return [["bottom", "right", "top", "left", "hole"]]
        return [["bottom", "right", "top", "left"], ["hole"]]

    def contains(self, xy, tol=0.0):
        xy = np.atleast_2d(xy)
        cx, cy = self.center
        w2, h2 = self.width / 2, self.height / 2
        x0, y0 = (cx, cy) if self.quarter else (cx - w2, cy - h2)
        ok = ((xy[:, 0] >= x0 - tol) & (xy[:, 0] <= cx + w2 + tol)
              & (xy[:, 1] >= y0 - tol) & (xy[:, 1] <= cy + h2 + tol))
        return ok & (np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) >= self.radius - tol)

    @property
    def area(self):
        full = self.width * self.height - math.pi * self.radius ** 2
        return full / 4 if self.quarter else full

    @property
    def bbox(self):
        cx, cy = self.center
        w2, h2 = self.width / 2, self.height / 2
        return (cx, cy, cx + w2, cy + h2) if self.quarter else (cx - w2, cy - h2, cx + w2, cy + h2)


@dataclass(frozen=True)
class Polygon(Shape):
    """Polygon (counter-clockwise or not) with optional polygonal holes. Parts: ``edge<k>`` for
    the outer edges (edge k runs from vertex k to k+1) unless ``edge_names`` names them, and
    ``hole<m>`` for each hole's whole boundary."""

    vertices: tuple
    holes: tuple = ()
    edge_names: tuple = ()
    kind = "polygon"

    def __post_init__(self):
        import shapely

        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3 or not np.all(np.isfinite(v)):
            raise SceneError("polygon needs at least 3 finite [x, y] vertices", "geometry.vertices")
        if self.edge_names and len(self.edge_names) != len(v):
            raise SceneError(f"edge_names has {len(self.edge_names)} names for {len(v)} edges",
                             "geometry.edge_names")
        if len(set(self.edge_names)) != len(self.edge_names):
            raise SceneError("edge_names must be unique", "geometry.edge_names")
        outer = shapely.Polygon(v)
        if not outer.is_valid or outer.area <= 0:
            raise SceneError(f"polygon is not valid ({shapely.is_valid_reason(outer)})", "geometry.vertices")
        for m, h in enumerate(self.holes):
            if len(h) < 3 or not outer.contains(shapely.Polygon(h)):
                raise SceneError(f"hole {m} is not inside the outer polygon", f"geometry.holes[{m}]")
        poly = shapely.Polygon(v, [np.asarray(h, float) for h in self.holes])
        if not poly.is_valid or poly.area <= 0:
            raise SceneError(f"polygon is not valid ({shapely.is_valid_reason(poly)})", "geometry")

    def _ccw(self, pts, ccw=True):
        pts = np.asarray(pts, dtype=float)
        x, y = pts[:, 0], pts[:, 1]
        signed = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        return pts if (signed > 0) == ccw else pts[::-1]

    @property
    def parts(self):
        v = self._ccw(self.vertices)
        flipped = not np.array_equal(v, np.asarray(self.vertices, float))
        names = list(self.edge_names) or [f"edge{k}" for k in range(len(v))]
        p = {}
        n = len(v)
        for k in range(n):
            # keep user numbering: edge k of the input runs vertex k -> k+1
            if flipped:
                a, b = np.asarray(self.vertices, float)[(k + 1) % n], np.asarray(self.vertices, float)[k]
            else:
                a, b = v[k], v[(k + 1) % n]
            p[names[k]] = Segment(tuple(a), tuple(b))
        for m, h in enumerate(self.holes):
            p[f"hole{m}"] = _PolyLine(self._ccw(h, ccw=False))
        return p

    def loop_parts(self):
        names = list(self.parts)
        n = len(self.vertices)
        outer = names[:n]
        v = np.asarray(self.vertices, float)
        if not np.array_equal(self._ccw(v), v):
            outer = outer[::-1]
        return [outer] + [[f"hole{m}"] for m in range(len(self.holes))]

    def contains(self, xy, tol=0.0):
        import shapely

        xy = np.atleast_2d(xy)
        poly = shapely.Polygon(self.vertices, list(self.holes))
        if tol > 0:
            poly = poly.buffer(tol)
        return shapely.contains_xy(poly, xy[:, 0], xy[:, 1]) | shapely.intersects_xy(poly.boundary, xy[:, 0], xy[:, 1])

    @property
    def area(self):
        import shapely

        return shapely.Polygon(self.vertices, list(self.holes)).area

    @property
    def bbox(self):
        v = np.asarray(self.vertices, float)
        return (*v.min(axis=0), *v.max(axis=0))


@dataclass(frozen=True)
class _PolyLine:
    """A closed polygonal hole boundary (body outside)."""

    pts: np.ndarray = field(compare=False)

    def _segments(self):
        n = len(self.pts)
        return [Segment(tuple(self.pts[k]), tuple(self.pts[(k + 1) % n])) for k in range(n)]

    def distance(self, xy):
        return np.min(np.column_stack([s.distance(xy) for s in self._segments()]), axis=1)

    def outward_normal(self, xy):
        segs = self._segments()
        d = np.column_stack([s.distance(xy) for s in segs])
        k = np.argmin(d, axis=1)
        normals = np.array([s.outward_normal(np.zeros((1, 2)))[0] for s in segs])
        return normals[k]

    def arclength(self, xy):
        segs = self._segments()
        d = np.column_stack([s.distance(xy) for s in segs])
        k = np.argmin(d, axis=1)
        start = np.concatenate([[0.0], np.cumsum([s.length for s in segs])])[:-1]
        return np.array([start[kk] + segs[kk].arclength(p[None])[0] for kk, p in zip(k, np.atleast_2d(xy))])

    def sample(self, h):
        pts = [s.sample(h)[:-1] for s in self._segments()]
        return np.vstack(pts + [self.pts[:1]])

    @property
    def length(self):
        return sum(s.length for s in self._segments())


@dataclass(frozen=True)
class PeriodicCell(Shape):
    """A periodic rectangular cell [0, width] x [0, height], driven by a macroscopic strain."""

    width: float
    height: float
    kind = "periodic"
    periodic = True

    def __post_init__(self):
        check_number(self.width, "geometry.width", lo=0.0)
        check_number(self.height, "geometry.height", lo=0.0)

    @property
    def parts(self):
        return {}

    def loop_parts(self):
        return [[]]

    def loops(self, h):
        r = Rectangle(0.0, 0.0, self.width, self.height)
        return r.loops(h)

    def contains(self, xy, tol=0.0):
        return Rectangle(0.0, 0.0, self.width, self.height).contains(xy, tol)

    @property
    def area(self):
        return self.width * self.height

    @property
    def bbox(self):
        return (0.0, 0.0, self.width, self.height)


SHAPES = {"rectangle": Rectangle, "disc": Disc, "annulus": Annulus,
          "plate_with_hole": PlateWithHole, "polygon": Polygon, "periodic": PeriodicCell}


def make_shape(spec: dict, path: str = "geometry") -> Shape:
    """Build a shape from a scene-file table (``kind`` plus that shape's keys)."""
    if not isinstance(spec, dict):
        raise SceneError(f"expected a table, got {spec!r}", path)
    spec = dict(spec)
    kind = spec.pop("kind", None)
    keys = {
        "rectangle": {"x0": 0.0, "y0": 0.0, "x1": None, "y1": None},
        "disc": {"center": (0.0, 0.0), "radius": None, "arcs": ()},
        "annulus": {"center": (0.0, 0.0), "inner_radius": None, "outer_radius": None, "theta": (0.0, 360.0)},
        "plate_with_hole": {"width": None, "height": None, "radius": None, "center": (0.0, 0.0), "quarter": False},
        "polygon": {"vertices": None, "holes": (), "edge_names": ()},
        "periodic": {"width": None, "height": None},
    }
    if kind not in keys:
        raise SceneError(f"unknown or missing shape kind {kind!r}; allowed: {sorted(keys)}", f"{path}.kind")
    args = {}
    for key, default in keys[kind].items():
        if key in spec:
            val = spec.pop(key)
        elif default is None:
            raise SceneError(f"missing key for shape kind {kind!r}", f"{path}.{key}")
        else:
            val = default
        if key in ("center",):
            val = check_point(val, f"{path}.{key}")
        elif key == "theta":
            if not isinstance(val, (list, tuple)) or len(val) != 2:
                raise SceneError(f"expected [t0, t1] in degrees, got {val!r}", f"{path}.theta")
            val = (check_number(val[0], f"{path}.theta[0]"), check_number(val[1], f"{path}.theta[1]"))
        elif key == "arcs":
            if not isinstance(val, (list, tuple)):
                raise SceneError("expected a list of [name, t0, t1] (degrees)", f"{path}.arcs")
            arcs = []
            for k, a in enumerate(val):
                if not isinstance(a, (list, tuple)) or len(a) != 3 or not isinstance(a[0], str) or not a[0]:
                    raise SceneError(f"expected [name, t0, t1] (a name, then degrees), got {a!r}", f"{path}.arcs[{k}]")
                arcs.append((a[0], check_number(a[1], f"{path}.arcs[{k}][1]"),
                             check_number(a[2], f"{path}.arcs[{k}][2]")))
            val = tuple(arcs)
        elif key == "quarter":
            if not isinstance(val, bool):
                raise SceneError(f"expected true or false, got {val!r}", f"{path}.quarter")
        elif key == "vertices":
            if not isinstance(val, (list, tuple)):
                raise SceneError("expected a list of [x, y] points", f"{path}.vertices")
            val = tuple(check_point(p, f"{path}.vertices[{k}]") for k, p in enumerate(val))
        elif key == "holes":
            if not isinstance(val, (list, tuple)) or not all(isinstance(h, (list, tuple)) for h in val):
                raise SceneError("expected a list of holes, each a list of [x, y] points", f"{path}.holes")
            val = tuple(tuple(check_point(p, f"{path}.holes[{m}][{k}]") for k, p in enumerate(h))
                        for m, h in enumerate(val))
        elif key == "edge_names":
            if not isinstance(val, (list, tuple)):
                raise SceneError(f"expected a list of names, got {val!r}", f"{path}.edge_names")
            val = tuple(str(v) for v in val)
        else:
            val = check_number(val, f"{path}.{key}")
        args[key] = val
    if spec:
        k = sorted(spec)[0]
        raise SceneError(f"unknown key for shape kind {kind!r}; allowed: {sorted(keys[kind]) + ['kind']}",
                         f"{path}.{k}")
    try:
        return SHAPES[kind](**args)
    except SceneError as e:
        raise SceneError(str(e).split(": ", 1)[-1], e.path.replace("geometry", path, 1)) from None


@dataclass(frozen=True)
class Region:
    """A named sub-shape of the domain filled with material ``material`` (a material name)."""

    name: str
    shape: Shape
    material: str
