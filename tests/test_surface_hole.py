"""Surface elements at a hole and next to an inclusion's interface, DEM vs FEM (issue 12, acceptance 3, 5).

Kirsch: the verify suite's quarter plate (10 R wide) at R/d = 12, the FEM at h = 0.05 m (P2; its hoop
stress at the DEM centres moves by < 0.5 % against h = 0.025 m, measured), uniaxial (``ty = S`` on 'top')
and pure-shear (plus ``tx = -S`` on 'right') far fields. Inclusion: ``inclusion_scene("quick", ...)``
(R/d = 10, FEM h = 0.05 m; the FEM stress of the element holding each DEM centre, which keeps the jump at the
interface that the nodal projection smears). The study with all packings is ``python -m benchmarks.surface_hole``; these
are its cases for hex-fitted / closed (the accepted treatment) and hex / bonded (the paper's, which fails).
"""
from functools import lru_cache

import pytest

from benchmarks.surface_hole import inclusion_metrics, kirsch_metrics

ACCEPT = 0.05
FEM_H = 0.05


@lru_cache(maxsize=None)
def kirsch(far, packing, surface):
    return kirsch_metrics(far, packing, surface, rd=12, mesh_size=FEM_H)


@lru_cache(maxsize=None)
def inclusion(contrast, packing, surface):
    return inclusion_metrics(contrast, packing, surface, size="quick")


def hoop_ok(m):
    """Acceptance 3a: every hole surface element's hoop stress within 5 % of the FEM at its centre."""
    return m["hoop_max"] <= ACCEPT


def scf_ok(m, p="scf"):
    """Acceptance 3b, the SCF read from the surface elements, two readings (both two-sided):
    the largest DEM hoop stress over them against the FEM's at the same centres, and that reading
    carried to r = R with the Kirsch radial profile against the FEM's SCF at the hole edge (the
    finite-width value of this very plate: finite width and height). ``p="cscf"``: the
    compressive peak (pure shear)."""
    return (abs(m[f"{p}_dem"] / m[f"{p}_fem_centres"] - 1) <= ACCEPT
            and abs(m[f"{p}_kx"] / m[f"{p}_fem"] - 1) <= ACCEPT)


def bands_ok(m):
    """Acceptance 5: the tensor error of each of the two layers on each side of the interface <= 5 %."""
    return all(m[f"{b}.tensor_l2"] <= ACCEPT for b in ("in2", "in1", "out1", "out2"))


@pytest.mark.parametrize("far", ["uniaxial", "shear"])
def test_hole_hoop_stress_fitted_closed(far):
    m = kirsch(far, "hex-fitted", "closed")
    assert m["hole_elements"] >= 15
    assert hoop_ok(m), m["hoop_max"]


@pytest.mark.parametrize("far", ["uniaxial", "shear"])
def test_hole_hoop_stress_mean_fitted_closed(far):
    """The weaker reading that both far fields meet: the mean over the hole's surface elements."""
    m = kirsch(far, "hex-fitted", "closed")
    assert m["hoop_mean"] <= ACCEPT, m["hoop_mean"]


@pytest.mark.parametrize("far", ["uniaxial", "shear"])
def test_hole_scf_from_surface_elements_fitted_closed(far):
    m = kirsch(far, "hex-fitted", "closed")
    assert scf_ok(m), (m["scf_dem"], m["scf_fem_centres"], m["scf_kx"], m["scf_fem"])


def test_hole_compressive_scf_shear_fitted_closed():
    m = kirsch("shear", "hex-fitted", "closed")
    assert scf_ok(m, "cscf"), (m["cscf_dem"], m["cscf_fem_centres"], m["cscf_kx"], m["cscf_fem"])


def test_hole_scf_uniaxial_against_heywood():
    """The literal reading: the largest DEM hoop stress over the surface elements / S against
    Heywood's finite-width SCF (a long strip; this square plate's FEM edge value is 6.7 % above it)."""
    m = kirsch("uniaxial", "hex-fitted", "closed")
    assert abs(m["scf_err_ref"]) <= ACCEPT, m["scf_err_ref"]


@pytest.mark.parametrize("far", ["uniaxial", "shear"])
def test_hole_checks_fail_with_bonded_hex(far):
    """The paper's bonded surface on the hex staircase misses both checks."""
    m = kirsch(far, "hex", "bonded")
    assert not hoop_ok(m), m["hoop_max"]
    assert not scf_ok(m), (m["scf_dem"], m["scf_fem_centres"], m["scf_kx"], m["scf_fem"])


#: measured, in2/in1/out1/out2: stiff 0.99/1.94/3.36/1.18 %, soft 0.91/1.43/4.73/1.87 % (the fitted
#: lattice's junctions of the interface with the symmetry edges, :func:`dem.packing.fitted_lattice`;
#: before them: stiff 1.64/4.54/6.61/1.48 %, soft 1.32/3.83/10.86/1.52 %, the surface row's cell on each
#: symmetry edge straddling the interface)
@pytest.mark.parametrize("contrast", ["stiff", "soft"])
def test_inclusion_interface_layers_fitted_closed(contrast):
    """Acceptance 5: the whole interface, the elements where it meets the symmetry edges included."""
    m = inclusion(contrast, "hex-fitted", "closed")
    assert min(m[f"{b}.n"] for b in ("in2", "in1", "out1", "out2")) >= 10
    assert bands_ok(m), {b: m[f"{b}.tensor_l2"] for b in ("in2", "in1", "out1", "out2")}


#: measured, symmetry-edge elements left out, in2/in1/out1/out2: stiff 0.83/1.44/3.42/0.85 %, soft
#: 0.76/1.12/4.55/1.10 % (before the junctions: stiff 1.16/3.93/4.07/0.91 %, soft 1.03/3.72/4.68/1.23 %;
#: before the own-material fit: stiff 3.86/12.36/9.69/1.94 %, soft 1.57/6.58/9.83/1.72 %, against the
#: same FEM stress)
@pytest.mark.parametrize("contrast", ["stiff", "soft"])
def test_inclusion_interface_layers_off_symmetry_edges_fitted_closed(contrast):
    """The same bands without the elements on the symmetry edges (surface layer 0)."""
    m = inclusion(contrast, "hex-fitted", "closed")
    errs = {b: m[f"{b}.off_surface.tensor_l2"] for b in ("in2", "in1", "out1", "out2")}
    assert max(errs.values()) <= ACCEPT, errs


@pytest.mark.parametrize("contrast", ["stiff", "soft"])
def test_inclusion_check_fails_with_bonded_hex(contrast):
    m = inclusion(contrast, "hex", "bonded")
    assert not bands_ok(m), {b: m[f"{b}.tensor_l2"] for b in ("in2", "in1", "out1", "out2")}
