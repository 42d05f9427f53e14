"""Ctrl-C and SIGTERM (issue 11, finding 3; acceptance 4). A DEM run sent SIGINT or SIGTERM in a
subprocess stops at the next chunk boundary, writes ``checkpoint.npz``, a frame and a summary
marked not finished, prints how to resume and exits 130 / 143; ``--resume`` then ends with the
same ``summary.json`` (wall time aside) and the same frames as an uninterrupted run (one numba
thread). The FEM keeps its last converged increment."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np
import pytest

from benchmarks import cli
from dem.output import read_pvd

ROOT = Path(__file__).resolve().parents[1]

SCENE = """
[scene]
name = "intr"
[[materials]]
name = "al"
rho = 2700.0
E = 70e9
nu = 0.3
[geometry]
kind = "rectangle"
x1 = 0.1
y1 = 0.2
[[bc]]
part = "bottom"
kind = "fixed"
[[bc]]
part = "top"
kind = "traction"
ty = 1e6
[loading]
programme = [["ramp", 0.01, 1.0]]
[dem]
spacing = 0.005
equilibrium_tol = 1e-4
output_interval = 0.002
"""


def demfem(*args, **kw):
    env = dict(os.environ, NUMBA_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "benchmarks.cli", *map(str, args)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("intr")
    f = d / "intr.toml"
    f.write_text(SCENE)
    return f


@pytest.fixture(scope="module")
def reference(scene_file):
    out = scene_file.parent / "full"
    p = demfem("run", scene_file, "--out", out, "--no-progress")
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    return out


def summary_without_wall(out):
    s = json.loads((out / "summary.json").read_text())
    s.pop("wall_time")
    return s


def frames(out):
    entries = read_pvd(out / "dem.pvd")
    data = []
    for _, f in entries:
        m = meshio.read(out / f)
        data.append((m.points, {k: np.asarray(v) for k, v in m.point_data.items()}))
    return entries, data


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_then_resume_equals_uninterrupted(signum, scene_file, reference):
    out = scene_file.parent / f"part-{signal.Signals(signum).name}"
    p = demfem("run", scene_file, "--out", out, "--no-progress")
    t0 = time.monotonic()
    while not (out / "dem_00002.vtu").exists():  # the run is 2/5 through its ramp
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 300
        time.sleep(0.01)
    time.sleep(0.1)  # most often mid-way between two output times (the in-process test below covers both)
    p.send_signal(signum)
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 128 + signum, (stdout, err)
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    ck = out / "checkpoint.npz"
    name = signal.Signals(signum).name
    assert f"interrupted ({name})" in lines[0] and f"--resume {ck}" in lines[0], err
    assert ck.is_file()
    s = json.loads((out / "summary.json").read_text())
    assert s["finished"] is False and s["converged"] is False and s["failure"] == f"interrupted by {name}"
    assert 0.004 <= s["t"] < 0.01  # stopped mid-ramp, at a chunk boundary
    assert not [f.name for f in out.iterdir() if f.name.endswith(".tmp")]

    p = demfem("run", scene_file, "--out", out, "--no-progress", "--resume", ck)
    stdout, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    assert summary_without_wall(out) == summary_without_wall(reference)
    e_part, d_part = frames(out)
    e_full, d_full = frames(reference)
    assert e_part == e_full
    for (pp, dp), (pf, df) in zip(d_part, d_full):
        assert np.array_equal(pp, pf) and dp.keys() == df.keys()
        for k in dp:
            assert np.array_equal(dp[k], df[k]), k
    # no frame beyond those of the index is left behind (the interruption's frame was overwritten)
    assert sorted(f.name for f in out.glob("dem_*.vtu")) == sorted(f for _, f in e_full)


# --------------------------------------------------------------------------- FEM
PLASTIC = {"materials[0].yield_stress": 0.6e6}


def plastic_scene(tmp_path):
    from tests.test_bad_input import to_toml, variant

    d = variant(**PLASTIC)
    d["fem"] = {"mesh_size": 0.05, "increments": 6}
    f = tmp_path / "p.toml"
    f.write_text(to_toml(d))
    return f


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_fem_interrupt_keeps_last_converged_increment(signum, tmp_path, monkeypatch, capsys):
    from fem import solver

    real = solver._newton
    calls = []

    def newton(*a, **k):
        calls.append(1)
        if len(calls) == 4:  # during the fourth increment
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            os.kill(os.getpid(), signal.SIGTERM)  # the CLI turns it into a KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(solver, "_newton", newton)
    out = tmp_path / "o"
    before = signal.getsignal(signal.SIGTERM)
    rc = cli.main(["run", str(plastic_scene(tmp_path)), "--solver", "fem", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 128 + signum, err
    assert signal.getsignal(signal.SIGTERM) is before  # the CLI's handler is removed again
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted; the last converged increment" in lines[0], err
    h = json.loads((out / "history.json").read_text())
    assert h["converged"] is False and "interrupted" in h["message"]
    assert len(h["history"]) == 4  # the initial state and three converged increments
    assert h["history"][-1]["factor"] == pytest.approx(3 / 6)
    assert (out / "fem.vtu").is_file()


def test_fem_interrupt_in_the_first_increment_keeps_the_initial_state(tmp_path, monkeypatch, capsys):
    from fem import solver

    def newton(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(solver, "_newton", newton)
    out = tmp_path / "o"
    rc = cli.main(["run", str(plastic_scene(tmp_path)), "--solver", "fem", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 130
    # the initial (zero) state is the last converged one: it is written, marked not converged
    h = json.loads((out / "history.json").read_text())
    assert h["converged"] is False and len(h["history"]) == 1
    assert "error:" in err and "Traceback" not in err


# --------------------------------------------------------------------------- in-process, deterministic
def test_interrupt_between_output_times_then_resume(tmp_path, monkeypatch):
    """SIGINT delivered during a chunk that ends between two output times: the run writes an extra
    frame of the interrupted state (listed in dem.pvd, flagged in the checkpoint), which the resumed
    run drops again, so that the frames and the summary equal an uninterrupted run's."""
    import numba

    from dem.run import RunInterrupted, run_scene
    from dem.simulation import Simulation
    from tests.test_run_failures import small

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        sc = small(dem={"output_interval": 2.5e-4, "equilibrium_tol": 1e-5})
        before = signal.getsignal(signal.SIGINT)  # (SIG_IGN when the tests run as a background job)
        n_out = round(2.5e-4 / Simulation(sc).dt)  # steps between output times
        full = run_scene(sc, tmp_path / "full", progress=False, chunk=n_out // 4)
        real = Simulation.advance

        def advance(self, n, *a, **k):
            done = real(self, n, *a, **k)
            if self.state.step >= n_out + n_out // 2 and not getattr(self, "_sent", False):
                self._sent = True
                os.kill(os.getpid(), signal.SIGINT)  # the handler sets a flag; the chunk ends normally
            return done

        monkeypatch.setattr(Simulation, "advance", advance)
        with pytest.raises(RunInterrupted) as e:
            run_scene(sc, tmp_path / "part", progress=False, chunk=n_out // 4)
        monkeypatch.setattr(Simulation, "advance", real)
        assert e.value.exit_code == 130
        part = tmp_path / "part"
        entries = read_pvd(part / "dem.pvd")
        t_int = e.value.sim.state.t
        assert entries[-1][0] == t_int and abs(t_int / 2.5e-4 - round(t_int / 2.5e-4)) > 0.1  # off the grid
        assert signal.getsignal(signal.SIGINT) is before  # handlers restored

        res = run_scene(sc, part, progress=False, resume=part / "checkpoint.npz", chunk=n_out // 4)
        assert res.state.step == full.state.step and np.array_equal(res.state.kin, full.state.kin)
        assert read_pvd(part / "dem.pvd") == read_pvd(tmp_path / "full" / "dem.pvd")
        assert summary_without_wall(part) == summary_without_wall(tmp_path / "full")
    finally:
        numba.set_num_threads(old)
