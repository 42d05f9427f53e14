"""Why the undamped block of ``friction-block`` does not slide from rest at the rigid block's
acceleration, and why the launched block does.

``python -m benchmarks.incline_study [--launched] [--json FILE]`` runs the block on the 35-degree incline of
:func:`benchmarks.cases_fracture.incline_run` (square lattice, undamped after settling) while
varying one thing at a time:

* the friction coefficient (mu_s = mu_k = 0, 0.1, 0.4, and the case's 0.6 / 0.4);
* the element size d (8, 4, 2 mm, mu 0.4);
* the time step (1, 1/2, 1/4, 1/8, 1/16 of the case's, mu 0.4, d = 4 mm);
* with ``--launched``, the block launched at v0 (:data:`LAUNCHED`).

It prints, per run, the acceleration against g (sin - mu_k cos), the friction dissipation against
mu_k N times the slip, the time at which an interface pair first came apart, the spread of
sigma_yy along the block's interface row at the end, relative to the weight's pressure, and the
spin of that row against the block's speed at the end.

What it shows, measured 2026-12-22 (see ``docs/verification.md``, friction-block):

* without friction the block slides in contact (spread a few % of the preload, no pair apart);
* with friction the spread grows until the pairs come apart; the onset time is the same at
  d = 8, 4 and 2 mm and at 1, 1/2 and 1/4 of the time step, and later at smaller mu. So it is an
  instability of the (time-continuous, and resolution-independent) elastic problem with Coulomb
  friction, not of the integrator or of the lattice;
* the acceleration's excess over the closed form halves with the time step down to dt / 4 (mu 0.4:
  +12.3, +6.0, +2.7 %), then stays (+3.7, +4.5 % at dt / 8, dt / 16): it is not a time-step error.
  The block from rest slides slowly (6 mm/s at the end) while its interface elements spin
  (``spin_over_slide``: the contact point's speed from the spin, rms, against the block's speed
  at the end: 0.13 to 0.24 at mu 0.4), so pairs stick and slip backwards and their friction falls
  short of mu_k times their normal force (``shortfall_total``: 6 % at mu 0.4, 15 % for the case's
  mu, three quarters of it backward); the friction's dissipation against mu_k N slip (the energy
  that feeds the vibration) does not change with the time step;
* launched at v0 = 0.1 m/s (``--launched`` runs, ``dem.contact_shape = "cells"``) every touching
  pair slips forward (no shortfall): the acceleration is the closed form's within 0.13 % at 35
  and 50 degrees, at dt, dt / 2, dt / 4, d = 8, 4, 2 mm, v0 = 0.03 to 0.3 m/s, over 2 and 10 ms,
  although the block chatters as much (all pairs apart at times). Decelerating (20 degrees,
  tan theta < mu_k) the net acceleration is 7 times smaller and its error larger (+0.6 and +2.3 %
  at dt and dt / 2, recorded).

The tests in ``tests/test_incline_study.py`` assert these points on a few runs each.
"""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

THETA = 35.0
RUNS = (  # (label, keyword arguments of incline_run)
    ("mu 0", dict(mu_s=0.0, mu_k=0.0)),
    ("mu 0.1", dict(mu_s=0.1, mu_k=0.1)),
    ("mu 0.4", dict(mu_s=0.4, mu_k=0.4)),
    ("mu 0.6/0.4 (the case)", dict()),
    ("mu 0.4, d 8 mm", dict(mu_s=0.4, mu_k=0.4, d=0.008)),
    ("mu 0.4, d 2 mm", dict(mu_s=0.4, mu_k=0.4, d=0.002)),
    ("mu 0.4, dt / 2", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.5)),
    ("mu 0.4, dt / 4", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.25)),
    ("mu 0.4, dt / 8", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.125)),
    ("mu 0.4, dt / 16", dict(mu_s=0.4, mu_k=0.4, dt_factor=0.0625)),
)
#: the block launched down the incline (``--launched``): (label, angle, keyword arguments of incline_run)
LAUNCHED = tuple((label, th, dict(kw, v0=kw.get("v0", 0.1), contact_shape="cells")) for label, th, kw in (
    ("35 deg", 35.0, {}),
    ("35 deg, dt / 2", 35.0, dict(dt_factor=0.5)),
    ("35 deg, dt / 4", 35.0, dict(dt_factor=0.25)),
    ("35 deg, d 8 mm", 35.0, dict(d=0.008)),
    ("35 deg, d 2 mm", 35.0, dict(d=0.002)),
    ("35 deg, v0 0.03", 35.0, dict(v0=0.03)),
    ("35 deg, v0 0.3", 35.0, dict(v0=0.3)),
    ("35 deg, 10 ms", 35.0, dict(t_end=0.01)),
    ("50 deg", 50.0, {}),
    ("50 deg, d 2 mm", 50.0, dict(d=0.002)),
    ("20 deg (decelerates)", 20.0, {}),
    ("20 deg, dt / 2", 20.0, dict(dt_factor=0.5)),
))


def summary(r):
    """The figures of one :func:`benchmarks.cases_fracture.incline_run` result."""
    a_err = r["a_fit"] / r["a_exact"] - 1.0 if r["a_exact"] else math.nan
    fric = r["friction"] / r["mu_N_slip"] if r["mu_N_slip"] else math.nan
    return dict(accel_err=float(a_err), friction_over_muN_slip=float(fric), t_apart=float(r["t_apart"]),
                apart=int(r["apart"]), spread_end=float(r["syy_spread"][-1] / r["preload"]),
                spread_max=float(r["syy_spread"].max() / r["preload"]), dt=float(r["sim"].dt),
                spin_over_slide=float(r["spin_speed"] / abs(r["v_end"])) if r["v_end"] else math.nan,
                **{f"shortfall_{k}": v for k, v in r["friction_shortfall"].items()})


def main(argv=None):
    from benchmarks.cases_fracture import incline_run

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the table here")
    ap.add_argument("--launched", action="store_true", help="also the launched block's runs (LAUNCHED)")
    args = ap.parse_args(argv)
    out = {}
    print(f"{'run':24s} {'accel err':>10s} {'fric/muNs':>10s} {'t apart ms':>11s} {'apart':>6s} "
          f"{'spread/p end':>13s} {'spin/slide':>11s} {'short: all':>10s} {'stick':>7s} {'back':>7s}")
    runs = [(label, THETA, kw) for label, kw in RUNS] + [
        (f"launched, {label}", th, kw) for label, th, kw in (LAUNCHED if args.launched else ())]
    for label, th, kw in runs:
        s = summary(incline_run(th, **kw))
        out[label] = s
        print(f"{label:24s} {s['accel_err']:+10.4f} {s['friction_over_muN_slip']:10.4f} "
              f"{1e3 * s['t_apart']:11.3f} {s['apart']:6d} {s['spread_end']:13.3g} {s['spin_over_slide']:11.3g} "
              f"{s['shortfall_total']:+10.4f} {s['shortfall_sticking']:7.4f} {s['shortfall_backward']:7.4f}",
              flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=lambda v: None if not np.isfinite(v) else v)
    return out


if __name__ == "__main__":
    main()
