"""The friction pair (issue 14, acceptance 3; the verify case ``friction-pair``,
:mod:`benchmarks.cases_friction_pair`): a block with a rough lower surface pressed onto a base with
the same rough upper surface and slid along it.

* the profile (:func:`profile`): ``"flat"``, ``"sine"`` (amplitude A, wavelength lam) or
  ``"self-affine"`` (a random Fourier series from a seed: wavelengths from lam down to lam_min,
  spectral density ~ q^-(1 + 2 H), H the Hurst exponent, rescaled to the rms amplitude A);
* the scene (:func:`friction_pair_scene`, :func:`friction_pair_spec`): the block (``block``, Lk
  long, Hk high) on the left of the base (``base``, long enough for the slip), an unlinked
  interface with Coulomb friction mu (the materials' own broken pairs too), both materials
  breakable (HMH), optional bonding of the interface or of both materials (the third body); the
  block's top pressed by sigma_n (a traction) and driven at V (a velocity), both ramped on over
  t_hold; the base's bottom fixed; ``dem.contacts = "all"`` (pairs that meet after sliding past
  each other) and ``dem.contact_shape = "cells"`` (square cells: a flat interface stays flat as it
  slides, :mod:`dem.contacts`). The interface and the block's front lie half a spacing off the
  lattice (an element centred on the interface was a step the block ran into);
* the measures (:func:`friction_pair_run`, sampled against the slip, the top's mean displacement):
  mu from the drive's reaction over sigma_n Lk, and from the interface's contacts (tangential over
  normal force), the real contact length (the faces the touching contacts between the two
  materials share), wear (:func:`detached`: clusters of linked elements attached to neither body,
  their number and sizes), the bonded pairs, the energy account and a digest of the final state
  (the run repeats bit for bit); :func:`summarise`, :func:`figure`, :func:`contact_zone` and
  :func:`render_zone` (the pyvista picture), :func:`speed_ratio` (acceptance 5).

``python -m benchmarks.friction_pair --n-lam 100 --V 3 --set '{"Hb_d": 4}' --out DIR`` runs the
long slides and writes the summaries, series, figure and pictures. Measured figures:
docs/verification.md (friction pair).
"""
from __future__ import annotations

import hashlib
import math

import numpy as np

#: the default pair (aluminium-like blocks, Pa, -, kg/m^3; lattice d, m; the profile's
#: wavelength and amplitude in d; the blocks' size in wavelengths / d; friction, normal stress, Pa;
#: the drive's rate, m/s, after a hold of t_hold s)
FP = dict(E=70e9, nu=0.25, rho=2500.0, sigma_c=200e6, d=0.002, lam_d=4.0, amp_d=1.0, hurst=0.8, lam_min_d=2.0,
          seed=1, Lk_lam=6.0, Hk_d=6.0, Hb_d=6.0, mu=0.3, sigma_n=10e6, V=1.0, t_hold=3e-4, damping=0.7,
          surface="closed")


def profile(kind, x, lam, amp, hurst=0.8, lam_min=None, seed=1):
    """Heights (m) of the profile at ``x`` (m): 0 for ``"flat"``, ``amp sin(2 pi x / lam)`` for
    ``"sine"``, and for ``"self-affine"`` a sum of sines of wavelengths lam / k (k = 1, 2, ...
    down to ``lam_min``) with random phases from ``seed`` and amplitudes ~ k^-(1/2 + H) (power
    spectral density ~ q^-(1 + 2 H)), scaled to the rms ``amp`` over a period lam (the series is
    periodic in lam)."""
    x = np.asarray(x, float)
    if kind == "flat":
        return np.zeros_like(x)
    if kind == "sine":
        return amp * np.sin(2.0 * math.pi * x / lam)
    if kind != "self-affine":
        raise ValueError(f"profile kind must be 'flat', 'sine' or 'self-affine', got {kind!r}")
    kmax = max(1, int(lam / (lam_min or lam / 8.0)))
    rng = np.random.default_rng(seed)
    ph = rng.uniform(0.0, 2.0 * math.pi, kmax)
    k = np.arange(1, kmax + 1)
    c = k ** -(0.5 + hurst)
    y = np.sum(c[:, None] * np.sin(2.0 * math.pi * k[:, None] * x[None] / lam + ph[:, None]), axis=0)
    rms = math.sqrt(0.5 * float(np.sum(c ** 2)))  # (of the series over a period)
    return amp * y / rms


def friction_pair_scene(n_lam=3.0, kind="sine", p=None, bonding=None, contacts="all", shape="cells", third_body=None):
    """The scene (module docstring) for a slip of ``n_lam`` wavelengths, and its parameters. The
    base is Lk + n_lam lam + 2 d long; the profile runs along the whole base (periodic in lam).
    ``bonding``: a bonding table for the interface (:mod:`scene.bonding`), None for none."""
    from scene.scene import scene_from_dict

    spec, p = friction_pair_spec(n_lam, kind, p, bonding, contacts, shape, third_body)
    return scene_from_dict(spec), p


def friction_pair_spec(n_lam=3.0, kind="sine", p=None, bonding=None, contacts="all", shape="cells", third_body=None):
    """The scene's dictionary (:func:`friction_pair_scene`) and its parameters. ``third_body``: a
    bonding table for both materials (their broken pairs bond again: worn cells pressed back onto a
    surface stick to it, the third body), None for none."""
    p = dict(FP, **(p or {}))
    d = p["d"]
    lam, amp = p["lam_d"] * d, p["amp_d"] * d
    # (the interface and the block's front half a spacing off the lattice's rows and columns, which
    # start on the outline's lower left corner: no element centre lies on them)
    Lk, Hk, Hb = p["Lk_lam"] * lam - 0.5 * d, p["Hk_d"] * d, (p["Hb_d"] - 0.5) * d
    Lb = Lk + n_lam * lam + 2.0 * d
    xs = np.linspace(0.0, Lb, int(round(Lb / (0.25 * d))) + 1)
    ys = Hb + profile(kind, xs, lam, amp, p["hurst"], p["lam_min_d"] * d, p["seed"])
    yk = float(Hb + profile(kind, np.array([Lk]), lam, amp, p["hurst"], p["lam_min_d"] * d, p["seed"])[0])
    back = [(float(x), float(y)) for x, y in zip(xs[::-1], ys[::-1]) if x > Lk + 1e-12]
    verts = [(0.0, 0.0), (Lb, 0.0)] + back + [(Lk, yk), (Lk, Hb + Hk), (0.0, Hb + Hk)]
    names = ["bottom", "right"] + [f"track{k}" for k in range(len(back))] + ["front", "top", "back"]
    block = [(float(x), float(y)) for x, y in zip(xs, ys) if x < Lk - 1e-12] + [(Lk, yk), (Lk, Hb + Hk),
                                                                             (0.0, Hb + Hk)]
    mat = dict(rho=p["rho"], E=p["E"], nu=p["nu"], fracture={"criterion": "hmh", "sigma_c": p["sigma_c"]},
               friction=p["mu"])
    if third_body is not None:
        mat["bonding"] = dict(third_body)
    t_slide = n_lam * lam / p["V"]
    itf = {"materials": ["base", "block"], "state": "unlinked", "friction": p["mu"]}
    if bonding is not None:
        itf["bonding"] = dict(bonding)
    spec = {
        "scene": {"name": f"friction-pair-{kind}"},
        "physics": {"plane": "strain", "fracture": True},
        "materials": [dict(name="base", **mat), dict(name="block", **mat)],
        "interfaces": [itf],
        "geometry": {"kind": "polygon", "vertices": [list(v) for v in verts], "edge_names": names,
                     "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "polygon", "vertices": [list(v) for v in block]}],
        "bc": [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "velocity", "vx": p["V"]},
               {"part": "top", "kind": "traction", "ty": -p["sigma_n"]}],
        "loading": {"programme": [["ramp", p["t_hold"], 1.0], ["hold", t_slide]]},
        "dem": {"packing": "square", "spacing": d, "damping": "local", "damping_coefficient": p["damping"],
                "settle": False, "surface": p["surface"], "contacts": contacts, "contact_shape": shape},
    }
    return spec, dict(p, lam=lam, amp=amp, Lk=Lk, Hk=Hk, Lb=Lb, t_end=p["t_hold"] + t_slide, n_lam=n_lam)


def detached(sim, anchors) -> np.ndarray:
    """Wear: the sizes (elements) of the clusters of elements held together by linked bonds that
    contain none of the ``anchors`` (element indices: the two bodies' driven and fixed rows),
    largest first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from dem.state import LINKED

    pk, s = sim.packing, sim.state
    lk = s.status == LINKED if len(s.status) else np.ones(pk.n_bonds, bool)
    g = coo_matrix((np.ones(int(lk.sum())), (pk.bi[lk], pk.bj[lk])), shape=(pk.n, pk.n))
    _, lab = connected_components(g, directed=False)
    held = np.zeros(lab.max() + 1, bool)
    held[lab[np.asarray(anchors, int)]] = True
    sizes = np.bincount(lab)
    return np.sort(sizes[~held])[::-1]


def digest(sim) -> str:
    """A SHA-256 of the state's arrays (the run's bits)."""
    h = hashlib.sha256()
    for name in ("kin", "vel", "s", "bst", "bf", "status", "brk", "cpair", "cst"):
        h.update(np.ascontiguousarray(getattr(sim.state, name)).tobytes())
    return h.hexdigest()


def friction_pair_run(n_lam=3.0, kind="sine", p=None, bonding=None, samples=300, shape="cells", third_body=None):
    """Run :func:`friction_pair_scene` and sample, against the slip (the drive's displacement, m):
    ``mu_drive`` (the drive's tangential reaction over the block's weight sigma_n Lk),
    ``mu_contacts`` (the interface's contacts: tangential over normal force), ``contact_length``
    (m: the face widths of the touching contacts between the materials over the block's length,
    as a fraction), ``bonded`` (interface pairs linked again), ``worn`` (elements in detached
    clusters). Returns the arrays, the final wear clusters, the energy account, the digest, the
    measured speed (element-steps per second) and the simulation."""
    import time

    from dem.fracture import bondings, touching
    from dem.simulation import Simulation

    sc, p = friction_pair_scene(n_lam, kind, p, bonding, shape=shape, third_body=third_body)
    sim = Simulation(sc)
    mid = sim.model.mat_id
    anchors = np.r_[sim.bc.parts["bottom"], sim.bc.parts["top"]]
    top = sim.bc.parts["top"]
    x0 = sim.packing.x[top, 0]
    thick = float(sim.model.thickness)
    chunk = max(1, int(p["t_end"] / sim.dt / samples))
    rows, t0 = [], time.perf_counter()
    while sim.state.t < p["t_end"] - 0.5 * sim.dt:
        sim.advance(max(1, min(chunk, int(round((p["t_end"] - sim.state.t) / sim.dt)))), track_work=True)
        c = touching(sim)
        cross = mid[c["i"]] != mid[c["j"]]
        N = -float(c["normal"][cross].sum())
        S = _faces(sim, c)[cross]
        rows.append((sim.state.t, float(np.mean(sim.state.kin[top, 0] - x0)),
                     float(sim.reaction("top")[0]) / (p["sigma_n"] * p["Lk"] * thick),
                     abs(float(c["tangential"][cross].sum())) / N if N > 0 else 0.0,
                     float(S.sum()) / thick / p["Lk"], float(len(bondings(sim)["bond"])),
                     float(detached(sim, anchors).sum())))
    wall = time.perf_counter() - t0
    a = np.array(rows)
    wear = detached(sim, anchors)
    return dict(t=a[:, 0], slip=a[:, 1], mu_drive=a[:, 2], mu_contacts=a[:, 3], contact_length=a[:, 4],
                bonded=a[:, 5], worn=a[:, 6], wear=wear, energy=sim.energy_balance(), digest=digest(sim), p=p, sim=sim,
                speed=sim.n * sim.state.step / wall)


def _faces(sim, c):
    """The face areas (m^2) of the contacts ``c`` (:func:`dem.fracture.touching`): a bond's S, a
    broad-phase contact's S_ij."""
    from dem.contacts import CC_ST
    from dem.fracture import face_fraction
    from dem.model import BC_ST
    from dem.state import CS_PHI

    out = np.zeros(len(c["i"]))
    kb = c["kind"] == 0
    if kb.any():
        key = sim.packing.bi.astype(np.int64) * sim.n + sim.packing.bj
        ii, jj = np.minimum(c["i"][kb], c["j"][kb]), np.maximum(c["i"][kb], c["j"][kb])
        b = np.searchsorted(key, ii * sim.n + jj)
        out[kb] = sim.model.bcon[b, BC_ST] * face_fraction(sim)[b]
    kc = ~kb
    if kc.any():
        pr = sim.state.cpair
        key = pr[:, 0] * sim.n + pr[:, 1]
        k = np.searchsorted(key, c["i"][kc] * sim.n + c["j"][kc])
        out[kc] = sim.broad.bundle.con[k, CC_ST] * sim.state.cst[k, CS_PHI]
    return out


def speed_ratio(n_lam=3.0, kind="sine", steps=20000, p=None):
    """The friction pair's cost per element-step against a plain fracture scene of the same
    elements (the same pair, held: no drive, ``dem.contacts = "bonds"``), measured in one call,
    ``steps`` steps each, the friction pair first slid to mid-run: (ratio, element-steps/s of the
    pair, of the plain scene)."""
    import time

    from dem.simulation import Simulation

    sc, q = friction_pair_scene(n_lam, kind, p)
    sim = Simulation(sc)
    sim.advance(int(0.5 * q["t_end"] / sim.dt))
    plain, _ = friction_pair_scene(n_lam, kind, dict(p or {}, V=1e-9), contacts="bonds", shape="discs")
    ref = Simulation(plain)
    ref.advance(100)
    out = []
    for s_ in (sim, ref):
        t0 = time.perf_counter()
        s_.advance(steps)
        out.append(s_.n * steps / (time.perf_counter() - t0))
    return out[1] / out[0], out[0], out[1]


SERIES = ("slip", "mu_drive", "mu_contacts", "contact_length", "bonded", "worn")


def summarise(r, tail=0.3) -> dict:
    """The figures of a run (:func:`friction_pair_run`) over the slip past ``tail`` of its end:
    the drive's mu (mean, min, max), the contacts' mu, the contact length, wear, broken and bonded
    pairs, the energy account as fractions of the work, the speed."""
    sel = r["slip"] > tail * r["slip"].max()
    e, sim = r["energy"], r["sim"]
    w = e["external"]
    return dict(kind=r["p"].get("kind"), n_lam=r["p"]["n_lam"], elements=sim.n, steps=int(sim.state.step),
                slip_m=float(r["slip"][-1]), mu=r["p"]["mu"], V=r["p"]["V"],
                mu_drive_mean=float(r["mu_drive"][sel].mean()), mu_drive_min=float(r["mu_drive"][sel].min()),
                mu_drive_max=float(r["mu_drive"][sel].max()), mu_contacts_mean=float(r["mu_contacts"][sel].mean()),
                contact_length_mean=float(r["contact_length"][sel].mean()), detached=len(r["wear"]),
                detached_elements=int(r["wear"].sum()), largest_particle=int(r["wear"][0]) if len(r["wear"]) else 0,
                broken=int((sim.state.brk[:, 0] >= 0).sum()), bonded=int(r["bonded"][-1]),
                energy={k: float(v) / w for k, v in e.items() if k != "external"}, work_J=float(w),
                speed=float(r["speed"]), digest=r["digest"])


def plot_series(axs, runs, lam, mu=None):
    """Onto three axes, against the slip (in wavelengths ``lam``, m), per run (name -> the series of
    :data:`SERIES`): the drive's and the contacts' mu (and mu), the contact length (fraction of the
    block's length) and wear (detached elements). Shared by :func:`figure` and the report."""
    for name, r in runs.items():
        x = np.asarray(r["slip"]) / lam
        axs[0].plot(x, r["mu_drive"], lw=0.8, label=f"{name}: drive")
        axs[0].plot(x, r["mu_contacts"], lw=0.8, ls="--", label=f"{name}: contacts")
        axs[1].plot(x, r["contact_length"], lw=0.8, label=name)
        axs[2].plot(x, r["worn"], lw=0.8, label=name)
    if mu is not None:
        axs[0].axhline(mu, color="k", lw=0.5)
    axs[0].set_ylabel("friction coefficient")
    axs[1].set_ylabel("contact length / block length")
    axs[2].set_ylabel("detached elements")
    axs[2].set_xlabel("slip (asperity wavelengths)")
    for a in axs:
        a.legend(fontsize=7)


def figure(runs, path):
    """:func:`plot_series` of :func:`friction_pair_run` results (name -> run) as one PNG (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    first = next(iter(runs.values()))["p"]
    plot_series(ax, runs, first["lam"], first["mu"])
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def contact_zone(sim, p, window=2.0) -> dict:
    """The contact zone at the block's front (``window`` wavelengths either side, 4 d about the
    interface) as arrays: ``zone_x`` (element centres, m), ``zone_v`` (material id + damage: 0..1
    the base, 1..2 the block), ``zone_seg`` (the touching contacts' end points x_i, y_i, x_j, y_j)
    and ``zone_fn`` (their compressive normal force per metre of thickness, N/m; the corners of
    square cells pressed together by the body's strain, below 1e-3 of the largest, left out)."""
    from dem.fracture import damage, touching

    x = sim.state.x
    front = float(x[sim.bc.parts["top"], 0].max())
    zone = (np.abs(x[:, 0] - front) < window * p["lam"]) & (np.abs(x[:, 1] - p["Hb_d"] * p["d"]) < 4 * p["d"])
    c = touching(sim)
    fn = -c["normal"] / float(sim.model.thickness)
    on = zone[c["i"]] & zone[c["j"]] & (fn > 1e-3 * max(float(fn.max(initial=0.0)), 1e-300))
    return dict(zone_x=x[zone].copy(), zone_v=(sim.model.mat_id + damage(sim))[zone].astype(float),
                zone_seg=np.column_stack([x[c["i"][on]], x[c["j"][on]]]), zone_fn=fn[on])


def render_zone(z, title=""):
    """A pyvista off-screen image (RGB array) of :func:`contact_zone`'s arrays: the elements coloured
    by material and damage, the contacts as lines coloured by their normal force."""
    try:  # (silence VTK's "bad X server connection" chatter: off-screen rendering needs no X)
        from vtkmodules.vtkCommonCore import vtkLogger, vtkObject

        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
        vtkObject.GlobalWarningDisplayOff()
    except Exception:
        pass
    import pyvista as pv

    pv.OFF_SCREEN = True
    pl = pv.Plotter(off_screen=True, window_size=(1200, 500))
    cloud = pv.PolyData(np.column_stack([z["zone_x"], np.zeros(len(z["zone_x"]))]))
    cloud["material + damage"] = z["zone_v"]
    pl.add_mesh(cloud, scalars="material + damage", point_size=14, render_points_as_spheres=True, cmap="coolwarm",
                clim=(0.0, 2.0), scalar_bar_args=dict(position_x=0.05, position_y=0.88, width=0.4))
    m = len(z["zone_fn"])
    if m:
        pts = np.zeros((2 * m, 3))
        pts[0::2, :2], pts[1::2, :2] = z["zone_seg"][:, :2], z["zone_seg"][:, 2:]
        lines = np.hstack([np.full((m, 1), 2), np.arange(2 * m).reshape(-1, 2)]).ravel()
        seg = pv.PolyData(pts, lines=lines)
        seg["normal force (N/m)"] = z["zone_fn"]
        pl.add_mesh(seg, scalars="normal force (N/m)", line_width=4, cmap="viridis",
                    scalar_bar_args=dict(position_x=0.55, position_y=0.88, width=0.4, fmt="%.2e"))
    if title:
        pl.add_text(title, font_size=9)
    pl.view_xy()
    img = pl.screenshot(return_img=True)
    pl.close()
    return img


def picture(sim, path, p, window=2.0):
    """:func:`render_zone` of :func:`contact_zone` written to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(str(path), render_zone(contact_zone(sim, p, window)))


def main(argv=None) -> int:
    """``python -m benchmarks.friction_pair [--n-lam N] [--V m/s] [--kinds flat sine ...] [--out DIR]``:
    the runs, their summaries (JSON), the series (JSON), the figure and the pictures, then the
    speed ratio against the plain fracture step (one call)."""
    import argparse
    import json
    from pathlib import Path

    ap = argparse.ArgumentParser(prog="python -m benchmarks.friction_pair")
    ap.add_argument("--n-lam", type=float, default=3.0, help="slip in asperity wavelengths")
    ap.add_argument("--V", type=float, default=FP["V"], help="the drive's rate, m/s")
    ap.add_argument("--kinds", nargs="+", default=["flat", "sine", "self-affine"])
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--out", default="friction-pair-out")
    ap.add_argument("--no-speed", action="store_true")
    ap.add_argument("--set", default="{}", help="JSON of parameters to change (FP), e.g. '{\"Hb_d\": 4}'")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    runs, res = {}, {}
    for kind in a.kinds:
        r = friction_pair_run(a.n_lam, kind, dict(json.loads(a.set), V=a.V), samples=a.samples)
        r["p"]["kind"] = kind
        runs[kind], res[kind] = r, summarise(r)
        print(kind, json.dumps(res[kind]), flush=True)
        (out / f"{kind}_series.json").write_text(json.dumps({k: r[k].tolist() for k in SERIES}))
        try:
            picture(r["sim"], out / f"{kind}_contact_zone.png", r["p"])
        except Exception as e:  # (no off-screen rendering here: the rest stands)
            print(f"picture skipped: {type(e).__name__}: {e}")
    figure(runs, out / "friction_pair.png")
    if not a.no_speed:
        ratio, pa, pb = speed_ratio(min(a.n_lam, 3.0))
        res["speed"] = dict(ratio=ratio, pair_element_steps_per_s=pa, plain_element_steps_per_s=pb)
        print(json.dumps(res["speed"]))
    (out / "summary.json").write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
