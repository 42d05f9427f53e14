"""scene.io: one atomic writer for every output (umask, no leftovers, recognisable temporaries)."""
import os
import stat

import numpy as np
import pytest

from scene.io import atomic_write, atomic_write_text, is_stale_temporary, remove_stale_temporaries, temporary_path


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.fixture
def umask():
    old = os.umask(0o022)
    os.umask(old)

    def set_(m):
        os.umask(m)
    yield set_
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_final_file_gets_the_users_umask(tmp_path, umask, mask):
    umask(mask)
    atomic_write_text(tmp_path / "a.json", "{}")
    atomic_write(tmp_path / "b.bin", lambda fh: fh.write(b"x"))
    atomic_write(tmp_path / "c.txt", lambda p: open(p, "w").write("y"), mode=None)
    for name in ("a.json", "b.bin", "c.txt"):
        assert _mode(tmp_path / name) == 0o666 & ~mask, name


def test_umask_test_can_fail(tmp_path, umask):
    """The check above tells 0o600 (what mkstemp gives) from the umask's 0o644."""
    import tempfile
    umask(0o022)
    fd, p = tempfile.mkstemp(dir=tmp_path)
    os.close(fd)
    assert _mode(p) == 0o600 != 0o666 & ~0o022


def test_content_and_replace(tmp_path):
    p = tmp_path / "sub" / "x.txt"
    atomic_write_text(p, "one\r\ntwo")
    assert p.read_bytes() == b"one\r\ntwo"
    atomic_write_text(p, "three")
    assert p.read_text() == "three"
    assert sorted(os.listdir(p.parent)) == ["x.txt"]


@pytest.mark.parametrize("mode", ["wb", None])
@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_failure_leaves_no_temporary_and_keeps_the_old_file(tmp_path, mode, exc):
    p = tmp_path / "f.npz"
    p.write_bytes(b"old")

    def bad(target):
        if mode is None:
            open(target, "wb").write(b"half")
        else:
            target.write(b"half")
        raise exc("boom")
    with pytest.raises(exc):
        atomic_write(p, bad, mode=mode)
    assert os.listdir(tmp_path) == ["f.npz"]
    assert p.read_bytes() == b"old"


def test_failing_replace_leaves_no_temporary(tmp_path):
    (tmp_path / "d").mkdir()                       # target is a folder: os.replace fails
    with pytest.raises(OSError):
        atomic_write_text(tmp_path / "d", "x")
    assert os.listdir(tmp_path) == ["d"]


def test_temporary_names_are_recognised_and_removed(tmp_path):
    t = temporary_path(tmp_path / "frame_0001.vtu")
    assert t.parent == tmp_path and t.name.startswith(".frame_0001.vtu.tmp-") and is_stale_temporary(t.name)
    t.write_text("left by a kill")
    legacy = [tmp_path / ".history.json.k3j_9xq2.tmp", tmp_path / "tmpab_cd123.npz.tmp"]
    for q in legacy:
        q.write_text("old writer")
    keep = [tmp_path / "frame_0001.vtu", tmp_path / ".hidden", tmp_path / "notes.tmp", tmp_path / "x.tmp-zz"]
    for q in keep:
        q.write_text("keep")
    gone = remove_stale_temporaries(tmp_path)
    assert sorted(gone) == sorted([t] + legacy)
    assert sorted(os.listdir(tmp_path)) == sorted(q.name for q in keep)
    assert remove_stale_temporaries(tmp_path / "missing") == []


def test_state_save_uses_it(tmp_path, umask):
    from dem.state import State
    umask(0o027)
    z = np.zeros
    st = State(kin=z((2, 5)), vel=z((2, 4)), s=z((2, 4)), f=z((2, 2)), m_prev=z(2), dm=z(2), bst=z((1, 3)),
               bf=z((1, 4)), H_prev=np.eye(2), ep=z(2), Mi=z(2), mt=z(2), sint_tr=z(2), szz_pl=z(2), E_free=z(3))
    st.save(tmp_path / "c.npz", step=3)
    assert _mode(tmp_path / "c.npz") == 0o640
    assert os.listdir(tmp_path) == ["c.npz"]
    back, meta = State.load(tmp_path / "c.npz")
    assert int(meta["step"]) == 3
