"""Verify checks that cannot pass for the wrong reason (issue 10, item 2 / acceptance 6): every
tolerance kind scales with --tolerance-scale, collapse is decided by displacement growth, the
lagged scheme's stability boundary is found to 1e-3 in nu, and no import circle between the
case modules. Each check is shown to fail on a deliberately broken input."""
import ast
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import cases as C
from benchmarks import cases_plastic as P
from benchmarks import registry as R

ROOT = Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------- tolerance scaling
def _case(tols):
    return R.Case("t", "test case", lambda size: dict(metrics={}), tols)


@pytest.mark.parametrize("s, ok", [(1.0, [True, False]), (2.0, [True, True]), (0.5, [False, False]),
                                   (0.0, [False, False])])
def test_scale_ceiling(s, ok):
    c = _case({"e": ("<=", 0.1)})
    for value, want in zip((0.08, 0.15), ok):
        tols, checks, passed = c.evaluate({"e": value}, tolerance_scale=s)
        assert tols["e"] == ["<=", pytest.approx(0.1 * s)]
        assert checks["e"] is want and passed is want


@pytest.mark.parametrize("s, ok", [(1.0, [True, False]), (2.0, [True, True]), (0.5, [False, False]),
                                   (0.0, [False, False])])
def test_scale_floor(s, ok):
    """A floor loosens (is lowered) for s > 1 and tightens for s < 1; s = 0 passes nothing."""
    c = _case({"j": (">=", 0.6)})
    for value, want in zip((0.7, 0.45), ok):
        tols, checks, passed = c.evaluate({"j": value}, tolerance_scale=s)
        assert tols["j"][1] == (math.inf if s == 0 else pytest.approx(0.6 / s))
        assert checks["j"] is want, (s, value)


@pytest.mark.parametrize("s, band, ok", [(1.0, [0.8, 1.2], [True, False, False]),
                                         (2.0, [0.6, 1.4], [True, True, True]),
                                         (0.5, [0.9, 1.1], [False, False, False]),
                                         (0.0, [1.0, 1.0], [False, False, False])])
def test_scale_band(s, band, ok):
    """A two-sided band widens (and narrows) both ways about its midpoint."""
    c = _case({"r": ("in", (0.8, 1.2))})
    for value, want in zip((0.85, 0.7, 1.3), ok):
        tols, checks, _ = c.evaluate({"r": value}, tolerance_scale=s)
        assert tols["r"][0] == "in" and tols["r"][1] == pytest.approx(band)
        assert checks["r"] is want, (s, value)


def test_band_is_two_sided():
    c = _case({"r": ("in", (0.8, 1.15))})
    assert c.evaluate({"r": 1.0})[2]
    assert not c.evaluate({"r": 1.2})[2]          # too large fails
    assert not c.evaluate({"r": 0.75})[2]         # too small fails
    assert not c.evaluate({"r": float("nan")})[2]
    assert not c.evaluate({})[2]                  # a metric not reported fails


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "x"])
def test_bad_scale(bad):
    with pytest.raises(ValueError, match=r"tolerance_scale must be a (finite )?number >= 0, got"):
        _case({"e": ("<=", 1.0)}).evaluate({"e": 0.5}, tolerance_scale=bad)


@pytest.mark.parametrize("tols, msg", [({"e": ("==", 1.0)}, "has op '=='"), ({"e": (">=", 0.0)}, "must be > 0"),
                                       ({"e": ("in", (1.0, 0.5))}, "lo < hi")])
def test_bad_tolerance_declaration(tols, msg):
    with pytest.raises(ValueError, match=msg):
        _case(tols)


def test_every_case_tolerance_scales():
    """No case keeps a tolerance that --tolerance-scale cannot move (no '==' checks left)."""
    for c in C.CASES.values():
        for size in R.SIZES:
            for k, (op, v) in c.tolerances_for(size).items():
                assert op in ("<=", ">=", "in"), (c.name, k, op)
                assert R.scale_tolerance(op, v, 2.0) != R.scale_tolerance(op, v, 1.0), (c.name, k)


def test_ungated_metric_is_reported_not_checked():
    """A metric ungated at a size is measured and reported there but not checked; at the other
    sizes its tolerance holds (a miss fails); naming an unknown size or metric is an error."""
    case = R.Case("t", "test case", lambda size: dict(metrics={"e": 0.5, "f": 0.1}),
                  {"e": ("<=", 0.1), "f": ("<=", 1.0)}, ungated={"quick": ("e",)})
    q, full = case.run(size="quick"), case.run(size="full")
    assert q["passed"] and "e" not in q["checks"] and q["metrics"]["e"] == 0.5
    assert not full["passed"] and full["checks"] == {"e": False, "f": True}
    with pytest.raises(ValueError, match="ungated size"):
        R.Case("t", "x", lambda size: {}, {"e": ("<=", 1.0)}, ungated={"big": ("e",)})
    with pytest.raises(ValueError, match="ungated metrics without a tolerance"):
        R.Case("t", "x", lambda size: {}, {"e": ("<=", 1.0)}, ungated={"quick": ("g",)})


def test_env_scale(monkeypatch):
    case = R.Case("t", "test case", lambda size: dict(metrics={"e": 0.5}), {"e": ("<=", 1.0)})
    monkeypatch.setenv("DEMFEM_TOL_SCALE", "0.25")
    r = case.run(size="tiny")
    assert r["tolerances"]["e"] == ["<=", 0.25] and not r["passed"]


# --------------------------------------------------------------------------- hill: displacement growth
class FakeSim:
    """A body whose watched displacement follows u(t) and whose unbalanced ratio never meets tol."""

    def __init__(self, u):
        self.u, self.dt, self.state, self.unbalanced_ratio = u, 1.0, type("S", (), {"t": 0.0})(), 1.0

    def extend_programme(self, t):
        pass

    def advance(self, n, stop_ratio=0.0):
        self.state.t += n * self.dt
        return n


def test_hold_late_settling_is_not_collapse():
    sim = FakeSim(lambda t: 1.0 - math.exp(-t / 100.0))     # still moving at the end of the budget
    v = P.hold(sim, lambda: sim.u(sim.state.t), 800.0, tol=1e-12)
    assert not v["settled"] and not v["collapsed"] and v["rate_ratio"] < P.COLLAPSE_RATE_RATIO


@pytest.mark.parametrize("u", [lambda t: 1e-3 * t, lambda t: 1e-6 * t * t, lambda t: 1e-3 * t + 1e-4 * np.sin(t)])
def test_hold_steady_or_growing_rate_is_collapse(u):
    sim = FakeSim(u)
    v = P.hold(sim, lambda: u(sim.state.t), 800.0, tol=1e-12)
    assert not v["settled"] and v["collapsed"] and v["rate_ratio"] >= 0.5


def test_hold_equilibrium_and_blow_up():
    sim = FakeSim(lambda t: 1.0)
    sim.unbalanced_ratio = 0.0
    assert P.hold(sim, lambda: 1.0, 800.0, tol=1e-6) | {"du": None} == dict(settled=True, collapsed=False,
                                                                            rate_ratio=0.0, du=None)
    from dem.simulation import SimulationError

    class Boom(FakeSim):
        def advance(self, n, stop_ratio=0.0):
            raise SimulationError("blew up", 0, 0, None)

    v = P.hold(Boom(lambda t: 0.0), lambda: 0.0, 800.0, tol=1e-6)
    assert v["collapsed"] and v["rate_ratio"] == P.BLOW_UP_RATE_RATIO
    case = R.get("hill-cylinder")
    assert case.evaluate({"above_rate_ratio": v["rate_ratio"]})[1]["above_rate_ratio"]      # a blow-up is collapse


def test_hill_late_settling_cylinder_is_not_collapse():
    """A real sub-limit cylinder (0.97 p_lim, tiny) held for a too-short budget at a tolerance it
    cannot reach in time: it does not settle (the old rule counted that as collapse) but its
    displacement rate decays, so it is not collapse."""
    *_, T = P.hill_setup("tiny")
    v, _, _ = P.hill_run("tiny", 0.97, budget=0.2 * T, tol=1e-14)
    assert not v["settled"]
    assert not v["collapsed"] and v["rate_ratio"] < P.COLLAPSE_RATE_RATIO


# --------------------------------------------------------------------------- poisson-range: bisection
@pytest.fixture(scope="module")
def boundaries():
    return {plane: C.lagged_boundary(plane) for plane in ("strain", "stress")}


def test_lagged_boundary_by_bisection(boundaries):
    for plane, (nu, (lo, hi), n) in boundaries.items():
        assert hi - lo <= C.BISECT_TOL and lo <= nu <= hi
        assert abs(nu - C.LAGGED_THEORY[plane]) <= 1e-3, (plane, nu)
        assert n <= 12
    case = C.CASES["poisson-range"]
    found = {p: b[0] for p, b in boundaries.items()}
    keys = [k for k in case.tolerances if "lagged_boundary" in k]
    assert sorted(keys) == ["strain.lagged_boundary_err", "stress.lagged_boundary_err"]
    _, checks, _ = case.evaluate(C.boundary_metrics(found))
    assert all(checks[k] for k in keys)
    # against a wrong theory value (2e-3 off in nu) the check fails
    wrong = dict(C.LAGGED_THEORY, strain=C.LAGGED_THEORY["strain"] + 2e-3)
    _, checks, _ = case.evaluate(C.boundary_metrics(found, wrong))
    assert not checks["strain.lagged_boundary_err"] and checks["stress.lagged_boundary_err"]


def test_lagged_growth_matches_theory():
    """|g| = |2 nu| (plane strain), |2 nu / (1 + nu)| (plane stress) near the boundary (measured within
    1e-7 relative at these nu); nu = 0 (g = 0) reads as no transient."""
    for plane, nu in (("strain", -0.51), ("strain", -0.49), ("stress", -0.34), ("stress", -0.33)):
        g = abs(2 * nu) if plane == "strain" else abs(2 * nu / (1 + nu))
        assert C.lagged_growth(nu, plane) == pytest.approx(g, rel=1e-4)
    assert C.lagged_growth(0.0, "strain") == 0.0


def test_lagged_boundary_refuses_a_non_bracket():
    with pytest.raises(RuntimeError, match="does not bracket"):
        C.lagged_boundary("strain", lo=-0.4, hi=-0.1)


# --------------------------------------------------------------------------- inclusion: from the scene
def test_inclusion_reads_radius_and_load_from_scene():
    from dataclasses import replace

    from scene import BoundaryCondition

    sc = C.inclusion_scene("tiny", "stiff")
    assert R.region_radius(sc) == 0.2 and sc.dem.spacing == 0.2 / 5          # not 0.20000000000060697
    assert R.load_values(sc, "traction")["tx"] == 100e6
    big = sc.with_(regions=(replace(sc.regions[0], shape=replace(sc.regions[0].shape, vertices=tuple(
        (1.5 * x, 1.5 * y) for x, y in sc.regions[0].shape.vertices))),),
        bcs=tuple(BoundaryCondition(b.part, b.kind, {"tx": 50e6}) if b.kind == "traction" else b for b in sc.bcs))
    assert R.region_radius(big) == 0.3
    assert R.load_values(big, "traction")["tx"] == 50e6
    with pytest.raises(ValueError, match="no 'pressure' boundary condition"):
        R.load_values(sc, "pressure")


# --------------------------------------------------------------------------- no import circle
def _imports(path):
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            out.add(node.module or "")
            out.update(a.name for a in node.names if not node.module)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("benchmarks"):
            out.add(node.module.split(".", 1)[1] if "." in node.module else "")
    return out


def test_no_import_circle():
    b = ROOT / "benchmarks"
    assert not _imports(b / "registry.py") & {"cases", "cases_plastic"}
    assert "cases" not in _imports(b / "cases_plastic.py")
    assert "cases_plastic" in _imports(b / "cases.py")
    p = subprocess.run([sys.executable, "-c", "import sys, benchmarks.cases_plastic; "
                        "from benchmarks.registry import CASES; "
                        "assert 'benchmarks.cases' not in sys.modules; print(sorted(CASES))"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "hill-cylinder" in p.stdout and "lame" not in p.stdout


def test_register_refuses_a_duplicate():
    with pytest.raises(ValueError, match="already registered"):
        R.register(R.Case("lame", "another lame", lambda s: {}, {"e": ("<=", 1.0)}))
