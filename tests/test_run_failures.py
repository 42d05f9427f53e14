"""Runs that fail say so (issue 11, finding 2): a converged verdict in every DEM summary, exit 1
with a message naming the cause when equilibrium is not reached, rigid-body modes refused by both
solvers and reported by ``check``, memory estimates, stale outputs, the scene hash in checkpoints,
plastic-strain output and the progress bar."""
import json
import math

import numpy as np
import pytest

from benchmarks import cli
from dem.output import POINT_FIELDS, clean_outputs, read_pvd
from dem.run import CheckpointError, EquilibriumError, run_scene, scene_hash, yield_excess
from dem.simulation import Simulation
from scene import SceneError, scene_from_dict
from scene.constraints import check_supported, rigid_body_modes


def scene_dict(bc=None, mat=None, dem=None, geometry=None, programme=None):
    m = {"name": "al", "rho": 2700.0, "E": 70e9, "nu": 0.3}
    m.update(mat or {})
    d = {"spacing": 0.02, "equilibrium_tol": 1e-4}
    d.update(dem or {})
    return {
        "scene": {"name": "small"},
        "materials": [m],
        "geometry": geometry or {"kind": "rectangle", "x1": 0.1, "y1": 0.2},
        "bc": bc if bc is not None else [{"part": "bottom", "kind": "fixed"},
                                         {"part": "top", "kind": "traction", "ty": 1e6}],
        "loading": {"programme": programme or [["ramp", 1e-3, 1.0]]},
        "dem": d,
    }


def small(**kw):
    return scene_from_dict(scene_dict(**kw))


def to_toml(d, path):
    from tests.test_bad_input import to_toml as _t

    path.write_text(_t(d))
    return path


def one_line(err, *needles):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], err
    return lines[0]


# --------------------------------------------------------------------------- rigid-body modes
ROLLER_Y = {"part": "bottom", "kind": "displacement", "uy": 0.0}
ROLLER_X = {"part": "left", "kind": "displacement", "ux": 0.0}


@pytest.mark.parametrize("bcs, modes", [
    ([{"part": "bottom", "kind": "fixed"}], []),
    ([ROLLER_Y, ROLLER_X], []),
    ([ROLLER_Y], ["x translation"]),
    ([ROLLER_X], ["y translation"]),
    ([{"part": "left", "kind": "displacement", "uy": 0.0}], ["x translation", "rotation"]),
    ([{"part": "top", "kind": "pressure", "p": 1e6}], ["x translation", "y translation", "rotation"]),
    ([{"part": "bottom", "kind": "velocity", "vx": 0.0, "vy": 0.0}], []),
], ids=["fixed", "rollers", "roller_y", "roller_x", "one_edge_uy", "none", "velocity"])
def test_rigid_body_modes(bcs, modes):
    assert rigid_body_modes(small(bc=bcs)) == modes


def test_quarter_annulus_rollers():
    """The Lame quarter model: rollers on both straight edges hold it; without the one on the
    y axis ("end": ux = 0) the body is free to slide along x."""
    sc = scene_from_dict(scene_dict(
        geometry={"kind": "annulus", "center": [0.0, 0.0], "inner_radius": 0.5, "outer_radius": 1.0,
                  "theta": [0.0, 90.0]},
        bc=[{"part": "start", "kind": "displacement", "uy": 0.0}, {"part": "end", "kind": "displacement", "ux": 0.0}],
        dem={"spacing": 0.1}))
    assert rigid_body_modes(sc) == []
    assert rigid_body_modes(sc.with_(bcs=sc.bcs[:1])) == ["x translation"]
    assert rigid_body_modes(sc.with_(bcs=sc.bcs[1:])) == ["y translation"]


def test_periodic_cell_has_no_modes():
    sc = scene_from_dict({"materials": [{"name": "al", "rho": 2700.0, "E": 70e9, "nu": 0.3}],
                          "geometry": {"kind": "periodic", "width": 0.1, "height": 0.1},
                          "bc": [{"kind": "macro_strain", "exx": 1e-4}]})
    assert rigid_body_modes(sc) == [] and check_supported(sc) == []


def test_loaded_free_mode_refused_unloaded_one_reported():
    # a roller (uy = 0) on the bottom: x translation free; a vertical load does not drive it
    assert check_supported(small(bc=[ROLLER_Y, {"part": "top", "kind": "traction", "ty": 1e6}])) == ["x translation"]
    # a horizontal traction drives it: refused, naming the motion and the net force
    with pytest.raises(SceneError, match=r"^bc: .*\(x translation\) and the loads drive it \(net force \(1e\+05, 0\)"):
        check_supported(small(bc=[ROLLER_Y, {"part": "top", "kind": "traction", "tx": 1e6}]))
    # pressure on the top alone: everything free, a net downward force of p * width
    with pytest.raises(SceneError, match=r"x translation, y translation, rotation\) .*\(0, -1e\+05\)"):
        check_supported(small(bc=[{"part": "top", "kind": "pressure", "p": 1e6}]))
    # equal pressures on top and bottom: no net force, no moment -> not refused (but reported)
    bal = [{"part": "top", "kind": "pressure", "p": 1e6}, {"part": "bottom", "kind": "pressure", "p": 1e6}]
    assert check_supported(small(bc=bal)) == ["x translation", "y translation", "rotation"]
    # opposite tangential tractions on top and bottom: no net force, a moment -> refused
    couple = [ROLLER_Y | {"part": "left"}, {"part": "top", "kind": "traction", "tx": 1e6},
              {"part": "bottom", "kind": "traction", "tx": -1e6}]
    with pytest.raises(SceneError, match="rotation"):
        check_supported(small(bc=couple))


FREE = scene_dict(bc=[{"part": "top", "kind": "pressure", "p": 1e6}])


@pytest.mark.parametrize("solver", ["dem", "fem"])
def test_cli_refuses_unsupported_body(solver, tmp_path, capsys):
    f = to_toml(FREE, tmp_path / "s.toml")
    out = tmp_path / "o"
    assert cli.main(["run", str(f), "--solver", solver, "--out", str(out), "--no-progress"]) == 2
    one_line(capsys.readouterr().err, "bc:", "x translation, y translation, rotation")
    assert not out.exists()
    assert cli.main(["check", str(f)]) == 2
    one_line(capsys.readouterr().err, "rigid-body motion")


def test_solvers_refuse_unsupported_body(tmp_path):
    import fem

    sc = scene_from_dict(FREE)
    with pytest.raises(SceneError, match="rigid-body motion"):
        run_scene(sc, tmp_path / "d", progress=False)
    with pytest.raises(fem.FemError, match="constrains no displacement"):  # FEM's own message
        fem.solve(sc)
    # a roller (uy = 0) and a horizontal traction: x translation driven
    sc = small(bc=[ROLLER_Y, {"part": "top", "kind": "traction", "tx": 1e6}])
    with pytest.raises(SceneError, match=r"rigid-body motion free \(x translation\)"):
        fem.solve(sc)
    with pytest.raises(SceneError, match=r"rigid-body motion free \(x translation\)"):
        run_scene(sc, tmp_path / "e", progress=False)


def test_check_reports_unloaded_mode(tmp_path, capsys):
    d = scene_dict(bc=[ROLLER_Y, {"part": "top", "kind": "displacement", "uy": -1e-5}])
    assert cli.main(["check", str(to_toml(d, tmp_path / "s.toml"))]) == 0
    out = capsys.readouterr().out
    assert "x translation free, not driven by the loads" in out
    assert cli.main(["check", str(to_toml(scene_dict(), tmp_path / "t.toml"))]) == 0
    assert "none (held)" in capsys.readouterr().out


# --------------------------------------------------------------------------- verdicts
def test_summary_has_verdict(tmp_path):
    sim = run_scene(small(), tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["converged"] is True and s["finished"] is True and s["failure"] is None and s["settled"] is True
    assert s["equilibrium_tol"] == 1e-4 and s["unbalanced_ratio"] < 1e-4
    assert s["unbalanced_ratio"] == sim.unbalanced_ratio
    assert s["max_yield_excess"] is None  # elastic


def test_no_equilibrium_fails_with_exit_1(tmp_path, capsys):
    sc = small(dem={"max_settle_time": 1e-5, "equilibrium_tol": 1e-5})
    with pytest.raises(EquilibriumError, match=r"no equilibrium: the unbalanced-force ratio is [0-9.e-]+ after "):
        run_scene(sc, tmp_path / "a", progress=False)
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["converged"] is False and s["settled"] is False and s["unbalanced_ratio"] > 1e-5
    assert "dem.max_settle_time" in s["failure"]
    f = to_toml(scene_dict(dem={"max_settle_time": 1e-5, "equilibrium_tol": 1e-5}), tmp_path / "s.toml")
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "b"), "--no-progress"])
    assert rc == 1
    one_line(capsys.readouterr().err, "no equilibrium", "dem.equilibrium_tol = 1e-05", "max_settle_time")
    assert not (tmp_path / "b" / "summary.json").read_text().count('"converged": true')


def test_resume_with_a_longer_settle_window_converges(tmp_path):
    """The checkpoint of a run that ran out of settling time stays in the settle phase: raising
    dem.max_settle_time (not part of the scene hash) and resuming finishes the settling, at the
    same state as a run with the longer window from the start."""
    short = small(dem={"max_settle_time": 1e-4})
    with pytest.raises(EquilibriumError):
        run_scene(short, tmp_path / "a", progress=False)
    long = small(dem={"max_settle_time": 5e-3})
    res = run_scene(long, tmp_path / "a", progress=False, resume=tmp_path / "a" / "checkpoint.npz")
    full = run_scene(long, tmp_path / "b", progress=False)
    assert res.state.step == full.state.step and np.array_equal(res.state.kin, full.state.kin)
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["converged"] is True


def test_no_settle_run_reports_its_ratio(tmp_path):
    sim = run_scene(small(dem={"settle": False}), tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["settled"] is None and s["converged"] is (sim.unbalanced_ratio <= 1e-4)
    assert s["converged"] is False  # the end of a 1 ms ramp is not static


def test_yield_excess_detects_a_stress_above_the_surface():
    sc = small(mat={"yield_stress": 1e8})
    sim = Simulation(sc)
    sim.advance(5)
    assert yield_excess(sim)["max_yield_excess"] < 0
    sim.state.s[3] = [3e8, 0.0, 0.0, 0.0]  # intensity 3e8 = 3 sigma_y
    ye = yield_excess(sim)
    assert ye["worst_element"] == 3 and ye["max_yield_excess"] == pytest.approx(2.0) and ye["n_above_yield"] == 1


def test_run_fails_when_the_yield_condition_is_exceeded(tmp_path, monkeypatch):
    """A run that ends with an element outside the yield surface exits 1 (the check fed a broken
    state: the final stress of one element scaled up)."""
    from dem import run

    real = run.yield_excess

    def broken(sim, rtol=1e-6):
        sim.state.s[0] *= 1e3
        return real(sim, rtol)

    monkeypatch.setattr(run, "yield_excess", broken)
    with pytest.raises(EquilibriumError, match="the yield condition is violated: 1 of .* elements"):
        run_scene(small(mat={"yield_stress": 1e8}, bc=None), tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["converged"] is False and s["n_above_yield"] == 1


def test_plastic_frames_and_summary_carry_plastic_strain(tmp_path):
    import meshio

    # a 1 MPa traction on a 0.5 MPa yield stress: yields at the top and hardens (linear, H = E)
    sc = small(mat={"yield_stress": 0.5e6, "hardening": {"kind": "linear", "H": 70e9}})
    sim = run_scene(sc, tmp_path, progress=False)
    last = read_pvd(tmp_path / "dem.pvd")[-1][1]
    m = meshio.read(tmp_path / last)
    assert {"equivalent_plastic_strain", "return_coefficient"} <= set(POINT_FIELDS) <= set(m.point_data)
    ep = np.asarray(m.point_data["equivalent_plastic_strain"])
    assert np.array_equal(ep, sim.state.ep) and ep.max() > 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["max_equivalent_plastic_strain"] == float(ep.max()) and s["n_plastic"] == int(np.sum(ep > 0))
    assert s["max_yield_excess"] <= 1e-6 and s["converged"] is True


# --------------------------------------------------------------------------- memory
def test_dem_memory_estimate_refuses(tmp_path, capsys):
    from dem.memory import check_memory, estimate

    e = estimate(small(dem={"spacing": 1e-5}))
    hexcell = math.sqrt(3) / 2 * 1e-10
    assert e["elements"] == round(0.02 / hexcell) and e["bytes"] > 1e11
    with pytest.raises(SceneError, match=r"^dem.spacing: spacing 1e-05 m gives ~\d+ elements, an estimated [\d.]+ GiB"):
        check_memory(small(dem={"spacing": 1e-5}))
    with pytest.raises(SceneError, match="dem.spacing"):  # the check fed a tiny machine
        check_memory(small(), available=1e6)
    assert check_memory(small(), available=1e12)["elements"] == estimate(small())["elements"]
    f = to_toml(scene_dict(dem={"spacing": 1e-5}), tmp_path / "s.toml")
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    one_line(capsys.readouterr().err, "dem.spacing", "GiB", "use dem.spacing >=")
    assert not (tmp_path / "o").exists()


def test_fem_memory_estimate_refuses(tmp_path, capsys):
    from fem.memory import check_memory, estimate

    sc = small().with_(fem={"mesh_size": 3e-5})
    assert estimate(sc)["dofs"] > 1e8
    with pytest.raises(SceneError, match=r"^fem.mesh_size: mesh size 3e-05 m"):
        check_memory(sc)
    d = scene_dict()
    d["fem"] = {"mesh_size": 3e-5}
    f = to_toml(d, tmp_path / "s.toml")
    assert cli.main(["run", str(f), "--solver", "fem", "--out", str(tmp_path / "o")]) == 2
    one_line(capsys.readouterr().err, "fem.mesh_size", "GiB")
    assert not (tmp_path / "o").exists()


def test_fem_estimate_matches_the_mesher():
    """The triangle count of the estimate within 25 % of the mesher's on a straight-sided scene."""
    from fem.memory import estimate
    from fem.mesh import build_mesh

    sc = small().with_(fem={"mesh_size": 0.01})
    assert estimate(sc)["triangles"] == pytest.approx(build_mesh(sc).n_elements, rel=0.25)


def test_check_prints_memory_estimates(tmp_path, capsys):
    assert cli.main(["check", str(to_toml(scene_dict(), tmp_path / "s.toml"))]) == 0
    out = capsys.readouterr().out
    assert "elements, ~0.2" in out and "DOFs" in out and "GiB of" in out


# --------------------------------------------------------------------------- outputs
def test_fresh_run_removes_stale_outputs(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    stale = ["dem_00007.vtu", "summary.json", "last_good.npz", "fem.vtu", "history.json", ".dem.pvd.abc.tmp",
             "tmpxyz.npz.tmp"]
    for name in stale:
        (out / name).write_text("old")
    (out / "notes.txt").write_text("mine")
    run_scene(small(), out, progress=False)
    names = sorted(p.name for p in out.iterdir())
    assert "notes.txt" in names and "dem_00007.vtu" not in names and "last_good.npz" not in names
    assert not [n for n in names if n.endswith(".tmp") or n.startswith(("fem", "history"))]
    assert json.loads((out / "summary.json").read_text())["converged"] is True
    frames = [f for _, f in read_pvd(out / "dem.pvd")]
    assert sorted(n for n in names if n.startswith("dem_")) == sorted(frames)


def test_resume_removes_only_temporaries(tmp_path):
    (tmp_path / "x.txt").write_text("x")
    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / ".a.tmp").write_text("")
    assert clean_outputs(tmp_path, temporaries_only=True) == [".a.tmp"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json", "x.txt"]


def test_resume_with_changed_scene_refused(tmp_path, capsys):
    run_scene(small(), tmp_path, progress=False, until=1e-4)
    ck = tmp_path / "checkpoint.npz"
    changed = small(bc=[{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "traction", "ty": 2e6}])
    assert scene_hash(changed) != scene_hash(small())
    assert scene_hash(small(dem={"output_interval": 1e-4, "max_settle_time": 1.0})) == scene_hash(small())
    with pytest.raises(CheckpointError, match=r"different scene \(scene hash [0-9a-f]{16} in the checkpoint"):
        run_scene(changed, tmp_path / "x", progress=False, resume=ck)
    d = scene_dict(programme=[["ramp", 2e-3, 1.0]])
    rc = cli.main(["run", str(to_toml(d, tmp_path / "s.toml")), "--out", str(tmp_path), "--no-progress",
                   "--resume", str(ck)])
    assert rc == 2
    one_line(capsys.readouterr().err, "different scene", "without --resume")


# --------------------------------------------------------------------------- progress bar
def test_progress_never_runs_past_its_total(capsys):
    import warnings

    from dem.progress import Progress

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tqdm's "clamping frac" is a TqdmWarning
        bar = Progress(True, 1.0)
        bar.update(0.5)
        bar.update(2.0)  # past the end (settling)
        assert bar.bar.n == pytest.approx(1.0) and bar.last == 1.0
        bar.extend(3.0)
        bar.update(2.5)
        assert bar.bar.n == pytest.approx(2.5) and bar.bar.total == 3.0
        bar.update(1.0)  # never backwards
        assert bar.bar.n == pytest.approx(2.5)
        bar.close()
    assert "clamping" not in capsys.readouterr().err


# --------------------------------------------------------------------------- plastic collapse
PERFECT = {"yield_stress": 0.5e6, "hardening": {"kind": "perfect"}}


def test_bar_above_its_limit_load_collapses(tmp_path):
    """A perfectly plastic bar, fixed at the bottom, under a 1 MPa traction on top: with a 0.5 MPa
    yield stress it cannot carry the load (the displacement keeps growing under the held load);
    with 2 MPa it settles, inside the yield surface."""
    sc = small(mat=PERFECT, dem={"max_settle_time": 1e-3})
    with pytest.raises(EquilibriumError, match=r"plastic collapse - the displacement keeps growing .* elements "
                                               r"yielding: the load exceeds what the body can carry"):
        run_scene(sc, tmp_path / "a", progress=False)
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["converged"] is False and "plastic collapse" in s["failure"] and s["n_yielding"] > 0
    sim = run_scene(small(mat={"yield_stress": 2e6, "hardening": {"kind": "perfect"}}), tmp_path / "b",
                    progress=False)
    s = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert s["converged"] is True and s["max_yield_excess"] <= 1e-6 and sim.unbalanced_ratio < 1e-4


HILL = {
    "mat": {"name": "al", "rho": 2700.0, "E": 70e9, "nu": 0.3, "yield_stress": 250e6, "hardening": {"kind": "perfect"}},
    "geometry": {"kind": "annulus", "center": [0.0, 0.0], "inner_radius": 0.5, "outer_radius": 1.0,
                 "theta": [0.0, 90.0]},
    "programme": [["ramp", 0.0339, 1.0]], "dem": {"spacing": 0.05, "equilibrium_tol": 1e-5}}


def hill_dict(p_over_plim):
    plim = 2 / math.sqrt(3) * 250e6 * math.log(2.0)  # Hill's limit pressure, b/a = 2
    bc = [{"part": "inner", "kind": "pressure", "p": p_over_plim * plim},
          {"part": "start", "kind": "displacement", "uy": 0.0}, {"part": "end", "kind": "displacement", "ux": 0.0}]
    return scene_dict(bc=bc, **HILL)


def test_cli_hill_cylinder_above_the_limit_fails(tmp_path, capsys):
    """The thick cylinder of finding 2 at 1.5 p_lim (coarse: spacing 0.05 m) exits 1 naming the
    plastic collapse; at 0.8 p_lim it exits 0 with every element inside the yield surface."""
    f = to_toml(hill_dict(1.5), tmp_path / "hi.toml")
    assert cli.main(["run", str(f), "--out", str(tmp_path / "hi"), "--no-progress"]) == 1
    # (the coarse cylinder's displacement overshoots during the ramp and then shrinks under the held load,
    # so the growth test does not fire: the no-equilibrium message names the yielding and the collapse)
    one_line(capsys.readouterr().err, "no equilibrium", "elements are yielding", "plastic collapse")
    f = to_toml(hill_dict(0.8), tmp_path / "lo.toml")
    assert cli.main(["run", str(f), "--out", str(tmp_path / "lo"), "--no-progress"]) == 0
    s = json.loads((tmp_path / "lo" / "summary.json").read_text())
    assert s["converged"] is True and s["n_plastic"] > 0 and s["max_yield_excess"] <= 1e-6


def test_checkpoint_without_scene_hash_refused(tmp_path):
    sim = Simulation(small())
    sim.state.save(tmp_path / "old.npz", n=sim.n, n_bonds=sim.packing.n_bonds, dt=sim.dt, phase="load")
    with pytest.raises(CheckpointError, match="has no scene hash"):
        run_scene(small(), tmp_path / "o", progress=False, resume=tmp_path / "old.npz")
