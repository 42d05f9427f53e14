"""Result files: ``fem.vtu`` (nodal fields, P2 nodes as triangle6 cells), ``history.json`` and
``history.csv`` (load factor and reactions per increment). Every file is written to a temporary
name in the same folder and moved into place with ``os.replace``, so readers never see half a file
(:mod:`scene.io`: the user's umask, no temporary file left on a failure).
"""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from scene.io import atomic_write, atomic_write_text, remove_stale_temporaries


def _atomic_write(path: Path, write):
    """Call ``write(tmp_path)`` then atomically replace ``path`` with the result (:func:`scene.io.atomic_write`)."""
    atomic_write(path, write, mode=None)


def _atomic_text(path: Path, text: str):
    atomic_write_text(path, text)


def write_vtu(result, path):
    import meshio

    sb = result.sbasis
    pts = np.column_stack([sb.doflocs.T, np.zeros(sb.N)])
    cell_type = "triangle6" if result.problem.scene.fem.order == 2 else "triangle"
    cells = [(cell_type, sb.element_dofs.T.astype(np.int64))]
    s = result.stress
    pd = {"displacement": np.column_stack([result.u, np.zeros(len(result.u))]),
          "stress_xx": s[:, 0], "stress_yy": s[:, 1], "stress_xy": s[:, 2], "stress_zz": s[:, 3],
          "von_mises": result.von_mises, "equivalent_plastic_strain": result.ep}
    mesh = meshio.Mesh(pts, cells, point_data=pd,
                       cell_data={"material_id": [np.asarray(result.mat_ids, np.int32)]})
    _atomic_write(Path(path), lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))


def history_rows(history):
    parts = sorted({p for h in history for p in h["reactions"]})
    head = ["step", "time", "factor", "iterations", "cuts", "max_ep"]
    head += [f"reaction_{p}_{c}" for p in parts for c in ("x", "y")]
    rows = []
    for h in history:
        row = [h["step"], h["time"], h["factor"], h["iterations"], h.get("cuts", 0), h.get("max_ep", 0.0)]
        for p in parts:
            row += list(h["reactions"].get(p, [np.nan, np.nan]))
        rows.append(row)
    return head, rows


def write(result, out_dir) -> dict:
    """Write ``fem.vtu``, ``history.json`` and ``history.csv`` to ``out_dir`` (first removing the
    temporary files an interrupted earlier write left there); returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)            # what a killed earlier write left behind
    paths = {"vtu": out / "fem.vtu", "json": out / "history.json", "csv": out / "history.csv"}
    write_vtu(result, paths["vtu"])
    doc = {"scene": result.scene.name, "converged": bool(result.converged), "message": result.message,
           "ndofs": int(result.u_dofs.size), "history": result.history}
    _atomic_text(paths["json"], json.dumps(doc, indent=1, default=float))
    head, rows = history_rows(result.history)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(head)
    w.writerows([[f"{v:.12g}" if isinstance(v, float) else v for v in r] for r in rows])
    _atomic_text(paths["csv"], buf.getvalue())
    return paths
