"""Physics switches and solver settings (the ``[physics]``, ``[dem]`` and ``[fem]`` tables).

Each settings class lists its fields with defaults; ``from_dict`` rejects unknown keys and bad
values with the key path. Solver-specific sections live here so that one scene file drives both
solvers.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from .errors import SceneError, check_choice, check_int, check_number


@dataclass(frozen=True)
class Physics:
    plane: str = "strain"        # "strain" | "stress"
    thickness: float = 1.0       # m (out-of-plane size of the 2D body)
    plasticity: str = "auto"     # "auto" (on iff a material has a yield stress) | "off"
    fracture: bool = False       # bond breaking and contacts (DEM; the FEM ignores them)
    gravity: tuple = (0.0, 0.0)  # body force per unit mass [gx, gy], m/s^2

    def __post_init__(self):
        if not isinstance(self.fracture, bool):
            raise SceneError(f"expected true or false, got {self.fracture!r}", "physics.fracture")
        object.__setattr__(self, "gravity", check_pair(self.gravity, "physics.gravity"))


def check_pair(value, path: str) -> tuple[float, float]:
    """A vector [x, y] of two finite numbers as a tuple of floats; errors name ``path``."""
    if isinstance(value, str) or not isinstance(value, (list, tuple)) or len(value) != 2:
        raise SceneError(f"expected a vector of two numbers [x, y], got {value!r}", path)
    return (check_number(value[0], f"{path}[0]"), check_number(value[1], f"{path}[1]"))


@dataclass(frozen=True)
class DemSettings:
    packing: str = "hex"           # "hex" | "square" | "random" | "hex-fitted" | "square-fitted"
    spacing: float = 0.0           # element size d, m (0: 1/40 of the smaller bbox side)
    dispersion: float = 0.2        # random packing: relative spread of element sizes
    seed: int = 0                  # random packing seed
    model: str = "many-body"       # "many-body" | "pair-wise" (classical baseline, volume term off)
    mean_stress: str = "stable"    # "stable" (same-step volumetric) | "lagged" (the paper's)
    surface: str = "bonded"        # "bonded" (the paper's (5) over bonds) | "closed" (dem.surface, issue 12)
    contact_damping: float = 0.0   # unlinked pairs in contact: viscous damping of their normal motion, fraction
                                   # of the pair's critical damping (0 to 1; fracture scenes)
    contacts: str = "bonds"        # "bonds" (only pairs bonded at the start touch) | "all" (also pairs never
                                   # bonded: a broad phase, dem.contacts; fracture scenes) | "granular" ("all",
                                   # and every bond starts broken: a packing of loose grains)
    contact_shape: str = "discs"   # "discs" | "cells" (square packings: unlinked pairs and the broad phase's
                                   # contacts touch as the elements' square cells, dem.contacts; fracture scenes)
    skin: float = 0.3              # broad phase: the list's skin, fraction of the smallest element size
    shear_ratio: float = -1.0      # pair-wise only: ks/kn (< 0: from nu via the hex formula)
    dt: float = 0.0                # s; 0: automatic (dt_safety * critical step)
    dt_safety: float = 0.8         # fraction of the critical step (which accounts for local damping)
    force_dt: bool = False         # accept a user dt above the critical estimate
    damping: str = "local"         # "local" (Cundall non-viscous) | "viscous" | "none"
    damping_coefficient: float = 0.7   # local: 0..1; viscous: fraction of critical of the lowest mode
    settle: bool = True            # after the programme, hold until equilibrium
    equilibrium_tol: float = 1e-5  # unbalanced-force ratio defining equilibrium
    max_settle_time: float = 0.0   # s; 0: 5x the programme duration
    output_interval: float = 0.0   # s of simulated time between VTU frames; 0: first and last only
    checkpoint_interval: int = 0   # steps between checkpoints; 0: only at the end


@dataclass(frozen=True)
class FemSettings:
    order: int = 2                 # 1 (P1) | 2 (P2)
    mesh_size: float = 0.0         # m; 0: 1/20 of the smaller bbox side
    refine: int = 0                # uniform refinements after meshing
    mesh_file: str = ""            # optional Gmsh .msh (physical groups name regions and parts)
    increments: int = 10           # load increments per programme segment (plastic scenes)
    newton_rtol: float = 1e-10
    newton_atol: float = 1e-12
    max_iterations: int = 25
    max_cuts: int = 8              # step cuttings allowed on divergence
    linear_solver: str = "auto"    # "auto" | "cholmod" | "superlu" | "spsolve"
    arc_segments: int = 64         # curved boundaries: at least this many boundary edges per full circle


_RULES = {
    "plane": dict(choices={"strain", "stress"}),
    "thickness": dict(lo=0.0),
    "plasticity": dict(choices={"auto", "off"}),
    "packing": dict(choices={"hex", "square", "random", "hex-fitted", "square-fitted"}),
    "spacing": dict(lo=0.0, lo_open=False),
    "dispersion": dict(lo=0.0, hi=0.9, lo_open=False, hi_open=False),
    "seed": dict(int=True, lo=0),
    "model": dict(choices={"many-body", "pair-wise"}),
    "mean_stress": dict(choices={"stable", "lagged"}),
    "surface": dict(choices={"bonded", "closed"}),
    "contact_damping": dict(lo=0.0, lo_open=False, hi=1.0, hi_open=False),
    "contacts": dict(choices={"bonds", "all", "granular"}),
    "contact_shape": dict(choices={"discs", "cells"}),
    "skin": dict(lo=0.0, hi=2.0, hi_open=False),
    "shear_ratio": dict(),
    "dt": dict(lo=0.0, lo_open=False),
    "dt_safety": dict(lo=0.0, hi=2.0, hi_open=False),
    "damping": dict(choices={"local", "viscous", "none"}),
    "damping_coefficient": dict(lo=0.0, lo_open=False, hi=1.0, hi_open=False),
    "equilibrium_tol": dict(lo=0.0),
    "max_settle_time": dict(lo=0.0, lo_open=False),
    "output_interval": dict(lo=0.0, lo_open=False),
    "checkpoint_interval": dict(int=True, lo=0),
    "order": dict(int=True, lo=1, hi=2),
    "mesh_size": dict(lo=0.0, lo_open=False),
    "refine": dict(int=True, lo=0, hi=8),
    "increments": dict(int=True, lo=1),
    "newton_rtol": dict(lo=0.0),
    "newton_atol": dict(lo=0.0),
    "max_iterations": dict(int=True, lo=1),
    "max_cuts": dict(int=True, lo=0),
    "linear_solver": dict(choices={"auto", "cholmod", "superlu", "spsolve"}),
    "arc_segments": dict(int=True, lo=4),
}


def settings_from_dict(cls, spec: dict | None, path: str):
    """Build settings ``cls`` from a table, validating every key against ``_RULES``."""
    spec = dict(spec or {})
    names = {f.name: f for f in fields(cls)}
    args = {}
    for key, val in spec.items():
        p = f"{path}.{key}"
        if key not in names:
            raise SceneError(f"unknown key; allowed: {sorted(names)}", p)
        default = names[key].default
        rule = dict(_RULES.get(key, {}))
        if "choices" in rule:
            args[key] = check_choice(val, p, rule["choices"])
        elif isinstance(default, tuple):
            args[key] = check_pair(val, p)
        elif isinstance(default, bool):
            if not isinstance(val, bool):
                raise SceneError(f"expected true or false, got {val!r}", p)
            args[key] = val
        elif isinstance(default, str):
            if not isinstance(val, str):
                raise SceneError(f"expected a string, got {val!r}", p)
            args[key] = val
        elif rule.pop("int", False) or isinstance(default, int):
            args[key] = check_int(val, p, lo=rule.get("lo"), hi=rule.get("hi"))
        else:
            args[key] = check_number(val, p, **rule)
    return cls(**args)
