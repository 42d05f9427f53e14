"""Verification suite plumbing (issue 4, items 2, 3, 5): every case smoke-runs at tiny size with a
physics assertion; summary.json schema; exit codes (1 with a deliberately broken tolerance,
2 on usage errors); baseline comparison; report re-rendering."""
import json
import os

import pytest

from benchmarks import cases as C
from benchmarks import report, verify

os.environ.setdefault("DEMFEM_NO_PYVISTA", "1")


@pytest.fixture(scope="module")
def tiny():
    """All cases at tiny size, run once for the module."""
    return {n: c.run(size="tiny") for n, c in C.CASES.items()}


def test_registry():
    assert set(C.CASES) == {"isotropy", "poisson-range", "lame", "kirsch", "inclusion",
                            "plastic-homogeneous", "nl1", "hill-cylinder", "plastic-hole",
                            "plastic-inclusion"}
    for c in C.CASES.values():
        assert c.tolerances and c.description and set(c.expected_s) == {"tiny", "quick", "full"}


def test_case_results_shape(tiny):
    for n, r in tiny.items():
        assert r["name"] == n and isinstance(r["passed"], bool) and r["wall_s"] > 0
        assert set(r["checks"]) == set(r["tolerances"])
        for k in r["tolerances"]:
            assert k in r["metrics"], (n, k)
        json.dumps({k: v for k, v in r.items() if k != "arrays"}, default=str)


def test_isotropy_physics(tiny):
    m = tiny["isotropy"]["metrics"]
    assert m["hex.E_spread"] < 1e-4 and m["hex.E_err"] < 1e-4
    assert m["random.E_err"] < 0.02
    assert m["square_pairwise.E_spread"] > 0.1          # the classical square lattice is anisotropic


def test_poisson_range_physics(tiny):
    r = tiny["poisson-range"]
    assert r["metrics"]["strain.nu_rel_err_max"] < 5e-3
    assert r["metrics"]["lagged_boundary_mismatches"] == 0.0
    a = r["arrays"]
    nu = a["nu"]
    # the lagged scheme diverges at nu = -0.9 in both planes, plane stress already at -0.4
    assert a["strain_lagged_diverged"][nu == -0.9].all() and a["stress_lagged_diverged"][nu == -0.4].all()
    assert not a["strain_lagged_diverged"][nu == 0.3].any()


def test_lame_physics(tiny):
    m = tiny["lame"]["metrics"]
    assert m["fem_vs_exact.interior.tensor.l2"] < 0.01
    assert m["dem_vs_exact.interior.tensor.l2"] < 0.15      # coarse (a/d = 10) DEM, first order
    assert m["load_resultant_err"] < 0.01                    # the pressure resultant p a on the cut


def test_kirsch_physics(tiny):
    m = tiny["kirsch"]["metrics"]
    assert 3.2 < m["scf_fem"] < 3.5          # plate 10 R wide: above Kirsch's 3 (Heywood strip: 3.14)
    assert 2.8 < m["scf_dem"] < 4.0
    assert m["scf_fit_bias"] < 0.02


def test_inclusion_physics(tiny):
    m = tiny["inclusion"]["metrics"]
    assert m["stiff.fem_sxx_in"] > 1.1e8 > 0.8e8 > m["soft.fem_sxx_in"]   # stiff attracts, soft sheds load
    assert m["stiff.dem_sxx_in"] > 1.05e8 and m["soft.dem_sxx_in"] < 0.8e8
    assert m["stiff.fem_vs_exact"] < 0.08


def test_plastic_cases_physics(tiny):
    assert tiny["plastic-homogeneous"]["metrics"]["max_err"] < 0.01
    assert tiny["nl1"]["metrics"]["max_rel_err"] < 0.02
    m = tiny["hill-cylinder"]["metrics"]
    assert m["elastic_bore_err"] < 0.05 and m["settles_below"] == 1.0
    assert m["front_err_in_elements"] <= 1.0      # measured 0.5 (tiny and quick)
    assert tiny["plastic-hole"]["metrics"]["curve_max_dev"] < 0.05


def test_plastic_inclusion_physics(tiny):
    r = tiny["plastic-inclusion"]
    m, S = r["metrics"], r["params"]["S"]               # measured at tiny (R/d = 6): 0.0088, 0.0054, 0.71, 0.052
    assert m["curve_max_dev"] < 0.02
    assert m["inside_err_fem"] < 0.02
    assert m["inclusion_plastic_fraction_fem"] == 1.0    # the soft inclusion yields throughout
    assert 0.2 * S < m["fem_syy_in"] < 0.4 * S           # and sheds load (measured 0.30 S)
    assert m["matrix_plastic_zone_jaccard"] > 0.6 and m["plastic_area_ratio"] > 0.7
    assert m["inclusion_mean_ep_err"] < 0.1


def test_broken_tolerance_fails(tiny):
    r = C.CASES["lame"].run(size="tiny", tolerance_scale=0.0)
    assert not r["passed"]


def test_verify_main_exit_codes_and_outputs(tmp_path, capsys):
    out = tmp_path / "v"
    rc = verify.main(["--size", "tiny", "--case", "lame", "--out", str(out)])
    assert rc in (0, 1)
    s = json.loads((out / "summary.json").read_text())
    assert s["schema"] == verify.SCHEMA and s["size"] == "tiny"
    assert {"numpy", "numba", "scikit-fem", "demfem"} <= set(s["versions"])
    c = s["cases"][0]
    for key in ("name", "metrics", "tolerances", "passed", "wall_s", "params", "checks"):
        assert key in c
    assert rc == (0 if s["passed"] else 1)
    assert (out / "report.md").exists() and (out / "lame.npz").exists() and (out / "verify.pvd").exists()
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html
    # deliberately broken tolerance -> exit code 1; baseline comparison flags the regression
    rc2 = verify.main(["--size", "tiny", "--case", "lame", "--out", str(tmp_path / "b"),
                       "--tolerance-scale", "0", "--no-vtk"])
    assert rc2 == 1
    base = json.loads((out / "summary.json").read_text())
    for cc in base["cases"]:
        cc["metrics"] = {k: v * 0.5 for k, v in cc["metrics"].items()}
    (tmp_path / "base.json").write_text(json.dumps(base))
    rc3 = verify.main(["--size", "tiny", "--case", "lame", "--out", str(tmp_path / "c"), "--no-vtk",
                       "--baseline", str(tmp_path / "base.json"), "--tolerance-scale", "100"])
    assert rc3 == 1
    s3 = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert s3["passed"] and s3["baseline"]["regressions"]
    # report re-renders from the folder alone
    (out / "report.md").unlink()
    assert report.main([str(out)]) == 0 and (out / "report.md").exists()


def test_usage_errors(tmp_path):
    assert verify.main(["--case", "nope", "--out", str(tmp_path)]) == 2
    assert verify.main(["--bogus"]) == 2
    assert verify.main(["--baseline", str(tmp_path / "missing.json"), "--out", str(tmp_path)]) == 2
    assert report.main([str(tmp_path / "nothing")]) == 2


def test_namespace_args(tmp_path):
    import argparse

    ns = argparse.Namespace(quick=True, case=["nope"], out=str(tmp_path), baseline=None)
    assert verify.main(ns) == 2
