"""Drivers: one linear solve for elastic scenes; incremental Newton for plastic scenes.

The plastic driver follows the loading programme segment by segment with
``scene.fem.increments`` increments per ramp/unload segment (a hold is one increment). Each
increment is solved by Newton's method with the consistent tangent; it converges when the
relative residual ``|R_free| / max(|f_ext|, |f_int|)`` is below ``newton_rtol`` (or the absolute
residual below ``newton_atol``, or the displacement correction is below ``newton_rtol |u|`` with a
small residual). A diverging or stagnating increment is halved, up to ``max_cuts`` times; when
that fails a :class:`FemError` names the cause and carries the last converged state.

A KeyboardInterrupt (Ctrl-C; the CLI turns SIGTERM into one too) during incremental loading
raises :class:`FemInterrupted`, a :class:`FemError` whose ``result`` is the last converged
increment (``converged = False``, ``message`` saying where it stopped), which :func:`fem.run`
writes out like any failed increment. Before meshing, :func:`solve` refuses a scene whose
boundary conditions leave a loaded rigid-body motion free (:mod:`scene.constraints`) or whose
mesh would not fit in memory (:mod:`fem.memory`), both as :class:`scene.SceneError`.
"""
from __future__ import annotations

import time

import numpy as np

from .elastic import build_problem, elastic_stress_qp, internal_forces, reactions, solve_unit, strain_qp
from .errors import FemError
from .linsolve import solve_linear
from .mesh import build_mesh
from .plasticity import State, make_law


class FemInterrupted(FemError):
    """The incremental solve was interrupted; ``result`` is the last converged increment."""


def _say(progress, msg):
    if progress:
        (progress if callable(progress) else print)(msg)


# ----------------------------------------------------------------------------- linear scenes
def solve_linear_scene(scene, pb, progress=False):
    from .result import make_result

    t0 = time.perf_counter()
    u1, K = solve_unit(pb, scene.fem.linear_solver)
    R1 = K @ u1 - pb.f_ext
    r1 = reactions(pb, R1)
    hist = []
    prog = scene.loading
    for k, (t, f) in enumerate(zip(prog.times, prog.factors)):
        hist.append(dict(step=k, time=float(t), factor=float(f), iterations=1, residuals=[],
                         reactions={p: [f * v[0], f * v[1]] for p, v in r1.items()}, max_ep=0.0, cuts=0))
    f = float(prog.factors[-1])
    u = f * u1
    sig = elastic_stress_qp(pb, strain_qp(pb, u))
    _say(progress, f"linear solve: {pb.ndofs} DOFs in {time.perf_counter() - t0:.3f} s")
    return make_result(scene, pb, u, sig, np.zeros(sig.shape[1:]), hist)


# ----------------------------------------------------------------------------- plastic scenes
def _newton(pb, law, u_n, st_n, f, settings, shape, ud=None):
    """Solve one increment to load factor ``f`` (external forces ``f f_ext``) with the prescribed
    displacements ``ud`` (default ``f dvalues``). Returns (u, state, sig, residual log, reason)."""
    nel, nqp = shape
    if ud is None:
        ud = f * pb.dvalues
    fext = f * pb.f_ext
    nf = np.linalg.norm(fext)
    I, Dd = pb.free, pb.dirichlet
    log = []
    # predictor: tangent of the last converged state, Dirichlet increment through the linearization
    # (no boundary-layer jump of the prescribed displacements into the first trial state)
    u = u_n.copy()
    sig, Dt, _, ok = law(strain_qp(pb, u).reshape(3, -1), st_n)
    R = internal_forces(pb, sig.reshape(4, nel, nqp)) - fext
    log.append(float(np.linalg.norm(R[I]) / max(nf, np.linalg.norm(R), 1e-300)))
    K = pb.stiffness(Dt.reshape(3, 3, nel, nqp))
    du = np.zeros_like(u)
    du[Dd] = ud - u_n[Dd]
    try:
        du[I] = solve_linear(K[I][:, I], -R[I] - K[I][:, Dd] @ du[Dd], settings.linear_solver)
    except FemError:
        return None, None, None, log, "the tangent stiffness became singular"
    u += du
    for it in range(settings.max_iterations + 1):
        eps = strain_qp(pb, u).reshape(3, -1)
        sig, Dt, st, ok = law(eps, st_n)
        if not ok:
            return None, None, None, log, "the local return mapping did not converge"
        sig = sig.reshape(4, nel, nqp)
        fint = internal_forces(pb, sig)
        R = fint - fext
        r = np.linalg.norm(R[I])
        ref = max(nf, np.linalg.norm(fint), 1e-300)
        rel = r / ref
        log.append(float(rel))
        if not np.isfinite(rel) or (it > 2 and rel > 1e3 * max(log[:4])):
            return None, None, None, log, "Newton diverged"
        if it >= 8 and rel > 0.1 * log[-5]:
            return None, None, None, log, "Newton stagnated (residual no longer decreasing)"
        du_rel = np.linalg.norm(du) / max(np.linalg.norm(u), 1e-300)
        if rel <= settings.newton_rtol or r <= settings.newton_atol or \
                (du_rel <= settings.newton_rtol and rel <= 1e3 * settings.newton_rtol):
            return u, st, sig, log, R
        if it == settings.max_iterations:
            break
        K = pb.stiffness(Dt.reshape(3, 3, nel, nqp))
        du = np.zeros_like(u)
        try:
            du[I] = solve_linear(K[I][:, I], -R[I], settings.linear_solver)
        except FemError:
            return None, None, None, log, "the tangent stiffness became singular"
        u += du
    return None, None, None, log, f"Newton did not converge in {settings.max_iterations} iterations"


def _targets(scene):
    n = scene.fem.increments
    out = []
    for (t0, t1, f0, f1) in scene.loading.segments():
        k = 1 if f0 == f1 else n
        out += [(t0 + (t1 - t0) * j / k, f0 + (f1 - f0) * j / k) for j in range(1, k + 1)]
    return out


class DirichletPath:
    """Independent piecewise-linear histories of prescribed displacement components.

    ``histories`` maps ``(part, "ux" | "uy")`` to the values (m, not scaled by the loading
    programme) at ``times``. The part must carry a ``displacement`` condition prescribing that
    component (its value in the scene is then ignored); every other prescribed value keeps following
    the loading programme. Where conditions share DOFs, the later one wins (as in the scene)."""

    def __init__(self, pb, times, histories):
        t = np.asarray(times, float)
        if t.ndim != 1 or len(t) < 2 or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise FemError("a displacement path needs >= 2 times starting at 0 and increasing")
        self.times = t
        bcs = pb.scene.bcs
        known = {(bc.part, c) for bc in bcs if bc.kind == "displacement" for c in bc.values}
        for key, vals in histories.items():
            if key not in known:
                raise FemError(f"displacement path {key!r}: no 'displacement' condition prescribes component "
                               f"{key[1]!r} on part {key[0]!r} (prescribed: {sorted(known)})")
            if len(vals) != len(t):
                raise FemError(f"displacement path {key!r}: {len(vals)} values for {len(t)} times")
        # which condition sets each constrained DOF last (the scene's override order)
        owner = {}
        for bc in bcs:
            dx, dy = pb.part_dofs[bc.part]
            comps = (("ux", dx), ("uy", dy)) if bc.kind in ("fixed", "displacement") else ()
            for c, d in comps:
                if bc.kind == "fixed" or c in bc.values:
                    owner.update(dict.fromkeys(d.tolist(), (bc.part, c)))
        pos = {d: i for i, d in enumerate(pb.dirichlet.tolist())}
        self.base = pb.dvalues.copy()
        self.paths = []
        for key, vals in histories.items():
            idx = np.array([pos[d] for d, o in owner.items() if o == key], dtype=np.int64)
            self.base[idx] = 0.0
            self.paths.append((idx, np.asarray(vals, float)))

    def __call__(self, t, f):
        ud = f * self.base
        for idx, vals in self.paths:
            ud[idx] = np.interp(t, self.times, vals)
        return ud

    def targets(self, n):
        t = self.times
        out = []
        for t0, t1 in zip(t[:-1], t[1:]):
            out += [t0 + (t1 - t0) * j / n for j in range(1, n + 1)]
        return out


def solve_plastic_scene(scene, pb, progress=False, keep_increments=False, path=None):
    """Incremental Newton solve along the loading programme, or along a :class:`DirichletPath`
    (``scene.fem.increments`` increments per path segment)."""
    from .result import make_result

    s = scene.fem
    nel, nqp = pb.mat_qp.shape
    law = make_law(scene, pb.mat_qp.reshape(-1))
    u = np.zeros(pb.ndofs)
    st = State.zeros(nel * nqp)
    sig = np.zeros((4, nel, nqp))
    hist = [dict(step=0, time=0.0, factor=0.0, iterations=0, residuals=[],
                 reactions={bc.part: [0.0, 0.0] for bc in scene.bcs}, max_ep=0.0, cuts=0)]
    t_cur, f_cur = 0.0, 0.0
    u_hist = [u.copy()] if keep_increments else None
    s_hist = [sig.copy()] if keep_increments else None
    targets = _targets(scene) if path is None else [(t, None) for t in path.targets(s.increments)]
    box = {"u": u, "st": st, "sig": sig, "hist": hist, "t": t_cur, "f": f_cur, "u_hist": u_hist, "s_hist": s_hist}
    try:
        _increments(scene, pb, law, s, nel, nqp, targets, path, progress, keep_increments, box)
    except KeyboardInterrupt:
        res = make_result(scene, pb, box["u"], box["sig"], box["st"].ep.reshape(nel, nqp), box["hist"],
                          converged=False)
        msg = (f"interrupted; the last converged increment (load factor {box['f']:.6g}, t = {box['t']:.6g}, "
               f"{len(box['hist']) - 1} increments) is kept")
        res.message = msg
        raise FemInterrupted(msg, result=res) from None
    u, st, sig = box["u"], box["st"], box["sig"]
    res = make_result(scene, pb, u, sig, st.ep.reshape(nel, nqp), hist)
    res.u_history = u_hist
    res.stress_history = s_hist
    return res


def _increments(scene, pb, law, s, nel, nqp, targets, path, progress, keep_increments, box):
    """The increment loop of :func:`solve_plastic_scene`; the converged state is kept in ``box``."""
    from .result import make_result

    u, st, sig, hist = box["u"], box["st"], box["sig"], box["hist"]
    t_cur, f_cur = box["t"], box["f"]
    u_hist, s_hist = box["u_hist"], box["s_hist"]
    for t_tgt, _f_tgt in targets:
        cuts, dt = 0, t_tgt - t_cur
        while t_cur < t_tgt - 1e-14 * max(1.0, abs(t_tgt)):
            tn = min(t_tgt, t_cur + dt)
            fn = float(scene.loading.factor(tn))
            ud = None if path is None else path(tn, fn)
            un, stn, sgn, log, R = _newton(pb, law, u, st, fn, s, (nel, nqp), ud)
            if un is None:
                cuts += 1
                _say(progress, f"  cut {cuts}: {R} at factor {fn:.6g} (residuals {log})")
                if cuts > s.max_cuts:
                    res = make_result(scene, pb, u, sig, st.ep.reshape(nel, nqp), hist, converged=False)
                    hint = (" - the load exceeds the limit load (plastic collapse)" if
                            abs(fn) > abs(f_cur) else "")
                    msg = (f"no equilibrium at load factor {fn:.6g} (t = {tn:.6g}): {R} after {s.max_cuts} step "
                           f"cuts{hint}; last converged load factor {f_cur:.6g} (t = {t_cur:.6g}) is kept")
                    res.message = msg
                    raise FemError(msg, result=res)
                dt *= 0.5
                continue
            u, st, sig = un, stn, sgn
            if keep_increments:
                u_hist.append(u.copy())
                s_hist.append(sig.copy())
            t_cur, f_cur = tn, fn
            hist.append(dict(step=len(hist), time=float(tn), factor=fn, iterations=len(log) - 1,   # solves
                             residuals=log, reactions=reactions(pb, R), max_ep=float(st.ep.max(initial=0.0)),
                             cuts=cuts))
            box.update(u=u, st=st, sig=sig, t=t_cur, f=f_cur)  # one statement: the box stays consistent
            _say(progress, f"step {len(hist) - 1}: t = {tn:.6g}, factor = {fn:.6g}, "
                           f"{len(log) - 1} iterations, residual ratios {['%.2e' % v for v in log]}")


def _preflight(scene, mesh=None):
    """Refuse a scene with a loaded rigid-body mode, or (when meshing) one too large for memory."""
    from scene.constraints import check_supported

    from .memory import check_memory

    # a scene with no prescribed displacement at all is left to build_problem's own FemError ("the
    # scene constrains no displacement"); the CLI refuses it (exit 2) before calling the FEM
    if any(bc.kind in ("fixed", "displacement") for bc in scene.bcs):
        check_supported(scene)
    if mesh is None:
        check_memory(scene)


def solve_path(scene, times, histories, mesh=None, progress=False, keep_increments=False):
    """Incremental (Newton) solve with independent piecewise-linear histories of prescribed
    displacement components, e.g. ``{("right", "ux"): [...], ("top", "uy"): [...]}`` at ``times``
    (see :class:`DirichletPath`); elastic and plastic scenes alike, ``scene.fem.increments``
    increments per segment. ``mesh``: a :class:`fem.mesh.FemMesh` to use instead of meshing."""
    _preflight(scene, mesh)
    fm = build_mesh(scene) if mesh is None else mesh
    pb = build_problem(scene, fm)
    return solve_plastic_scene(scene, pb, progress, keep_increments, DirichletPath(pb, times, histories))


def solve(scene, progress=False, keep_increments=False, mesh=None):
    """Mesh and solve a scene; returns a :class:`fem.FemResult`. ``keep_increments`` keeps the DOF
    vector and the quadrature-point stress of every converged increment (plastic scenes) in
    ``result.u_history`` and ``result.stress_history``. ``mesh``: a :class:`fem.mesh.FemMesh`
    (e.g. from :func:`fem.mesh.from_triangles`) to use instead of meshing the scene."""
    _preflight(scene, mesh)
    fm = build_mesh(scene) if mesh is None else mesh
    pb = build_problem(scene, fm)
    _say(progress, f"mesh: {fm.n_elements} elements, {pb.ndofs} DOFs (P{scene.fem.order}, "
                   f"plane {scene.physics.plane})")
    if scene.plastic:
        return solve_plastic_scene(scene, pb, progress, keep_increments)
    return solve_linear_scene(scene, pb, progress)
