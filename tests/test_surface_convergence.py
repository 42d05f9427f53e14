"""Issue 12, acceptance 2 (quick form): the Lame cylinder's surface layers and whole body against the
closed form at 15 and 30 elements across the wall (nu = 0.3, plane strain), DEM with the
boundary-fitted hex lattice and the closed surface; and the same check on the present default
(hex lattice, bonded surface), which it must reject. The full study (both plane states,
nu in {-0.5, 0.3, 0.45}, 15/30/60 across) is ``python -m benchmarks.surface_convergence``."""
import math

import pytest

from benchmarks.surface_convergence import ACCEPT_ACROSS, CEILINGS, MIN_RATE, run

COARSE = 15
FINE = 60


def acceptance_misses(coarse, fine):
    """Acceptance 2 on two runs (``fine`` at ACCEPT_ACROSS): ``{what: measured}`` for every miss of
    the layer-0 / layer-1 / whole-body ceilings and of the whole-body rate from coarse to fine."""
    out = {k: fine[k] for k, lim in CEILINGS.items() if not fine[k] <= lim}
    q = whole_rate(coarse, fine)
    if not q >= MIN_RATE:
        out["whole.rate"] = q
    return out


def whole_rate(coarse, fine):
    return math.log(coarse["whole.tensor_l2"] / fine["whole.tensor_l2"]) / math.log(fine["across"] / coarse["across"])


@pytest.fixture(scope="module")
def fitted():
    return {n: run(n, 0.3, "strain", "hex-fitted", "closed") for n in (COARSE, ACCEPT_ACROSS)}


@pytest.fixture(scope="module")
def bonded():
    return {n: run(n, 0.3, "strain", "hex", "bonded") for n in (COARSE, ACCEPT_ACROSS)}


@pytest.mark.parametrize("key", sorted(CEILINGS))
def test_fitted_closed_error_below_ceiling(fitted, key):
    r = fitted[ACCEPT_ACROSS]
    assert r["across"] == ACCEPT_ACROSS and r["elements"] > 1000
    assert r[key] <= CEILINGS[key], f"{key} = {r[key]:.4f} at {ACCEPT_ACROSS} across (ceiling {CEILINGS[key]})"


def test_fitted_closed_whole_body_rate(fitted):
    q = whole_rate(fitted[COARSE], fitted[ACCEPT_ACROSS])
    assert q >= MIN_RATE, f"whole-body rate {COARSE}->{ACCEPT_ACROSS} across = {q:.3f}"


def test_fitted_closed_passes_the_whole_check(fitted):
    assert acceptance_misses(fitted[COARSE], fitted[ACCEPT_ACROSS]) == {}


def test_fitted_closed_whole_body_rate_30_to_60(fitted):
    """Acceptance 2's rate from 30 to 60 across (one 9640-element run, about 8 s on one thread)."""
    fine = run(FINE, 0.3, "strain", "hex-fitted", "closed")
    q = whole_rate(fitted[ACCEPT_ACROSS], fine)
    assert q >= MIN_RATE, f"whole-body rate {ACCEPT_ACROSS}->{FINE} across = {q:.3f}"


def test_bonded_hex_fails_the_check(bonded):
    """The present default (formula (5) over the bonds, staircase hex surface) misses acceptance 2:
    the check can fail. Its surface layer is far off (layer 0 is the miss the issue reports)."""
    miss = acceptance_misses(bonded[COARSE], bonded[ACCEPT_ACROSS])
    assert "layer0.tensor_l2" in miss, miss
    assert miss["layer0.tensor_l2"] > 2 * CEILINGS["layer0.tensor_l2"], miss
