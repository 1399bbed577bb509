"""acoustic.nc's narrow-band wall force (coupling.stages.sound_narrowband) on a ball held on a
shaken bottom, whose force is known: m (g - A ω² sin ωt), a mean and one line at the drive."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from coupling.stages.dem import build
from coupling.stages.sound import SoundRecorder, acoustic_dataset
from dem.simulation import Simulation

sys.path.insert(0, str(Path(__file__).parent))
from test_sound import shaken_ball_case  # noqa: E402

PERIODS = 4


@pytest.fixture(scope="module")
def held():
    """Four drive periods of the held ball at full stiffness (contact resonance far above 100 Hz)."""
    case = shaken_ball_case(1.0)
    dt = 1.0e-6
    model, _ = build(case, dt)
    sim = Simulation(model, np.array([[0.0, 0.0, 1.0e-3]]))
    sim.run(int(round(0.01 / dt)))  # one period: the landing rings down
    rec = SoundRecorder(case, dt)
    window = PERIODS / case.drive.frequency
    sim.run(int(round(window / dt)), force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    return case, rec, acoustic_dataset(case, rec, window, {})


def test_the_drive_line_and_the_weight_have_their_levels(held):
    case, rec, ds = held
    lv = ds.wall_force_level.sel(wall="bottom")
    f = ds.narrowband_frequency.values
    fd = case.drive.frequency
    weight = case.particle_material.density * 4 / 3 * math.pi * 1e-9 * case.dem.gravity
    # bins of f/n over n whole periods (the record is one force sample short of them)
    assert lv.attrs["resolution"] == pytest.approx(fd / PERIODS, rel=1e-3)
    assert lv.attrs["units"] == "dB" and lv.attrs["reference"] == "1 N"
    k = int(np.argmax(lv.values[1:])) + 1
    assert f[k] == pytest.approx(fd, rel=1e-3) and k == PERIODS
    # the line: amplitude m A ω² = Γ m g (measured 0.0075 dB off; the DC bin 1e-8 dB)
    assert lv.values[k] == pytest.approx(10 * math.log10((case.drive.gamma * weight) ** 2 / 2), abs=0.02)
    assert lv.values[0] == pytest.approx(20 * math.log10(weight), abs=1e-3)
    # Parseval: the bins kept (to 50 harmonics) hold the record's mean square within 1 %, and
    # that is the mean square of m (g - A ω² sin ωt)
    rms = float(ds.wall_force_rms.sel(wall="bottom"))
    assert (10 ** (lv.values / 10)).sum() == pytest.approx(rms**2, rel=0.01)
    assert rms**2 == pytest.approx(weight**2 * (1 + case.drive.gamma**2 / 2), rel=1e-3)
    # nothing touched the side: no level, rather than a level of minus infinity
    assert np.isnan(ds.wall_force_level.sel(wall="side").values).all()
    assert float(ds.wall_force_rms.sel(wall="side")) == 0.0


def test_the_narrow_band_is_written_as_cf(held, tmp_path):
    from cf_rules import file_problems
    from coupling.output.files import write_dataset
    _, _, ds = held
    write_dataset(ds, tmp_path / "acoustic.nc")
    assert file_problems(tmp_path / "acoustic.nc") == []
    assert ds.narrowband_frequency.attrs["units"] == "Hz" and "long_name" in ds.narrowband_frequency.attrs
    # and the report draws it under the one-third-octave and band panels
    from PIL import Image
    from coupling.report.figures import spectra_figure
    with Image.open(spectra_figure(ds, tmp_path / "sound_spectra.png")) as im:
        w, h = im.size
    assert h > 0.6 * w  # two rows of panels, not one
