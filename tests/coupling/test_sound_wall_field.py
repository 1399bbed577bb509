"""acoustic.wall_field = "calibrate" (coupling.stages.sound_wall_field): the key's checks, the octave
factor, and that the calibration scales the modal wall path and is cached. The calibration's accuracy
is measured by bench/wall_radiation.py (docs/wall_radiation.md); here the grid is coarse."""

import numpy as np
import pytest

from coupling.case.errors import CaseError
from coupling.stages import sound_wall_field as W
from coupling.stages.sound import SoundRecorder, acoustic_dataset
from coupling.stages.sound_modal import modal_wall_spectra

from test_sound import impact_case

CONTAINER = (24.0e-3, 12.0e-3, 3.0e-3)  # 26 modes below 20 kHz (tests/coupling/test_sound_modal.py)
MODAL = (("f_max", 1.0e6), ("segment", 2.0e-4), ("wall_model", "modal"))


def test_wall_field_key_is_checked_before_any_compute():
    with pytest.raises(CaseError, match="acoustic.wall_field") as err:
        impact_case(lid=True, container=CONTAINER, acoustic=(("wall_model", "plate"), ("wall_field", "calibrate")))
    assert "wall_model" in str(err.value)
    with pytest.raises(CaseError, match="acoustic.wall_field") as err:
        impact_case(lid=False, container=CONTAINER, acoustic=MODAL + (("wall_field", "calibrate"),))
    assert "lid" in str(err.value)
    with pytest.raises(CaseError, match="acoustic.wall_field"):
        impact_case(lid=True, container=CONTAINER, acoustic=MODAL + (("wall_field", "maybe"),))
    assert impact_case(lid=True, container=CONTAINER, acoustic=MODAL).acoustic.wall_field == "off"


def test_octave_factor():
    cal = W.WallFieldCalibration(np.array([0.5, 0.7, 1.5, 1.0, np.nan]), np.ones(5), np.ones(5), 10, 1.0)
    f = np.array([100.0, 1000.0, 2000.0, 4000.0, 8000.0, 15000.0, 25000.0])
    np.testing.assert_array_equal(cal.factor(f), [0.5, 0.5, 0.7, 1.5, 1.0, 1.0, 1.0])


def test_calibration_scales_the_modal_wall_path_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("GRAINDAMP_CACHE", str(tmp_path))
    monkeypatch.setattr(W, "PPW", 2.5)  # 6.9 mm cells: the plumbing, not the accuracy
    on = impact_case(lid=True, container=CONTAINER, acoustic=MODAL + (("wall_field", "calibrate"),))
    rec_on = SoundRecorder(on, 1e-6)
    cal = rec_on.wall_calibration
    assert not cal.from_cache
    # the octaves to 4 kHz (11 points per wavelength and more) radiated, and the field answered
    assert np.all(cal.analytic_energy[:3] > 0) and np.all(np.isfinite(cal.ratio[:3]) & (cal.ratio[:3] > 0))
    forces = np.zeros((rec_on.plan.segment_samples, rec_on.patches.count))
    forces[3, ::7] = np.random.default_rng(0).normal(size=forces[3, ::7].size)
    rec_on.add_wall_segment(forces, rec_on.plan.segment_samples * rec_on.plan.dt)
    rec_on.flush()
    got = rec_on.wall_spectra("modal")
    plain = modal_wall_spectra(rec_on.modal, rec_on.plates, rec_on.medium)  # what wall_field = off reports
    assert plain.sum() > 0
    np.testing.assert_allclose(got, plain * cal.factor(rec_on.freq)[None, :], rtol=1e-12)
    ds = acoustic_dataset(on, rec_on, 1e-3, {})  # acoustic.nc records what scaled the wall path
    np.testing.assert_array_equal(ds["wall_field_ratio"].values, cal.ratio)
    assert ds["wall_octave_edges"].attrs["units"] == "Hz"
    again = W.wall_field_calibration(on, rec_on.patches)
    assert again.from_cache and np.array_equal(again.ratio, cal.ratio, equal_nan=True)


def test_a_case_without_the_calibration_keeps_its_identity():
    """Checkpoints and recorded runs from before the key resume: off leaves the identity as it was."""
    off = impact_case(lid=True, container=CONTAINER, acoustic=MODAL)
    on = impact_case(lid=True, container=CONTAINER, acoustic=MODAL + (("wall_field", "calibrate"),))
    assert "wall_field" not in off.identity()["acoustic"]
    assert on.identity()["acoustic"]["wall_field"] == "calibrate"
