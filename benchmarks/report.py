"""``demfem report DIR``: render ``DIR/report.md`` and a self-contained ``DIR/report.html`` from
``DIR/summary.json`` and the saved arrays ``DIR/<case>.npz`` without recomputing anything.

Figures are matplotlib PNGs (embedded as base64 in the HTML, written to ``DIR/figures/`` for the
Markdown). Field maps are rendered off-screen with pyvista when it works here (set
``DEMFEM_NO_PYVISTA=1`` to skip it); otherwise matplotlib ``tripcolor``/``scatter`` is used and
the report says so.
"""
from __future__ import annotations

import argparse
import base64
import html
import io
import json
import math
import os
import re
import sys
from pathlib import Path

import numpy as np

EXIT_OK, EXIT_USAGE = 0, 2


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    _plt().close(fig)
    return buf.getvalue()


def _intensity(s):
    from scene.mechanics import von_mises

    return von_mises(*np.asarray(s).T)


# ----------------------------------------------------------------------------- per-case figures
def fig_isotropy(a, c):
    plt = _plt()
    th = a["theta"]
    thc = np.concatenate([th, th + math.pi, th[:1]])
    fig, axs = plt.subplots(1, 2, subplot_kw=dict(projection="polar"), figsize=(9, 4.2))
    for key, lab in (("hex", "hex many-body"), ("square", "square many-body"), ("hex_pairwise", "hex pair-wise"),
                     ("square_pairwise", "square pair-wise")):
        if f"{key}_E" in a:
            E = a[f"{key}_E"]
            axs[0].plot(thc, np.concatenate([E, E, E[:1]]), label=lab)
            nu = a[f"{key}_nu"]
            axs[1].plot(thc, np.concatenate([nu, nu, nu[:1]]), label=lab)
    for k in [k for k in a if k.startswith("random") and k.endswith("_E")]:
        E, nu = a[k], a[k[:-2] + "_nu"]
        axs[0].plot(thc, np.concatenate([E, E, E[:1]]), "--", lw=0.8, label=k[:-2])
        axs[1].plot(thc, np.concatenate([nu, nu, nu[:1]]), "--", lw=0.8, label=k[:-2])
    axs[0].set_title("E(theta) / E")
    axs[1].set_title("nu(theta)")
    axs[1].legend(loc="upper left", bbox_to_anchor=(1.05, 1.0), fontsize=7)
    return [("isotropy_polar.png", _png(fig), "Apparent E(theta)/E and nu(theta), plane strain, input nu = 0.3")]


def fig_poisson(a, c):
    plt = _plt()
    nu = a["nu"]
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for plane, mk in (("strain", "o"), ("stress", "s")):
        axs[0].plot(nu, a[f"{plane}_nu_app"], mk, mfc="none", label=f"plane {plane} (stable)")
        div = a[f"{plane}_lagged_diverged"].astype(bool)
        axs[0].plot(nu[div], a[f"{plane}_nu_app"][div], "x", color="r" if plane == "strain" else "m",
                    label=f"lagged diverges, plane {plane}")
        rel = np.abs(a[f"{plane}_nu_app"] - nu) / np.maximum(np.abs(nu), 1e-2)
        axs[1].semilogy(nu, np.maximum(rel, 1e-12), mk + "-", mfc="none", label=f"plane {plane}")
        if f"{plane}_nu_pairwise" in a:
            axs[0].plot(nu, a[f"{plane}_nu_pairwise"], mk + "--", color="0.5", ms=3,
                        label=f"pair-wise baseline, plane {plane}")
    axs[0].plot([-1, 0.5], [-1, 0.5], "k:", lw=0.8)
    for x, ls in ((-0.5, "--"), (-1 / 3, ":")):
        axs[0].axvline(x, color="grey", ls=ls, lw=0.8)
    axs[0].set_xlabel("input nu"), axs[0].set_ylabel("apparent nu"), axs[0].legend(fontsize=7)
    axs[1].axhline(0.005, color="r", lw=0.8, label="tolerance 0.5 %")
    axs[1].set_xlabel("input nu"), axs[1].set_ylabel("|nu_app - nu| / |nu|"), axs[1].legend(fontsize=7)
    return [("poisson_range.png", _png(fig), "Apparent vs input nu (hex), many-body (stable) and the pair-wise "
                                             "baseline (grey, capped at nu_2D = 1/3); crosses: the lagged scheme "
                                             "diverges; dashed/dotted lines nu = -1/2, -1/3")]


def fig_lame(a, c):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    r, inter = a["dem_r"], a["interior"].astype(bool)
    ax.plot(r[~inter], a["dem_srr"][~inter] / 1e6, ".", color="0.7", ms=2, label="DEM surface layers")
    ax.plot(r[~inter], a["dem_stt"][~inter] / 1e6, ".", color="0.7", ms=2)
    ax.plot(r[inter], a["dem_srr"][inter] / 1e6, ".", color="C0", ms=2, label="DEM sigma_rr (interior)")
    ax.plot(r[inter], a["dem_stt"][inter] / 1e6, ".", color="C1", ms=2, label="DEM sigma_tt (interior)")
    ax.plot(a["line_r"], a["line_fem_rr"] / 1e6, "-", color="C0", lw=1, label="FEM (45 deg)")
    ax.plot(a["line_r"], a["line_fem_tt"] / 1e6, "-", color="C1", lw=1)
    ax.plot(a["line_r"], a["line_exact_rr"] / 1e6, "k--", lw=1, label="Lame")
    ax.plot(a["line_r"], a["line_exact_tt"] / 1e6, "k--", lw=1)
    ax.set_xlabel("r (m)"), ax.set_ylabel("stress (MPa)"), ax.legend(fontsize=7)
    return [("lame_profiles.png", _png(fig), "Lame cylinder: radial and hoop stress, DEM vs FEM vs closed form")]


def fig_kirsch(a, c):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    x = a["dem_x"]
    near = a["near"].astype(bool)
    th = np.degrees(np.arctan2(x[:, 1], x[:, 0]))
    S = c["params"].get("S", 1.0)
    ax.plot(th[near], a["dem_stt"][near] / S, ".", ms=3, label="DEM, layers 0-3 around the hole")
    ax.plot(th[near], a["fem_stt"][near] / S, "+", ms=3, label="FEM at the same points")
    ax.plot(np.degrees(a["ring_theta"]), a["ring_fem_tt"] / S, "-", label="FEM at r = R")
    ax.plot(np.degrees(a["ring_theta"]), a["ring_kirsch_tt"] / S, "k--", label="Kirsch (infinite plate, load along y)")
    m = c["metrics"]
    ax.set_title(f"SCF: DEM {m.get('scf_dem', float('nan')):.3f}, FEM {m.get('scf_fem', float('nan')):.3f}")
    ax.set_xlabel("theta (deg)"), ax.set_ylabel("sigma_tt / S"), ax.legend(fontsize=7)
    return [("kirsch_hoop.png", _png(fig), "Kirsch plate: hoop stress around the hole")]


def fig_inclusion(a, c):
    plt = _plt()
    out = []
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for ax, con in zip(axs, ("stiff", "soft")):
        if f"{con}_dem_x" not in a:
            continue
        x, s, f = a[f"{con}_dem_x"], a[f"{con}_dem_stress"], a[f"{con}_dem_fem"]
        rows = np.unique(np.round(x[:, 1], 9))
        y1 = rows[1] if len(rows) > 1 else rows[0]          # the first full row above the symmetry edge
        band = np.abs(x[:, 1] - y1) < 1e-6 * max(1.0, abs(y1))
        o = np.argsort(x[band, 0])
        ax.plot(x[band, 0][o], s[band, 0][o] / 1e6, ".-", ms=3, label=f"DEM sigma_xx (row y = {y1:.3g} m)")
        ax.plot(x[band, 0][o], f[band, 0][o] / 1e6, "-", label="FEM at the same points")
        ax.axhline(a[f"{con}_exact_in"][0] / 1e6, color="k", ls="--", lw=0.8, label="closed form inside")
        ax.set_title(f"{con} inclusion"), ax.set_xlabel("x (m)"), ax.set_ylabel("MPa"), ax.legend(fontsize=7)
    out.append(("inclusion_profiles.png", _png(fig),
                "Inclusion: sigma_xx along the first full lattice row above the symmetry edge y = 0"))
    return out


def fig_plastic_hole(a, c):
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2))
    cv = a["curve"]
    axs[0].plot(cv[:, 1] * 1e3, cv[:, 0] * a["S"][0] / 1e6, "-", label="DEM (quasi-static ramp)")
    axs[0].plot(a["fem_u"] * 1e3, a["fem_f"] * a["S"][0] / 1e6, "o", mfc="none", label="FEM increments")
    axs[0].set_xlabel("mean displacement of the loaded edge (mm)"), axs[0].set_ylabel("traction (MPa)")
    axs[0].legend(fontsize=8)
    x, ed, ef = a["dem_x"], a["dem_ep"] > 1e-5, a["fem_ep_at_dem"] > 1e-5
    axs[1].scatter(x[:, 0], x[:, 1], s=2, c="0.85")
    for m, col, lab in ((ed & ef, "tab:green", "plastic in both"), (ed & ~ef, "tab:blue", "DEM only"),
                        (~ed & ef, "tab:red", "FEM only")):
        axs[1].scatter(x[m, 0], x[m, 1], s=6, c=col, label=lab)
    axs[1].set_aspect("equal"), axs[1].set_xlim(0, 0.3), axs[1].set_ylim(0, 0.3), axs[1].legend(fontsize=7)
    axs[1].set_title("plastic zone (ep > 1e-5) at the DEM centres")
    return [("plastic_hole.png", _png(fig),
             "Plate with a hole past yield: load-displacement and plastic zone, DEM vs FEM")]


def fig_plastic_inclusion(a, c):
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.4))
    cv, S = a["curve"], a["S"][0]
    axs[0].plot(cv[:, 1] * 1e3, cv[:, 0] * S / 1e6, "-", label="DEM (quasi-static ramp)")
    axs[0].plot(a["fem_u"] * 1e3, a["fem_f"] * S / 1e6, "o", mfc="none", label="FEM increments")
    axs[0].set_xlabel("mean displacement of the loaded edge (mm)"), axs[0].set_ylabel("traction (MPa)")
    m = c.get("metrics", {})
    axs[0].set_title(f"max deviation {m.get('curve_max_dev', float('nan')):.2%} of the FEM's")
    axs[0].legend(fontsize=8)
    x, R = a["dem_x"], float(a["R"][0])
    ed, ef = a["dem_ep"] > 1e-5, a["fem_ep_at_dem"] > 1e-5
    th = np.linspace(0.0, math.pi / 2, 91)
    lim = min(float(x.max()), 3.0 * R)
    axs[1].scatter(x[:, 0], x[:, 1], s=3, c="0.85")
    for msk, col, lab in ((ed & ef, "tab:green", "plastic in both"), (ed & ~ef, "tab:blue", "DEM only"),
                          (~ed & ef, "tab:red", "FEM only")):
        axs[1].scatter(x[msk, 0], x[msk, 1], s=7, c=col, label=lab)
    axs[1].set_title(f"plastic zone (ep > 1e-5): Jaccard {m.get('plastic_zone_jaccard', float('nan')):.2f}, "
                     f"matrix {m.get('matrix_plastic_zone_jaccard', float('nan')):.2f}", fontsize=9)
    axs[1].legend(fontsize=7, loc="upper right")
    lg = {k: np.log10(np.maximum(a[k], 1e-6)) for k in ("dem_ep", "fem_ep_at_dem")}
    vmax = float(np.percentile(np.concatenate(list(lg.values())), 99.5))
    up = x[:, 1] > x[:, 0]                          # DEM above the diagonal, FEM below (the band crosses it)
    sc = axs[2].scatter(x[up, 0], x[up, 1], s=7, c=lg["dem_ep"][up], vmin=-5, vmax=max(vmax, -4), cmap="viridis")
    axs[2].scatter(x[~up, 0], x[~up, 1], s=7, c=lg["fem_ep_at_dem"][~up], vmin=-5, vmax=max(vmax, -4), cmap="viridis")
    axs[2].plot([0, lim], [0, lim], "w--", lw=0.8)
    box = dict(facecolor="w", alpha=0.8, lw=0)
    axs[2].text(0.03 * lim, 0.92 * lim, "DEM", fontsize=10, bbox=box)
    axs[2].text(0.85 * lim, 0.05 * lim, "FEM", fontsize=10, bbox=box)
    axs[2].set_title("log10 ep at the DEM centres (FEM: nearest quadrature point)", fontsize=9)
    fig.colorbar(sc, ax=axs[2], shrink=0.8)
    for ax in axs[1:]:
        ax.plot(R * np.cos(th), R * np.sin(th), "k-", lw=1)
        ax.set_aspect("equal"), ax.set_xlim(0, lim), ax.set_ylim(0, lim)
    return [("plastic_inclusion.png", _png(fig), "Soft weak inclusion in a steel matrix past yield: "
             "load-displacement, plastic zones and ep, DEM vs FEM (the inclusion outline in black)")]


def fig_cracks(a, c):
    """The crack pattern of each run of a fracture case (arrays ``<run>_crack_x``, ``_y``, ``_mode``):
    the broken bonds' contact points coloured by mode, the disc's or the hole's outline in black."""
    plt = _plt()
    runs = [k[: -len("_crack_x")] for k in a if k.endswith("_crack_x")]
    if not runs:
        return []
    prm = c.get("params", {})
    fig, axs = plt.subplots(1, len(runs), figsize=(4.6 * len(runs), 4.4), squeeze=False)
    th = np.linspace(0.0, 2 * math.pi, 361)
    r0 = 0.5 * prm["D"] if "D" in prm else prm.get("R")
    for ax, run in zip(axs[0], runs):
        x, y, mode = a[f"{run}_crack_x"], a[f"{run}_crack_y"], a[f"{run}_crack_mode"]
        for k, (lab, col) in enumerate((("tension", "tab:red"), ("shear", "tab:blue"),
                                        ("compression-shear", "tab:green"))):
            m = mode == k
            if m.any():
                ax.scatter(x[m], y[m], s=6, c=col, label=f"{lab} ({int(m.sum())})")
        if r0:
            ax.plot(r0 * np.cos(th), r0 * np.sin(th), "k-", lw=0.8)
        ax.set_aspect("equal"), ax.set_title(f"{run}: {len(x)} broken bonds", fontsize=9), ax.legend(fontsize=7)
    return [(f"{c['name']}_cracks.png", _png(fig), f"{c['name']}: broken bonds' contact points by mode at the end "
             "of each run")]


def fig_energy(a, c):
    """The energy account of each run of ``energy-balance`` (arrays ``<run>_t``, ``_kinetic``,
    ``_stored``, ``_fracture``, ``_friction``, ``_residual``) as fractions of the input, and the
    broken bonds by mode (:func:`fig_cracks`)."""
    plt = _plt()
    runs = [k[: -len("_residual")] for k in a if k.endswith("_residual")]
    if not runs:
        return []
    prm = c.get("params", {})
    fig, axs = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 3.8), squeeze=False)
    for ax, run in zip(axs[0], runs):
        e0 = prm.get(run, {}).get("input_J") or 1.0
        t = 1e3 * a[f"{run}_t"]
        for k, col in (("kinetic", "tab:blue"), ("stored", "tab:orange"), ("fracture", "tab:red"),
                       ("friction", "tab:green")):
            ax.plot(t, a[f"{run}_{k}"] / e0, color=col, label=k)
        ax.plot(t, 100 * a[f"{run}_residual"] / e0, "k--", label="residual x 100")
        ax.set_xlabel("t (ms)"), ax.set_ylabel("fraction of the input energy"), ax.legend(fontsize=7)
        ax.set_title(f"{run}", fontsize=9)
    out = [(f"{c['name']}_account.png", _png(fig), f"{c['name']}: the energy account over the run (the residual "
            "magnified 100 times)")]
    return out + fig_cracks(a, {**c, "params": {}})


def fig_rate_state(a, c):
    """``rate-state``: each velocity step's mu against slip (in Dc, from the step) with the law's
    steady values, and the spring-slider's block rate over the drive's against time."""
    plt = _plt()
    laws = [k[: -len("_theta")] for k in a if k.endswith("_theta")]
    springs = [k[: -len("_v")] for k in a if k.endswith("_v") and k.startswith("k")]
    fig, axs = plt.subplots(1, 2, figsize=(10.4, 3.8))
    rs = c.get("params", {}).get("RS", {})
    Dc = rs.get("Dc", 1.0)
    lo, hi = np.inf, -np.inf
    for law in laws:
        s = (a[f"{law}_slip"] - np.interp(0.0, a[f"{law}_t"], a[f"{law}_slip"])) / Dc
        sel = s >= -2.0
        axs[0].plot(s[sel], a[f"{law}_mu"][sel], label=f"{law} law")
        lo, hi = min(lo, a[f"{law}_mu"][sel].min()), max(hi, a[f"{law}_mu"][sel].max())
    if np.isfinite(lo):
        axs[0].set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    axs[0].set_xlim(-2, None), axs[0].set_xlabel("slip since the step / Dc"), axs[0].set_ylabel("mu (interface)")
    axs[0].set_title(f"V {rs.get('V1', 0):g} -> {rs.get('V2', 0):g} m/s", fontsize=9), axs[0].legend(fontsize=7)
    for sp in springs:
        kk = c.get("metrics", {}).get(f"{sp}.k_over_kc")
        axs[1].semilogy(1e3 * a[f"{sp}_t"], np.maximum(a[f"{sp}_v"], 1e-6),
                        label=f"k = {kk:.3g} k_c" if kk is not None else sp)
    axs[1].set_xlabel("t (ms) after the pre-stretch"), axs[1].set_ylabel("block rate / drive rate")
    axs[1].set_title("spring-slider: stick-slip below k_c, steady above", fontsize=9), axs[1].legend(fontsize=7)
    return [(f"{c['name']}.png", _png(fig), f"{c['name']}: friction through the velocity steps, and the "
             "spring-slider's block rate")]


def fig_friction_pair(a, c):
    """``friction-pair``: the drive's and the contacts' mu, the contact length and wear against the
    slip (wavelengths) for each surface; and the contact zone of the sine run at its end (pyvista
    off-screen, matplotlib where it is unavailable or DEMFEM_NO_PYVISTA is set)."""
    from .friction_pair import SERIES, plot_series, render_zone

    plt = _plt()
    runs = [k[: -len("_slip")] for k in a if k.endswith("_slip")]
    fp = c.get("params", {}).get("FP", {})
    lam = fp.get("lam_d", 4.0) * fp.get("d", 0.002)
    fig, axs = plt.subplots(3, 1, figsize=(8.4, 7.6), sharex=True)
    plot_series(axs, {r: {k: a[f"{r}_{k}"] for k in SERIES} for r in runs}, lam, fp.get("mu"))
    out = [(f"{c['name']}.png", _png(fig), f"{c['name']}: friction, contact length and wear against the slip")]
    if "zone_x" in a:
        z = {k: a[k] for k in ("zone_x", "zone_v", "zone_seg", "zone_fn")}
        fig = plt.figure(figsize=(10, 4.2))
        how = "matplotlib"
        img = None
        if not os.environ.get("DEMFEM_NO_PYVISTA"):
            try:
                img, how = render_zone(z), "pyvista (off-screen)"
            except Exception as e:  # (no GL: fall back)
                how = f"matplotlib (pyvista unavailable: {type(e).__name__})"
        if img is not None:
            plt.imshow(img)
            plt.axis("off")
        else:
            ax = fig.add_subplot(111)
            for (x0, y0, x1, y1), f in zip(z["zone_seg"], z["zone_fn"]):
                ax.plot([x0, x1], [y0, y1], color=plt.cm.viridis(f / max(z["zone_fn"].max(), 1e-300)), lw=2)
            ax.scatter(z["zone_x"][:, 0], z["zone_x"][:, 1], c=z["zone_v"], cmap="coolwarm", vmin=0, vmax=2, s=30)
            ax.set_aspect("equal")
        out.append((f"{c['name']}_zone.png", _png(fig), f"{c['name']}: the sine run's contact zone at its end "
                    f"(elements by material + damage, contacts by normal force; {how})"))
    return out


FIGS = {"plastic-hole": fig_plastic_hole, "plastic-inclusion": fig_plastic_inclusion, "isotropy": fig_isotropy,
        "poisson-range": fig_poisson, "lame": fig_lame, "kirsch": fig_kirsch,
        "inclusion": fig_inclusion, "hole-initiation": fig_cracks, "brazilian": fig_cracks,
        "energy-balance": fig_energy, "rate-state": fig_rate_state, "friction-pair": fig_friction_pair}


def field_maps(name, a):
    """Intensity maps (DEM and FEM) of a case: pyvista off-screen when available, else matplotlib."""
    pairs = []
    for key in [k for k in a if k.endswith("dem_x")]:
        pre = key[: -len("dem_x")]
        if pre + "fem_p" in a:
            pairs.append((pre, a[key], a[pre + "dem_stress"], a[pre + "fem_p"], a[pre + "fem_t"],
                          a[pre + "fem_stress"]))
    if not pairs:
        return [], None
    if not os.environ.get("DEMFEM_NO_PYVISTA"):
        try:
            return _maps_pyvista(name, pairs), "pyvista (off-screen)"
        except Exception as e:  # no GL / no X: fall back
            note = f"matplotlib (pyvista off-screen rendering unavailable: {type(e).__name__})"
    else:
        note = "matplotlib (pyvista disabled by DEMFEM_NO_PYVISTA)"
    return _maps_mpl(name, pairs), note


def _maps_mpl(name, pairs):
    plt = _plt()
    out = []
    for pre, x, s, p, t, fs in pairs:
        fig, axs = plt.subplots(1, 2, figsize=(10, 4.2))
        vi, fi = _intensity(s) / 1e6, _intensity(fs) / 1e6
        vmax = np.nanpercentile(fi, 99.5)
        sc = axs[0].scatter(x[:, 0], x[:, 1], c=vi, s=4, vmin=0, vmax=vmax, cmap="viridis")
        axs[0].set_title("DEM intensity (MPa)")
        axs[1].tripcolor(p[:, 0], p[:, 1], t, fi, shading="gouraud", vmin=0, vmax=vmax, cmap="viridis")
        axs[1].set_title("FEM intensity (MPa)")
        for ax in axs:
            ax.set_aspect("equal")
        fig.colorbar(sc, ax=axs, shrink=0.8)
        out.append((f"{name}_{pre}maps.png", _png(fig), f"{name} {pre.strip('_')}: stress intensity, DEM vs FEM"))
    return out


def _maps_pyvista(name, pairs):
    try:   # silence VTK's "bad X server connection" chatter: off-screen rendering needs no X
        from vtkmodules.vtkCommonCore import vtkLogger, vtkObject

        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
        vtkObject.GlobalWarningDisplayOff()
    except Exception:
        pass
    import pyvista as pv

    pv.OFF_SCREEN = True
    out = []
    for pre, x, s, p, t, fs in pairs:
        vmax = float(np.nanpercentile(_intensity(fs), 99.5))
        pl = pv.Plotter(off_screen=True, shape=(1, 2), window_size=(1000, 460))
        cloud = pv.PolyData(np.column_stack([x, np.zeros(len(x))]))
        cloud["intensity"] = _intensity(s)
        pl.subplot(0, 0)
        pl.add_text("DEM intensity", font_size=9)
        pl.add_mesh(cloud, scalars="intensity", clim=(0, vmax), point_size=4, render_points_as_spheres=False,
                    scalar_bar_args=dict(title="intensity (Pa)", fmt="%.2e", n_labels=3, label_font_size=10))
        pl.view_xy()
        pl.subplot(0, 1)
        faces = np.hstack([np.full((len(t), 1), 3), t]).ravel()
        m = pv.PolyData(np.column_stack([p, np.zeros(len(p))]), faces)
        m["intensity"] = _intensity(fs)
        pl.add_text("FEM intensity", font_size=9)
        pl.add_mesh(m, scalars="intensity", clim=(0, vmax), show_edges=False,
                    scalar_bar_args=dict(title="intensity (Pa) ", fmt="%.2e", n_labels=3, label_font_size=10))
        pl.view_xy()
        img = pl.screenshot(return_img=True)
        pl.close()
        plt = _plt()
        fig = plt.figure(figsize=(10, 4.6))
        plt.imshow(img)
        plt.axis("off")
        out.append((f"{name}_{pre}maps.png", _png(fig), f"{name} {pre.strip('_')}: stress intensity (Pa), DEM vs FEM"))
    return out


# ----------------------------------------------------------------------------- rendering
def _fmt(v):
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


class SummaryError(ValueError):
    """A ``summary.json`` that cannot be read or is not a verify summary (one line, names the file)."""


def load_summary(path) -> dict:
    """The verify summary at ``path``, checked for what :func:`render` reads; SummaryError otherwise."""
    path = Path(path)
    try:
        s = json.loads(path.read_text())
    except OSError as e:
        raise SummaryError(f"cannot read {path}: {e.strerror or e}") from None
    except ValueError as e:
        raise SummaryError(f"{path} is not valid JSON ({e}); re-run demfem verify --out {path.parent}") from None
    if not isinstance(s, dict) or not isinstance(s.get("cases"), list):
        raise SummaryError(f"{path} is not a demfem verify summary (no 'cases' list)")
    for k, c in enumerate(s["cases"]):
        ok = (isinstance(c, dict) and isinstance(c.get("name"), str) and isinstance(c.get("metrics", {}), dict)
              and isinstance(c.get("checks", {}), dict) and isinstance(c.get("tolerances", {}), dict)
              and all(isinstance(t, (list, tuple)) and len(t) == 2 for t in c.get("tolerances", {}).values()))
        if not ok:
            raise SummaryError(f"{path}: cases[{k}] is malformed (needs 'name' and dicts 'metrics', 'checks', "
                               "'tolerances' of [op, value])")
    return s


def _layer_table(m):
    """Markdown rows of the per-surface-layer errors (``[prefix]layer<k>.tensor_l2`` and
    ``.worst``, layer 0 the surface) of a case's metrics, shown beside its gated metrics."""
    prefixes = sorted({k[:k.index("layer")] for k in m if k.endswith(".tensor_l2") and "layer" in k
                       and k[k.index("layer") + 5:k.index(".tensor_l2")].isdigit()})
    out = []
    for pre in prefixes:
        ks = sorted(int(k[len(pre) + 5:-len(".tensor_l2")]) for k in m
                    if k.startswith(pre + "layer") and k.endswith(".tensor_l2") and k[len(pre) + 5:-10].isdigit())
        out += ["", f"Surface layers{' (' + pre.rstrip('.') + ')' if pre else ''} (0: the surface):", "",
                "| layer | tensor error | worst element |", "|---|---|---|"]
        out += [f"| {k} | {_fmt(m.get(f'{pre}layer{k}.tensor_l2'))} | {_fmt(m.get(f'{pre}layer{k}.worst'))} |"
                for k in ks]
    return out


def _tol(op, tol):
    if op == "in" and isinstance(tol, (list, tuple)):
        return f"in [{_fmt(tol[0])}, {_fmt(tol[1])}]"
    return f"{op} {_fmt(tol)}"


def render(out_dir) -> dict:
    """(Re-)write report.md and report.html of a verify output folder; returns the paths."""
    out = Path(out_dir)
    summary = load_summary(out / "summary.json")
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    md = ["# demfem verification report", "",
          f"Created {summary.get('created')}, size **{summary.get('size')}**, total wall time "
          f"{_fmt(summary.get('wall_s'))} s. Versions: " +
          ", ".join(f"{k} {v}" for k, v in summary.get("versions", {}).items()), "",
          f"**Overall: {'PASS' if summary.get('passed') else 'FAIL'}**", "",
          "| case | passed | wall (s) | failed checks |", "|---|---|---|---|"]
    for c in summary["cases"]:
        failed = [k for k, ok in c.get("checks", {}).items() if not ok]
        md.append(f"| {c['name']} | {'yes' if c['passed'] else 'NO'} | {_fmt(c.get('wall_s'))} | "
                  f"{', '.join(failed) or (c.get('error') or '')} |")
    base = summary.get("baseline")
    if base:
        md += ["", f"## Baseline comparison ({base['file']}, relative tolerance {base['rel_tol']})", ""]
        md += [f"- {g['case']}: {g['metric']} {_fmt(g['baseline'])} -> {_fmt(g['value'])}"
               for g in base["regressions"]] \
            or ["No toleranced metric got worse."]
    figures = []
    map_notes = set()
    for c in summary["cases"]:
        md += ["", f"## {c['name']}", "", c.get("description", ""), ""]
        if c.get("error"):
            md += [f"**Error:** `{c['error']}`", ""]
        md += ["| metric | value | tolerance | pass |", "|---|---|---|---|"]
        for k, (op, tol) in c.get("tolerances", {}).items():
            ok = "yes" if c["checks"].get(k) else "NO"
            md.append(f"| {k} | {_fmt(c['metrics'].get(k))} | {_tol(op, tol)} | {ok} |")
        md += _layer_table(c.get("metrics", {}))
        others = [k for k in c.get("metrics", {}) if k not in c.get("tolerances", {})]
        if others:
            md += ["", "<details><summary>all metrics</summary>", "", "| metric | value |", "|---|---|"]
            md += [f"| {k} | {_fmt(c['metrics'][k])} |" for k in others]
            md += ["", "</details>"]
        for n in c.get("notes", []):
            md += ["", f"- {n}"]
        md += ["", f"Parameters: `{json.dumps(c.get('params', {}), default=str)}`", ""]
        npz = out / f"{c['name']}.npz"
        case_figs = []
        if npz.exists():
            a = dict(np.load(npz, allow_pickle=False))
            fn = FIGS.get(c["name"])
            try:
                if fn:
                    case_figs += fn(a, c)
                maps, note = field_maps(c["name"], a)
                if note:
                    map_notes.add(note)
                case_figs += maps
            except Exception as e:
                md += [f"(figure failed: {type(e).__name__}: {e})", ""]
        for fname, png, cap in case_figs:
            (figdir / fname).write_bytes(png)
            md += [f"![{cap}](figures/{fname})", "", f"*{cap}*", ""]
            figures.append((c["name"], fname, png, cap))
    if map_notes:
        md += ["", "Field maps rendered with: " + "; ".join(sorted(map_notes)) + "."]
    md += ["", "ParaView: open `verify.pvd` (DEM points with stress, FEM stress and error; FEM meshes)."]
    (out / "report.md").write_text("\n".join(md) + "\n")
    (out / "report.html").write_text(_html(md, figures))
    return dict(md=out / "report.md", html=out / "report.html")


_CODE = re.compile(r"`([^`]+)`")
_STRONG = re.compile(r"\*\*(.+?)\*\*")
_EM = re.compile(r"(?<![\w*])\*(?!\s)([^*]+?)(?<!\s)\*(?![\w*])")


def inline(text: str) -> str:
    """Markdown inline markup to HTML: `code`, **strong**, *emphasis*; everything else escaped."""
    parts = _CODE.split(text)
    out = []
    for k, p in enumerate(parts):
        if k % 2:
            out.append(f"<code>{html.escape(p)}</code>")
        else:
            t = html.escape(p, quote=False)
            t = _STRONG.sub(r"<strong>\1</strong>", t)
            out.append(_EM.sub(r"<em>\1</em>", t))
    return "".join(out)


def _html(md_lines, figures):
    """A minimal self-contained HTML rendering of the Markdown (tables, headings, images inline)."""
    figmap = {f"figures/{fname}": png for _, fname, png, _ in figures}
    body, in_table, first_row = [], False, False
    for line in md_lines:
        if line.startswith("|"):
            cells = [x.strip() for x in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-"):
                continue
            if not in_table:
                body.append("<table>")
                in_table, first_row = True, True
            tag = "th" if first_row else "td"
            body.append("<tr>" + "".join(f"<{tag}>{inline(x)}</{tag}>" for x in cells) + "</tr>")
            first_row = False
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("!["):
            cap, src = line[2:].split("](")
            src = src.rstrip(")")
            b64 = base64.b64encode(figmap.get(src, b"")).decode()
            body.append(f'<figure><img src="data:image/png;base64,{b64}" alt="{html.escape(cap)}"/></figure>')
        elif line.startswith("# "):
            body.append(f"<h1>{inline(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{inline(line[3:])}</h2>")
        elif line.startswith("<details") or line.startswith("</details"):
            body.append(line)
        elif line.startswith("- "):
            body.append(f"<p>&bull; {inline(line[2:])}</p>")
        elif line.strip():
            body.append(f"<p>{inline(line)}</p>")
    if in_table:
        body.append("</table>")
    css = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}table{border-collapse:collapse;"
           "margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}img{max-width:100%}"
           "code{background:#f3f3f3;padding:0 2px}")
    return f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>demfem verification</title><style>{css}</style>" \
           f"</head><body>{''.join(body)}</body></html>\n"


def main(args=None) -> int:
    if args is None:
        args = sys.argv[1:]
    if isinstance(args, (list, tuple)):
        ap = argparse.ArgumentParser(prog="demfem report")
        ap.add_argument("dir")
        try:
            args = ap.parse_args(list(args))
        except SystemExit as e:
            return int(e.code) if isinstance(e.code, int) else EXIT_USAGE
    d = Path(args.dir)
    if not (d / "summary.json").is_file():
        print(f"error: {d / 'summary.json'} does not exist (run demfem verify --out {d} first)", file=sys.stderr)
        return EXIT_USAGE
    try:
        p = render(d)
    except SummaryError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {p['md']} and {p['html']}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
