"""demfem.coupling: field transfer and error metrics between the DEM and the FEM.

This is the only package that combines ``dem`` and ``fem`` results (it never needs to import
them: it works on their result objects and arrays).

* :func:`fem_to_dem` — FEM stress/displacement at DEM centres (outside points handled explicitly);
* :func:`dem_to_fem` — least-squares projection of DEM per-element values onto P1 or P0;
* :func:`compare`, :func:`surface_layers` — metrics per component, mean stress and intensity,
  whole body and interior (excluding k surface layers);
* :func:`initiation_factor` — the load factor at which a fracture criterion is first met in an
  elastic FEM solution, at given points (the DEM's first-layer bond contact points);
* :mod:`coupling.analytic` — closed-form fields (Lame, Kirsch, circular inclusion).
"""
from . import analytic
from .initiation import Initiation, check_homogeneous, initiation_factor, initiation_from_stress
from .metrics import COMPONENTS, compare, intensity, mean_stress, polar, surface_layers
from .transfer import TriMesh, dem_to_fem, evaluate_p0, evaluate_p1, fem_to_dem, p1_mesh

__all__ = ["analytic", "COMPONENTS", "compare", "intensity", "mean_stress", "polar", "surface_layers",
           "Initiation", "check_homogeneous", "initiation_factor", "initiation_from_stress",
           "TriMesh", "dem_to_fem", "evaluate_p0", "evaluate_p1", "fem_to_dem", "p1_mesh"]
