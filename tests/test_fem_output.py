"""FEM result files: the user's umask, and no temporary left behind (issue 11 finding 8)."""
import os
import stat

import pytest

import fem
from scene import load_scene


@pytest.fixture(scope="module")
def result():
    return fem.solve(load_scene("examples/uniaxial.toml").with_(fem={"mesh_size": 0.25}))


@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_files_get_the_umask(result, tmp_path, mask):
    old = os.umask(mask)
    try:
        paths = fem.write(result, tmp_path)
    finally:
        os.umask(old)
    assert sorted(p.name for p in paths.values()) == sorted(os.listdir(tmp_path))
    for p in paths.values():
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o666 & ~mask, p


def test_stale_temporaries_are_removed_and_a_failed_write_leaves_none(result, tmp_path, monkeypatch):
    (tmp_path / ".fem.vtu.tmp-0123abcd").write_bytes(b"<VTKFile half")
    (tmp_path / "notes.txt").write_text("mine")
    fem.write(result, tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["fem.vtu", "history.csv", "history.json", "notes.txt"]
    import meshio

    def broken(path, *a, **k):
        open(path, "wb").write(b"<VTKFile half")
        raise OSError("disk full")
    monkeypatch.setattr(meshio, "write", broken)
    before = (tmp_path / "fem.vtu").read_bytes()
    with pytest.raises(OSError, match="disk full"):
        fem.write(result, tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["fem.vtu", "history.csv", "history.json", "notes.txt"]
    assert (tmp_path / "fem.vtu").read_bytes() == before
