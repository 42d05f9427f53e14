"""Validation gaps of issue 11 finding 7 and the FEM's periodic refusal (finding 6), in the style of
tests/test_bad_input.py: the exception names the field path and the value; the CLI prints one
``error:`` line and exits 2."""
import pytest
from test_bad_input import BASE, assert_one_line_error, check_refuses, edit

from benchmarks import cli
from scene import SceneError, load_scene, scene_from_dict
from scene.support import require, unsupported, warnings

TWO = {"materials": [BASE["materials"][0], {"name": "steel", "rho": 7800.0, "E": 200e9, "nu": 0.3}]}


def disc(name, x, y, r=0.02, mat="steel"):
    return {"name": name, "material": mat, "kind": "disc", "center": [x, y], "radius": r}


# (id, dict edits, expected key path, expected text in the message)
CASES = [
    ("material_fracture_string", {"materials[0].fracture": "banana"}, "materials[0].fracture", "'banana'"),
    ("material_fracture_table", {"materials[0].fracture": {"strength": 1e6}}, "materials[0].fracture.criterion",
     "needs a 'criterion'"),
    ("material_fracture_bad_strength", {"materials[0].fracture": {"criterion": "hmh", "sigma_c": -1e6}},
     "materials[0].fracture.sigma_c", "-1e+06"),
    ("physics_fracture_true", {"physics": {"fracture": True}}, "physics.fracture", "nothing can break"),
    ("physics_fracture_string", {"physics": {"fracture": "yes"}}, "physics.fracture", "'yes'"),
    ("scene_name_number", {"scene.name": 42}, "scene.name", "42"),
    ("scene_name_empty", {"scene.name": ""}, "scene.name", "''"),
    ("region_name_number", dict(TWO, regions=[disc(42, 0.05, 0.1)]), "regions[0].name", "42"),
    ("region_name_twice", dict(TWO, regions=[disc("a", 0.05, 0.05), disc("a", 0.05, 0.15)]), "regions[1].name",
     "'a'"),
]


@pytest.mark.parametrize("edits, path, value", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_scene_from_dict(edits, path, value):
    with pytest.raises(SceneError) as e:
        scene_from_dict(edit(edits))
    msg = str(e.value)
    assert e.value.path == path and msg.startswith(path + ":") and value in msg, msg
    assert "\n" not in msg


@pytest.mark.parametrize("edits, path, value", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_cli_check(edits, path, value, tmp_path, capsys):
    check_refuses(edits, path, value, tmp_path, capsys)


def test_fracture_false_and_no_key_are_valid():
    assert not scene_from_dict(edit({"physics": {"fracture": False}})).physics.fracture


def test_fracture_true_with_a_criterion_is_valid_and_checked_by_the_scene():
    """physics.fracture = true is accepted (issue 13); the scene, not Physics, refuses it when nothing
    could break, so the DEM, the FEM and check share the refusal."""
    from scene import HMH, Physics
    assert Physics(fracture=True).fracture is True
    with pytest.raises(SceneError, match=r"^physics.fracture: expected true or false, got 'yes'"):
        Physics(fracture="yes")
    sc = scene_from_dict(edit({"physics": {"fracture": True},
                               "materials[0].fracture": {"criterion": "hmh", "sigma_c": 5e6}}))
    assert sc.physics.fracture and sc.materials[0].fracture.criterion == HMH(5e6)
    assert warnings(sc, "dem") == [] and "the FEM ignores fracture" in warnings(sc)[0]
    off = scene_from_dict(edit({"materials[0].fracture": {"criterion": "hmh", "sigma_c": 5e6}}))
    assert warnings(off) == ["fracture criteria given but physics.fracture is false: they are ignored "
                             "(materials[0].fracture)"]


def test_overlapping_regions_warn_with_both_names():
    sc = scene_from_dict(edit(dict(TWO, regions=[disc("a", 0.05, 0.1), disc("b", 0.06, 0.1)])))
    w = warnings(sc)
    assert len(w) == 1 and "'a'" in w[0] and "'b'" in w[0] and "later one, 'b'" in w[0], w
    (a, b, area), = sc.overlapping_regions()
    assert (a, b) == ("a", "b") and 0 < area < 3.1416 * 0.02 ** 2
    assert sc.material_ids([[0.07, 0.1]])[0] == sc.material_index("steel")     # b wins (it is later)


def test_apart_or_touching_regions_do_not_warn():
    sc = scene_from_dict(edit(dict(TWO, regions=[disc("a", 0.05, 0.05), disc("b", 0.05, 0.09)])))   # touch
    assert warnings(sc) == [] and sc.overlapping_regions() == []
    sq = [{"name": n, "material": "steel", "kind": "rectangle", "x0": 0.0, "y0": y0, "x1": 0.1, "y1": y0 + 0.05}
          for n, y0 in (("low", 0.0), ("high", 0.05))]                                            # shared edge
    assert warnings(scene_from_dict(edit(dict(TWO, regions=sq)))) == []


def test_fem_refuses_the_periodic_example_in_one_line(tmp_path, capsys):
    import fem

    sc = load_scene("examples/periodic.toml")
    assert unsupported(sc, "dem") == []
    with pytest.raises(SceneError, match=r"^geometry.kind: a periodic cell is not supported by the FEM solver"):
        fem.solve(sc)
    with pytest.raises(SceneError, match=r"^geometry.kind: "):
        require(sc, "fem")
    rc = cli.main(["run", "examples/periodic.toml", "--solver", "fem", "--out", str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert rc == 2
    assert_one_line_error(err, "geometry.kind", "--solver dem")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    assert unsupported(load_scene("examples/uniaxial.toml"), "fem") == []
    with pytest.raises(ValueError, match="solver must be one of"):
        unsupported(sc, "bem")
