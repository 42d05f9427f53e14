"""dem.contact_shape = "cells" (issue 14, the friction pair): square cells that touch over the overlap of
their faces. A cell slid along a row of cells keeps the row's normal stiffness; bad input names the
field; old checkpoints load as discs. The friction pair itself: tests/test_friction_pair.py."""
import numpy as np
import pytest

from benchmarks import friction_pair as FPM
from dem import kernels as K
from dem.contacts import Contacts
from dem.state import CF_CELL, CF_COLS, CS_CODE, CS_COLS, CS_PHI, CT_APART, State
from scene import SceneError
from scene.support import require


@pytest.mark.parametrize("cells", [True, False])
def test_cell_slid_along_a_row_keeps_its_normal_force(cells):
    """One cell (side d) pressed by an overlap g onto a row of cells, moved along the row by a
    twentieth of d at a time: with cells the summed normal force is a g d t at every position (to
    1e-12) and acts straight down; discs (the check fails) lose the contact between the row's
    centres and the force varies by more than 50 %."""
    d, g, a, t = 1e-3, 1e-6, 1e12, 1.0
    row = np.arange(-3, 4) * d
    kin = np.zeros((len(row) + 1, 5))
    kin[:-1, 0] = row
    kin[-1, 1] = d - g  # (the cell above, pressed by g)
    top = len(row)
    pair = np.column_stack([np.arange(len(row)), np.full(len(row), top)]).astype(np.int64)
    c = len(pair)
    con = np.column_stack([np.full(c, a), np.full(c, d), np.full(c, d * t), np.full(c, 0.5 * d),
                           np.full(c, 0.5 * d), np.zeros(c), np.full(c, 1.0 / d)])
    ctab = np.zeros((1, CF_COLS))
    ctab[0, CF_CELL] = float(cells)
    fy = []
    for x in np.linspace(-0.5 * d, 0.5 * d, 21):
        kin[-1, 0] = x
        cst = np.zeros((c, CS_COLS))
        ct = Contacts(pair, np.zeros(c, np.int32), con, cst, ctab, np.zeros((len(kin), 6)), np.zeros(4), 1.0)
        K.contacts(kin, ct, 0.5, False)
        fy.append(ct.fc[top, 1])
        if cells:
            assert abs(ct.fc[top, 0]) < 1e-12 * a * g * d * t  # (no friction here: straight down)
            assert np.sum(cst[:, CS_PHI]) == pytest.approx(1.0, abs=1e-12)  # (w - s and s of the face)
    fy = np.array(fy)
    if cells:
        np.testing.assert_allclose(fy, a * g * d * t, rtol=1e-12)
    else:
        assert fy.max() - fy.min() > 0.5 * a * g * d * t


@pytest.mark.parametrize("change, field", [
    (dict(packing="hex"), "dem.contact_shape"),
    (dict(contact_shape="boxes"), "dem.contact_shape"),
])
def test_bad_contact_shape_names_the_field(change, field):
    spec, _ = FPM.friction_pair_spec(0.5, "flat")
    spec["dem"].update(change)
    from scene import scene_from_dict

    with pytest.raises(SceneError) as e:
        require(scene_from_dict(spec), "dem")
    assert e.value.path == field


def test_cells_need_fracture():
    from scene import scene_from_dict

    spec, _ = FPM.friction_pair_spec(0.5, "flat", contacts="bonds")
    spec["physics"]["fracture"] = False
    with pytest.raises(SceneError) as e:
        require(scene_from_dict(spec), "dem")
    assert e.value.path == "dem.contact_shape" and "fracture" in str(e.value)


def test_old_contact_state_loads_as_discs(tmp_path):
    """A checkpoint written before the face fraction (cst with 4 columns) loads with CS_PHI = 1."""
    z = {"kin": np.zeros((2, 5)), "vel": np.zeros((2, 4)), "s": np.zeros((2, 4)), "f": np.zeros((2, 2)),
         "m_prev": np.zeros(2), "dm": np.zeros(2), "bst": np.zeros((1, 3)), "bf": np.zeros((1, 4)),
         "H_prev": np.eye(2), "status": np.zeros(1, np.int8), "cpair": np.array([[0, 1]]),
         "cst": np.array([[-1.0, 2.0, 1.0, 3.0]]),
         **{k: np.zeros(2) for k in ("ep", "Mi", "mt", "sint_tr", "szz_pl")}, "E_free": np.zeros(3)}
    State(**z).save(tmp_path / "c.npz")
    back, _ = State.load(tmp_path / "c.npz")
    assert back.cst.shape == (1, CS_COLS) and back.cst[0].tolist() == [-1.0, 2.0, 1.0, 3.0, 1.0]
    assert CT_APART == 0 and CS_CODE == 2
