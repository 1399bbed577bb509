"""The virtual impedance head on DEM runs (PHYSICS §4): small beds, a few periods."""

import numpy as np
import pytest

from coupling.case import resolve_case
from coupling.pipeline import run_case


def bed(gamma, periods=4, samples=50, name="vr", frequency=100.0):
    return {
        "case": {"name": name, "seed": 5, "physics": ["dem"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 120},
        "container": {"material": "pmma", "inner_diameter": 14.0e-3, "inner_height": 20.0e-3,
                      "wall_thickness": 3.0e-3, "lid": True},
        "drive": {"frequency": frequency, "gamma": gamma, "transient_periods": 2, "analysis_periods": periods},
        "dem": {"settle_time": 0.1, "time_step_fraction": 0.2, "record_rate": samples * frequency},
    }


@pytest.fixture(scope="module")
def solid(tmp_path_factory):
    return run_case(resolve_case(bed(0.5, name="solid", frequency=25.0)), tmp_path_factory.mktemp("solid"),
                    progress=False)


def test_solid_like_bed_moves_as_one_mass(solid):
    e = solid.energy
    case = resolve_case(bed(0.5, frequency=25.0))
    m_bed = case.particles.total_mass
    # Γ < 1: the bed never leaves the bottom and rides with the container as one mass, so the
    # dynamic mass is container + bed. The bed sits on its contact springs: below their
    # resonance f0 it weighs m / (1 - (f/f0)^2). With the fast preset's 100x softened contacts
    # f0 is a few hundred Hz (measured: +3.4 % of the total at 100 Hz), so drive at 25 Hz,
    # where (f/f0)^2 is well under 1 %
    assert float(e.dynamic_mass) == pytest.approx(case.container.mass + m_bed, rel=0.01)
    # and almost no power flows: the loss factor is near zero
    assert abs(float(e.loss_factor)) < 0.02


def test_eq15_agrees_with_the_ledger_on_a_fluidised_bed(tmp_path):
    r = run_case(resolve_case(bed(3.0, periods=4, samples=200, name="gas")), tmp_path, progress=False)
    e = r.energy
    # eq. 15 from the record-interval mean force (sinc-corrected) against the ledger's exact
    # per-step work: what remains is the aliasing of impact harmonics near the sampling
    # rate, 1e-3 at 200 samples per period
    assert float(e.input_power_eq15) == pytest.approx(float(e.input_power), rel=1e-3)


def test_solid_like_bed_is_labelled_solid_like(solid):
    from coupling.analysis.states import classify, state_metrics
    m = state_metrics(solid.dem, solid.energy, resolve_case(bed(0.5, frequency=25.0)))
    # Γ < 1: never out of contact with the bottom, agitation far below the drive's scale
    assert m["flight_fraction"] == 0.0
    assert m["temperature_ratio"] < 0.01
    assert classify(m) == "solid-like"
