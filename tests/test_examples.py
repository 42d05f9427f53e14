"""Every example scene, run by both solvers at its shipped settings (issue 11 finding 6), each with
a physical check (equilibrium reactions, Hooke's law on the periodic cell). A solver that cannot
compute an example (the FEM and the periodic cell) must refuse it with one line naming the field.

Measured on the shared 2-core development machine (load about 11), one numba thread as the test
session sets: the whole file 12.3 s once compiled; DEM inclusion 5.5 s, kirsch 2.1 s, lame 0.8 s,
periodic 0.4 s, uniaxial 4.3 s (with dem/boundary.py switched to dem.packing.part_elements: 1479
elements, top reaction 3.974e6 N against 3.928e6 N, +1.2 %, the top row sitting 0.637 d below the
top edge); every FEM run under 1 s. Through the CLI with two numba threads on that loaded machine
the DEM took far longer (lame 43 to 95 s, 3.7 s with NUMBA_NUM_THREADS=1).
"""
import json
from pathlib import Path

import pytest
from test_cli import CHECKS, check_uniaxial

import fem
from dem.run import run_scene
from scene import SceneError, load_scene
from scene.support import unsupported

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NAMES = sorted(p.stem for p in EXAMPLES.glob("*.toml"))
# dem/boundary.py (not this branch's file) must select part elements with dem.packing.part_elements
DEM_PENDING = {}  # example -> reason, for an example the DEM cannot run yet (strict xfail)


def test_every_example_has_a_check():
    assert set(NAMES) == set(CHECKS)


@pytest.mark.parametrize("name", NAMES)
def test_example_fem(name, tmp_path):
    sc = load_scene(EXAMPLES / f"{name}.toml")
    if unsupported(sc, "fem"):
        with pytest.raises(SceneError) as e:
            fem.run(sc, tmp_path / "out")
        assert "\n" not in str(e.value) and e.value.path and not (tmp_path / "out").exists()
        return
    res = fem.run(sc, tmp_path / "out")
    assert res.converged
    doc = json.loads((tmp_path / "out" / "history.json").read_text())
    assert doc["converged"] and (tmp_path / "out" / "fem.vtu").is_file()
    CHECKS[name](sc, {"reactions": {p: list(v) for p, v in res.history[-1]["reactions"].items()}})


@pytest.mark.parametrize("name", NAMES)
def test_example_dem(name, tmp_path, request):
    if name in DEM_PENDING:
        request.applymarker(pytest.mark.xfail(raises=SceneError, strict=True, reason=DEM_PENDING[name]))
    sc = load_scene(EXAMPLES / f"{name}.toml")
    assert unsupported(sc, "dem") == []
    run_scene(sc, tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["load_factor"] == pytest.approx(sc.loading.factors[-1])
    CHECKS[name](sc, s)


def test_the_reaction_check_fails_on_a_wrong_reaction():
    sc = load_scene(EXAMPLES / "uniaxial.toml")
    m = sc.materials[0]
    f = m.E / (1 - m.nu ** 2) * 1e-4 * (sc.geometry.x1 - sc.geometry.x0)
    check_uniaxial(sc, {"reactions": {"top": [0.0, -f], "bottom": [0.0, f]}})
    with pytest.raises(AssertionError):
        check_uniaxial(sc, {"reactions": {"top": [0.0, -1.05 * f], "bottom": [0.0, 1.05 * f]}})
