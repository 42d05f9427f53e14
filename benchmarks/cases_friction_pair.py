"""The friction pair (issue 14, acceptance 3): a block with a rough lower surface pressed onto a base
with the same surface and slid along it (:mod:`benchmarks.friction_pair`: the scene, the measures,
the long runs), the contacts square cells (``dem.contact_shape = "cells"``).

* ``smooth``: a flat interface slid 3 wavelengths (12 d; tiny: 1): the drive's mean mu and the
  contacts' tangential over normal force against mu, the drive's largest deviation, nothing broken,
  the energy account (work = elastic + friction + fracture + damping + kinetic) and the friction's
  share of the work;
* ``sine`` and ``self_affine`` (A = d): the same slide over rough surfaces: the drive's and the
  contacts' mu, the contact length, broken pairs and wear (detached clusters) are reported, the
  energy account is gated;
* ``third_body``: the sine run with re-bonding on in both materials (:data:`THIRD_BODY`): the
  pairs bonded again are reported (at least one gated), the energy account gated;
* ``repeat``: a self-affine run twice with the same seed gives the same bits, with another seed
  other bits.
"""
from __future__ import annotations

import numpy as np

from . import cases as _cases  # noqa: F401  (every earlier case registers first, whoever imports first)
from .registry import Case, phase, register

#: the third body: both materials' broken pairs bond again when pressed past 20 MPa (twice sigma_n)
THIRD_BODY = {"sigma_bond": 20e6}


def _friction_pair(size):
    from . import friction_pair as FPM

    n_lam = 1.0 if size == "tiny" else (100.0 if size == "full" else 3.0)
    V = 3.0 if size == "full" else FPM.FP["V"]  # (full: 100 wavelengths on a thinner base, 3x faster)
    extra = dict(Hb_d=4.0) if size == "full" else {}
    m, arrays, params = {}, {}, {}
    runs = (("smooth", "flat", None), ("sine", "sine", None), ("self_affine", "self-affine", None),
            ("third_body", "sine", THIRD_BODY))
    for name, kind, tb in runs:
        r = FPM.friction_pair_run(n_lam, kind, dict(extra, V=V), samples=400 if size == "full" else 200,
                                  third_body=tb)
        r["p"]["kind"] = kind
        sm = FPM.summarise(r)
        mu, e = r["p"]["mu"], r["energy"]
        sel = r["slip"] > 0.3 * r["slip"].max()
        m[f"{name}.mu_drive_err"] = sm["mu_drive_mean"] / mu - 1.0
        m[f"{name}.mu_contacts_err"] = sm["mu_contacts_mean"] / mu - 1.0
        m[f"{name}.mu_drive_dev_max"] = float(np.abs(r["mu_drive"][sel] / mu - 1.0).max())
        m[f"{name}.contact_length"] = sm["contact_length_mean"]
        m[f"{name}.broken"] = float(sm["broken"])
        m[f"{name}.detached"] = float(sm["detached"])
        m[f"{name}.detached_elements"] = float(sm["detached_elements"])
        m[f"{name}.bonded"] = float(sm["bonded"])
        m[f"{name}.energy_residual"] = e["residual"] / e["external"]
        m[f"{name}.friction_share"] = e["friction"] / e["external"]
        m[f"{name}.fracture_share"] = e["fracture"] / e["external"]
        m[f"{name}.slip_wavelengths"] = float(r["slip"][-1] / r["p"]["lam"])
        for k in FPM.SERIES:
            arrays[f"{name}_{k}"] = r[k]
        if name == "sine":
            arrays.update(FPM.contact_zone(r["sim"], r["p"]))
        params[name] = {k: v for k, v in sm.items() if k not in ("energy",)}
        phase(f"{name}: drive mu {sm['mu_drive_mean']:.4f} (mu {mu}), contacts {sm['mu_contacts_mean']:.4f}, "
              f"{sm['broken']} broken, {sm['bonded']} bonded, {sm['detached']} detached, "
              f"residual {m[f'{name}.energy_residual']:+.2e}")
    params["FP"] = dict(FPM.FP, **extra, V=V, n_lam=n_lam)
    a = FPM.friction_pair_run(0.25, "self-affine", dict(t_hold=5e-5), samples=5)
    b = FPM.friction_pair_run(0.25, "self-affine", dict(t_hold=5e-5), samples=5)
    c = FPM.friction_pair_run(0.25, "self-affine", dict(t_hold=5e-5, seed=2), samples=5)
    m["repeat.same_bits"] = float(a["digest"] == b["digest"] and np.array_equal(a["mu_drive"], b["mu_drive"]))
    m["repeat.other_seed_differs"] = float(c["digest"] != a["digest"])
    return dict(metrics=m, arrays=arrays, params=params, notes=[
        "<run>.mu_drive_err: the drive's tangential reaction over the applied normal force sigma_n Lk, mean over "
        "the last 70 % of the slip, over mu, - 1; mu_contacts_err: the interface contacts' summed tangential over "
        "normal force, the same way; mu_drive_dev_max: the largest |mu_drive / mu - 1| there",
        "<run>.contact_length: the touching faces between the two materials over the block's length (vertical "
        "step faces of a rough surface count: above 1); broken / detached / detached_elements: pairs broken, "
        "clusters of linked elements held by neither body and their elements at the end",
        "<run>.energy_residual: (work - elastic - friction - fracture - damping - kinetic) / work; "
        "friction_share, fracture_share: those terms over the work",
        "sine, self_affine: reported; only their energy account is gated (roughness wears the surfaces: the "
        "loose cells roll between them and lower the drive's mu below the contacts' law)",
        "third_body: the sine run with both materials' broken pairs bonding again past sigma_bond = 20 MPa "
        "(worn cells pressed back onto a surface stick to it); bonded: pairs linked again at the end",
        "repeat.*: 1 where the same seed gave the same bits, and another seed other bits"])


_RES = ("in", (-0.0078125, 0.0078125))
FRICTION_PAIR_TOL = {"smooth.mu_drive_err": _RES, "smooth.mu_contacts_err": _RES,
                     "smooth.mu_drive_dev_max": ("<=", 0.03125), "smooth.broken": ("<=", 0.5),
                     "smooth.detached": ("<=", 0.5), "smooth.energy_residual": _RES,
                     "smooth.friction_share": ("in", (0.96875, 1.0)),
                     "sine.energy_residual": _RES, "self_affine.energy_residual": _RES,
                     "third_body.energy_residual": _RES, "third_body.bonded": (">=", 1.0),
                     "repeat.same_bits": (">=", 1.0), "repeat.other_seed_differs": (">=", 1.0)}
register(Case("friction-pair", "friction pair: a block with a flat, sine or self-affine lower surface pressed "
              "onto a base with the same surface and slid (square-cell contacts): a smooth interface slides at mu, "
              "the rough ones' friction, contact length and wear are reported, the energy account closes, the run "
              "repeats bit for bit", _friction_pair, FRICTION_PAIR_TOL, dict(tiny=30, quick=85, full=2400)))
