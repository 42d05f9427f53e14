"""The registry of verification cases and the helpers the case modules share (issue 10, item 7).

Case modules (:mod:`benchmarks.cases`, :mod:`benchmarks.cases_plastic`) import this module and
register their cases at their bottom with :func:`register`; this module imports no case module,
so there is no import circle. :mod:`benchmarks.cases` imports :mod:`benchmarks.cases_plastic`
at its bottom, so ``benchmarks.cases.CASES`` (the same dict as :data:`CASES`) holds every case
once :mod:`benchmarks.cases` is imported.

Tolerances map a metric name to ``(op, value)``:

- ``("<=", tol)``: a ceiling; ``--tolerance-scale s`` makes it ``s * tol``;
- ``(">=", floor)``: a floor (``floor > 0``); scaled to ``floor / s`` (``s = 0``: no value passes);
- ``("in", (lo, hi))``: a two-sided band; scaled about its midpoint, ``mid -+ s * (mid - lo)``
  (``s = 0``: the band shrinks to its midpoint).

``s > 1`` loosens every check, ``s < 1`` tightens it, ``s = 0`` breaks (nearly) all of them.
A case declares its tolerances per size: ``tolerances`` hold at ``quick`` and ``full`` (the
documented accuracy) and ``tiny_tolerances`` override them at ``tiny`` size (the test-suite's
coarse smoke runs, stated and reported like the others). ``ungated`` names, per size, metrics
whose tolerance does not apply at that size (an acceptance that only the ``full`` resolution is
meant to meet): they are still measured and reported, only not checked.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TRANSITS = 10.0  # on the measured Pareto front (docs/tradeoff): 40 transits cost 3x for the same error
EQ_TOL = 1e-6
K_LAYERS = 1  # interior metrics leave out the surface layer only (issue 12)
SIZES = ("tiny", "quick", "full")
OPS = ("<=", ">=", "in")
SCENES = Path(__file__).resolve().parent / "scenes"

CASES: dict = {}


# ----------------------------------------------------------------------------- progress
_phase_sink = {"on": False, "case": "", "t0": 0.0}


def set_progress(on: bool, case: str = "") -> None:
    """Turn the per-phase progress lines of the running case on or off (``verify`` turns them on)."""
    _phase_sink.update(on=bool(on), case=case, t0=time.perf_counter())


def phase(text: str) -> None:
    """One progress line on stderr (``      <case>: <text> (+12.3 s)``) when progress is on."""
    if _phase_sink["on"]:
        dt = time.perf_counter() - _phase_sink["t0"]
        print(f"      {_phase_sink['case']}: {text} (+{dt:.1f} s)", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- helpers
def _size(quick, size):
    if size is None:
        size = "quick" if quick else "full"
    if size not in SIZES:
        raise ValueError(f"size must be one of {SIZES}, got {size!r}")
    return size


def check_scale(tolerance_scale) -> float:
    """The tolerance scale as a float; a ValueError naming the value and the allowed range otherwise."""
    try:
        s = float(tolerance_scale)
    except (TypeError, ValueError):
        raise ValueError(f"tolerance_scale must be a number >= 0, got {tolerance_scale!r}") from None
    if not (math.isfinite(s) and s >= 0):
        raise ValueError(f"tolerance_scale must be a finite number >= 0, got {tolerance_scale!r}")
    return s


def scale_tolerance(op, value, s):
    """The tolerance ``(op, value)`` scaled by ``s`` (see the module docstring)."""
    if op == "<=":
        return float(value) * s
    if op == ">=":
        return float(value) / s if s > 0 else math.inf
    if op == "in":
        lo, hi = (float(v) for v in value)
        mid = 0.5 * (lo + hi)
        return [mid - s * (mid - lo), mid + s * (hi - mid)]
    raise ValueError(f"tolerance op must be one of {OPS}, got {op!r}")


def _check(value, op, tol):
    if value is None or not np.isfinite(value):
        return False
    if op == "in":
        return bool(tol[0] <= value <= tol[1])
    return bool({"<=": value <= tol, ">=": value >= tol, "==": value == tol}[op])


def quasi_static(scene, transits=TRANSITS, tol=EQ_TOL, **dem):
    """The scene with a ramp over ``transits`` P-wave transits, local damping 0.7 and settle."""
    from scene import LoadingProgramme

    x0, y0, x1, y1 = scene.geometry.bbox
    L = max(x1 - x0, y1 - y0)
    plane = scene.physics.plane
    c_p = max(math.sqrt(m.p_wave_modulus(plane) / m.rho) for m in scene.materials)
    T = transits * L / c_p
    settings = dict(damping="local", damping_coefficient=0.7, settle=True, equilibrium_tol=tol,
                    max_settle_time=20 * T)
    settings.update(dem)
    return scene.with_(loading=LoadingProgramme((0.0, T), (0.0, 1.0)), dem=settings)


def layer_metrics(s, ref, w, layer, prefix="", kmax=3):
    """Per surface layer k = 0..kmax (0: the surface, :func:`coupling.surface_layers`): the tensor
    error of the DEM stress ``s`` against ``ref`` (weights ``w``) and the worst element's
    relative error, as ``{prefix}layer{k}.tensor_l2`` and ``{prefix}layer{k}.worst``; the
    surface is reported as prominently as the interior."""
    from coupling import compare

    out = {}
    for k in range(kmax + 1):
        mk = layer == k
        if mk.any():
            out[f"{prefix}layer{k}.tensor_l2"] = compare(s[mk], ref[mk], w[mk])["all.tensor.l2"]
            scale = np.sqrt(np.max(np.sum(ref[mk, :3] ** 2, axis=1)))
            out[f"{prefix}layer{k}.worst"] = float(np.max(np.linalg.norm((s - ref)[mk, :3], axis=1)) / scale)
    return out


def run_dem(scene):
    from dem.simulation import Simulation

    t0, c0 = time.perf_counter(), time.process_time()
    sim = Simulation(scene)
    sim.run()
    sim.cpu_s = time.process_time() - c0       # CPU time: robust to other loads on shared cores
    return sim, time.perf_counter() - t0


def run_fem(scene):
    import fem

    t0 = time.perf_counter()
    res = fem.solve(scene)
    return res, time.perf_counter() - t0


def _fem_arrays(res, prefix="fem"):
    """Straight-mesh vertices/triangles and the FEM stress there (for VTU and tripcolor)."""
    p, t = res.triangulation()  # (the FemResult's public surface)
    s = res.stress_at(p.T)
    bad = ~np.isfinite(s).all(axis=1)
    if bad.any():
        from scipy.spatial import cKDTree

        _, nn = cKDTree(res.nodes).query(p.T[bad])
        s[bad] = res.stress[nn]
    return {f"{prefix}_p": p.T.copy(), f"{prefix}_t": t.T.copy(), f"{prefix}_stress": s}


def _flat(prefix, d):
    return {f"{prefix}.{k}": float(v) for k, v in d.items() if isinstance(v, (int, float, np.floating, np.integer))}


def region_radius(scene, region=0):
    """Radius of a region's shape about the origin: a circle's radius, or a polygon's largest vertex
    distance rounded to 9 significant digits (the shipped quarter polygon's vertices are written to
    12 digits, so the unrounded value is 0.20000000000060697 m, and a spacing R / n built from it
    would shift the lattice against the plate's edges)."""
    shape = scene.regions[region].shape
    if getattr(shape, "vertices", None) is not None:
        v = np.asarray(shape.vertices, float)
        return float(f"{np.max(np.hypot(v[:, 0], v[:, 1])):.9g}")
    return float(shape.radius)


def load_values(scene, kind):
    """The values of the scene's first boundary condition of ``kind`` (``"traction"``, ``"pressure"``)."""
    for bc in scene.bcs:
        if bc.kind == kind:
            return bc.values
    raise ValueError(f"scene {scene.name!r} has no {kind!r} boundary condition")


def inclusion_scene(size, contrast="stiff"):
    """``scenes/inclusion_<contrast>.toml`` at a size: spacing R / (5, 10, 20) for tiny, quick, full
    with R the inclusion's radius read from the scene's region (0.2 m in the shipped scenes)."""
    from scene import load_scene

    base = load_scene(SCENES / f"inclusion_{contrast}.toml")
    R = region_radius(base)
    d = R / {"tiny": 5, "quick": 10, "full": 20}[size]
    h = {"tiny": 0.1, "quick": 0.05, "full": 0.025}[size]
    return quasi_static(base.with_(fem=dict(mesh_size=h, order=2)), spacing=d)


# ----------------------------------------------------------------------------- the case
def _validate_tolerances(name, tols):
    for k, t in tols.items():
        op, v = t
        if op not in OPS:
            raise ValueError(f"case {name!r}: tolerance of {k!r} has op {op!r}; allowed: {OPS}")
        if op == ">=" and not float(v) > 0:
            raise ValueError(f"case {name!r}: floor of {k!r} must be > 0 to scale, got {v!r}")
        if op == "in" and not float(v[0]) < float(v[1]):
            raise ValueError(f"case {name!r}: band of {k!r} must have lo < hi, got {v!r}")


@dataclass
class Case:
    name: str
    description: str
    runner: object                   # runner(size) -> dict(metrics, params, arrays)
    tolerances: dict                 # metric -> (op, value), at quick and full size
    expected_s: dict = field(default_factory=dict)   # size -> expected wall time here, s
    tiny_tolerances: dict = field(default_factory=dict)   # overrides at tiny size
    ungated: dict = field(default_factory=dict)   # size -> metrics measured but not checked at that size

    def __post_init__(self):
        _validate_tolerances(self.name, self.tolerances)
        _validate_tolerances(self.name, self.tiny_tolerances)
        extra = set(self.tiny_tolerances) - set(self.tolerances)
        if extra:
            raise ValueError(f"case {self.name!r}: tiny tolerances for metrics without a tolerance: {sorted(extra)}")
        for size, names in self.ungated.items():
            if size not in SIZES:
                raise ValueError(f"case {self.name!r}: ungated size {size!r}; allowed: {SIZES}")
            extra = set(names) - set(self.tolerances)
            if extra:
                raise ValueError(f"case {self.name!r}: ungated metrics without a tolerance: {sorted(extra)}")

    def tolerances_for(self, size):
        t = dict(self.tolerances)
        if size == "tiny":
            t.update(self.tiny_tolerances)
        for k in self.ungated.get(size, ()):
            t.pop(k, None)
        return t

    def evaluate(self, metrics, size="quick", tolerance_scale=1.0):
        """(tolerances, checks, passed) of ``metrics`` against this case's tolerances at ``size``, scaled."""
        s = check_scale(tolerance_scale)
        tols, checks = {}, {}
        for k, (op, v) in self.tolerances_for(size).items():
            tols[k] = [op, scale_tolerance(op, v, s)]
            checks[k] = _check(metrics.get(k), op, tols[k][1])
        return tols, checks, bool(all(checks.values()))

    def run(self, quick: bool = True, *, size: str | None = None, tolerance_scale: float | None = None) -> dict:
        size = _size(quick, size)
        if tolerance_scale is None:
            tolerance_scale = os.environ.get("DEMFEM_TOL_SCALE", "1")
        check_scale(tolerance_scale)
        t0 = time.perf_counter()
        out = self.runner(size)
        wall = time.perf_counter() - t0
        metrics = {k: float(v) for k, v in out["metrics"].items()}
        tols, checks, passed = self.evaluate(metrics, size, tolerance_scale)
        return dict(name=self.name, description=self.description, size=size, metrics=metrics,
                    tolerances=tols, checks=checks, passed=passed,
                    params=out.get("params", {}), notes=out.get("notes", []), wall_s=wall,
                    arrays=out.get("arrays", {}))


#: the case modules in the suite's order: :data:`CASES` lists their cases in it (and each module's
#: in its registration order) whichever module was imported first
MODULE_ORDER = ("benchmarks.cases", "benchmarks.cases_plastic", "benchmarks.cases_fracture",
                "benchmarks.cases_brazilian", "benchmarks.cases_energy", "benchmarks.cases_friction",
                "benchmarks.cases_bonding", "benchmarks.cases_friction_pair")


def _rank(case):
    mod = getattr(case.runner, "__module__", "")
    return MODULE_ORDER.index(mod) if mod in MODULE_ORDER else len(MODULE_ORDER)


def register(case: Case) -> Case:
    """Add ``case`` to :data:`CASES` (a second case of the same name is an error), in the
    suite's order (:data:`MODULE_ORDER`; the same dict, reordered in place)."""
    if case.name in CASES and CASES[case.name] is not case:
        raise ValueError(f"a case named {case.name!r} is already registered")
    CASES[case.name] = case
    items = sorted(CASES.items(), key=lambda kv: _rank(kv[1]))  # (stable: registration order within a module)
    CASES.clear()
    CASES.update(items)
    return case


def get(name) -> Case:
    if name not in CASES:
        raise KeyError(f"unknown case {name!r}; available: {sorted(CASES)}")
    return CASES[name]
