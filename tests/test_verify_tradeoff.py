"""Speed/accuracy study plumbing (issue 4, item 4): one tiny point per case, local and Dask runs."""
import json

import numpy as np

from benchmarks import tradeoff


def test_tradeoff_local_and_outputs(tmp_path):
    jobs = [("lame", dict(tradeoff.BASE, per_length=5, transits=5.0)),
            ("lame", dict(tradeoff.BASE, per_length=10, transits=5.0)),
            ("kirsch", dict(tradeoff.BASE, per_length=4, transits=5.0))]
    rows = tradeoff.run_all(jobs, workers=1, progress=lambda s: None)
    assert all(np.isfinite(r["error"]) and r["dem_cpu_s"] >= 0 for r in rows)
    lame = [r for r in rows if r["case"] == "lame"]
    assert lame[1]["elements"] > lame[0]["elements"]
    res = tradeoff.write(tmp_path, rows)
    assert (tmp_path / "pareto.png").exists() and (tmp_path / "tradeoff.md").exists()
    d = json.loads((tmp_path / "tradeoff.json").read_text())
    assert len(d["rows"]) == 3 and d["pareto"]["lame"]
    assert res["cheapest"]["lame"]["0.05"] is None or res["cheapest"]["lame"]["0.05"]["error"] <= 0.05


def test_tradeoff_points():
    pts = tradeoff.points("lame", quick=True)
    assert pts[0] == dict(tradeoff.BASE, per_length=40)
    assert len(pts) == len({json.dumps(p, sort_keys=True) for p in pts})


def test_tradeoff_dask_in_process():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        rows = tradeoff.run_all([("lame", dict(tradeoff.BASE, per_length=5, transits=5.0))],
                                scheduler=cl.scheduler_address, progress=lambda s: None)
    assert len(rows) == 1 and np.isfinite(rows[0]["error"])
