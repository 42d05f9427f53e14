"""The ``energy-balance`` verification case (issue 13, item 7): a fragmenting body's energy account.

A brittle disc (:mod:`benchmarks.fragmentation`: R = 20 mm, hex, HMH sigma_c = 1 MPa, plane strain,
no damping) flies at 5 m/s onto a rigid wall that it was never bonded to (the broad phase,
``dem.contacts = "all"``) and breaks into fragments. The energy account of
``Simulation.energy_balance`` must close: the kinetic energy given at the start plus the external
work (the wall's support: zero, it does not move) equals the kinetic energy now plus the elastic
energy the bonds and contacts store plus friction, damping and the fracture energy released, to
1 % of the input at every chunk of the run (``<run>.worst_residual``). Two runs per size: with
friction (mu = 0.5, ``dt_safety`` 0.4) and without (mu = 0, ``dt_safety`` 0.2: the residual is
first order in the step, and frictionless fragments meet and part more often per step; measured in
docs/verification.md). A free disc given a uniform expansion flies apart: its linear momentum must
not change (``free.momentum_change``, relative to sum m |v|). The crack front's speed (the largest
distance of a break from the first one, over 10-step windows) is compared with the Rayleigh speed:
the fraction of windows above it is reported and bounded (``front_above_rayleigh``: breaks that the
stress wave nucleates ahead of the front are faster than any crack; measured 1.6-7.1 %).
"""
from __future__ import annotations

from . import cases as _cases  # noqa: F401  (every earlier case registers first, whoever imports first)
from . import fragmentation as Fr
from .registry import Case, phase, register

#: per size: the element size d (m) and the runs (name, mu, dt_safety)
RUNS = {"tiny": (0.004, (("friction", 0.5, 0.4),)),
        "quick": (0.002, (("friction", 0.5, 0.4), ("frictionless", 0.0, 0.2))),
        "full": (0.001, (("friction", 0.5, 0.4), ("frictionless", 0.0, 0.2)))}
V0 = 5.0


def _energy_balance(size):
    d, runs = RUNS[size]
    metrics, arrays, params = {}, {}, dict(d=d, v0=V0, R=Fr.R, E=Fr.E, nu=Fr.NU, sigma_c=Fr.SIGMA_C,
                                          rayleigh_m_s=Fr.rayleigh_speed())
    from dem.fracture import cracks

    for name, mu, safety in runs:
        r = Fr.run_impact(d=d, v0=V0, safety=safety, mu=mu)
        ke0 = r["input_J"]
        metrics.update({f"{name}.worst_residual": r["worst_residual"], f"{name}.end_residual": abs(r["residual"]),
                        f"{name}.broken_fraction": r["breaks"] / r["bonds"],
                        f"{name}.fracture_share": r["fracture_J"] / ke0,
                        f"{name}.friction_share": r["friction_J"] / ke0,
                        f"{name}.kinetic_share_end": r["kinetic_J"] / ke0,
                        f"{name}.external_share": abs(r["external_J"]) / ke0,
                        f"{name}.front_above_rayleigh": r["front_above_rayleigh"],
                        f"{name}.front_max_over_rayleigh": r["front_max_m_s"] / r["rayleigh_m_s"]})
        for k, v in r["series"].items():
            arrays[f"{name}_{k}"] = v
        c = cracks(r["sim"])
        arrays.update({f"{name}_crack_x": c["x"], f"{name}_crack_y": c["y"], f"{name}_crack_mode": c["mode"]})
        params[name] = dict(mu=mu, dt_safety=safety, steps=r["steps"], elements=r["n"], bonds=r["bonds"],
                            breaks=r["breaks"], input_J=ke0, builds=r["builds"])
        phase(f"{name}: worst residual {r['worst_residual']:.2%} of {ke0:.3g} J, "
              f"{r['breaks']}/{r['bonds']} broken")
    f = Fr.run_free(d=d, v0=V0, steps=1000)
    metrics["free.momentum_change"] = f["momentum_change"]
    metrics["free.broken_fraction"] = f["breaks"] / f["bonds"]
    return dict(metrics=metrics, arrays=arrays, params=params, notes=[
        "worst_residual: |kinetic0 + external - kinetic - internal - damping| / kinetic0, largest over the run's "
        "100-step chunks (internal: the work of every bond and contact, = elastic + friction + fracture)",
        "the residual is first order in the step (the leapfrog's error where contacts start and end): without "
        "friction it needs dt_safety 0.2 for 1 % (5.6 % at the default 0.8, docs/verification.md)",
        "front_above_rayleigh: the fraction of 10-step windows in which the damage front moves faster than the "
        "Rayleigh speed; not zero because the stress wave breaks bonds ahead of the crack (nucleation)"])


def _tolerances(runs):
    t = {}
    for name, mu, _ in runs:
        t.update({f"{name}.worst_residual": ("<=", 0.01), f"{name}.broken_fraction": ("in", (0.3, 0.99)),
                  f"{name}.fracture_share": ("in", (0.03125, 0.5)), f"{name}.external_share": ("<=", 1e-12),
                  f"{name}.front_above_rayleigh": ("<=", 0.15)})
        if mu > 0:
            t[f"{name}.friction_share"] = ("in", (0.125, 0.875))  # (bands exact in binary: scaled to themselves)
        else:
            t[f"{name}.friction_share"] = ("<=", 1e-12)
    t.update({"free.momentum_change": ("<=", 1e-13), "free.broken_fraction": ("in", (0.3, 1.0))})
    return t


ENERGY_TOL = _tolerances(RUNS["quick"][1])

register(Case("energy-balance", "a brittle disc fragmenting against a rigid wall it meets through the broad phase: the "
              "energy account (kinetic, elastic, friction, fracture, external work) closes within 1 % of the input "
              "at every chunk; a free fragmenting disc keeps its momentum; the crack front against the Rayleigh "
              "speed", _energy_balance, ENERGY_TOL, dict(tiny=5, quick=10, full=60),
              ungated={"tiny": tuple(k for k in ENERGY_TOL if k.startswith("frictionless."))}))
