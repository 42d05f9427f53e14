"""Atomic file writes shared by every package that writes results.

:func:`atomic_write` writes to a temporary file beside the target and ``os.replace``-s it onto
the final name, so that a reader, a crash or a kill never sees half a file. The temporary file is
created with mode ``0o666`` filtered by the process umask (as ``open`` would create the final
file; :func:`tempfile.mkstemp` would give ``0o600`` whatever the umask), and it is removed on any
failure, including ``KeyboardInterrupt``. Its name is recognisable, ``.NAME.tmp-XXXXXXXX``
(8 hex digits), so that a later run can remove what a ``kill -9`` left behind with
:func:`remove_stale_temporaries`.
"""
from __future__ import annotations

import os
import re
import secrets
from pathlib import Path

TMP_TAG = ".tmp-"
# ours, then any hidden ``.tmp`` file and the earlier mkstemp-based writers' names (.NAME.XXXX.tmp,
# tmpXXXX.npz.tmp): only folders demfem writes into are cleaned
_STALE = (re.compile(r"^\..+\.tmp-[0-9a-f]{8}$"), re.compile(r"^\..+\.tmp$"), re.compile(r"^tmp.+\.tmp$"))


def temporary_path(path) -> Path:
    """The name of a new temporary file for ``path``: ``.NAME.tmp-XXXXXXXX`` in the same folder."""
    path = Path(path)
    return path.with_name(f".{path.name}{TMP_TAG}{secrets.token_hex(4)}")


def _create(path: Path) -> tuple[int, Path]:
    for _ in range(100):
        tmp = temporary_path(path)
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"could not create a temporary file beside {path}")


def atomic_write(path, write, mode: str | None = "wb") -> Path:
    """Write ``path`` atomically: ``write(fh)`` on an open temporary file (``mode`` ``"wb"`` or
    ``"w"``, text as UTF-8), or ``write(tmp_path)`` when ``mode`` is None (for writers that want a
    file name, such as meshio). The parent folder is created. The final file gets the user's
    umask (``0o666 & ~umask``); on any failure the temporary file is removed and the target is
    left as it was. Returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create(path)
    try:
        if mode is None:
            os.close(fd)
            fd = -1
            write(str(tmp))
        else:
            if mode not in ("wb", "w"):
                raise ValueError(f"mode must be 'wb', 'w' or None, got {mode!r}")
            kw = {} if mode == "wb" else dict(encoding="utf-8", newline="")
            with os.fdopen(fd, mode, **kw) as fh:
                fd = -1
                write(fh)
        os.replace(tmp, path)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically."""
    return atomic_write(path, lambda fh: fh.write(text), mode="w")


def available_memory():
    """``MemAvailable`` of /proc/meminfo in bytes (None where it cannot be read): what the memory
    estimates of both solvers compare against."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def is_stale_temporary(name: str) -> bool:
    """Whether a file name is one that :func:`atomic_write` (or its predecessors) uses for a
    temporary file."""
    return any(p.match(name) for p in _STALE)


def remove_stale_temporaries(folder) -> list[Path]:
    """Delete the temporary files an interrupted :func:`atomic_write` left in ``folder`` (not its
    sub-folders); returns the paths removed. A missing folder has none."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    gone = []
    for p in sorted(folder.iterdir()):
        if is_stale_temporary(p.name) and p.is_file() and not p.is_symlink():
            try:
                p.unlink()
            except FileNotFoundError:
                continue
            gone.append(p)
    return gone
