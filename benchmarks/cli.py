"""The ``demfem`` command line.

::

    demfem run SCENE.toml --solver dem|fem --out DIR [--resume CKPT] [--no-progress]
               [--set KEY=VALUE ...]
    demfem verify [--quick] [--case NAME ...] [--out DIR] [--baseline FILE] [--baseline-tol REL]
                  [--tolerance-scale X] [--size tiny|quick|full] [--list] [--no-vtk]
    demfem bench dem|fem [OPTIONS of benchmarks/dem_speed.py or benchmarks/fem_speed.py]
    demfem report DIR
    demfem check SCENE.toml [--set KEY=VALUE ...]

Exit codes: 0 success, 1 a run failed (SimulationError, FemError; a DEM run that reaches no
equilibrium, collapses plastically or ends outside the yield surface), 2 usage or input error
(bad arguments, a bad scene file, a rigid-body motion the loads drive, an output folder that
cannot be used, a memory estimate above the available memory: ``error: <message>`` on stderr,
one line, no traceback), 130 / 143 interrupted by SIGINT / SIGTERM (the DEM leaves a checkpoint
to ``--resume`` from, the FEM its last converged increment). A fresh ``run`` first removes the
files an earlier demfem run left in ``--out`` (frames, summary, checkpoints, FEM results,
leftover temporaries; see ``dem.output.OUTPUT_PATTERNS``); ``--resume`` keeps them.

``--set KEY=VALUE`` overrides one field of the scene file before validation: ``KEY`` is a key
path such as ``dem.spacing`` or ``materials[0].E``; ``VALUE`` is read as a TOML value
(``0.01``, ``true``, ``"hex"``, ``[1, 2]``), or taken as a plain string when it is not one.
"""
from __future__ import annotations

import argparse
import importlib
import math
import re
import sys
import tomllib
from pathlib import Path

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


# --------------------------------------------------------------------------- scene loading
_KEY = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(d: dict, assignment: str) -> None:
    """Apply ``KEY=VALUE`` (``KEY`` a dotted key path with optional ``[index]``) to ``d``."""
    from scene import SceneError

    if "=" not in assignment:
        raise SceneError(f"--set expects KEY=VALUE, got {assignment!r}")
    key, text = assignment.split("=", 1)
    key = key.strip()
    steps = []
    for part in key.split("."):
        m = _KEY.fullmatch(part)
        if not m:
            raise SceneError(f"--set: malformed key path {key!r}")
        steps.append(m.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    node = d
    for k, nxt in zip(steps[:-1], steps[1:]):
        if isinstance(k, int):
            if not isinstance(node, list) or k >= len(node):
                raise SceneError(f"--set: no element [{k}] in key path {key!r}")
            node = node[k]
        else:
            if not isinstance(node, dict):
                raise SceneError(f"--set: {key!r} does not name a table field")
            node = node.setdefault(k, [] if isinstance(nxt, int) else {})
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise SceneError(f"--set: no element [{last}] in key path {key!r}")
    elif not isinstance(node, dict):
        raise SceneError(f"--set: {key!r} does not name a table field")
    node[last] = _parse_value(text.strip())


def load_scene_with(path, overrides=()):
    """:func:`scene.load_scene` with ``--set`` overrides applied to the TOML tables.

    A malformed file that the scene layer does not diagnose itself (a value where a table or a
    list of tables belongs, e.g. ``[bc]`` written for ``[[bc]]``) is turned into a
    :class:`SceneError` too, so that the command line never shows a traceback for bad input."""
    from scene import SceneError

    try:
        return _load_scene_with(path, overrides)
    except SceneError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, IndexError) as e:
        raise SceneError(f"{path}: malformed scene file ({type(e).__name__}: {e}); check that every table "
                         "is a table and every [[list]] of tables (materials, regions, bc) is a list") from None


def _load_scene_with(path, overrides=()):
    from scene import load_scene

    def edit(d):
        for a in overrides:
            apply_override(d, a)

    return load_scene(path, edit=edit)


# --------------------------------------------------------------------------- output helpers
def _fmt(v) -> str:
    if isinstance(v, (list, tuple)) or (hasattr(v, "shape") and getattr(v, "ndim", 0)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float) or hasattr(v, "dtype"):
        return f"{float(v):.6g}"
    return str(v)


def _table(rows, out=None):
    out = out or sys.stdout
    w = max((len(k) for k, _ in rows), default=0)
    for k, v in rows:
        print(f"  {k:<{w}}  {_fmt(v)}", file=out)


def dem_rows(sim, wall=None):
    import numpy as np

    rows = [("scene", sim.scene.name), ("solver", "dem"), ("elements", sim.n),
            ("bonds", sim.packing.n_bonds), ("steps", sim.state.step), ("time [s]", sim.state.t),
            ("dt [s]", sim.dt), ("dt critical [s]", sim.dt_critical),
            ("final load factor", sim.load_factor()),
            ("unbalanced ratio", sim.unbalanced_ratio)]
    from dem.output import support_parts

    for part in support_parts(sim):
        rows.append((f"reaction {part} [N]", sim.reaction(part)))
    rows.append(("macro stress Sxx,Syy,Sxy,Szz [Pa]", sim.macro_stress()))
    rows.append(("max intensity [Pa]", float(np.max(sim.intensity()))))
    rows.append(("max |u| [m]", float(np.max(np.hypot(*sim.displacement.T)))))
    if sim.scene.plastic:
        rows.append(("max plastic strain", float(np.max(sim.state.ep))))
    rows.append(("converged", bool(sim.unbalanced_ratio <= sim.scene.dem.equilibrium_tol)))
    if wall is not None:
        rows.append(("wall time [s]", wall))
    return rows


def fem_rows(res, scene):
    import numpy as np

    rows = [("scene", scene.name), ("solver", "fem")]
    hist = getattr(res, "history", None) or []
    last = hist[-1] if hist else {}
    if isinstance(last, dict):
        for key in ("time", "factor"):
            if key in last:
                rows.append(({"factor": "final load factor"}.get(key, key), last[key]))
        for part, r in sorted((last.get("reactions") or {}).items()):
            rows.append((f"reaction {part} [N]", np.asarray(r, float)))
    for name in ("von_mises", "ep"):
        val = getattr(res, name, None)
        if val is not None and np.size(val):
            rows.append(({"von_mises": "max intensity [Pa]", "ep": "max plastic strain"}[name],
                         float(np.max(val))))
    u = getattr(res, "u", None)
    if u is not None and np.size(u):
        rows.append(("max |u| [m]", float(np.max(np.hypot(*np.asarray(u).T)))))
    rows.append(("converged", getattr(res, "converged", True)))
    return rows


# --------------------------------------------------------------------------- commands
def cmd_run(a) -> int:
    """``demfem run``: 0 finished (and, for the DEM, converged within the yield condition), 1 the
    run failed (blow-up, no equilibrium, plastic collapse, FEM non-convergence), 2 bad input (scene,
    output folder, memory estimate, checkpoint), 128 + signal number when interrupted (130 Ctrl-C,
    143 SIGTERM; the DEM writes a checkpoint to resume from, the FEM its last converged increment)."""
    import time

    from dem.output import OutputDirError, prepare_out_dir

    scene = load_scene_with(a.scene, a.set)
    out = Path(a.out)
    if a.resume and a.solver != "dem":
        return _error("--resume applies to --solver dem only", EXIT_USAGE)
    from scene.constraints import check_supported

    check_supported(scene)  # SceneError (exit 2): a rigid-body motion the loads drive
    if a.solver == "dem":
        from dem.memory import check_memory
    else:
        from fem.memory import check_memory
    check_memory(scene)     # SceneError (exit 2): the estimate exceeds the available memory
    if a.resume and not Path(a.resume).is_file():
        return _error(f"checkpoint {a.resume!r} does not exist", EXIT_USAGE)
    existed = out.exists()
    try:
        prepare_out_dir(out, resume=bool(a.resume))
    except OutputDirError as e:
        return _error(str(e), EXIT_USAGE)
    try:
        rc = _run_in(a, scene, out, time.perf_counter())
    except BaseException:
        _drop_if_empty(out, existed)
        raise
    if rc == EXIT_USAGE:  # refused before anything was written: leave no empty folder behind
        _drop_if_empty(out, existed)
    return rc


def _drop_if_empty(out, existed):
    try:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
    except OSError:
        pass


def _run_in(a, scene, out, t0) -> int:
    import time

    if a.solver == "dem":
        from dem.run import CheckpointError, EquilibriumError, RunInterrupted, run_scene
        from dem.simulation import SimulationError

        try:
            sim = run_scene(scene, out, progress=a.progress, resume=a.resume)
        except CheckpointError as e:
            return _error(str(e), EXIT_USAGE)
        except NotImplementedError as e:
            return _error(f"the DEM cannot run scene {scene.name!r}: {e}", EXIT_USAGE)
        except RunInterrupted as e:
            return _error(f"{e}; resume with: demfem run {a.scene} --out {a.out} --resume {e.checkpoint}"
                          + "".join(f" --set {x}" for x in a.set), e.exit_code)
        except EquilibriumError as e:
            return _error(f"DEM run of {scene.name!r} failed: {e} (results so far in {out})", EXIT_FAIL)
        except SimulationError as e:
            return _error(f"{e} (last good state: {out / 'last_good.npz'})", EXIT_FAIL)
        except MemoryError:
            return _error(f"out of memory running scene {scene.name!r} with the DEM; use a larger dem.spacing",
                          EXIT_USAGE)
        print(f"DEM run of {scene.name!r} finished; output in {out}")
        _table(dem_rows(sim, time.perf_counter() - t0))
        return EXIT_OK
    try:
        fem = importlib.import_module("fem")
        run = fem.run
    except (ImportError, AttributeError) as e:
        return _error(f"the FEM solver is not available (fem.run: {e})", EXIT_USAGE)
    FemError = getattr(fem, "FemError", None) or RuntimeError
    from fem.solver import FemInterrupted
    from scene.support import ignored

    for w in ignored(scene, "fem"):     # fracture, friction, interfaces, gravity: DEM only
        print(f"warning: {w}")

    got = []

    def _term(signum, frame):  # SIGTERM ends the FEM like Ctrl-C: its last converged increment is kept
        got.append(signum)
        raise KeyboardInterrupt

    import signal

    old = signal.signal(signal.SIGTERM, _term)
    try:
        res = run(scene, out)
    except FemInterrupted as e:
        code = 128 + (got[0] if got else signal.SIGINT)
        return _error(f"FEM run of {scene.name!r} {e}; written to {out}", code)
    except KeyboardInterrupt:
        code = 128 + (got[0] if got else signal.SIGINT)
        return _error(f"FEM run of {scene.name!r} interrupted before the first converged increment; nothing "
                      "written", code)
    except FemError as e:
        return _error(f"FEM run failed: {e}", EXIT_FAIL)
    except MemoryError:
        return _error(f"out of memory running scene {scene.name!r} with the FEM; use a larger fem.mesh_size",
                      EXIT_USAGE)
    finally:
        signal.signal(signal.SIGTERM, old)
    print(f"FEM run of {scene.name!r} finished; output in {out}")
    _table(fem_rows(res, scene))
    return EXIT_OK


def cmd_check(a) -> int:
    scene = load_scene_with(a.scene, a.set)
    from dem.memory import describe as dem_memory
    from fem.memory import describe as fem_memory
    from scene.constraints import check_supported

    unloaded = check_supported(scene)  # SceneError (exit 2) for a rigid-body motion the loads drive
    g = scene.geometry
    x0, y0, x1, y1 = g.bbox
    d = scene.dem_spacing
    rows = [("scene", scene.name), ("geometry", f"{g.kind}, bbox [{x0:g}, {y0:g}] - [{x1:g}, {y1:g}] m, "
                                                f"area {g.area:.6g} m^2"),
            ("parts", ", ".join(g.parts) or "(periodic cell)")]
    for k, m in enumerate(scene.materials):
        txt = f"{m.name}: rho {m.rho:g}, E {m.E:.4g}, nu {m.nu:.4g}"
        if m.plastic:
            txt += f", yield {m.yield_stress:.4g} ({type(m.hardening).__name__})"
        if m.fracture is not None:
            txt += f"; fracture: {m.fracture.describe()}"
        if m.friction is not None:
            txt += f"; {m.friction.describe()}"
        if m.bonding is not None:
            txt += f"; {m.bonding.describe()}"
        rows.append((f"material[{k}]", txt))
    for k, itf in enumerate(scene.interfaces):
        parts = [itf.state] + [x.describe() for x in (itf.fracture, itf.friction, itf.bonding) if x is not None]
        rows.append((f"interface[{k}]", f"{itf.materials[0]} - {itf.materials[1]}: {'; '.join(parts)}"))
    for k, r in enumerate(scene.regions):
        rows.append((f"region[{k}]", f"{r.name}: {r.shape.kind} of {r.material}"))
    for k, bc in enumerate(scene.bcs):
        vals = ", ".join(f"{kk}={v:g}" for kk, v in bc.values.items())
        rows.append((f"bc[{k}]", f"{bc.part}: {bc.kind}" + (f" ({vals})" if vals else "")))
    rows.append(("rigid-body modes", "none (held)" if not unloaded else
                 f"{', '.join(unloaded)} free, not driven by the loads (warning: any unbalanced load moves the body)"))
    rows.append(("loading", f"{len(scene.loading.times) - 1} segments, duration {scene.loading.duration:g} s, "
                            f"final factor {scene.loading.factors[-1]:g}"))
    rows.append(("physics", f"plane {scene.physics.plane}, thickness {scene.physics.thickness:g} m, "
                            f"plastic {scene.plastic}, fracture {scene.physics.fracture}"
                            + (f", gravity [{scene.physics.gravity[0]:g}, {scene.physics.gravity[1]:g}] m/s^2"
                               if scene.physics.gravity != (0.0, 0.0) else "")))
    rows.append(("dem", f"{scene.dem.packing} packing, spacing {d:g} m, {dem_memory(scene)}"))
    rows.append(("fem", f"P{scene.fem.order}, {fem_memory(scene)}"))
    c_p = max(math.sqrt(m.p_wave_modulus(scene.physics.plane) / m.rho) for m in scene.materials)
    L = max(x1 - x0, y1 - y0)
    rows.append(("wave transits", f"{scene.loading.duration * c_p / L:.3g} over the loading (c_p {c_p:.4g} m/s)"))
    from scene.support import warnings

    print(f"scene file {a.scene} is valid")
    for w in warnings(scene):
        print(f"warning: {w}")
    _table(rows)
    return EXIT_OK


def _delegate(modname, argv) -> int:
    try:
        mod = importlib.import_module(modname)
    except ModuleNotFoundError as e:
        if e.name and (e.name == modname or modname.startswith(e.name + ".")):
            return _error(f"{modname} is not available yet (module {e.name!r} not found)", EXIT_USAGE)
        raise
    if not hasattr(mod, "main"):
        return _error(f"{modname} has no main()", EXIT_USAGE)
    rc = mod.main(argv)
    return int(rc) if isinstance(rc, int) else EXIT_OK


def cmd_verify(a) -> int:
    """``demfem verify``: its options come from :func:`benchmarks.verify.add_arguments`, so this
    command and ``python -m benchmarks.verify`` take the same ones; the namespace goes through."""
    from . import verify

    rc = verify.main(a)
    return int(rc) if isinstance(rc, int) else EXIT_OK


BENCHES = {"dem": "benchmarks.dem_speed", "fem": "benchmarks.fem_speed"}


def cmd_bench(a) -> int:
    """``demfem bench dem|fem ARGS``: the speed benchmarks, their options passed through."""
    argv0 = sys.argv[0] if sys.argv else ""
    sys.argv[:1] = [f"demfem bench {a.which}"]        # the benchmark's own usage line names this command
    try:
        return _delegate(BENCHES[a.which], list(a.args))
    except SystemExit as e:  # the benchmark's own argparse: --help (0) or a usage error (2)
        return int(e.code) if isinstance(e.code, int) else EXIT_USAGE
    finally:
        sys.argv[:1] = [argv0]


def cmd_report(a) -> int:
    return _delegate("benchmarks.report", [a.dir])


def _error(msg, code) -> int:
    msg = " ".join(str(msg).split())  # one line
    print(f"error: {msg}", file=sys.stderr)
    return code


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="demfem", description="Many-body DEM and FEM reference solver for 2D elasticity-plasticity")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    r = sub.add_parser("run", help="run a scene with the DEM or the FEM")
    r.add_argument("scene", metavar="SCENE.toml")
    r.add_argument("--solver", choices=["dem", "fem"], default="dem")
    r.add_argument("--out", required=True, metavar="DIR")
    r.add_argument("--resume", metavar="CKPT", default=None, help="DEM: continue from a checkpoint")
    r.add_argument("--no-progress", dest="progress", action="store_false")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene field, e.g. dem.spacing=0.01 (repeatable)")
    r.set_defaults(func=cmd_run)

    from .verify import add_arguments as verify_arguments

    v = sub.add_parser("verify", help="run the verification cases", description="run the DEM/FEM verification cases")
    verify_arguments(v)
    v.set_defaults(func=cmd_verify)

    bn = sub.add_parser("bench", help="run the speed benchmarks (dem: benchmarks/dem_speed.py, fem: fem_speed.py)",
                        description="run a speed benchmark; the options after dem|fem go to it "
                                    "(demfem bench dem --help lists them)")
    bn.add_argument("which", choices=sorted(BENCHES), help="dem or fem")
    bn.add_argument("args", nargs=argparse.REMAINDER, help="options of the benchmark, e.g. --sizes 1e4")
    bn.set_defaults(func=cmd_bench)

    p = sub.add_parser("report", help="build a report from a verification output folder")
    p.add_argument("dir", metavar="DIR")
    p.set_defaults(func=cmd_report)

    c = sub.add_parser("check", help="validate a scene file and print a summary")
    c.add_argument("scene", metavar="SCENE.toml")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    c.set_defaults(func=cmd_check)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    try:
        a = ap.parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2)
        return int(e.code or 0)
    from scene import SceneError

    try:
        return a.func(a)
    except SceneError as e:
        return _error(str(e), EXIT_USAGE)
    except KeyboardInterrupt:
        return _error("interrupted", 130)
    except MemoryError:
        return _error("out of memory: make the problem smaller (a larger dem.spacing or fem.mesh_size)", EXIT_USAGE)
    except OSError as e:  # e.g. the output folder vanished or the disk filled during a run
        where = f" ({e.filename})" if getattr(e, "filename", None) else ""
        return _error(f"{e.strerror or e}{where}", EXIT_FAIL)


if __name__ == "__main__":
    sys.exit(main())
