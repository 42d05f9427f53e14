"""The friction pair (issue 14, acceptance 3; work in progress, not a verify case yet): a block with
a rough lower surface pressed onto a base with the same rough upper surface and slid along it.

* the profile (:func:`profile`): ``"flat"``, ``"sine"`` (amplitude A, wavelength lam) or
  ``"self-affine"`` (a random Fourier series from a seed: wavelengths from lam down to lam_min,
  spectral density ~ q^-(1 + 2 H), H the Hurst exponent, rescaled to the rms amplitude A);
* the scene (:func:`friction_pair_scene`): the block (``block``, Lk long, Hk high) on the left of
  the base (``base``, long enough for the slip), an unlinked interface with Coulomb (or
  rate-and-state) friction, both materials breakable, optional bonding (the third body), the
  block pressed by its weight (gravity sigma_n / (rho Hk)), its top driven at V after a hold, the
  base's bottom fixed, ``dem.contacts = "all"`` (pairs that meet after sliding past each other);
* the measures (:func:`friction_pair_run`, sampled against the slip): mu from the drive's
  reaction over the block's weight, and from the interface's contacts (tangential over normal
  force), the real contact length (the faces of the touching contacts between the two
  materials), wear (:func:`detached`: clusters of linked elements attached to neither body, their
  number and sizes), the bonded pairs, the energy account and a digest of the final state (the
  run repeats bit for bit).

**What is measured so far (2026-12-22, ``python -m benchmarks.friction_pair 3``; the
acceptance is not met):** over 3 wavelengths of 8 mm (d = 2 mm, 423 elements, mu = 0.3,
sigma_n = 10 MPa, V = 1 m/s, local damping 0.7), last 70 % of the slip:

* flat: the drive's mu swings from -0.36 to 1.29 about a mean of 0.21; the contacts' tangential
  over normal force is 0.106; their faces add up to 1.28 of the block's length; 71 bonds break
  (HMH 200 MPa against 3 MPa of shear) and 33 clusters (35 elements) come loose;
* sine (A = d): mu -0.11 to 1.12, mean 0.36; contacts 0.039; contact length 0.68; 36 broken,
  22 clusters (29 elements);
* self-affine (H = 0.8, seed 1): blows up at 9.2 ms (2.3 wavelengths);
* the energy account closes (residual 0.24 % / 0.03 % of the work); the cost per element-step is
  1.22-1.27x the same elements' plain fracture step (8.1-8.5e6 against 1.03e7 element-steps/s,
  :func:`speed_ratio`, one call, while CI ran beside it).

Measured causes: (1) an unlinked pair of the bond list touches across a flat face of no finite
extent (``dem.kernels._pair``), so after sliding past each other two elements can still hold
each other up; (2) the broad phase's pairs are discs, and a row of discs slid over another rises
and falls by 0.134 d every d (the block bounces on the lattice). The acceptance's "mean mu of a
smooth interface within 1 %" needs a contact model for sliding past the packing's spacing; the
strict xfail in ``tests/test_friction_pair.py`` holds the failure.
"""
from __future__ import annotations

import hashlib
import math

import numpy as np

#: the default pair (aluminium-like blocks, Pa, -, kg/m^3; lattice d, m; the profile's
#: wavelength and amplitude in d; the blocks' size in wavelengths / d; friction, normal stress, Pa;
#: the drive's rate, m/s, after a hold of t_hold s)
FP = dict(E=70e9, nu=0.25, rho=2500.0, sigma_c=200e6, d=0.002, lam_d=4.0, amp_d=1.0, hurst=0.8, lam_min_d=2.0,
          seed=1, Lk_lam=6.0, Hk_d=6.0, Hb_d=6.0, mu=0.3, sigma_n=10e6, V=1.0, t_hold=3e-4, damping=0.7)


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


def friction_pair_scene(n_lam=3.0, kind="sine", p=None, bonding=None, contacts="all"):
    """The scene (module docstring) for a slip of ``n_lam`` wavelengths, and its parameters. The
    base is Lk + n_lam lam + 2 d long; the profile runs along the whole base (periodic in lam).
    ``bonding``: a bonding table for the interface (:mod:`scene.bonding`), None for none."""
    from scene.scene import scene_from_dict

    p = dict(FP, **(p or {}))
    d = p["d"]
    lam, amp = p["lam_d"] * d, p["amp_d"] * d
    Lk, Hk, Hb = p["Lk_lam"] * lam, p["Hk_d"] * d, p["Hb_d"] * d
    Lb = Lk + n_lam * lam + 2.0 * d
    xs = np.linspace(0.0, Lb, int(round(Lb / (0.25 * d))) + 1)
    ys = Hb + profile(kind, xs, lam, amp, p["hurst"], p["lam_min_d"] * d, p["seed"])
    yk = float(Hb + profile(kind, np.array([Lk]), lam, amp, p["hurst"], p["lam_min_d"] * d, p["seed"])[0])
    back = [(float(x), float(y)) for x, y in zip(xs[::-1], ys[::-1]) if x > Lk + 1e-12]
    verts = [(0.0, 0.0), (Lb, 0.0)] + back + [(Lk, yk), (Lk, Hb + Hk), (0.0, Hb + Hk)]
    names = ["bottom", "right"] + [f"track{k}" for k in range(len(back))] + ["front", "top", "back"]
    block = [(float(x), float(y)) for x, y in zip(xs, ys) if x < Lk - 1e-12] + [(Lk, yk), (Lk, Hb + Hk),
                                                                             (0.0, Hb + Hk)]
    mat = dict(rho=p["rho"], E=p["E"], nu=p["nu"], fracture={"criterion": "hmh", "sigma_c": p["sigma_c"]})
    t_slide = n_lam * lam / p["V"]
    itf = {"materials": ["base", "block"], "state": "unlinked", "friction": p["mu"]}
    if bonding is not None:
        itf["bonding"] = dict(bonding)
    sc = scene_from_dict({
        "scene": {"name": f"friction-pair-{kind}"},
        "physics": {"plane": "strain", "fracture": True, "gravity": [0.0, -p["sigma_n"] / (p["rho"] * Hk)]},
        "materials": [dict(name="base", **mat), dict(name="block", **mat)],
        "interfaces": [itf],
        "geometry": {"kind": "polygon", "vertices": [list(v) for v in verts], "edge_names": names,
                     "material": "base"},
        "regions": [{"name": "block", "material": "block", "kind": "polygon", "vertices": [list(v) for v in block]}],
        "bc": [{"part": "bottom", "kind": "fixed"}, {"part": "top", "kind": "displacement", "ux": n_lam * lam}],
        "loading": {"programme": [["hold", p["t_hold"]], ["ramp", t_slide, 1.0]]},
        "dem": {"packing": "square", "spacing": d, "damping": "local", "damping_coefficient": p["damping"],
                "settle": False, "surface": "closed", "contacts": contacts},
    })
    return sc, dict(p, lam=lam, amp=amp, Lk=Lk, Hk=Hk, Lb=Lb, t_end=p["t_hold"] + t_slide, n_lam=n_lam)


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


def friction_pair_run(n_lam=3.0, kind="sine", p=None, bonding=None, samples=300):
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

    sc, p = friction_pair_scene(n_lam, kind, p, bonding)
    sim = Simulation(sc)
    mid = sim.model.mat_id
    anchors = np.r_[sim.bc.parts["bottom"], sim.bc.parts["top"]]
    thick = float(sim.model.thickness)
    chunk = max(1, int(p["t_end"] / sim.dt / samples))
    rows, t0 = [], time.perf_counter()
    while sim.state.t < p["t_end"] - 0.5 * sim.dt:
        sim.advance(max(1, min(chunk, int(round((p["t_end"] - sim.state.t) / sim.dt)))), track_work=True)
        c = touching(sim)
        cross = mid[c["i"]] != mid[c["j"]]
        N = -float(c["normal"][cross].sum())
        S = _faces(sim, c)[cross]
        rows.append((sim.state.t, float(sc.loading.factor(sim.state.t)) * p["n_lam"] * p["lam"],
                     float(sim.reaction("top")[0]) / (p["sigma_n"] * p["Lk"] * thick),
                     abs(float(c["tangential"][cross].sum())) / N if N > 0 else 0.0,
                     float(S.sum()) / thick / p["Lk"], float(len(bondings(sim)["bond"]))))
    wall = time.perf_counter() - t0
    a = np.array(rows)
    wear = detached(sim, anchors)
    return dict(t=a[:, 0], slip=a[:, 1], mu_drive=a[:, 2], mu_contacts=a[:, 3], contact_length=a[:, 4],
                bonded=a[:, 5], wear=wear, energy=sim.energy_balance(), digest=digest(sim), p=p, sim=sim,
                speed=sim.n * sim.state.step / wall)


def _faces(sim, c):
    """The face areas (m^2) of the contacts ``c`` (:func:`dem.fracture.touching`): a bond's S, a
    broad-phase contact's S_ij."""
    from dem.contacts import CC_ST
    from dem.model import BC_ST

    out = np.zeros(len(c["i"]))
    kb = c["kind"] == 0
    if kb.any():
        key = sim.packing.bi.astype(np.int64) * sim.n + sim.packing.bj
        ii, jj = np.minimum(c["i"][kb], c["j"][kb]), np.maximum(c["i"][kb], c["j"][kb])
        b = np.searchsorted(key, ii * sim.n + jj)
        out[kb] = sim.model.bcon[b, BC_ST]
    kc = ~kb
    if kc.any():
        pr = sim.state.cpair
        key = pr[:, 0] * sim.n + pr[:, 1]
        k = np.searchsorted(key, c["i"][kc] * sim.n + c["j"][kc])
        out[kc] = sim.broad.bundle.con[k, CC_ST]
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
    plain, _ = friction_pair_scene(n_lam, kind, dict(p or {}, V=1e-9), contacts="bonds")
    ref = Simulation(plain)
    ref.advance(100)
    out = []
    for s_ in (sim, ref):
        t0 = time.perf_counter()
        s_.advance(steps)
        out.append(s_.n * steps / (time.perf_counter() - t0))
    return out[1] / out[0], out[0], out[1]


if __name__ == "__main__":  # python -m benchmarks.friction_pair [n_lam]: the three profiles, then the speed
    import json
    import sys

    n = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
    res = {}
    for kind in ("flat", "sine", "self-affine"):
        r = friction_pair_run(n, kind)
        sel = r["slip"] > 0.3 * r["slip"].max()
        e = r["energy"]
        res[kind] = dict(mu_drive_mean=float(r["mu_drive"][sel].mean()), mu_drive_min=float(r["mu_drive"][sel].min()),
                         mu_drive_max=float(r["mu_drive"][sel].max()),
                         mu_contacts_mean=float(r["mu_contacts"][sel].mean()),
                         contact_length_mean=float(r["contact_length"][sel].mean()),
                         detached=len(r["wear"]), detached_elements=int(r["wear"].sum()),
                         broken=int((r["sim"].state.brk[:, 0] >= 0).sum()),
                         energy_residual=e["residual"] / e["external"], elements=r["sim"].n, speed=r["speed"])
        print(kind, json.dumps(res[kind]), flush=True)
    ratio, a, b = speed_ratio(n)
    print(json.dumps(dict(ratio=ratio, pair_speed=a, plain_speed=b)))
