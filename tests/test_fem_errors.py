"""Bad input and failure handling: imported meshes, hardening tables, loads beyond the limit load."""
import json

import meshio
import numpy as np
import pytest

import fem
from fem.mesh import build_mesh
from scene import SceneError, scene_from_dict


def base(**over):
    d = dict(materials=[dict(name="steel", rho=7800.0, E=200e9, nu=0.3)],
             geometry=dict(kind="rectangle", x0=0.0, y0=0.0, x1=2.0, y1=1.0),
             bc=[dict(part="left", kind="fixed"), dict(part="right", kind="traction", tx=1e6)],
             fem=dict(mesh_size=0.25))
    d.update(over)
    return d


def write_msh(path, fm, surface="domain", lines=("left", "right", "top", "bottom"), shape=None):
    """Write the straight mesh of ``fm`` as Gmsh 2.2 with physical groups."""
    m = fm.mesh1
    cells, phys, field = [("triangle", m.t.T)], [np.full(m.t.shape[1], 1)], {surface: np.array([1, 2])}
    for k, name in enumerate(lines):
        f = fm.boundaries[name]
        cells.append(("line", m.facets[:, f].T))
        phys.append(np.full(len(f), 10 + k))
        field[name] = np.array([10 + k, 1])
    mesh = meshio.Mesh(np.column_stack([m.p.T, np.zeros(m.p.shape[1])]), cells,
                       cell_data={"gmsh:physical": phys, "gmsh:geometrical": phys}, field_data=field)
    meshio.write(path, mesh, file_format="gmsh22", binary=False)


def test_gmsh_import_roundtrip(tmp_path):
    sc = scene_from_dict(base())
    fm = build_mesh(sc)
    write_msh(tmp_path / "plate.msh", fm)
    sc2 = scene_from_dict(base(fem=dict(mesh_file="plate.msh")), base_dir=tmp_path)
    r1, r2 = fem.solve(sc), fem.solve(sc2)
    assert r2.problem.ndofs == r1.problem.ndofs
    tip1 = r1.displacement_at([[2.0, 0.5]])[0]
    tip2 = r2.displacement_at([[2.0, 0.5]])[0]
    assert tip2 == pytest.approx(tip1, rel=1e-10)
    assert r2.reaction("left")[0] == pytest.approx(-1e6, rel=1e-10)


def test_gmsh_import_missing_boundary_group(tmp_path):
    fm = build_mesh(scene_from_dict(base()))
    write_msh(tmp_path / "plate.msh", fm, lines=("left", "top", "bottom"))
    sc = scene_from_dict(base(fem=dict(mesh_file="plate.msh")), base_dir=tmp_path)
    with pytest.raises(fem.FemError, match="boundary part 'right'.*bc\\[1\\]"):
        fem.solve(sc)


def test_gmsh_import_missing_region(tmp_path):
    d = base(materials=[dict(name="steel", rho=7800.0, E=200e9, nu=0.3),
                        dict(name="alu", rho=2700.0, E=70e9, nu=0.33)],
             regions=[dict(name="insert", kind="rectangle", x0=0.5, y0=0.25, x1=1.0, y1=0.75, material="alu")])
    fm = build_mesh(scene_from_dict(base()))
    write_msh(tmp_path / "plate.msh", fm, surface="steel")
    sc = scene_from_dict(dict(d, fem=dict(mesh_file="plate.msh")), base_dir=tmp_path)
    with pytest.raises(fem.FemError, match="region 'insert'"):
        fem.solve(sc)
    write_msh(tmp_path / "bad.msh", fm, surface="concrete")
    sc = scene_from_dict(dict(d, fem=dict(mesh_file="bad.msh")), base_dir=tmp_path)
    with pytest.raises(fem.FemError, match="'concrete' is neither a region"):
        fem.solve(sc)


def test_unreadable_mesh_file(tmp_path):
    (tmp_path / "x.msh").write_text("garbage")
    sc = scene_from_dict(base(fem=dict(mesh_file="x.msh")), base_dir=tmp_path)
    with pytest.raises(fem.FemError, match="cannot read mesh file"):
        fem.solve(sc)


def test_non_monotone_hardening_table_is_rejected():
    d = base(materials=[dict(name="steel", rho=7800.0, E=200e9, nu=0.3, yield_stress=250e6,
                             hardening=dict(kind="table", ep=[0.0, 0.01, 0.02], sy=[250e6, 300e6, 280e6]))])
    with pytest.raises(SceneError, match="not monotone") as e:
        scene_from_dict(d)
    assert e.value.path == "materials[0].hardening.sy[2]"


def test_unconstrained_and_unsupported_bcs():
    with pytest.raises(fem.FemError, match="constrains no displacement"):
        fem.solve(scene_from_dict(base(bc=[dict(part="right", kind="traction", tx=1e6)])))
    with pytest.raises(SceneError, match="velocity drive is not supported by the FEM") as e:  # (scene.support)
        fem.solve(scene_from_dict(base(bc=[dict(part="left", kind="fixed"),
                                            dict(part="right", kind="velocity", vx=1.0)])))
    assert e.value.path == "bc[1].kind" and "\n" not in str(e.value)


def test_load_beyond_limit_load_keeps_last_converged_increment(tmp_path):
    """Perfectly plastic bar in plane stress pulled by a traction of 1.25 sigma_y: collapse at
    load factor 0.8 exactly (sigma_xx = sigma_y)."""
    sy = 250e6
    d = base(materials=[dict(name="steel", rho=7800.0, E=200e9, nu=0.3, yield_stress=sy)],
             bc=[dict(part="left", kind="displacement", ux=0.0), dict(part="bottom", kind="displacement", uy=0.0),
                 dict(part="right", kind="traction", tx=1.25 * sy)],
             physics=dict(plane="stress"), fem=dict(mesh_size=0.5, increments=5, max_cuts=6))
    sc = scene_from_dict(d)
    with pytest.raises(fem.FemError) as e:
        fem.run(sc, tmp_path)
    msg = str(e.value)
    assert "limit load" in msg and "last converged load factor" in msg
    res = e.value.result
    f_last = res.history[-1]["factor"]
    assert 0.8 - 0.2 / 2 ** 6 <= f_last <= 0.8 + 1e-9
    doc = json.loads((tmp_path / "history.json").read_text())
    assert doc["converged"] is False and "limit load" in doc["message"]
    assert doc["history"][-1]["factor"] == pytest.approx(f_last)
    vtu = meshio.read(tmp_path / "fem.vtu")
    assert np.allclose(vtu.point_data["stress_xx"], 1.25 * sy * f_last, rtol=1e-6)
