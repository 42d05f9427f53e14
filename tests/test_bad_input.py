"""Bad input through the public entry points (scene_from_dict, load_scene, Simulation, run_scene,
the CLI): the right exception type, a message naming the field path and the value (or the step
and element), and for the CLI exit code 2 with one ``error:`` line and no traceback."""
import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest

from benchmarks import cli
from dem.run import run_scene
from dem.simulation import Simulation, SimulationError
from scene import SceneError, load_scene, scene_from_dict

BASE = {
    "scene": {"name": "bad"},
    "materials": [{"name": "al", "rho": 2700.0, "E": 70e9, "nu": 0.3}],
    "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": 0.1, "y1": 0.2},
    "bc": [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "traction", "ty": 1e6}],
    "loading": {"programme": [["ramp", 1e-3, 1.0]]},
    "dem": {"spacing": 0.02},
}


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def to_toml(d: dict) -> str:
    """Enough TOML for scene dictionaries: top-level tables and arrays of tables."""
    out = []
    for key, val in d.items():
        if isinstance(val, dict):
            out.append(f"[{key}]")
            out += [f"{k} = {toml_value(v)}" for k, v in val.items()]
        elif isinstance(val, list) and val and all(isinstance(x, dict) for x in val):
            for item in val:
                out.append(f"[[{key}]]")
                out += [f"{k} = {toml_value(v)}" for k, v in item.items()]
        else:
            out.insert(0, f"{key} = {toml_value(val)}")
        out.append("")
    return "\n".join(out)


def variant(**edits):
    """BASE with edits ``{"a.b[0].c": value}`` (key paths as in scene messages); the value
    ``DELETE`` removes the key."""
    d = copy.deepcopy(BASE)
    for path, value in edits.items():
        steps = []
        for part in path.split("."):
            name, *idx = re.split(r"\[(\d+)\]", part)
            steps.append(name)
            steps += [int(i) for i in idx if i != ""]
        node = d
        for s in steps[:-1]:
            node = node[s]
        if value is DELETE:
            del node[steps[-1]]
        else:
            node[steps[-1]] = value
    return d


DELETE = object()
MAT = "materials[0]"


def mat(**kw):
    m = {"name": "al", "rho": 2700.0}
    m.update(kw)
    return {"materials": [m]}


def edit(d):
    return variant(**d)


# (id, dict edits, expected key path, expected value text or None)
CASES = [
    ("rho_zero", {"materials[0].rho": 0.0}, f"{MAT}.rho", "0"),
    ("rho_negative", {"materials[0].rho": -2700.0}, f"{MAT}.rho", "-2700"),
    ("rho_string", {"materials[0].rho": "heavy"}, f"{MAT}.rho", "heavy"),
    ("rho_nan", {"materials[0].rho": float("nan")}, f"{MAT}.rho", "nan"),
    ("E_zero", {"materials[0].E": 0.0}, f"{MAT}.E", "0"),
    ("E_negative", {"materials[0].E": -70e9}, f"{MAT}.E", "-7e+10"),
    ("nu_minus_one", {"materials[0].nu": -1.0}, f"{MAT}.nu", "-1"),
    ("nu_half", {"materials[0].nu": 0.5}, f"{MAT}.nu", "0.5"),
    ("nu_above_half", {"materials[0].nu": 0.7}, f"{MAT}.nu", "0.7"),
    ("K_zero", mat(K=0.0, nu=0.3), f"{MAT}.K", "0"),
    ("G_negative", mat(E=70e9, G=-1e9), f"{MAT}.G", "-1e+09"),
    ("E_G_inconsistent", mat(E=70e9, G=10e9), MAT, "nu = 2.5"),
    ("three_constants", mat(E=70e9, nu=0.3, K=60e9), MAT, "exactly two"),
    ("one_constant", mat(E=70e9), MAT, "exactly two"),
    ("no_constants", mat(), MAT, "none"),
    ("yield_zero", {"materials[0].yield_stress": 0.0}, f"{MAT}.yield_stress", "0"),
    ("yield_negative", {"materials[0].yield_stress": -1e6}, f"{MAT}.yield_stress", "-1e+06"),
    ("hardening_without_yield", {"materials[0].hardening": {"kind": "linear", "H": 1e9}}, f"{MAT}.hardening",
     "yield_stress"),
    ("hardening_bad_kind", {"materials[0].yield_stress": 1e8, "materials[0].hardening": {"kind": "exponential"}},
     f"{MAT}.hardening.kind", "exponential"),
    ("hardening_bad_key", {"materials[0].yield_stress": 1e8, "materials[0].hardening": {"kind": "linear", "K": 1.0}},
     f"{MAT}.hardening.K", None),
    ("hardening_negative_H", {"materials[0].yield_stress": 1e8,
                              "materials[0].hardening": {"kind": "linear", "H": -1e9}}, f"{MAT}.hardening.H", "-1e+09"),
    ("hardening_power_n", {"materials[0].yield_stress": 1e8,
                           "materials[0].hardening": {"kind": "power", "k": 1e8, "n": 1.5}},
     f"{MAT}.hardening.n", "1.5"),
    ("table_not_monotone", {"materials[0].yield_stress": 1e8, "materials[0].hardening":
                            {"kind": "table", "ep": [0.0, 0.1, 0.2], "sy": [1e8, 2e8, 1.5e8]}},
     f"{MAT}.hardening.sy[2]", "1.5e+08"),
    ("table_ep_not_increasing", {"materials[0].yield_stress": 1e8, "materials[0].hardening":
                                 {"kind": "table", "ep": [0.0, 0.2, 0.1], "sy": [1e8, 2e8, 3e8]}},
     f"{MAT}.hardening.ep[2]", "0.1"),
    ("table_first_stress", {"materials[0].yield_stress": 1e8, "materials[0].hardening":
                            {"kind": "table", "ep": [0.0, 0.1], "sy": [2e8, 3e8]}}, f"{MAT}.hardening.sy[0]", "2e+08"),
    ("material_unknown_key", {"materials[0].density": 1.0}, f"{MAT}.density", None),
    ("disc_negative_radius", {"geometry": {"kind": "disc", "center": [0.0, 0.0], "radius": -1.0},
                              "bc": [{"part": "outer", "kind": "fixed"}]}, "geometry.radius", "-1"),
    ("disc_arcs_gap", {"geometry": {"kind": "disc", "radius": 1.0, "arcs": [["a", 0, 90], ["b", 100, 360]]},
                       "bc": [{"part": "a", "kind": "fixed"}]}, "geometry.arcs[1][1]", "100"),
    ("disc_arcs_short", {"geometry": {"kind": "disc", "radius": 1.0, "arcs": [["a", 0, 90], ["b", 90, 350]]},
                         "bc": [{"part": "a", "kind": "fixed"}]}, "geometry.arcs[1][2]", "350"),
    ("disc_arcs_backwards", {"geometry": {"kind": "disc", "radius": 1.0, "arcs": [["a", 0, -90], ["b", -90, 360]]},
                             "bc": [{"part": "a", "kind": "fixed"}]}, "geometry.arcs[0][2]", "-90"),
    ("disc_arcs_twice", {"geometry": {"kind": "disc", "radius": 1.0, "arcs": [["a", 0, 90], ["a", 90, 360]]},
                         "bc": [{"part": "a", "kind": "fixed"}]}, "geometry.arcs[1][0]", "'a'"),
    ("disc_arcs_not_triple", {"geometry": {"kind": "disc", "radius": 1.0, "arcs": [["a", 0]]},
                              "bc": [{"part": "a", "kind": "fixed"}]}, "geometry.arcs[0]", "['a', 0]"),
    ("disc_arcs_unknown_part", {"geometry": {"kind": "disc", "radius": 1.0, "arcs": [["a", 0, 180], ["b", 180, 360]]},
                                "bc": [{"part": "outer", "kind": "fixed"}]}, "bc[0].part", "'outer'"),
    ("annulus_inner_ge_outer", {"geometry": {"kind": "annulus", "inner_radius": 1.0, "outer_radius": 0.5},
                                "bc": [{"part": "outer", "kind": "fixed"}]}, "geometry.outer_radius", "0.5"),
    ("hole_larger_than_plate", {"geometry": {"kind": "plate_with_hole", "width": 1.0, "height": 1.0,
                                             "radius": 0.6}, "bc": []}, "geometry.radius", "0.6"),
    ("polygon_bowtie", {"geometry": {"kind": "polygon", "vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]},
                        "bc": []}, "geometry.vertices", "not valid"),
    ("polygon_two_points", {"geometry": {"kind": "polygon", "vertices": [[0, 0], [1, 1]]}, "bc": []},
     "geometry.vertices", None),
    ("polygon_hole_outside", {"geometry": {"kind": "polygon", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]],
                                           "holes": [[[2, 2], [3, 2], [3, 3]]]}, "bc": []},
     "geometry.holes[0]", "not inside"),
    ("geometry_unknown_kind", {"geometry": {"kind": "torus"}}, "geometry.kind", "torus"),
    ("geometry_missing_key", {"geometry.y1": DELETE}, "geometry.y1", None),
    ("geometry_unknown_key", {"geometry.z1": 1.0}, "geometry.z1", None),
    ("region_outside", {"regions": [{"name": "blob", "material": "al", "kind": "disc", "center": [0.5, 0.5],
                                     "radius": 0.1}]}, "regions[0]", "blob"),
    ("region_unknown_material", {"regions": [{"name": "blob", "material": "steel", "kind": "disc",
                                              "center": [0.05, 0.1], "radius": 0.01}]}, "regions[0].material", "steel"),
    ("unknown_top_level", {"bcs": []}, "bcs", None),
    ("unknown_scene_key", {"scene.author": "me"}, "scene.author", None),
    ("unknown_dem_key", {"dem.spacingg": 0.1}, "dem.spacingg", None),
    ("unknown_physics_key", {"physics": {"plane": "strain", "body_force": 9.81}}, "physics.body_force", None),
    ("gravity_not_a_pair", {"physics": {"plane": "strain", "gravity": 9.81}}, "physics.gravity", "9.81"),
    ("fracture_negative_strength", {"materials[0].fracture": {"criterion": "hmh", "sigma_c": -5e6}},
     "materials[0].fracture.sigma_c", "-5e+06"),
    ("dp_compressive_below_tensile", {"materials[0].fracture": {"criterion": "drucker-prager", "tensile": 3e7,
                                                                "compressive": 3e6}},
     "materials[0].fracture.compressive", "3e+06"),
    ("friction_negative", {"materials[0].friction": -0.5}, "materials[0].friction", "-0.5"),
    ("interface_unknown_material", {"interfaces": [{"materials": ["al", "steel"]}]}, "interfaces[0].materials[1]",
     "steel"),
    ("bad_plane", {"physics": {"plane": "3d"}}, "physics.plane", "3d"),
    ("dem_negative_spacing", {"dem.spacing": -0.01}, "dem.spacing", "-0.01"),
    ("dem_bad_packing", {"dem.packing": "fcc"}, "dem.packing", "fcc"),
    ("dem_checkpoint_negative", {"dem.checkpoint_interval": -5}, "dem.checkpoint_interval", "-5"),
    ("dem_checkpoint_float", {"dem.checkpoint_interval": 2.5}, "dem.checkpoint_interval", "2.5"),
    ("bc_unknown_part", {"bc[0].part": "roof"}, "bc[0].part", "roof"),
    ("bc_bad_kind", {"bc[0].kind": "glued"}, "bc[0].kind", "glued"),
    ("bc_bad_key", {"bc[1].uz": 1.0}, "bc[1].uz", None),
    ("bc_traction_key_for_displacement", {"bc[0]": {"part": "bottom", "kind": "displacement", "tx": 1.0}},
     "bc[0].tx", None),
    ("bc_displacement_empty", {"bc[0]": {"part": "bottom", "kind": "displacement"}}, "bc[0]", "displacement"),
    ("bc_value_string", {"bc[1].ty": "big"}, "bc[1].ty", "big"),
    ("macro_strain_not_periodic", {"bc": [{"kind": "macro_strain", "exx": 1e-4}]}, "bc[0].kind", "periodic"),
    ("loading_bad_segment", {"loading.programme": [["jump", 1.0, 1.0]]}, "loading.programme[0]", "jump"),
    ("loading_negative_duration", {"loading.programme": [["ramp", -1.0, 1.0]]}, "loading.programme[0][1]", "-1"),
    ("loading_ramp_args", {"loading.programme": [["ramp", 1.0]]}, "loading.programme[0]", None),
    ("loading_empty", {"loading.programme": []}, "loading.programme", None),
    ("loading_unknown_key", {"loading.cycles": 3}, "loading.cycles", None),
]


@pytest.mark.parametrize("edits, path, value", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_scene_from_dict(edits, path, value):
    with pytest.raises(SceneError) as e:
        scene_from_dict(edit(edits))
    msg = str(e.value)
    assert e.value.path == path, msg
    assert msg.startswith(path + ":"), msg
    if value is not None:
        assert value in msg, msg


def assert_one_line_error(err, *needles):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], err


# the CLI (TOML -> load_scene) gives the same messages, as one line, exit code 2
CLI_CASES = [c for c in CASES if c[0] not in ("rho_nan",)]  # TOML nan is fine too, but keep the set lean


def check_refuses(edits, path, value, tmp_path, capsys):
    """``demfem check`` on the base scene with ``edits`` exits 2 with one error line naming ``path``
    (and ``value``, when given)."""
    f = tmp_path / "s.toml"
    f.write_text(to_toml(edit(edits)))
    rc = cli.main(["check", str(f)])
    out, err = capsys.readouterr()
    assert rc == 2, (out, err)
    assert_one_line_error(err, path, *([value] if value else []))


@pytest.mark.parametrize("edits, path, value", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_cli_check(edits, path, value, tmp_path, capsys):
    check_refuses(edits, path, value, tmp_path, capsys)


def test_base_scene_is_valid(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(to_toml(BASE))
    assert load_scene(f) == scene_from_dict(BASE)
    assert cli.main(["check", str(f)]) == 0


# --------------------------------------------------------------------------- files
def test_invalid_toml(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text("[scene]\nname = \"x\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(f)
    assert cli.main(["check", str(f)]) == 2
    assert_one_line_error(capsys.readouterr().err, "not valid TOML", "line 2")


def test_missing_file(tmp_path, capsys):
    f = tmp_path / "nope.toml"
    with pytest.raises(SceneError, match="does not exist"):
        load_scene(f)
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "nope.toml", "does not exist")


# --------------------------------------------------------------------------- time step
def test_dt_above_critical(tmp_path, capsys):
    dt_c = Simulation(scene_from_dict(BASE)).dt_critical
    d = variant(**{"dem.dt": 3 * dt_c})
    with pytest.raises(SceneError) as e:
        Simulation(scene_from_dict(d))
    msg = str(e.value)
    assert e.value.path == "dem.dt" and msg.startswith("dem.dt:")
    assert f"{dt_c:.4g}" in msg and f"{3 * dt_c:.4g}" in msg and "force_dt" in msg
    f = tmp_path / "s.toml"
    f.write_text(to_toml(d))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "dem.dt", f"{dt_c:.4g}")
    assert not (tmp_path / "o" / "checkpoint.npz").exists()


# --------------------------------------------------------------------------- runs that fail
def test_nan_injected():
    sim = Simulation(scene_from_dict(BASE))
    sim.advance(20)
    good = sim.state.copy()
    sim.state.v[7, 1] = np.nan
    with pytest.raises(SimulationError) as e:
        sim.advance(10)
    msg = str(e.value)
    assert e.value.step == 21 and e.value.element == 7
    assert "step 21" in msg and "element 7" in msg and "Likely cause" in msg and "non-finite" in msg
    assert np.array_equal(sim.state.x, good.x)  # the last good state is kept


def _leftovers(d):
    return [p.name for p in d.iterdir() if p.name.startswith(".") or p.name.endswith(".tmp")]


def test_blow_up_writes_last_good(tmp_path, capsys):
    base = Simulation(scene_from_dict(BASE))
    d = variant(**{"dem.dt": 50 * base.dt_critical, "dem.force_dt": True, "dem.output_interval": 1e-4})
    sc = scene_from_dict(d)
    with pytest.raises(SimulationError) as e:
        run_scene(sc, tmp_path / "o", progress=False)
    msg = str(e.value)
    assert re.search(r"step \d+", msg) and re.search(r"element \d+", msg) and "Likely cause" in msg
    assert "above the critical" in msg
    out = tmp_path / "o"
    assert (out / "last_good.npz").is_file() and not (out / "summary.json").exists()
    assert not _leftovers(out)
    from dem.state import State

    st, meta = State.load(out / "last_good.npz")
    assert np.all(np.isfinite(st.kin)) and int(meta["n"]) == base.n

    f = tmp_path / "s.toml"
    f.write_text(to_toml(d))
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "c"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 1
    assert_one_line_error(err, "blew up", "last_good.npz")
    assert (tmp_path / "c" / "last_good.npz").is_file() and not _leftovers(tmp_path / "c")


def test_cli_bad_resume(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(to_toml(BASE))
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a checkpoint")
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress", "--resume", str(junk)]) == 2
    assert_one_line_error(capsys.readouterr().err, "junk.npz", "cannot be read")


# --------------------------------------------------------------------------- malformed tables
# The scene layer raises TypeError/ValueError (not SceneError) when a value stands where a table
# or a list of tables belongs; the CLI turns them into one-line errors (exit 2). The xfail cases
# document the scene-layer gap (reported; see scene/scene.py scene_from_dict).
MALFORMED = [
    ("bc_table_not_array", '[bc]\npart = "bottom"\nkind = "fixed"\n', "bc"),
    ("bc_not_table", "bc = [1]\n", "bc"),
    ("regions_not_table", "regions = [1]\n", "regions"),
    ("dem_not_table", "dem = 5\n", "dem"),
    ("loading_not_table", "loading = 5\n", "loading"),
]


def _malformed(text):
    base = {k: v for k, v in BASE.items() if k not in ("bc", "dem", "loading")}
    return text + to_toml(base) + ("" if "bc" in text else to_toml({"bc": BASE["bc"]}))


@pytest.mark.parametrize("text, key", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_cli_malformed_tables(text, key, tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(_malformed(text))
    assert cli.main(["check", str(f)]) == 2
    assert_one_line_error(capsys.readouterr().err, "s.toml")


@pytest.mark.parametrize("text, key", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_scene_malformed_tables(text, key, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(_malformed(text))
    with pytest.raises(SceneError) as e:
        load_scene(f)
    assert e.value.path.startswith(key)


def test_cli_dem_fracture_with_nothing_to_break(tmp_path, capsys):
    """physics.fracture = true without any fracture criterion or unlinked interface: one line naming
    physics.fracture, exit 2, no output folder."""
    d = variant(physics={"fracture": True})
    f = tmp_path / "s.toml"
    f.write_text(to_toml(d))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "physics.fracture", "nothing can break")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- output folders (finding 4)
def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _ro_folder(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    return d


OUT_CASES = [
    ("existing_file", lambda t: (t / "afile").write_text("x") and t / "afile", "is an existing file, not a folder"),
    ("parent_is_file", lambda t: (t / "afile").write_text("x") and t / "afile" / "sub", "is a file, not a folder"),
    ("read_only_folder", _ro_folder, "is read-only"),
    ("under_read_only_folder", lambda t: _ro_folder(t) / "sub", "is read-only"),
    ("under_proc", lambda t: Path("/proc/demfem-out"), "under /proc, a virtual file system"),
    ("proc_itself", lambda t: Path("/proc/self"), "under /proc"),
]


@pytest.mark.parametrize("solver", ["dem", "fem"])
@pytest.mark.parametrize("make, needle", [c[1:] for c in OUT_CASES], ids=[c[0] for c in OUT_CASES])
def test_cli_bad_output_folder(make, needle, solver, tmp_path, capsys):
    work = tmp_path / "w"
    work.mkdir()
    f = tmp_path / "s.toml"
    f.write_text(to_toml(BASE))
    out = make(work)
    before = _files(work)
    try:
        rc = cli.main(["run", str(f), "--solver", solver, "--out", str(out), "--no-progress"])
    finally:
        for p in work.rglob("*"):
            if p.is_dir():
                p.chmod(0o755)
    assert rc == 2
    assert_one_line_error(capsys.readouterr().err, str(out), needle)
    assert _files(work) == before  # nothing created, nothing half-written


def test_cli_output_folder_that_is_fine(tmp_path, capsys):
    """The check fed a good folder (nested, not yet existing) runs."""
    f = tmp_path / "s.toml"
    f.write_text(to_toml(BASE))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "a" / "b"), "--no-progress"]) == 0
    assert (tmp_path / "a" / "b" / "summary.json").is_file()


# --------------------------------------------------------------------------- memory (finding 4)
def test_cli_dem_spacing_too_fine(tmp_path, capsys):
    """dem.spacing = 1e-5 (a 86 GiB allocation in the issue): refused at once, naming the setting."""
    f = tmp_path / "s.toml"
    f.write_text(to_toml(variant(**{"dem.spacing": 1e-5})))
    for cmd in (["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"],):
        assert cli.main(cmd) == 2
        assert_one_line_error(capsys.readouterr().err, "dem.spacing", "GiB", "available")
    assert not (tmp_path / "o").exists()


def test_cli_ten_million_elements_on_a_small_machine(tmp_path, capsys, monkeypatch):
    """About 1e7 elements (a MemoryError after 74 s of set-up in the issue, on a machine with less
    memory): refused before the set-up when the estimate exceeds what is available (8 GiB here)."""
    import dem.memory

    monkeypatch.setattr(dem.memory, "available_bytes", lambda: 8 * 1024 ** 3)
    d = math.sqrt(0.02 / (math.sqrt(3) / 2 * 1e7))  # spacing for 1e7 hex elements on the 0.02 m^2 plate
    f = tmp_path / "s.toml"
    f.write_text(to_toml(variant(**{"dem.spacing": d})))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "dem.spacing", "~10000000 elements", "8 GiB available")
    assert cli.main(["check", str(f)]) == 0
    assert "~10000000 elements, ~13.5 GiB of 8 GiB available" in capsys.readouterr().out


def test_cli_memory_error_is_one_line(tmp_path, capsys, monkeypatch):
    """Should the estimate be wrong, a MemoryError in the set-up is still one line (exit 2)."""
    import dem.run

    def boom(*a, **k):
        raise MemoryError

    monkeypatch.setattr(dem.run, "Simulation", boom)
    f = tmp_path / "s.toml"
    f.write_text(to_toml(BASE))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "out of memory", "dem.spacing")
    assert not (tmp_path / "o").exists()


def test_cli_fem_mesh_too_fine(tmp_path, capsys):
    """A FEM mesh_size = 3e-4 (minutes at 9 GB in the issue, on examples/uniaxial.toml's 0.5 m^2):
    refused at once, naming fem.mesh_size and the estimate."""
    d = variant(**{"geometry.x1": 0.5, "geometry.y1": 1.0})
    d["fem"] = {"mesh_size": 3e-4}
    f = tmp_path / "s.toml"
    f.write_text(to_toml(d))
    assert cli.main(["run", str(f), "--solver", "fem", "--out", str(tmp_path / "o")]) == 2
    assert_one_line_error(capsys.readouterr().err, "fem.mesh_size", "DOFs", "GiB")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- failing runs (finding 2)
def test_cli_no_equilibrium_exit_1(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(to_toml(variant(**{"dem.max_settle_time": 1e-5})))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 1
    assert_one_line_error(capsys.readouterr().err, "no equilibrium", "unbalanced-force ratio")
    import json

    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["converged"] is False and s["unbalanced_ratio"] > s["equilibrium_tol"]


@pytest.mark.parametrize("solver", ["dem", "fem"])
def test_cli_unsupported_body(solver, tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(to_toml(variant(bc=[{"part": "top", "kind": "pressure", "p": 1e6}])))
    assert cli.main(["run", str(f), "--solver", solver, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert_one_line_error(capsys.readouterr().err, "rigid-body motion", "x translation, y translation, rotation")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- stale outputs (finding 8)
@pytest.mark.parametrize("solver", ["dem", "fem"])
def test_cli_rerun_leaves_no_stale_output(solver, tmp_path, capsys):
    """A run into a folder used before: the earlier run's frames, summary, checkpoints and leftover
    temporaries are removed first (files demfem did not write stay)."""
    out = tmp_path / "o"
    out.mkdir()
    for name in ("dem_00099.vtu", "summary.json", "last_good.npz", "checkpoint.npz", ".dem.pvd.k3j.tmp",
                 "fem.vtu", "history.json", "keep.txt"):
        (out / name).write_text("stale")
    f = tmp_path / "s.toml"
    f.write_text(to_toml(BASE))
    assert cli.main(["run", str(f), "--solver", solver, "--out", str(out), "--no-progress"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert "keep.txt" in names and "dem_00099.vtu" not in names and "last_good.npz" not in names
    assert not [n for n in names if n.endswith(".tmp")]
    for n in names:
        if n != "keep.txt":
            assert (out / n).read_bytes() != b"stale", n
