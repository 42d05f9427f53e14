"""The ``demfem`` command line: run (DEM/FEM), check, verify/bench/report, exit codes, and a
smoke test of every example scene at a coarse spacing with a physical check."""
import json
import math
import subprocess
import sys
import types
from pathlib import Path

import pytest

from benchmarks import cli
from dem.output import read_pvd
from scene import load_scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run_cli(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_clean_error(err):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert lines and lines[-1].startswith("error: "), err
    assert "Traceback" not in err
    errors = [ln for ln in lines if ln.startswith("error")]
    assert len(errors) == 1, err


# --------------------------------------------------------------------------- examples
def _summary(out):
    return json.loads((out / "summary.json").read_text())


def check_kirsch(sc, s):
    tx = sc.bcs[0].values["tx"]
    h = sc.geometry.height / 2
    assert s["reactions"]["left"][0] == pytest.approx(-tx * h * sc.physics.thickness, rel=0.02)


def check_inclusion(sc, s):
    tx = sc.bcs[0].values["tx"]
    h = sc.geometry.y1 - sc.geometry.y0
    assert s["reactions"]["left"][0] == pytest.approx(-tx * h * sc.physics.thickness, rel=0.02)


def check_uniaxial(sc, s):
    m = sc.materials[0]
    eyy = sc.bcs[1].values["uy"] / (sc.geometry.y1 - sc.geometry.y0)
    width = sc.geometry.x1 - sc.geometry.x0
    f = m.E / (1 - m.nu ** 2) * eyy * width * sc.physics.thickness   # plane strain, free sides
    assert s["reactions"]["top"][1] == pytest.approx(f, rel=0.03)
    assert s["reactions"]["bottom"][1] == pytest.approx(-f, rel=0.03)


def check_periodic(sc, s):
    m = sc.materials[0]
    exx = sc.bcs[0].values["exx"]
    S = s["macro_stress"]
    assert S["Sxx"] == pytest.approx((m.lam + 2 * m.G) * exx, rel=1e-3)
    assert S["Syy"] == pytest.approx(m.lam * exx, rel=1e-3)
    assert S["Szz"] == pytest.approx(m.lam * exx, rel=1e-3)
    assert abs(S["Sxy"]) < 1e-6 * m.G * exx


def check_lame(sc, s):
    # equilibrium of the quarter ring: each symmetry edge carries p * a (per thickness)
    p, a = sc.bcs[0].values["p"], sc.geometry.inner_radius
    assert abs(s["reactions"]["start"][1]) == pytest.approx(p * a * sc.physics.thickness, rel=0.03)
    assert abs(s["reactions"]["end"][0]) == pytest.approx(p * a * sc.physics.thickness, rel=0.03)


def check_friction_pair(sc, s):
    # the block slides at mu: the drive's reaction over the applied normal force (sigma_n x the top's
    # length); the base's support takes the same tangential force back
    ty = next(bc.values["ty"] for bc in sc.bcs if bc.kind == "traction")
    mu = sc.interfaces[0].friction.mu_kinetic
    n = -ty * 0.047 * sc.physics.thickness
    assert s["reactions"]["top"][0] == pytest.approx(mu * n, rel=0.01)
    assert s["reactions"]["bottom"][0] == pytest.approx(-mu * n, rel=0.02)


SMOKE = {"lame": 0.1, "kirsch": 0.1, "inclusion": 0.1, "uniaxial": 0.05, "periodic": 0.02, "friction_pair": 0.002}
CHECKS = {"lame": check_lame, "kirsch": check_kirsch, "inclusion": check_inclusion, "uniaxial": check_uniaxial,
          "periodic": check_periodic, "friction_pair": check_friction_pair}


def test_every_example_is_covered():
    assert {p.stem for p in EXAMPLES.glob("*.toml")} == set(SMOKE)


@pytest.mark.parametrize("name", sorted(SMOKE))
def test_example_check(name, capsys):
    rc, out, err = run_cli(["check", EXAMPLES / f"{name}.toml"], capsys)
    assert rc == 0, err
    assert "valid" in out and "elements" in out
    sc = load_scene(EXAMPLES / f"{name}.toml")
    # loading slow compared with the wave transit time, a few thousand elements at most
    c_p = max(math.sqrt(m.p_wave_modulus(sc.physics.plane) / m.rho) for m in sc.materials)
    x0, y0, x1, y1 = sc.geometry.bbox
    if name != "lame":  # lame.toml is not ours
        assert sc.loading.duration >= 30 * max(x1 - x0, y1 - y0) / c_p
    d = sc.dem.spacing or sc.length_scale / 40
    assert sc.geometry.area / (math.sqrt(3) / 2 * d * d) < 4000


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_example_dem_smoke(name, tmp_path, capsys):
    out = tmp_path / name
    rc, stdout, err = run_cli(["run", EXAMPLES / f"{name}.toml", "--solver", "dem", "--out", out,
                               "--no-progress", "--set", f"dem.spacing={SMOKE[name]}"], capsys)
    assert rc == 0, err
    assert "final load factor" in stdout and "max intensity" in stdout
    sc = load_scene(EXAMPLES / f"{name}.toml").with_(dem=dict(spacing=SMOKE[name]))
    s = _summary(out)
    assert s["load_factor"] == pytest.approx(sc.loading.factors[-1])
    CHECKS[name](sc, s)
    entries = read_pvd(out / "dem.pvd")
    assert len(entries) >= 2 and all((out / f).is_file() for _, f in entries)
    assert (out / "checkpoint.npz").is_file()


def test_fem_run(tmp_path, capsys):
    rc, out, err = run_cli(["run", EXAMPLES / "uniaxial.toml", "--solver", "fem", "--out", tmp_path,
                            "--set", "fem.mesh_size=0.1", "--set", "fem.order=1"], capsys)
    assert rc == 0, err
    assert "reaction top" in out and "fem" in out


def test_fem_missing(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "fem", types.ModuleType("fem"))  # a fem without run()
    rc, out, err = run_cli(["run", EXAMPLES / "uniaxial.toml", "--solver", "fem", "--out", tmp_path], capsys)
    assert rc == 2
    assert_clean_error(err)
    assert "FEM solver is not available" in err


def test_fem_failure_exit_1(tmp_path, capsys, monkeypatch):
    mod = types.ModuleType("fem")

    class FemError(RuntimeError):
        pass

    def run(scene, out_dir):
        raise FemError("no convergence at increment 3")

    mod.FemError, mod.run = FemError, run
    monkeypatch.setitem(sys.modules, "fem", mod)
    rc, out, err = run_cli(["run", EXAMPLES / "uniaxial.toml", "--solver", "fem", "--out", tmp_path], capsys)
    assert rc == 1
    assert_clean_error(err)
    assert "increment 3" in err


# --------------------------------------------------------------------------- resume via the CLI
def test_cli_resume(tmp_path, capsys):
    args = ["run", EXAMPLES / "uniaxial.toml", "--out", tmp_path, "--no-progress",
            "--set", "dem.spacing=0.1", "--set", "loading.programme=[['ramp', 2e-3, 1.0]]"]
    rc, _, err = run_cli(args, capsys)
    assert rc == 0, err
    s1 = _summary(tmp_path)
    rc, out, err = run_cli(args + ["--resume", tmp_path / "checkpoint.npz"], capsys)
    assert rc == 0, err
    assert _summary(tmp_path)["steps"] == s1["steps"]
    rc, out, err = run_cli(args[:-2] + ["--set", "dem.spacing=0.05", "--resume", tmp_path / "checkpoint.npz"],
                           capsys)
    assert rc == 2
    assert_clean_error(err)
    assert "does not match" in err


# --------------------------------------------------------------------------- verify, bench, report
VERIFY_OPTIONS = ["--quick", "--case", "--out", "--baseline", "--baseline-tol", "--tolerance-scale", "--size",
                  "--list", "--no-vtk"]


def _options(help_text):
    return {w.rstrip(",") for w in help_text.split() if w.startswith("--")}


def test_verify_one_parser_for_both_entry_points(capsys):
    """`demfem verify` and `python -m benchmarks.verify` document and take the same options."""
    rc, out_cli, _ = run_cli(["verify", "--help"], capsys)
    assert rc == 0 and out_cli.startswith("usage: demfem verify")
    p = subprocess.run([sys.executable, "-m", "benchmarks.verify", "--help"], capture_output=True, text=True,
                       timeout=120, cwd=Path(__file__).resolve().parent.parent)
    assert p.returncode == 0 and p.stdout.startswith("usage: demfem verify")
    assert _options(out_cli) == _options(p.stdout) == set(VERIFY_OPTIONS) | {"--help"}


def test_verify_takes_every_documented_option(tmp_path, capsys, monkeypatch):
    seen = {}
    from benchmarks import verify

    def fake_run(self, quick=True, *, size=None, tolerance_scale=None):
        seen.update(size=size, tolerance_scale=tolerance_scale)
        return dict(name=self.name, description="", size=size, metrics={"m": 1.0}, tolerances={"m": ["<=", 2.0]},
                    checks={"m": True}, passed=True, params={}, notes=[], wall_s=0.1, arrays={})

    from benchmarks import registry
    monkeypatch.setattr(registry.Case, "run", fake_run)
    rc, out, err = run_cli(["verify", "--quick", "--case", "lame", "--out", tmp_path / "v", "--baseline-tol", "0.2",
                            "--tolerance-scale", "0.5", "--size", "tiny", "--no-vtk"], capsys)
    assert rc == 0, err
    assert seen == dict(size="tiny", tolerance_scale=0.5)
    s = _summary(tmp_path / "v")
    assert s["size"] == "tiny" and not (tmp_path / "v" / "verify.pvd").exists()
    rc, out, err = run_cli(["verify", "--list"], capsys)
    assert rc == 0 and "hill-cylinder" in out
    assert verify.main(["--list"]) == 0


@pytest.mark.parametrize("value", ["-1", "nan", "x"])
def test_verify_bad_tolerance_scale(value, capsys):
    rc, out, err = run_cli(["verify", "--list", "--tolerance-scale", value], capsys)
    assert rc == 2
    assert_clean_error(err)
    assert "--tolerance-scale" in err and (value in err or "invalid float" in err)


def test_verify_bad_tolerance_scale_env(capsys, monkeypatch):
    monkeypatch.setenv("DEMFEM_TOL_SCALE", "-2")
    rc, out, err = run_cli(["verify", "--list"], capsys)
    assert rc == 2
    assert_clean_error(err)
    assert "DEMFEM_TOL_SCALE must be a finite number >= 0, got '-2'" in err


@pytest.mark.parametrize("content, msg", [("", "not valid JSON"), ("{not json", "not valid JSON"),
                                          ("[]", "no 'cases' list"), ('{"cases": []}', "holds no cases"),
                                          ('{"cases": [{"metrics": {}}]}', "cases[0] is malformed"),
                                          (None, "cannot read baseline")])
def test_verify_bad_baseline_is_an_error(content, msg, tmp_path, capsys, monkeypatch):
    from benchmarks import registry
    monkeypatch.setattr(registry.Case, "run", lambda *a, **k: pytest.fail("no case may run on a bad baseline"))
    base = tmp_path / "base.json"
    if content is not None:
        base.write_text(content)
    rc, out, err = run_cli(["verify", "--case", "lame", "--out", tmp_path / "v", "--baseline", base], capsys)
    assert rc == 2
    assert_clean_error(err)
    assert msg in err and str(base) in err
    assert not (tmp_path / "v" / "summary.json").exists()


@pytest.mark.parametrize("which, argv, mod", [("dem", ["--sizes", "1e4", "--threads", "1"], "benchmarks.dem_speed"),
                                              ("fem", ["--out", "f.json", "--dofs", "1e4"], "benchmarks.fem_speed")])
def test_bench_passes_options_through(which, argv, mod, capsys, monkeypatch):
    seen = {}
    fake = types.ModuleType(mod)
    fake.main = lambda a: seen.setdefault("argv", a) and 0
    monkeypatch.setitem(sys.modules, mod, fake)
    import benchmarks
    monkeypatch.setattr(benchmarks, mod.split(".")[1], fake, raising=False)
    rc, out, err = run_cli(["bench", which, *argv], capsys)
    assert rc == 0, err
    assert seen["argv"] == argv


def test_bench_usage(capsys):
    rc, out, _ = run_cli(["bench", "dem", "--help"], capsys)
    assert rc == 0 and out.startswith("usage: demfem bench dem") and "--sizes" in out
    rc, out, err = run_cli(["bench", "fem"], capsys)              # fem_speed needs --out
    assert rc == 2 and "--out" in err and "Traceback" not in err
    rc, out, err = run_cli(["bench", "gpu"], capsys)
    assert rc == 2
    assert_clean_error(err)


def test_bench_runs_the_dem_benchmark(tmp_path, capsys):
    """`demfem bench dem` really runs benchmarks/dem_speed.py (one small size, one thread)."""
    p = subprocess.run([sys.executable, "-m", "benchmarks.cli", "bench", "dem", "--sizes", "1e3", "--threads", "1",
                        "--repeats", "1", "--json", str(tmp_path / "d.json")], capture_output=True, text=True,
                       timeout=300, cwd=Path(__file__).resolve().parent.parent)
    assert p.returncode == 0, p.stderr
    rows = json.loads((tmp_path / "d.json").read_text())
    assert len(rows) == 1 and rows[0]["threads"] == 1 and 900 <= rows[0]["n"] <= 1100
    assert rows[0]["element_steps_per_s"] > 0 and str(rows[0]["n"]) in p.stdout


def test_report_delegation(capsys, monkeypatch):
    seen = {}
    fake = types.ModuleType("benchmarks.report")
    fake.main = lambda argv: seen.setdefault("argv", argv) and 0
    monkeypatch.setitem(sys.modules, "benchmarks.report", fake)
    import benchmarks
    monkeypatch.setattr(benchmarks, "report", fake, raising=False)
    rc, out, err = run_cli(["report", "somedir"], capsys)
    assert rc == 0, err
    assert seen["argv"] == ["somedir"]


@pytest.mark.parametrize("content, msg", [("{", "is not valid JSON"), ('{"cases": 3}', "no 'cases' list"),
                                          ('{"cases": [{"name": "a", "tolerances": {"m": 1}}]}',
                                           "cases[0] is malformed")])
def test_report_malformed_summary(content, msg, tmp_path, capsys):
    (tmp_path / "summary.json").write_text(content)
    rc, out, err = run_cli(["report", tmp_path], capsys)
    assert rc == 2
    assert_clean_error(err)
    assert msg in err and str(tmp_path / "summary.json") in err
    p = subprocess.run([sys.executable, "-m", "benchmarks.cli", "report", str(tmp_path)], capture_output=True,
                       text=True, timeout=120, cwd=Path(__file__).resolve().parent.parent)
    assert p.returncode == 2 and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_delegation_failure_code(capsys, monkeypatch):
    fake = types.ModuleType("benchmarks.report")
    fake.main = lambda argv: 1
    monkeypatch.setitem(sys.modules, "benchmarks.report", fake)
    import benchmarks
    monkeypatch.setattr(benchmarks, "report", fake, raising=False)
    assert cli.main(["report", "d"]) == 1


# --------------------------------------------------------------------------- usage errors
@pytest.mark.parametrize("argv", [[], ["frobnicate"], ["run"], ["run", "x.toml"],
                                  ["run", "x.toml", "--out", "o", "--solver", "abaqus"],
                                  ["check"], ["report"]])
def test_usage_errors(argv, capsys):
    rc, out, err = run_cli(argv, capsys)
    assert rc == 2
    assert_clean_error(err)


def test_help(capsys):
    rc, out, _ = run_cli(["--help"], capsys)
    assert rc == 0 and "run" in out and "verify" in out


def test_set_override(tmp_path, capsys):
    rc, out, err = run_cli(["check", EXAMPLES / "kirsch.toml", "--set", "dem.spacing=0.05",
                            "--set", "materials[0].E=100e9", "--set", "scene.name=\"k2\""], capsys)
    assert rc == 0, err
    assert "spacing 0.05 m" in out and "E 1e+11" in out and "k2" in out
    rc, out, err = run_cli(["check", EXAMPLES / "kirsch.toml", "--set", "dem.spacingg=0.05"], capsys)
    assert rc == 2 and "dem.spacingg" in err
    assert_clean_error(err)
    rc, out, err = run_cli(["check", EXAMPLES / "kirsch.toml", "--set", "novalue"], capsys)
    assert rc == 2 and "KEY=VALUE" in err
    rc, out, err = run_cli(["check", EXAMPLES / "kirsch.toml", "--set", "materials[3].E=1"], capsys)
    assert rc == 2 and "[3]" in err


def test_subprocess_cli(tmp_path):
    p = subprocess.run([sys.executable, "-m", "benchmarks.cli", "check", str(EXAMPLES / "periodic.toml")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene\n")
    p = subprocess.run([sys.executable, "-m", "benchmarks.cli", "check", str(bad)], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2
    assert_clean_error(p.stderr)
