"""The ``brazilian`` case's pieces (issue 13, item 3): the disc's named arcs, the split measure, and
a DEM with a wrong strength failing the case (the case itself runs at tiny size in test_verify)."""
import math

import numpy as np
import pytest

from benchmarks import cases_brazilian as B
from benchmarks.registry import get


def test_disc_arcs_are_the_parts_in_order():
    sc = B.brazilian_scene(20)
    g = sc.geometry
    names = [a[0] for a in B.arcs()]
    assert list(g.parts) == names and g.loop_parts() == [names]
    total = sum(p.length for p in g.parts.values())
    assert total == pytest.approx(math.pi * B.DISC["D"], rel=1e-12)
    top = g.parts["top_pin"]
    assert math.degrees(top.a0) == pytest.approx(90 - B.DISC["GAMMA"]) and math.degrees(top.a1) == pytest.approx(
        90 + B.DISC["GAMMA"])
    # a point at 90 degrees is on the top pin, one at 45 on the free arc
    k, dist = g.nearest_part(np.array([[0.0, 0.05], [0.05 * math.cos(0.785), 0.05 * math.sin(0.785)]]))
    assert [names[i] for i in k] == ["top_pin", "upper_right"] and np.all(dist < 1e-12)


def test_split_fraction():
    D = 1.0
    y = np.linspace(-0.4, 0.4, 17)                            # a crack of 0.8 D on the diameter, gaps 0.05
    c = dict(x=np.zeros(17), y=y)
    assert B.split_fraction(c, D) == pytest.approx(0.8)
    c2 = dict(x=np.r_[np.zeros(17), [0.3]], y=np.r_[y, [0.45]])  # a break off the diameter does not count
    assert B.split_fraction(c2, D) == pytest.approx(0.8)
    gap = dict(x=np.zeros(4), y=np.array([-0.4, -0.35, 0.32, 0.4]))  # a gap over 0.1 D splits it in two
    assert B.split_fraction(gap, D) == pytest.approx(0.08)
    assert B.split_fraction(dict(x=np.zeros(0), y=np.zeros(0)), D) == 0.0


def test_hondros_centre_small_strips_is_the_point_load_solution():
    """As the strips shrink at a fixed resultant P, Hondros' centre stress tends to 2 P / (pi D t)
    (tension) and -6 P / (pi D t)."""
    a = 0.01
    p = 1.0 / (2 * 0.5 * math.sin(math.radians(a)))           # P = 1 N per unit thickness on D = 1
    sx, sy = B.hondros_centre(p, a)
    assert sx == pytest.approx(2 / math.pi, rel=1e-6) and sy == pytest.approx(-6 / math.pi, rel=1e-6)


def test_a_dem_with_a_wrong_strength_fails_the_case():
    """The DEM's tension cut-off 20 % low (the FEM's prediction unchanged): the first break comes
    about 20 % early and the case's 10 % check fails."""
    o = B.brazilian_run(20, dem_tension_scale=0.8)
    m = B.brazilian_metrics(o, "d20", 1.0)
    assert -0.25 <= m["d20.first_break_err"] <= -0.10
    _, checks, passed = get("brazilian").evaluate(m, "tiny")
    assert not passed and not checks["d20.first_break_abs_err"]


@pytest.mark.parametrize("module", ["cases", "cases_plastic", "cases_fracture", "cases_brazilian", "cases_energy",
                                    "cases_friction", "cases_bonding", "cases_friction_pair"])
def test_each_case_module_imports_first(module):
    """Any case module imported first, then :mod:`benchmarks.cases`: every case registered once
    (no import circle; cases_brazilian read cases_fracture's names at import time, which failed
    when cases_fracture came first)."""
    import subprocess
    import sys

    code = f"import benchmarks.{module}, benchmarks.cases; from benchmarks.registry import CASES; print(len(CASES))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout.split()[-1]) == 20
