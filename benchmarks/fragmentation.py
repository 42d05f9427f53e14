"""A brittle disc hitting a rigid wall, and a free disc flying apart: the energy balance, momentum
and crack speed of a fragmenting body (issue 13, acceptance 7).

Run: ``python -m benchmarks.fragmentation [--d 0.002] [--v0 5] [--safety 0.8 0.4 0.2] [--mu 0.5]
[--json FILE]``.

* **Impact.** A disc (R = 20 mm, hex, element size d; rock-like: E = 100 MPa, nu = 0.25, HMH
  sigma_c = 1 MPa, Coulomb mu) flies at v0 onto a wall (a row of fixed elements of an unbreakable
  material, 6 R wide) across a gap of d / 5, plane strain, no damping. The disc and the wall were
  never bonded: they meet through the broad phase (``dem.contacts = "all"``). No external work is
  done (the wall's elements do not move), so the disc's kinetic energy at the start equals the
  kinetic energy now plus the internal work of every pair (``State.work``: bonds and contacts, the
  trapezoid of the stresses they carry over their relative motion), which is the elastic energy they
  store plus what friction, contact damping and breaking took. The residual of that balance, as a
  fraction of the input, is reported over the run (its largest) and at the end, with the energies
  (fracture, friction, contact elastic) and the breaks by count.
* **Crack speed.** From the break record: the distance of each break from the first one against its
  time; the crack front's speed between breaks further than all before (over windows of 10 steps)
  against the Rayleigh speed ``c_R = c_s (0.862 + 1.14 nu) / (1 + nu)``; the fraction of windows
  above it is reported (breaks that a stress wave nucleates ahead of the front move faster than any
  crack can: the "front" is then the damage front).
* **Free body.** The same disc alone, no wall, no gravity, given a uniform expansion ``v = v0 (x -
  x_c) / R`` plus a drift: it fragments; its linear momentum must stay what it was, to round-off.
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

R, E, NU, RHO, SIGMA_C = 0.02, 1e8, 0.25, 2500.0, 1e6
W = 6 * R


def _scene(d, safety, mu, wall=True):
    from scene import scene_from_dict

    h = 3 * R + 2 * d
    spec = {
        "physics": {"plane": "strain", "fracture": True},
        "materials": [dict(name="rock", rho=RHO, E=E, nu=NU, friction=mu,
                           fracture={"criterion": "hmh", "sigma_c": SIGMA_C}),
                      dict(name="wall", rho=RHO, E=E, nu=NU, friction=mu)],
        "geometry": {"kind": "rectangle", "x1": W, "y1": h},
        "loading": {"programme": [["ramp", 1e-9, 1.0], ["hold", 1.0]]},
        "dem": {"packing": "hex", "spacing": d, "damping": "none", "contacts": "all", "settle": False,
                "dt_safety": safety}}
    if wall:
        spec["regions"] = [{"name": "wall", "material": "wall", "kind": "rectangle", "x0": 0.0, "y0": 0.0, "x1": W,
                            "y1": 0.5 * d}]
        spec["bc"] = [{"part": "bottom", "kind": "displacement", "ux": 0.0, "uy": 0.0}]
    return scene_from_dict(spec)


def impact_sim(d=0.002, v0=5.0, safety=0.8, mu=0.5, wall=True, kernel="serial"):
    """The :class:`dem.Simulation` of the impact (``wall=False``: the free disc), the disc's
    elements flying at ``v0`` (m/s) towards the wall; returns (sim, disc mask)."""
    from dem.packing import lattice_packing
    from dem.packing_base import combine
    from dem.simulation import Simulation
    from scene.geometry import Disc, Rectangle

    disc = lattice_packing(Disc((0.0, 0.0), R), "hex", d)
    row = lattice_packing(Rectangle(0.0, 0.0, W, 0.5 * d), "hex", d)  # (one row, at y = 0)
    parts = [(row, (0.0, 0.0))] if wall else []
    p = combine(*parts, (disc, (W / 2, d + R + 0.2 * d)))
    sim = Simulation(_scene(d, safety, mu, wall), packing=p, kernel=kernel)
    isdisc = sim.model.mat_id == 0
    sim.state.vel[isdisc, 1] = -v0
    return sim, isdisc


def rayleigh_speed():
    G = E / (2 * (1 + NU))
    return math.sqrt(G / RHO) * (0.862 + 1.14 * NU) / (1 + NU)


def crack_front(sim, window_steps=10):
    """(front speeds over windows, their times): the largest distance of a break from the first
    break, differenced over windows of ``window_steps`` steps."""
    from dem.fracture import cracks

    c = cracks(sim)
    if len(c["time"]) < 2:
        return np.zeros(0), np.zeros(0)
    t, x, y = c["time"], c["x"], c["y"]
    # (break points at their contact points now; the front is measured from the first break's)
    dist = np.hypot(x - x[0], y - y[0])
    front = np.maximum.accumulate(dist)
    edges = np.arange(t[0], t[-1] + window_steps * sim.dt, window_steps * sim.dt)
    k = np.searchsorted(t, edges, side="right") - 1
    f = front[np.clip(k, 0, len(front) - 1)]
    return np.diff(f) / np.diff(edges), edges[1:]


#: the energy account's terms recorded per chunk by :func:`run_impact` (J; ``Simulation.energy_balance``)
SERIES = ("kinetic", "stored", "fracture", "friction", "external", "residual")


def run_impact(d=0.002, v0=5.0, safety=0.8, mu=0.5, chunk=100):
    """Run the impact for the time the disc's centre would take to travel 3 R (or 40 P-wave
    transits of the disc, the shorter); returns the measured dict, with the energy account
    (``Simulation.energy_balance``) after each chunk of ``chunk`` steps in ``series`` (times ``t``
    and the terms :data:`SERIES`) and the simulation (``sim``)."""
    from dem.fracture import energies
    from dem.state import BR_T

    sim, isdisc = impact_sim(d, v0, safety, mu)
    m = 1.0 / sim.model.inv_m
    ke0 = 0.5 * float(np.sum(m[isdisc])) * v0 ** 2
    cp = math.sqrt(E * (1 - NU) / ((1 + NU) * (1 - 2 * NU)) / RHO)
    t_end = min(3 * R / v0, 40 * 2 * R / cp + 0.2 * d / v0)
    n = int(t_end / sim.dt)
    worst = 0.0
    series = {k: [] for k in ("t",) + SERIES}
    wall0 = time.perf_counter()
    while sim.state.step < n:
        sim.advance(min(chunk, n - sim.state.step), track_work=True)
        bal = sim.energy_balance(ke0)
        worst = max(worst, abs(bal["residual"]) / ke0)
        series["t"].append(sim.state.t)
        for k in SERIES:
            series[k].append(bal[k])
    e = energies(sim)
    speeds, _ = crack_front(sim)
    cr = rayleigh_speed()
    return dict(d=d, v0=v0, dt_safety=safety, mu=mu, n=sim.n, steps=n, dt=sim.dt, builds=sim.broad.builds,
                wall_s=time.perf_counter() - wall0, breaks=int(np.sum(sim.state.brk[:, BR_T] >= 0)),
                bonds=sim.packing.n_bonds, input_J=ke0, kinetic_J=sim.kinetic_energy, internal_work_J=sim.state.work,
                residual=bal["residual"] / ke0, worst_residual=worst, **{
                    f"{k}_J": v for k, v in e.items() if k != "slip"},
                rayleigh_m_s=cr, front_windows=len(speeds), front_max_m_s=float(speeds.max(initial=0.0)),
                front_above_rayleigh=float(np.mean(speeds > cr)) if len(speeds) else 0.0,
                external_J=sim.state.wext, series={k: np.array(v) for k, v in series.items()}, sim=sim)


def run_free(d=0.002, v0=5.0, steps=2000, chunk=200):
    """The free disc flying apart: (relative momentum change, breaks, momentum scale)."""
    from dem.state import BR_T

    sim, _ = impact_sim(d, v0, 0.8, 0.5, wall=False)
    x = sim.state.kin[:, :2]
    c = x.mean(axis=0)
    sim.state.vel[:, :2] = v0 * (x - c) / R + [0.3 * v0, -0.2 * v0]
    m = 1.0 / sim.model.inv_m
    p0 = (m[:, None] * sim.state.vel[:, :2]).sum(axis=0)
    scale = float(np.sum(m * np.hypot(*sim.state.vel[:, :2].T)))
    for _ in range(steps // chunk):
        sim.advance(chunk)
    p1 = (m[:, None] * sim.state.vel[:, :2]).sum(axis=0)
    return dict(momentum_change=float(np.abs(p1 - p0).max() / scale), breaks=int(np.sum(sim.state.brk[:, BR_T] >= 0)),
                bonds=sim.packing.n_bonds, builds=sim.broad.builds)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--d", type=float, default=0.002)
    ap.add_argument("--v0", type=float, default=5.0)
    ap.add_argument("--safety", type=float, nargs="+", default=[0.8, 0.4, 0.2])
    ap.add_argument("--mu", type=float, nargs="+", default=[0.5, 0.0])
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    rows = []
    print(f"{'mu':>4} {'safety':>6} {'steps':>6} {'breaks':>11} {'residual':>9} {'worst':>8} {'fracture J':>10} "
          f"{'friction J':>10} {'front>c_R':>9} {'wall s':>6}")
    for mu in a.mu:
        for s in a.safety:
            r = run_impact(a.d, a.v0, s, mu)
            rows.append(r)
            print(f"{mu:>4} {s:>6} {r['steps']:>6} {r['breaks']:>5}/{r['bonds']:<5} {r['residual']:>+9.3%} "
                  f"{r['worst_residual']:>8.3%} {r['fracture_J']:>10.3g} {r['friction_J']:>10.3g} "
                  f"{r['front_above_rayleigh']:>9.1%} {r['wall_s']:>6.1f}", flush=True)
    f = run_free(a.d, a.v0)
    print(f"free disc: {f['breaks']}/{f['bonds']} bonds broken, momentum change {f['momentum_change']:.2e} of sum m|v|")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(dict(impact=[{k: v for k, v in r.items() if k not in ("series", "sim")} for r in rows], free=f),
                      fh, indent=2)
    return rows, f


if __name__ == "__main__":
    main()
