"""demfem.scene: the one language both solvers read (SI units throughout: m, Pa, kg, s)."""
from .errors import SceneError
from .fracture import (
                       CRIT_DP,
                       CRIT_HMH,
                       CRIT_MC,
                       HMH,
                       Criterion,
                       DruckerPrager,
                       Fracture,
                       Friction,
                       Interface,
                       MohrCoulomb,
                       RateStateFriction,
                       Weibull,
                       make_fracture,
                       make_friction,
                       make_interface,
)
from .geometry import (
                       Annulus,
                       Arc,
                       Disc,
                       PeriodicCell,
                       PlateWithHole,
                       Polygon,
                       Rectangle,
                       Region,
                       Segment,
                       Shape,
                       make_shape,
)
from .loading import BoundaryCondition, LoadingProgramme, make_bc
from .material import (
                       Hardening,
                       LinearHardening,
                       Material,
                       PowerHardening,
                       TableHardening,
                       VoceHardening,
                       make_hardening,
                       material,
)
from .scene import Scene, load_scene, scene_from_dict
from .settings import DemSettings, FemSettings, Physics

__all__ = [
    "SceneError", "Annulus", "Arc", "Disc", "PeriodicCell", "PlateWithHole", "Polygon", "Rectangle",
    "Region", "Segment", "Shape", "make_shape", "BoundaryCondition", "LoadingProgramme", "make_bc",
    "Hardening", "LinearHardening", "Material", "PowerHardening", "TableHardening", "VoceHardening",
    "make_hardening", "material", "Scene", "load_scene", "scene_from_dict", "DemSettings",
    "FemSettings", "Physics", "CRIT_HMH", "CRIT_DP", "CRIT_MC", "Criterion", "HMH", "DruckerPrager",
    "MohrCoulomb", "Weibull", "Fracture", "Friction", "RateStateFriction", "Interface", "make_fracture",
    "make_friction", "make_interface",
]
