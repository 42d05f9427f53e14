"""Bonding of contacts (issue 14, acceptance 2): two blocks across an unlinked interface with a
bonding criterion (:mod:`scene.bonding`), pressed, then pulled apart or sheared.

The scene (:func:`bonding_scene`): a base and a block, each W x H/2, plane stress, square lattice,
an unlinked interface with Coulomb friction mu and the new bond's fracture law, Mohr-Coulomb with
a tension cut-off T (its cohesion far above: in tension the pair breaks when its normal stress
reaches T exactly, whatever the element stresses beside it). The top is driven by displacement
(uy; ux where the interface is sheared, the block pressed by its weight), the bottom on rollers
(uy = 0) or fixed (sheared).
Measured on the interface pairs themselves (their normal and tangential force over their face
area, summed: the top's reaction differs from it by the damped blocks' inertia, 5 % at these
rates), every step:

* ``force``: sigma_bond, the block pressed to 1.5 sigma_bond, held, pulled to 1.25 T, pressed
  and pulled again: every pair bonds at a compression within one step's increment above
  sigma_bond, carries tension up to T and breaks again (the second cycle: bonds and breaks
  again); ``force_below``: pressed to 0.5 sigma_bond, the interface carries no tension at all;
* ``strain``: eps_bond, pressed to 1.5 eps_bond: the pairs bond at a pair strain within a
  step of eps_bond, and at that moment the interface's compression over E (Hooke's law of the
  uniaxial stress it carries) is eps_bond;
* ``work``: w_bond, pressed to sigma_n by the block's weight, then sheared: the pairs bond when their friction work
  per face area reaches w_bond, at the slip w_bond / (mu sigma_n) (closed form, with the
  interface's measured sigma_n while it slips) and not before; afterwards the bonded interface
  carries shear far above mu sigma_n;
* ``stress_free``: as ``force`` with ``start = "stress-free"``: the new bonds start from zero
  stress, so the blocks' zero-tension displacement moves by the bonded pair's compression over
  its normal stiffness, sigma_b / k_n, against ``force``'s (``start = "carry"``, which keeps the
  contact's force: no shift).
"""
from __future__ import annotations

import numpy as np

from . import cases as _cases  # noqa: F401  (every earlier case registers first, whoever imports first)
from .registry import Case, phase, register

#: the blocks (aluminium-like: Pa, -, kg/m^3), their size and the lattice spacing (m), the
#: interface's friction and tension cut-off (Pa), the criteria's thresholds (Pa, -, J/m^2), the
#: normal stress of the sheared run (Pa), the ramps' duration (s)
BD = dict(E=70e9, nu=0.25, rho=2500.0, W=0.04, H=0.04, d=0.004, mu=0.5, T=5e6, sigma_bond=20e6, eps_bond=2e-4,
          w_bond=100.0, sigma_n=10e6, t_ramp=1e-3, t_hold=2e-4)


def bonding_scene(bonding, programme, p=None, shear=False):
    """The two blocks (module docstring) with the interface's ``bonding`` table (scene-file form),
    the top driven by uy = 1 m times the loading ``programme`` (factors in m), or, ``shear``, the
    bottom fixed, the block pressed by its weight (gravity sigma_n / (rho H / 2), from the start)
    and the top driven by ux (uy free) = the programme's factor."""
    from scene.scene import scene_from_dict

    p = dict(BD, **(p or {}))
    mat = dict(rho=p["rho"], E=p["E"], nu=p["nu"])
    itf = {"materials": ["base", "block"], "state": "unlinked", "friction": p["mu"],
           "fracture": {"criterion": "mohr-coulomb", "cohesion": 20.0 * p["T"], "friction_angle": 30.0,
                        "tension_cutoff": p["T"]},
           "bonding": dict(bonding)}
    physics = {"plane": "stress", "fracture": True}
    if shear:  # (pressed by its weight under g = sigma_n / (rho H / 2), as in cases_friction)
        bc = [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "displacement", "ux": 1.0}]
        physics["gravity"] = [0.0, -p["sigma_n"] / (p["rho"] * 0.5 * p["H"])]
    else:
        bc = [{"part": "bottom", "kind": "displacement", "uy": 0.0},
              {"part": "top", "kind": "displacement", "uy": 1.0}]
    return scene_from_dict({
        "scene": {"name": "bonding"},
        "physics": physics,
        "materials": [dict(name="base", **mat), dict(name="block", **mat)],
        "interfaces": [itf],
        "geometry": {"kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": p["W"], "y1": p["H"], "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "rectangle", "x0": 0.0, "y0": p["H"] / 2,
                     "x1": p["W"], "y1": p["H"]}],
        "bc": bc,
        "loading": {"programme": [list(s) for s in programme]},
        "dem": {"packing": "square", "spacing": p["d"], "damping": "local", "damping_coefficient": 0.7,
                "settle": False, "surface": "closed"},
    }), p


def bonding_run(bonding, programme, p=None, shear=False, per_pair=False):
    """Run :func:`bonding_scene` to the programme's end, sampling every step: time, the drive's
    factor (m), the interface's mean normal and tangential stress (Pa, tension positive; its
    pairs' forces over their face areas), how many of its pairs are linked and how many ever
    bonded; with ``per_pair`` also each interface pair's normal stress (Pa) and slip (m). Returns the
    arrays, the interface's pairs and the simulation."""
    from dem.simulation import Simulation
    from dem.state import BR_NB, BR_SLIP, LINKED

    sc, p = bonding_scene(bonding, programme, p, shear)
    sim = Simulation(sc)
    itf = np.flatnonzero(sim.model.status0 != LINKED)
    S = sim.model.bcon[itf, 5].astype(float)
    rows, pairs = [], []
    t_end = sc.loading.duration
    while sim.state.t < t_end - 0.5 * sim.dt:
        sim.advance(1, track_work=True)
        bf = sim.state.bf[itf]
        fn = bf[:, 0] * bf[:, 2] + bf[:, 1] * bf[:, 3]
        ft = bf[:, 0] * bf[:, 3] - bf[:, 1] * bf[:, 2]
        rows.append((sim.state.t, float(sc.loading.factor(sim.state.t)), fn.sum() / S.sum(), ft.sum() / S.sum(),
                     float(np.sum(sim.state.status[itf] == LINKED)), float(np.sum(sim.state.brk[itf, BR_NB] > 0)),
                     sim.state.wext))
        if per_pair:
            pairs.append(np.r_[fn / S, sim.state.brk[itf, BR_SLIP]])
    a = np.array(rows)
    extra = {}
    if per_pair:
        pp = np.array(pairs)
        extra = dict(pair_sn=pp[:, :len(itf)], pair_slip=pp[:, len(itf):])
    return dict(t=a[:, 0], u=a[:, 1], sn=a[:, 2], st=a[:, 3], linked=a[:, 4], bonded=a[:, 5], wext=a[:, 6],
                itf=itf, S=S,
                sim=sim, p=p, **extra)


def _press_pull(p, press, cycles=1):
    """The normal programme: press to ``press`` (Pa of uniaxial stress), hold, pull to 1.25 T;
    ``cycles`` times."""
    U_p = -press / p["E"] * p["H"]
    U_t = 1.25 * p["T"] / p["E"] * p["H"]
    seg = [["ramp", p["t_ramp"], U_p], ["hold", p["t_hold"]], ["ramp", p["t_ramp"], U_t]]
    return seg * cycles


def _bond_step(r):
    """The index of the first sample with every interface pair bonded (-1: never)."""
    k = np.flatnonzero(r["bonded"] >= len(r["itf"]))
    return int(k[0]) if len(k) else -1


def _zero_tension_u(r, k0, k1):
    """The drive's displacement at zero interface stress, from a line through the samples
    k0..k1 with 0.2 T < sigma < 0.8 T (the pulled, bonded interface)."""
    T = r["p"]["T"]
    sel = np.arange(k0, k1)
    sel = sel[(r["sn"][sel] > 0.2 * T) & (r["sn"][sel] < 0.8 * T)]
    if len(sel) < 3:
        return float("nan")
    slope, icpt = np.polyfit(r["u"][sel], r["sn"][sel], 1)
    return -icpt / slope


def _bonding(size):
    from dem.state import BR_BVAL, BR_FRIC, BR_NB, BR_TB, BR_WB

    p = dict(BD)
    if size == "tiny":
        p.update(t_ramp=5e-4, t_hold=1e-4)
    T, SB, EB, WB = p["T"], p["sigma_bond"], p["eps_bond"], p["w_bond"]
    m, arrays, params = {}, {}, dict(BD=p)
    seg = p["t_ramp"] + p["t_hold"] + p["t_ramp"]

    def pulled(r, cyc):  # (the samples of cycle cyc's pull)
        t0 = cyc * seg + p["t_ramp"] + p["t_hold"]
        return np.flatnonzero((r["t"] > t0) & (r["t"] <= t0 + p["t_ramp"]))

    # seed i: the force criterion, two cycles
    r = bonding_run({"sigma_bond": SB}, _press_pull(p, 1.5 * SB, 2), p)
    brk, itf, n = r["sim"].state.brk, r["itf"], len(r["itf"])
    k1 = _bond_step(r)
    pull1, pull2 = pulled(r, 0), pulled(r, 1)
    m["force.bonded_fraction"] = float(r["bonded"].max()) / n
    m["force.bond_value_err"] = float(brk[itf, BR_BVAL].mean()) / SB - 1.0  # (the second bonding's)
    m["force.peak_tension_err"] = float(r["sn"][pull1].max()) / T - 1.0
    m["force.peak_tension2_err"] = float(r["sn"][pull2].max()) / T - 1.0
    m["force.linked_after_pull"] = float(r["linked"][pull1[-1]]) / n
    m["force.bonded_twice"] = float(np.mean(r["sim"].state.brk[itf, BR_NB] >= 2.0))
    m["force.linked_end"] = float(r["linked"][-1]) / n
    u0_carry = _zero_tension_u(r, pull1[0], pull1[-1])
    eb = r["sim"].energy_balance()
    m["force.energy_residual"] = eb["residual"] / float(r["wext"].max())
    arrays.update(force_t=r["t"], force_u=r["u"], force_sn=r["sn"])
    params["force"] = dict(steps=r["sim"].state.step, pairs=n, dt=r["sim"].dt, elements=r["sim"].n,
                           bond_time=float(r["t"][k1]) if k1 >= 0 else None)
    phase(f"force: bonded {m['force.bonded_fraction']:.0%} at sigma_bond {m['force.bond_value_err']:+.2%}, "
          f"tension to T {m['force.peak_tension_err']:+.2%} / {m['force.peak_tension2_err']:+.2%}")

    r = bonding_run({"sigma_bond": SB}, _press_pull(p, 0.5 * SB), p)
    m["force_below.bonded_fraction"] = float(r["bonded"].max()) / len(r["itf"])
    m["force_below.peak_tension_over_T"] = max(float(r["sn"].max()), 0.0) / T
    arrays.update(below_t=r["t"], below_sn=r["sn"])

    # seed ii: the strain criterion
    r = bonding_run({"eps_bond": EB}, _press_pull(p, 1.5 * EB * p["E"]), p)
    itf, n = r["itf"], len(r["itf"])
    k = _bond_step(r)
    m["strain.bonded_fraction"] = float(r["bonded"].max()) / n
    m["strain.bond_value_err"] = float(r["sim"].state.brk[itf, BR_BVAL].mean()) / EB - 1.0
    m["strain.hooke_err"] = (-float(r["sn"][k]) / p["E"]) / EB - 1.0 if k >= 0 else float("inf")
    m["strain.peak_tension_err"] = float(r["sn"][pulled(r, 0)].max()) / T - 1.0
    arrays.update(strain_t=r["t"], strain_sn=r["sn"])
    phase(f"strain: bonded {m['strain.bonded_fraction']:.0%}, Hooke at bonding {m['strain.hooke_err']:+.2%}")

    # seed iii: the friction work, a sheared interface
    slip_b = WB / (p["mu"] * p["sigma_n"])
    Ux = 2.0 * slip_b + 0.6 * p["mu"] * p["sigma_n"] * p["H"] / (p["E"] / (2 * (1 + p["nu"])))
    prog = [["hold", 2.0 * p["t_hold"]], ["ramp", 2.0 * p["t_ramp"], Ux]]
    pw = dict(p, W=2.0 * p["W"], H=0.4 * p["H"], T=1e3 * p["T"])  # (a long thin block: the drive's moment
    r = bonding_run({"w_bond": WB}, prog, pw, shear=True, per_pair=True)  # smaller; no pair breaks again)
    st, itf, n = r["sim"].state, r["itf"], len(r["itf"])
    bonded = st.brk[itf, BR_NB] > 0
    val = st.brk[itf, BR_BVAL][bonded] / WB - 1.0
    # each bonded pair's friction work to its bonding step, integrated here from the samples: mu times
    # the trapezoid of its compression over its slip increments
    sig, slip = r["pair_sn"], r["pair_slip"]
    w_int = np.zeros(n)
    for q in range(n):
        kq = int(np.searchsorted(r["t"], st.brk[itf[q], BR_TB] - 0.5 * r["sim"].dt)) if bonded[q] else len(r["t"]) - 1
        ds = np.diff(slip[:kq + 1, q])
        w_int[q] = p["mu"] * float(np.sum(0.5 * (np.abs(np.minimum(sig[1:kq + 1, q], 0.0))
                                                 + np.abs(np.minimum(sig[:kq, q], 0.0))) * ds))
    first = int(np.flatnonzero(r["bonded"] > 0)[0]) if bonded.any() else len(r["t"])
    after = np.flatnonzero(r["t"] > r["t"][min(first, len(r["t"]) - 1)] + 0.1 * p["t_ramp"])
    slid = (r["t"] > 2 * p["t_hold"]) & (r["t"] < r["t"][min(first, len(r["t"]) - 1)])
    sn_slip = -float(r["sn"][slid].mean()) if slid.any() else float("nan")
    m["work.bonded_fraction"] = float(bonded.mean())
    m["work.linked_end"] = float(np.mean(st.status[itf][bonded] == 0)) if bonded.any() else 0.0
    m["work.bond_value_err_min"] = float(val.min()) if len(val) else -1.0
    m["work.bond_value_err_max"] = float(val.max()) if len(val) else -1.0
    m["work.unbonded_work_max"] = float(st.brk[itf, BR_WB][~bonded].max()) / WB if (~bonded).any() else 0.0
    m["work.closed_form_err"] = float(np.abs(w_int[bonded] / st.brk[itf, BR_BVAL][bonded] - 1.0).max()
                                      if bonded.any() else np.inf)
    fric = st.brk[itf, BR_FRIC][bonded] / r["S"][bonded]
    m["work.friction_record_err"] = float(np.abs(fric / st.brk[itf, BR_BVAL][bonded] - 1.0).max()
                                          if bonded.any() else np.inf)
    m["work.first_bond_slip_over_closed_form"] = (float(slip[first, :].mean()) / (WB / (p["mu"] * sn_slip))
                                                  if first < len(r["t"]) else 0.0)
    m["work.shear_after_over_mu_sigma"] = (float(np.abs(r["st"][after]).max()) / (p["mu"] * sn_slip)
                                           if len(after) else 0.0)
    arrays.update(work_t=r["t"], work_u=r["u"], work_st=r["st"], work_sn=r["sn"])
    params["work"] = dict(slip_closed_form=slip_b, sigma_n_measured=sn_slip,
                          bond_times=st.brk[itf, BR_TB].tolist())
    phase(f"work: {m['work.bonded_fraction']:.0%} of the pairs bonded, at w_bond {m['work.bond_value_err_min']:+.2%}"
          f"..{m['work.bond_value_err_max']:+.2%}, their friction work integrated {m['work.closed_form_err']:.2%}")

    # the new bond's start: stress-free against carry
    r = bonding_run({"sigma_bond": SB, "start": "stress-free"}, _press_pull(p, 1.5 * SB), p)
    st, itf, n = r["sim"].state, r["itf"], len(r["itf"])
    pull = pulled(r, 0)
    a = float(r["sim"].model.bcon[itf, 0].mean())
    delta = float(st.brk[itf, BR_BVAL].mean()) / a
    m["stress_free.bonded_fraction"] = float(r["bonded"].max()) / n
    m["stress_free.peak_tension_err"] = float(r["sn"][pull].max()) / T - 1.0
    m["stress_free.shift_err"] = (u0_carry - _zero_tension_u(r, pull[0], pull[-1])) / delta - 1.0
    m["stress_free.u0_carry_over_delta"] = u0_carry / delta
    eb = r["sim"].energy_balance()
    m["stress_free.bonding_energy_J"] = eb["bonding"]
    m["stress_free.energy_residual"] = eb["residual"] / float(r["wext"].max())
    arrays.update(free_t=r["t"], free_u=r["u"], free_sn=r["sn"])
    params["stress_free"] = dict(delta=delta, k_n=a)
    phase(f"stress-free: the zero-tension shift against sigma_b / k_n {m['stress_free.shift_err']:+.2%}")
    return dict(metrics=m, arrays=arrays, params=params, notes=[
        "force.*: seed i (sigma_bond); bond_value_err: the compression at which the pairs bonded (the second "
        "cycle's) over sigma_bond; peak_tension_err: the interface's largest mean tension in each pull over "
        "the new bond's strength T; linked_after_pull: the fraction still linked after the first pull (0: "
        "broke again); bonded_twice: the fraction that bonded in both cycles",
        "force_below.*: pressed to 0.5 sigma_bond: no bond, no tension",
        "strain.*: seed ii (eps_bond); hooke_err: the interface's compression over E when the pairs bonded, "
        "over eps_bond",
        "work.*: seed iii (w_bond), the block sheared under its weight (the drive's moment makes the pairs' "
        "compression uneven, so they bond one after another and the first bonded lock the rest); "
        "bond_value_err_min/max: the bonded pairs' counted work at bonding over w_bond; unbonded_work_max: the "
        "others' work so far over w_bond (below 1: not before); closed_form_err: each bonded pair's friction "
        "work integrated from the samples (mu x its compression over its slip increments) against the "
        "counted; friction_record_err: its friction dissipation per face area against the counted; "
        "first_bond_slip_over_closed_form: the interface's mean slip at the first bonding over w_bond / "
        "(mu sigma_n) (reported); shear_after_over_mu_sigma: the bonded interface's largest shear over "
        "mu sigma_n",
        "stress_free.*: start = \"stress-free\"; shift_err: the zero-tension displacement's shift against "
        "force's (start = \"carry\") over sigma_b / k_n; bonding_energy_J: the elastic energy the stress-free "
        "start released",
        "<run>.energy_residual: the energy account's residual (work of the supports - kinetic - internal work - "
        "damping) over the largest work of the supports in the run (it presses and releases: the net work at "
        "the end is far smaller)"])


#: measured (quick, 2026-12-22): see docs/verification.md. Bands exact in binary; the fractions of 11 pairs
#: (steps of 1/11) that must be 0 have a ceiling of 1/64 (a ceiling of 0 would not scale).
BONDING_TOL = {**{f"{k}.bonded_fraction": (">=", 1.0) for k in ("force", "strain", "stress_free")},
               "work.bonded_fraction": (">=", 0.75), "work.linked_end": (">=", 1.0),
               "force_below.bonded_fraction": ("<=", 0.015625), "force_below.peak_tension_over_T": ("<=", 2.0 ** -30),
               **{f"{k}.bond_value_err": ("in", (0.0, 0.015625)) for k in ("force", "strain")},
               **{f"work.bond_value_err_{k}": ("in", (0.0, 0.015625)) for k in ("min", "max")},
               "work.shear_after_over_mu_sigma": (">=", 1.5),
               "work.unbonded_work_max": ("in", (0.0, 1.0)),
               **{k: ("in", (-0.015625, 0.015625)) for k in (
                   "force.peak_tension_err", "force.peak_tension2_err", "strain.peak_tension_err",
                   "stress_free.peak_tension_err", "strain.hooke_err")},
               "work.closed_form_err": ("<=", 0.015625), "work.friction_record_err": ("<=", 2.0 ** -20),
               "force.linked_after_pull": ("<=", 0.015625), "force.bonded_twice": (">=", 1.0),
               "force.linked_end": ("<=", 0.015625),
               "stress_free.shift_err": ("in", (-0.0625, 0.0625)),
               "force.energy_residual": ("in", (-0.0078125, 0.0078125)),
               "stress_free.energy_residual": ("in", (-0.03125, 0.03125))}
register(Case("bonding", "bonding of contacts (seed criteria i-iii): two blocks across an unlinked interface "
              "pressed past sigma_bond / eps_bond, or sheared to the friction work w_bond, bond and then carry "
              "tension up to the new bond's strength; pressed below, none; stress-free against carrying start",
              _bonding, BONDING_TOL, dict(tiny=10, quick=20, full=20)))
