"""Verification suite plumbing (issue 4, items 2, 3, 5; issue 10, item 6): every case runs at tiny
size and must pass the tolerances it declares for that size (nothing looser of the tests' own);
summary.json schema; exit codes (1 with a deliberately broken tolerance, 2 on usage errors);
baseline comparison; report re-rendering; a plastic zone 20 % too large fails its case."""
import json
import os

import numpy as np
import pytest

from benchmarks import cases as C
from benchmarks import cases_plastic as P
from benchmarks import registry, report, verify

os.environ.setdefault("DEMFEM_NO_PYVISTA", "1")


@pytest.fixture(scope="module")
def tiny():
    """All cases at tiny size, run once for the module."""
    return {n: c.run(size="tiny") for n, c in C.CASES.items()}


def test_registry():
    assert list(C.CASES) == ["isotropy", "poisson-range", "lame", "kirsch", "inclusion", "plastic-hole",
                             "plastic-homogeneous", "nl1", "hill-cylinder", "plastic-inclusion", "pair-stress",
                             "strength-homogeneous", "no-tension", "friction-block", "hole-initiation", "brazilian",
                             "energy-balance", "rate-state", "bonding", "friction-pair"]
    assert C.CASES is registry.CASES
    for c in C.CASES.values():
        assert c.tolerances and c.description and set(c.expected_s) == {"tiny", "quick", "full"}


def test_case_results_shape(tiny):
    for n, r in tiny.items():
        assert r["name"] == n and isinstance(r["passed"], bool) and r["wall_s"] > 0
        assert set(r["checks"]) == set(r["tolerances"])
        json.dumps({k: v for k, v in r.items() if k != "arrays"}, default=str)


@pytest.mark.parametrize("name", list(C.CASES))
def test_case_passes_its_tiny_tolerances(tiny, name):
    """The case's own verdict at tiny size, against the tolerances it declares and reports for tiny."""
    r, case = tiny[name], C.CASES[name]
    declared = case.tolerances_for("tiny")
    assert {k: [op, v] for k, (op, v) in r["tolerances"].items()} == \
        {k: [op, list(v) if op == "in" else v] for k, (op, v) in declared.items()}
    for k in declared:
        assert k in r["metrics"] and np.isfinite(r["metrics"][k]), (name, k)
    failed = {k: (r["metrics"][k], r["tolerances"][k]) for k, ok in r["checks"].items() if not ok}
    assert r["passed"], failed


def test_inclusion_reports_scene_values(tiny):
    for contrast in ("stiff", "soft"):
        sc = C.inclusion_scene("tiny", contrast)
        prm = tiny["inclusion"]["params"][contrast]
        assert prm["R"] == registry.region_radius(sc) and prm["S"] == registry.load_values(sc, "traction")["tx"]


def test_hill_collapse_still_counted(tiny):
    """Above the limit load the displacement keeps growing: collapse; below it the rate decays."""
    m = tiny["hill-cylinder"]["metrics"]
    assert m["collapses_above"] == 1.0 and m["above_rate_ratio"] > P.COLLAPSE_RATE_RATIO
    assert m["settles_below"] == 1.0 and m["below_rate_ratio"] < P.COLLAPSE_RATE_RATIO


def _grow(x, zone, A, factor, allowed):
    """``zone`` grown outwards within ``allowed`` (the nearest elements first) to ``factor`` times its area."""
    from scipy.spatial import cKDTree

    out = zone.copy()
    dist, _ = cKDTree(x[zone]).query(x)
    for k in np.argsort(dist):
        if A[out].sum() >= factor * A[zone].sum():
            break
        out[k] |= bool(allowed[k])
    return out


@pytest.mark.parametrize("name", ["plastic-hole", "plastic-inclusion"])
def test_plastic_zone_too_large_fails(tiny, name):
    """A DEM plastic zone 20 % larger than the FEM's fails its case (at tiny and quick tolerances),
    the FEM's own zone passes, and the run's zone reproduces the run's metrics."""
    r, case = tiny[name], C.CASES[name]
    a = r["arrays"]
    x, A, inner, ep_f = a["dem_x"], a["dem_area"], a["dem_inner"], a["fem_ep_at_dem"] > 1e-5
    matrix = a.get("dem_matrix")
    everywhere = np.ones(len(A), bool)

    def verdict(ep_d, size="tiny"):
        m = dict(r["metrics"], **P.zone_metrics(A, ep_d, ep_f, inner, matrix))
        return m, case.evaluate(m, size)

    assert verdict(a["dem_ep"] > 1e-5)[0] == r["metrics"]
    m, (_, checks, passed) = verdict(ep_f)
    zone_keys = [k for k in case.tolerances if "plastic_area_ratio" in k or "jaccard" in k]
    assert m["plastic_area_ratio"] == 1.0 and all(checks[k] for k in zone_keys) and passed == r["passed"]
    grow = [("plastic_area_ratio", ep_f, everywhere)]
    if matrix is not None:
        grow.append(("matrix_plastic_area_ratio", ep_f & matrix, matrix.astype(bool)))
    for key, zone, allowed in grow:
        big = ep_f | _grow(x, zone, A, 1.2, allowed)
        for size in ("tiny", "quick"):
            m, (_, checks, passed) = verdict(big, size)
            assert m[key] >= 1.2 - 1e-9 and not checks[key] and not passed, (key, size, m[key])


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
    # the surface layers next to the gated metrics (issue 12): layer 0 to 3, with their measured values
    md = (out / "report.md").read_text()
    assert "Surface layers (0: the surface):" in md
    for k in range(4):
        assert f"| {k} | {report._fmt(c['metrics'][f'layer{k}.tensor_l2'])} |" in md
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


def test_report_html_renders_inline_markdown():
    assert report.inline("read *what vs what* and `a*b`, **bold**") == \
        "read <em>what vs what</em> and <code>a*b</code>, <strong>bold</strong>"
    assert report.inline("2 * 3 * 4 <b>") == "2 * 3 * 4 &lt;b&gt;"
    html = report._html(["# T", "*caption*", "- a `x` note", "| `m` | *v* |", "|---|---|"], [])
    assert "<p><em>caption</em></p>" in html and "<code>x</code>" in html and "<th><code>m</code></th>" in html
    assert "*" not in html.split("<body>")[1] and "`" not in html


def test_verify_progress_per_phase(tmp_path, capsys, monkeypatch):
    """A case's phases print one line each on stderr while verify runs it (and only then)."""
    def runner(size):
        registry.phase("first phase")
        registry.phase("second phase")
        return dict(metrics={"m": 1.0})

    monkeypatch.setitem(registry.CASES, "fake", registry.Case("fake", "a fake case", runner, {"m": ("<=", 2.0)},
                                                              dict(tiny=1, quick=1, full=1)))
    assert verify.main(["--case", "fake", "--size", "tiny", "--out", str(tmp_path), "--no-vtk"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "fake:" in ln]
    assert len(lines) == 2 and "first phase" in lines[0] and "second phase" in lines[1] and "(+" in lines[0]
    registry.CASES["fake"].run(size="tiny")              # outside verify: silent
    assert "phase" not in capsys.readouterr().err
