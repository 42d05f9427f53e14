"""Why the undamped block of ``friction-block`` does not slide at the rigid block's acceleration.

``python -m benchmarks.incline_study [--json FILE]`` runs the block on the 35-degree incline of
:func:`benchmarks.cases_fracture.incline_run` (square lattice, undamped after settling) while
varying one thing at a time:

* the friction coefficient (mu_s = mu_k = 0, 0.1, 0.4, and the case's 0.6 / 0.4);
* the element size d (8, 4, 2 mm, mu 0.4);
* the time step (1, 1/2, 1/4 of the case's, mu 0.4, d = 4 mm).

It prints, per run, the acceleration against g (sin - mu_k cos), the friction dissipation against
mu_k N times the slip, the time at which an interface pair first came apart and the spread of
sigma_yy along the block's interface row at the end, relative to the weight's pressure.

What it shows, measured 2026-12-22 (see ``docs/verification.md``, friction-block):

* without friction the block slides in contact (spread a few % of the preload, no pair apart);
* with friction the spread grows until the pairs come apart; the onset time is the same at
  d = 8, 4 and 2 mm and at 1, 1/2 and 1/4 of the time step, and later at smaller mu. So it is an
  instability of the (time-continuous, and resolution-independent) elastic problem with Coulomb
  friction, not of the integrator or of the lattice;
* the acceleration's excess over the closed form halves with the time step (a first-order
  integration error of the chattering contacts), while the friction's shortfall (the energy that
  feeds the vibration) does not change.

The tests in ``tests/test_incline_study.py`` assert the first three points on two runs each.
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
)


def summary(r):
    """The figures of one :func:`benchmarks.cases_fracture.incline_run` result."""
    a_err = r["a_fit"] / r["a_exact"] - 1.0 if r["a_exact"] else math.nan
    fric = r["friction"] / r["mu_N_slip"] if r["mu_N_slip"] else math.nan
    return dict(accel_err=float(a_err), friction_over_muN_slip=float(fric), t_apart=float(r["t_apart"]),
                apart=int(r["apart"]), spread_end=float(r["syy_spread"][-1] / r["preload"]),
                spread_max=float(r["syy_spread"].max() / r["preload"]), dt=float(r["sim"].dt))


def main(argv=None):
    from benchmarks.cases_fracture import incline_run

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the table here")
    args = ap.parse_args(argv)
    out = {}
    print(f"{'run':24s} {'accel err':>10s} {'fric/muNs':>10s} {'t apart ms':>11s} {'apart':>6s} "
          f"{'spread/p end':>13s}")
    for label, kw in RUNS:
        s = summary(incline_run(THETA, **kw))
        out[label] = s
        print(f"{label:24s} {s['accel_err']:+10.4f} {s['friction_over_muN_slip']:10.4f} "
              f"{1e3 * s['t_apart']:11.3f} {s['apart']:6d} {s['spread_end']:13.3g}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=lambda v: None if not np.isfinite(v) else v)
    return out


if __name__ == "__main__":
    main()
