"""DEM output: VTU frames (one per call) with a ParaView ``.pvd`` index, and a JSON summary.

Every file is written atomically: to a temporary file in the same directory, then
``os.replace``-d onto its final name, so that a reader (or a crash) never sees a half-written
file. ``VtuWriter`` is a ``writer(sim)`` callback for :meth:`dem.simulation.Simulation.run` and
:func:`dem.run.run_scene`.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from scene.io import atomic_write as _atomic_write
from scene.io import atomic_write_text as _atomic_write_text
from scene.io import remove_stale_temporaries

from .fracture import MODES, cracks, damage, energies, touching

POINT_FIELDS = ("displacement", "velocity", "sxx", "syy", "sxy", "szz", "mean_stress", "intensity",
                "radius", "material_id", "rotation", "equivalent_plastic_strain", "return_coefficient", "damage")
#: cell data of the crack files (one line cell per broken bond: its contact face)
CRACK_FIELDS = ("time", "mode", "value", "energy", "state", "bond")
CRACK_COLUMNS = ("bond", "time", "x", "y", "nx", "ny", "half_length", "mode", "value", "energy", "state")


def atomic_write(path, write, mode="wb"):
    """Call ``write(fh_or_tmp_path)`` on a temporary file beside ``path``, then rename it.

    ``write`` receives an open file object when ``mode`` is given, else the temporary path.
    The temporary file is removed on any failure. See :func:`scene.io.atomic_write`."""
    return _atomic_write(path, write, mode)


def atomic_write_text(path, text: str):
    return _atomic_write_text(path, text)


def frame_data(sim) -> dict:
    """Point data of one frame (arrays of length ``sim.n``)."""
    n = sim.n
    u = np.zeros((n, 3))
    u[:, :2] = sim.displacement
    v = np.zeros((n, 3))
    v[:, :2] = sim.state.v
    s = sim.stress()
    return {
        "displacement": u,
        "velocity": v,
        "sxx": s[:, 0].copy(), "syy": s[:, 1].copy(), "sxy": s[:, 2].copy(), "szz": s[:, 3].copy(),
        "mean_stress": np.asarray(sim.mean_stress(), float),
        "intensity": np.asarray(sim.intensity(), float),
        "radius": 0.5 * np.asarray(sim.packing.d, float),
        "material_id": np.asarray(sim.model.mat_id, np.int32),
        "rotation": np.asarray(sim.state.rotation, float).copy(),
        # plasticity: equivalent plastic strain and the return coefficient M of the last step
        # (1: elastic; zeros and ones for elastic scenes)
        "equivalent_plastic_strain": np.asarray(sim.state.ep, float).copy(),
        "return_coefficient": np.asarray(sim.state.Mi, float).copy(),
        # fracture: the fraction of the element's bonds that are broken (zeros without fracture)
        "damage": damage(sim),
    }


def write_cracks_vtu(path, sim):
    """The crack path as VTK line cells, one per broken bond: its contact face (the segment of
    half-length S/2 through the contact point, normal to the bond), with the cell data
    :data:`CRACK_FIELDS` (time of breaking, s; mode, index into ``dem.fracture.MODES``; criterion
    ratio; released energy, J; the pair state now; the bond). ParaView draws the crack."""
    import meshio

    c = cracks(sim)
    n = len(c["bond"])
    tx, ty = -c["ny"], c["nx"]
    pts = np.zeros((2 * n, 3))
    pts[0::2, 0] = c["x"] - c["half_length"] * tx
    pts[0::2, 1] = c["y"] - c["half_length"] * ty
    pts[1::2, 0] = c["x"] + c["half_length"] * tx
    pts[1::2, 1] = c["y"] + c["half_length"] * ty
    cells = [("line", np.arange(2 * n, dtype=np.int64).reshape(-1, 2))]
    data = {k: [np.asarray(c[k], float)] for k in CRACK_FIELDS}
    mesh = meshio.Mesh(pts, cells, cell_data=data)
    atomic_write(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"), mode=None)


def write_contacts_vtu(path, sim):
    """The touching contacts as VTK line cells from element i to element j (unlinked bonds in
    contact and the broad phase's contacts, :func:`dem.fracture.touching`), with the cell data
    ``normal`` and ``tangential`` (force on i, N; normal < 0 presses), ``state`` (1 stick, 2
    slip) and ``kind`` (0 a bond, 1 a contact of the broad phase): ParaView draws the force chains."""
    import meshio

    c = touching(sim)
    n = len(c["i"])
    pts = np.zeros((2 * n, 3))
    pts[0::2, :2] = sim.state.x[c["i"]]
    pts[1::2, :2] = sim.state.x[c["j"]]
    cells = [("line", np.arange(2 * n, dtype=np.int64).reshape(-1, 2))]
    data = {k: [np.asarray(c[k], float)] for k in ("normal", "tangential", "state", "kind")}
    mesh = meshio.Mesh(pts, cells, cell_data=data)
    atomic_write(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"), mode=None)


def write_crack_csv(path, sim):
    """The crack log: one row per broken bond, in order of breaking (:func:`dem.fracture.cracks`;
    SI units, the mode by name)."""
    c = cracks(sim)
    lines = [",".join(CRACK_COLUMNS)]
    for k in range(len(c["bond"])):
        row = []
        for col in CRACK_COLUMNS:
            v = c[col][k]
            if col == "mode":
                row.append(MODES[int(v)])
            else:
                row.append(str(int(v)) if col in ("bond", "state") else repr(float(v)))
        lines.append(",".join(row))
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_vtu(path, points_xy, point_data: dict):
    """Write points (N, 2) as VTK vertex cells with ``point_data`` to ``path`` atomically."""
    import meshio

    xy = np.asarray(points_xy, float)
    pts = np.zeros((len(xy), 3))
    pts[:, :2] = xy
    cells = [("vertex", np.arange(len(xy), dtype=np.int64).reshape(-1, 1))]
    mesh = meshio.Mesh(pts, cells, point_data=point_data)
    atomic_write(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"), mode=None)


def pvd_text(entries) -> str:
    """ParaView collection XML for ``entries`` = [(time, file name), ...]."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, fname in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=fname)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def read_pvd(path) -> list:
    """[(time, file name), ...] of a ``.pvd`` index."""
    root = ET.parse(path).getroot()
    return [(float(ds.get("timestep")), ds.get("file")) for ds in root.iter("DataSet")]


class VtuWriter:
    """Writes ``{prefix}_{k:05d}.vtu`` per call and keeps ``{prefix}.pvd`` listing them.

    ``resume=True`` continues an existing index (see :meth:`drop_after`); a frame at a time not
    later than the index's last one replaces the frames from that time on (their files are
    overwritten as the run proceeds)."""

    def __init__(self, out_dir, prefix: str = "dem", resume: bool = False):
        self.out_dir = Path(out_dir)
        self.prefix = prefix
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.entries: list = []
        if resume and self.pvd_path.is_file():
            try:
                self.entries = read_pvd(self.pvd_path)
            except ET.ParseError:
                self.entries = []
        self._resume = resume

    def drop_after(self, t: float) -> None:
        """Forget frames later than ``t`` (written by a run that is being resumed from ``t``)."""
        self.entries = [e for e in self.entries if e[0] <= t]

    @property
    def pvd_path(self) -> Path:
        return self.out_dir / f"{self.prefix}.pvd"

    @property
    def files(self) -> list:
        return [self.out_dir / f for _, f in self.entries]

    def __call__(self, sim):
        t = float(sim.state.t)
        if self.entries and self.entries[-1][0] >= t:
            # same time again (e.g. the last frame after a run that ended on an output time,
            # or a resumed run): replace the frames at or after t
            self.entries = [e for e in self.entries if e[0] < t]
        k = len(self.entries)
        fname = f"{self.prefix}_{k:05d}.vtu"
        write_vtu(self.out_dir / fname, sim.state.x, frame_data(sim))
        self.entries.append((t, fname))
        if sim.contacts:  # the crack path and the contacts of this frame beside it, with their own indexes
            for kind, write in (("cracks", write_cracks_vtu), ("contacts", write_contacts_vtu)):
                write(self.out_dir / f"{self.prefix}_{kind}_{k:05d}.vtu", sim)
                atomic_write_text(self.out_dir / f"{self.prefix}_{kind}.pvd",
                                  pvd_text([(tt, f.replace(self.prefix + "_", f"{self.prefix}_{kind}_", 1))
                                            for tt, f in self.entries]))
        atomic_write_text(self.pvd_path, pvd_text(self.entries))
        return self.out_dir / fname


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


SUPPORT_KINDS = ("fixed", "displacement", "velocity")


def support_parts(sim) -> list:
    """Boundary parts with prescribed degrees of freedom (those that carry reactions)."""
    return sorted({bc.part for bc in sim.scene.bcs if bc.kind in SUPPORT_KINDS and bc.part in sim.bc.parts})


def summary(sim, wall_time=None, verdict=None) -> dict:
    """A dict of the run's final results (JSON-ready). ``verdict`` (from :func:`dem.run.run_scene`):
    ``finished``, ``converged``, ``equilibrium_tol``, ``failure`` (message or None), the yield check;
    without it ``converged`` is whether the last unbalanced-force ratio is within
    ``dem.equilibrium_tol``."""
    bc_parts = support_parts(sim)
    S = sim.macro_stress()
    tol = sim.scene.dem.equilibrium_tol
    v = {"finished": True, "converged": bool(sim.unbalanced_ratio <= tol), "equilibrium_tol": tol, "failure": None}
    v.update(verdict or {})
    ep = np.asarray(sim.state.ep, float)
    return _jsonable({
        "converged": v.pop("converged"),
        "finished": v.pop("finished"),
        "failure": v.pop("failure"),
        "equilibrium_tol": v.pop("equilibrium_tol"),
        "scene": sim.scene.name,
        "t": float(sim.state.t),
        "steps": int(sim.state.step),
        "dt": float(sim.dt),
        "dt_critical": float(sim.dt_critical),
        "load_factor": sim.load_factor(),
        "n_elements": int(sim.n),
        "n_bonds": int(sim.packing.n_bonds),
        "macro_stress": {"Sxx": S[0], "Syy": S[1], "Sxy": S[2], "Szz": S[3]},
        "reactions": {p: sim.reaction(p) for p in bc_parts},
        "unbalanced_ratio": sim.unbalanced_ratio,
        "max_intensity": float(np.max(sim.intensity())) if sim.n else 0.0,
        "max_displacement": float(np.max(np.hypot(*sim.displacement.T))) if sim.n else 0.0,
        "max_equivalent_plastic_strain": float(np.max(ep)) if sim.n else 0.0,
        "n_plastic": int(np.sum(ep > 0.0)),
        "fracture": fracture_summary(sim),
        **v,
        "wall_time": wall_time,
        "history": {"columns": list(sim.history.columns), "rows": sim.history.as_array()},
    })


def fracture_summary(sim) -> dict | None:
    """Broken bonds by mode, pair states now, energies released and dissipated (None without
    fracture)."""
    if not sim.contacts:
        return None
    from .state import LINKED, SEPARATED, SLIP, STICK

    c = cracks(sim)
    st = sim.state.status
    return {"n_broken": int(len(c["bond"])),
            "by_mode": {m: int(np.sum(c["mode"] == k)) for k, m in enumerate(MODES)},
            "pairs": {"linked": int(np.sum(st == LINKED)), "stick": int(np.sum(st == STICK)),
                      "slip": int(np.sum(st == SLIP)), "separated": int(np.sum(st == SEPARATED))},
            "first_break_time": float(c["time"][0]) if len(c["time"]) else None,
            "energy": energies(sim)}


def write_summary_json(sim, path, wall_time=None, verdict=None) -> dict:
    """Write :func:`summary` to ``path`` (JSON, atomically); return the dict."""
    d = summary(sim, wall_time, verdict)
    atomic_write_text(path, json.dumps(d, indent=1))
    return d


# ----------------------------------------------------------------------------- output folders
class OutputDirError(ValueError):
    """An output folder that cannot be used (the CLI prints it as one line, exit code 2)."""


# what demfem writes into an output folder (DEM and FEM); a fresh run removes these first
OUTPUT_PATTERNS = ("dem_*.vtu", "dem.pvd", "summary.json", "checkpoint.npz", "last_good.npz", "fem.vtu",
                   "fem_*", "history.json", "history.csv")
_VIRTUAL = ("/proc", "/sys", "/dev")


def prepare_out_dir(path, resume=False) -> Path:
    """Check that ``path`` can hold a run's output, create it, and remove what an earlier demfem
    run left there (frames, index, summary, checkpoints, FEM files, leftover temporaries; with
    ``resume`` only the temporaries). Raises :class:`OutputDirError` naming the problem; nothing
    is created when the folder is unusable."""
    p = Path(path)
    full = Path(os.path.abspath(p))
    real = Path(os.path.realpath(full))
    for v in _VIRTUAL:
        if real == Path(v) or Path(v) in real.parents:
            raise OutputDirError(f"output folder {str(p)!r} is under {v}, a virtual file system; choose a folder "
                                 "on disk")
    if p.exists() and not p.is_dir():
        raise OutputDirError(f"output folder {str(p)!r} is an existing file, not a folder; choose another --out")
    anc = full
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise OutputDirError(f"output folder {str(p)!r} cannot be created: {str(anc)!r} is a file, not a folder")
    if not _writable(anc):
        what = "is read-only" if anc == full else f"cannot be created: {str(anc)!r} is read-only"
        raise OutputDirError(f"output folder {str(p)!r} {what}; choose a writable --out")
    try:
        full.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputDirError(f"output folder {str(p)!r} cannot be created: {e.strerror or e}") from None
    clean_outputs(full, temporaries_only=resume)
    return full


def _writable(d: Path) -> bool:
    """Whether files can be created in ``d``: permission bits (the owner's write bit counts even for
    root, who is not stopped by them) and a probe file that is removed again."""
    import stat

    try:
        st = d.stat()
    except OSError:
        return False
    if not os.access(d, os.W_OK | os.X_OK):
        return False
    if st.st_uid == os.geteuid() and not st.st_mode & stat.S_IWUSR:
        return False
    try:
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".demfem-probe.", suffix=".tmp")
    except OSError:
        return False
    os.close(fd)
    os.unlink(tmp)
    return True


def clean_outputs(out_dir, temporaries_only=False) -> list:
    """Remove files an earlier demfem run wrote in ``out_dir`` (see ``OUTPUT_PATTERNS``) and leftover
    temporaries; only plain files, nothing else. Returns the removed names."""
    out = Path(out_dir)
    if not out.is_dir():
        return []
    gone = [f.name for f in remove_stale_temporaries(out)]  # (left behind by a kill)
    for pat in () if temporaries_only else OUTPUT_PATTERNS:
        for f in sorted(out.glob(pat)):
            if f.is_file() and not f.is_symlink():
                f.unlink()
                gone.append(f.name)
    return gone
