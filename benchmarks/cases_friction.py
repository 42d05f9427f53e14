"""Rate-and-state friction (issue 14, acceptance 1): a block on a base across an unlinked
interface with Dieterich-Ruina friction (:class:`scene.fracture.RateStateFriction`), pressed by a
normal stress sigma_n (its weight under a scaled gravity), its top driven tangentially at V1 and
then, from one step to the next, at V2 (``velocity_step_run``). The block's own shear stiffness
(G / H_block, 1.75e12 Pa/m here) is the "stiff spring": far above the critical stiffness
sigma_n (b - a) / Dc (2.5e8 Pa/m here), so sliding is steady at both rates. ``dem.surface =
"closed"``: with the paper's bonded surface the square lattice's counter-rotating (gear) mode
makes every other interface pair slip fast and its neighbours slow (measured: 1.8e-3 and 2e-4
m/s at a drive of 1e-3 m/s), the interface's mu 6 % below the law's.

Measured at the interface pairs themselves (their tangential over their normal force, summed;
their mean slip and state), against the law's closed forms:

* the direct effect, the jump of mu at the state it had before the step: the peak of mu after
  the step less the steady mu at V1, less ``b ln(theta_peak / theta_1)`` (the state's own part,
  from the pairs' states: the jump reaches the interface through the block, within tens of
  microseconds, while the state moves by a fraction of a percent), against a ln(V2/V1); the raw
  peak's jump is reported too (``peak_jump_err``);
* the steady-state change, the steady mu at V2 less that at V1: (a - b) ln(V2/V1);
* the state's transient against the exact solution at constant V2 (:func:`theta_exact`; aging
  law theta = Dc/V2 + (Dc/V1 - Dc/V2) exp(-slip/Dc)), slip counted from the step.

The rates are scaled up from the laboratory's (V1 = 3 mm/s, V2 = 30 mm/s, Dc = 0.1 mm) so that a
run is about 10^5 explicit steps; what the closed forms compare is dimensionless in V2/V1 and
slip/Dc.
"""
from __future__ import annotations

import math

import numpy as np

from . import cases as _cases  # noqa: F401  (every earlier case registers first, whoever imports first)
from .registry import Case, phase, register

#: the blocks' material (aluminium-like, as in ``friction-block``): Pa, -, kg/m^3
E, NU, RHO = 70e9, 0.25, 2500.0

#: the velocity-step scene: the law's parameters (a, b, mu0, Dc in m, V0 in m/s), the normal
#: stress (Pa), the drive's two rates (m/s), the block and base (m) on a square lattice of spacing d
RS = dict(mu0=0.6, a=0.01, b=0.015, Dc=1e-4, V0=1e-6, sigma_n=5e6, V1=3e-3, V2=3e-2, W=0.08, H_base=0.016,
          H_block=0.016, d=0.008)


def rate_state_scene(t1, t2, evolution="aging", rs=None, surface="closed"):
    """The block (``block``, y >= H_base) on the base (``base``, fixed at its bottom) across an
    unlinked rate-and-state interface (theta0 = Dc / V1: steady at V1), pressed by its weight
    under g = sigma_n / (rho H_block); its top driven by ux = V1 t for ``t1`` s, then at V2 for
    ``t2`` s (uy free). Local damping 0.7."""
    from scene.scene import scene_from_dict

    p = dict(RS, **(rs or {}))
    U = p["V1"] * t1 + p["V2"] * t2
    mat = dict(rho=RHO, E=E, nu=NU)
    fr = {"law": "rate-state", "mu0": p["mu0"], "a": p["a"], "b": p["b"], "Dc": p["Dc"], "V0": p["V0"],
          "evolution": evolution, "theta0": p["Dc"] / p["V1"]}
    H = p["H_base"] + p["H_block"]
    return scene_from_dict({
        "scene": {"name": "rate-state-velocity-step"},
        "physics": {"plane": "strain", "fracture": True, "gravity": [0.0, -p["sigma_n"] / (RHO * p["H_block"])]},
        "materials": [dict(name="base", **mat), dict(name="block", **mat)],
        "interfaces": [{"materials": ["base", "block"], "state": "unlinked", "friction": fr}],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": p["W"], "y1": H, "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "rectangle", "x0": 0.0, "y0": p["H_base"],
                     "x1": p["W"], "y1": H}],
        "bc": [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "displacement", "ux": U}],
        "loading": {"programme": [["ramp", t1, p["V1"] * t1 / U], ["ramp", t2, 1.0]]},
        "dem": {"packing": "square", "spacing": p["d"], "damping": "local", "damping_coefficient": 0.7,
                "settle": False, "surface": surface},
    }), p


def velocity_step_run(evolution="aging", slips1=5.0, slips2=12.0, samples=600, rs=None):
    """Drive :func:`rate_state_scene` for ``slips1`` Dc of slip at V1 (after the block's elastic
    loading, about 3e-6 m) and ``slips2`` Dc at V2. Samples (about ``samples`` in all) the time,
    the interface's friction coefficient (sum of the pairs' tangential forces over their normal
    forces), their mean slip (m), mean state theta (s) and the number of pairs in contact.
    Returns the arrays with the step time ``t1`` and the parameters ``p``."""
    from dem.fracture import touching
    from dem.simulation import Simulation
    from dem.state import BR_SLIP, BR_THETA, LINKED

    p0 = dict(RS, **(rs or {}))
    t1 = slips1 * p0["Dc"] / p0["V1"] + 3e-6 / p0["V1"]
    t2 = slips2 * p0["Dc"] / p0["V2"]
    sc, p = rate_state_scene(t1, t2, evolution, rs)
    sim = Simulation(sc)
    unl = np.flatnonzero(sim.state.status != LINKED)
    t_end = t1 + t2
    chunk = max(1, int((t_end / sim.dt) / samples))
    fine = (t1, t1 + 0.05 * p["Dc"] / p["V2"])  # (the jump: sampled every 10 steps)
    rows = []
    while sim.state.t < t_end - 0.5 * sim.dt:
        n = 10 if fine[0] <= sim.state.t < fine[1] else chunk
        if sim.state.t < t1:
            n = min(n, int(round((t1 - sim.state.t) / sim.dt)))
        sim.advance(max(1, min(n, int(round((t_end - sim.state.t) / sim.dt)))))
        c = touching(sim)
        N = -float(c["normal"].sum())
        mu = abs(float(c["tangential"].sum())) / N if N > 0 else 0.0
        rows.append((sim.state.t, mu, float(sim.state.brk[unl, BR_SLIP].mean()),
                     float(sim.state.brk[unl, BR_THETA].mean()), float(len(c["normal"]))))
    a = np.array(rows)
    return dict(t=a[:, 0], mu=a[:, 1], slip=a[:, 2], theta=a[:, 3], touching=a[:, 4], t1=t1, p=p, sim=sim,
                n_pairs=len(unl), evolution=evolution)


def velocity_step_metrics(run):
    """The closed-form comparisons of a :func:`velocity_step_run` (see the module docstring), as
    relative errors: ``direct_effect_err`` (the jump of mu at constant state, from the samples of
    the first 0.05 Dc of slip after the step whose slip rate is V2 within 2 %, each scaled by
    ln(V2/V1) / ln(V/V1)), ``peak_jump_err`` (the raw peak, reported: the interface's slip rate
    overshoots V2 for a moment), ``steady_change_err``, the steady mu at V1 and V2 against the
    law's (``mu_ss1_err``, ``mu_ss2_err``: the last 20 % of the V1 phase, the last Dc of slip),
    ``theta_transient_err`` (the largest, from the first sample that slips at V2 within 5 %, at
    ``theta_transient_from_slip_over_Dc``), and the pairs ever apart."""
    from scene.fracture import RateStateFriction

    p, t, mu, slip, th = run["p"], run["t"], run["mu"], run["slip"], run["theta"]
    a, b, Dc, V1, V2 = p["a"], p["b"], p["Dc"], p["V1"], p["V2"]
    L = math.log(V2 / V1)
    law = RateStateFriction(p["mu0"], a, b, Dc, p["V0"])
    after = t > run["t1"]
    k_step = int(np.argmax(after)) - 1  # (the last sample at V1)
    mu1 = float(mu[(t > 0.8 * run["t1"]) & ~after].mean())
    s2 = slip - slip[k_step]
    v = np.r_[0.0, np.diff(slip) / np.diff(t)]  # (the mean slip rate over the interval up to each sample)
    mu2 = float(mu[after & (s2 > s2.max() - Dc)].mean())
    jump = np.flatnonzero(after & (s2 <= 0.05 * Dc) & (np.abs(v / V2 - 1.0) <= 0.02))
    direct = (mu[jump] - mu1 - b * np.log(th[jump] / th[k_step])) * (L / np.log(v[jump] / V1))
    k0 = int(np.argmax(after & (np.abs(v / V2 - 1.0) <= 0.05)))
    sel = after & (np.arange(len(t)) >= k0)
    return {"direct_effect_err": float(direct.mean()) / (a * L) - 1.0 if len(jump) else math.inf,
            "direct_effect_samples": float(len(jump)),
            "peak_jump_err": (float(mu[after].max()) - mu1) / (a * L) - 1.0,
            "steady_change_err": (mu2 - mu1) / ((a - b) * L) - 1.0,
            "mu_ss1_err": mu1 / float(law.steady_mu(V1)) - 1.0,
            "mu_ss2_err": mu2 / float(law.steady_mu(V2)) - 1.0,
            "theta_transient_err": float(np.abs(th[sel] / theta_exact(run["evolution"], s2[sel], Dc, V1, V2)
                                                - 1.0).max()),
            "theta_transient_from_slip_over_Dc": float(s2[k0] / Dc),
            "pairs_apart": float(run["n_pairs"] - run["touching"].min())}


def theta_exact(evolution, s, Dc, V1, V2):
    """The state after a step from steady sliding at V1 to a constant V2, at slip ``s`` since the
    step: aging law ``Dc/V2 + (Dc/V1 - Dc/V2) exp(-s/Dc)``; slip law ``(Dc/V2) (V2/V1)^exp(-s/Dc)``
    (ln(V theta / Dc) decays as exp(-s/Dc))."""
    if evolution == "aging":
        return Dc / V2 + (Dc / V1 - Dc / V2) * np.exp(-s / Dc)
    return (Dc / V2) * (V2 / V1) ** np.exp(-s / Dc)


#: the spring-slider's stability (acceptance 1): the issue's parameters, k_c = sigma_n (b - a) / Dc =
#: 2.5e9 Pa/m; the drive's rate scaled up from 10 um/s (the slider's inertia M V^2 / (sigma_n a Dc)
#: = 0.01 at 10 mm/s, M its mass per area: near the quasi-static limit); the spring a soft layer of
#: height h_s on the block, G_s = k h_s
KC = dict(a=0.01, b=0.015, Dc=1e-5, V=1e-2, h_s=0.016)
#: the soft layer's stiffness per area, measured (``spring_slider_run``'s ``k_measured``, the slope of
#: the interface's shear stress against the drive while the interface sticks) over G_s / h_s: 0.475
#: at d = 8 mm (the drive moves the top row's centres, and the layer carries the block's normal
#: stress, 0.1 E_s); G_s is set to k h_s / K_LAYER so that the layer's measured stiffness is k
K_LAYER = 0.475


def spring_slider_scene(k, t_pre, t_end, rs=None, kc=None):
    """:func:`rate_state_scene`'s block and base with a soft layer (``spring``, height h_s, shear
    modulus G_s = k h_s / K_LAYER, its measured stiffness per area k) bonded on the block's top;
    the layer's top driven to the steady friction's stretch mu_ss sigma_n / k at 30 V over ``t_pre``
    s (30 V t_pre = that stretch), then at V until ``t_end`` (theta0 = Dc / V)."""
    from scene.scene import scene_from_dict

    q = dict(KC, **(kc or {}))
    p = dict(RS, a=q["a"], b=q["b"], Dc=q["Dc"], **(rs or {}))
    G_s = k * q["h_s"] / K_LAYER
    E_s = 2.0 * G_s * (1.0 + NU)
    fr = {"law": "rate-state", "mu0": p["mu0"], "a": p["a"], "b": p["b"], "Dc": p["Dc"], "V0": p["V0"],
          "theta0": p["Dc"] / q["V"]}
    y1, y2 = p["H_base"], p["H_base"] + p["H_block"]
    H = y2 + q["h_s"]
    mat = dict(rho=RHO, nu=NU)
    return scene_from_dict({
        "scene": {"name": "rate-state-spring-slider"},
        "physics": {"plane": "strain", "fracture": True, "gravity": [0.0, -p["sigma_n"] / (RHO * (H - y1))]},
        "materials": [dict(name="base", E=E, **mat), dict(name="block", E=E, **mat),
                      dict(name="spring", E=E_s, **mat)],
        "interfaces": [{"materials": ["base", "block"], "state": "unlinked", "friction": fr}],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": p["W"], "y1": H, "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "rectangle", "x0": 0.0, "y0": y1,
                     "x1": p["W"], "y1": y2},
                    {"name": "spring", "material": "spring", "kind": "rectangle", "x0": 0.0, "y0": y2,
                     "x1": p["W"], "y1": H}],
        "bc": [{"part": "bottom", "kind": "fixed"},
               {"part": "top", "kind": "displacement", "ux": q["V"] * (30.0 * t_pre + (t_end - t_pre))}],
        "loading": {"programme": [["ramp", t_pre, 30.0 * t_pre / (30.0 * t_pre + t_end - t_pre)],
                                  ["ramp", t_end - t_pre, 1.0]]},
        "dem": {"packing": "square", "spacing": p["d"], "damping": "local", "damping_coefficient": 0.7,
                "settle": False, "surface": "closed"},
    }), p, q


def spring_slider_run(k_ratio, slips=60.0, samples=2000, rs=None, kc=None):
    """Drive :func:`spring_slider_scene` at k = ``k_ratio`` k_c over ``slips`` Dc of the drive's
    travel; samples the interface's mu and the block's centre of mass. Returns the arrays, k, k_c,
    the measured k and the run's figures over its last quarter: the block's rate's range (largest
    and smallest sample over the drive's V) and mu's range over its steady value."""
    from dem.fracture import touching
    from dem.simulation import Simulation

    q = dict(KC, **(kc or {}))
    p0 = dict(RS, **(rs or {}))
    k_c = p0["sigma_n"] * (q["b"] - q["a"]) / q["Dc"]
    from scene.fracture import RateStateFriction
    mu_ss = float(RateStateFriction(p0["mu0"], q["a"], q["b"], q["Dc"], p0["V0"]).steady_mu(q["V"]))
    t_pre = mu_ss * p0["sigma_n"] / (k_ratio * k_c) / (30.0 * q["V"])
    t_end = t_pre + slips * q["Dc"] / q["V"]
    sc, p, q = spring_slider_scene(k_ratio * k_c, t_pre, t_end, rs, kc)
    sim = Simulation(sc)
    blk = sim.model.mat_id == sc.material_index("block")
    m = 1.0 / sim.model.inv_m[blk]
    chunk = max(1, int((t_end / sim.dt) / samples))
    rows = []
    while sim.state.t < t_end - 0.5 * sim.dt:
        sim.advance(max(1, min(chunk, int(round((t_end - sim.state.t) / sim.dt)))))
        c = touching(sim)
        N = -float(c["normal"].sum())
        rows.append((sim.state.t, abs(float(c["tangential"].sum())) / N if N > 0 else 0.0,
                     float((m * sim.state.x[blk, 0]).sum() / m.sum())))
    a = np.array(rows)
    t, mu, xb = a[:, 0], a[:, 1], a[:, 2]
    v = np.r_[0.0, np.diff(xb) / np.diff(t)]  # (the block's, its centre of mass: the slider's rate)
    pre = (t > 0.3 * t_pre) & (t < 0.9 * t_pre)  # (stuck, creeping at < 1e-4 V: the spring's slope)
    k_meas = float(np.polyfit(30.0 * q["V"] * t[pre], mu[pre] * p["sigma_n"], 1)[0])
    last = t > t_pre + 0.75 * (t_end - t_pre)
    return dict(t=t, mu=mu, x_block=xb - xb[0], v=v, k=k_ratio * k_c, k_c=k_c, sim=sim, V=q["V"], t_pre=t_pre,
                k_measured=k_meas,
                v_max=float(v[last].max() / q["V"]), v_min=float(v[last].min() / q["V"]),
                mu_range=float((mu[last].max() - mu[last].min()) / mu_ss), mu_ss=mu_ss)


# ----------------------------------------------------------------------------- the verify case
#: per size: the velocity steps (law, Dc of slip at V1, at V2) and the spring-slider stiffnesses
#: (k / k_c, as designed; the measured ratio is reported)
RATE_STATE_RUNS = {"tiny": ((("aging", 3.0, 8.0),), (0.5, 2.0)),
                   "quick": ((("aging", 5.0, 12.0), ("slip", 5.0, 12.0)), (0.5, 2.0)),
                   "full": ((("aging", 5.0, 12.0), ("slip", 5.0, 12.0)), (0.5, 0.8, 1.25, 2.0))}


def _rate_state(size):
    steps, ratios = RATE_STATE_RUNS[size]
    metrics, arrays, params = {}, {}, dict(RS=RS, KC=KC, K_LAYER=K_LAYER)
    for law, s1, s2 in steps:
        r = velocity_step_run(law, slips1=s1, slips2=s2)
        for k, v in velocity_step_metrics(r).items():
            metrics[f"{law}.{k}"] = v
        arrays.update({f"{law}_t": r["t"] - r["t1"], f"{law}_mu": r["mu"], f"{law}_slip": r["slip"],
                       f"{law}_theta": r["theta"]})
        params[law] = dict(slips_V1=s1, slips_V2=s2, steps=r["sim"].state.step, elements=r["sim"].n,
                           pairs=r["n_pairs"], dt=r["sim"].dt)
        phase(f"{law} law: direct effect {metrics[f'{law}.direct_effect_err']:+.2%}, steady change "
              f"{metrics[f'{law}.steady_change_err']:+.2%}, state {metrics[f'{law}.theta_transient_err']:.2%}")
    for kr in ratios:
        r = spring_slider_run(kr)
        tag = f"k{kr:g}"
        metrics.update({f"{tag}.k_over_kc": r["k_measured"] / r["k_c"], f"{tag}.v_max": r["v_max"],
                        f"{tag}.v_min": r["v_min"], f"{tag}.v_range": r["v_max"] - r["v_min"],
                        f"{tag}.mu_range": r["mu_range"]})
        arrays.update({f"{tag}_t": r["t"] - r["t_pre"], f"{tag}_v": r["v"] / r["V"], f"{tag}_mu": r["mu"]})
        params[tag] = dict(k_design=r["k"], k_measured=r["k_measured"], k_c=r["k_c"], steps=r["sim"].state.step)
        phase(f"spring k = {r['k_measured'] / r['k_c']:.3g} k_c: block's rate {r['v_min']:.3g}..{r['v_max']:.3g} V")
    return dict(metrics=metrics, arrays=arrays, params=params, notes=[
        "<law>.direct_effect_err: the jump of the interface's mu at constant state (its pairs' states) on the "
        "step V1 -> V2 against a ln(V2/V1); <law>.peak_jump_err: the raw peak (the slip rate overshoots V2 for "
        "a moment: reported, not gated); <law>.steady_change_err: (mu_ss(V2) - mu_ss(V1)) against "
        "(a - b) ln(V2/V1); <law>.theta_transient_err: the pairs' mean state against the exact solution at V2 "
        "(aging: Dc/V2 + (Dc/V1 - Dc/V2) exp(-slip/Dc); slip law: (Dc/V2) (V2/V1)^exp(-slip/Dc))",
        "k<r>.*: the spring-slider, a soft layer of measured stiffness k_over_kc x k_c (k_c = sigma_n (b - a) / Dc "
        "= 2.5e9 Pa/m) between the drive and the block; v_max, v_min: the block's rate over the last quarter "
        "of the run over the drive's V (stick-slip: far apart; steady: both 1)"])


#: measured (quick, 2026-12-22): direct effect +0.26 % (aging) / +0.57 % (slip), steady change +0.11 % /
#: +0.0075 %, state 0.08 % / 0.15 %, steady mu within 3e-5 of the law; k = 0.54 k_c: the block's rate
#: 0.017..35 V (stick-slip), k = 2.2 k_c: 0.9999..1.0000 V. The issue's 1 % and 2 % as 1/128 and 1/64.
RATE_STATE_TOL = {**{f"{law}.{k}": ("in", (-0.0078125, 0.0078125)) for law in ("aging", "slip")
                     for k in ("direct_effect_err", "steady_change_err")},
                  **{f"{law}.theta_transient_err": ("<=", 0.015625) for law in ("aging", "slip")},
                  **{f"{law}.{k}": ("in", (-0.0009765625, 0.0009765625)) for law in ("aging", "slip")
                     for k in ("mu_ss1_err", "mu_ss2_err")},
                  **{f"{law}.pairs_apart": ("<=", 0.5) for law in ("aging", "slip")},
                  "k0.5.v_max": (">=", 2.0), "k0.5.v_min": ("<=", 0.5), "k0.5.k_over_kc": ("<=", 0.75),
                  "k2.v_range": ("<=", 0.0078125), "k2.k_over_kc": (">=", 1.5)}

register(Case("rate-state", "rate-and-state friction: a block on a base driven at V1 then V2: direct effect "
              "a ln(V2/V1), steady change (a - b) ln(V2/V1), the state's transient against the exact solution "
              "(aging and slip laws); through a soft spring: stick-slip below k_c = sigma_n (b - a) / Dc, steady "
              "above", _rate_state, RATE_STATE_TOL, dict(tiny=10, quick=25, full=30),
              ungated={"tiny": [f"slip.{k}" for k in ("direct_effect_err", "steady_change_err",
                                                       "theta_transient_err", "mu_ss1_err", "mu_ss2_err",
                                                       "pairs_apart")]}))
