"""The whole-run cost estimate (coupling.case.run_cost) follows the laws it states, and check prints it.

How far it is from measured runs is bench/cost_estimate.py's business (docs/cost_estimate.md):
timing on a shared machine has no place in a test.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from coupling.case import load_case
from coupling.case import run_cost as rc
from coupling.case.formulas import dem_cost, field_size
from coupling.cli import format_case

CASES = Path(__file__).resolve().parents[2] / "cases"


def _case(*overrides):
    return load_case(CASES / "quickstart.toml", ["drive.transient_periods=2", "drive.analysis_periods=3", *overrides])


def test_stages_follow_the_physics_a_case_runs():
    dem_only = rc.run_cost(_case('case.physics=["dem"]'))
    assert set(dem_only) == {"dem", "write", "total"}
    d = dem_cost(_case('case.physics=["dem"]'))
    assert dem_only["dem"] == (d["estimated_seconds_shaken"], d["estimated_seconds"])
    assert dem_only["total"][0] == pytest.approx(dem_only["dem"][0] + dem_only["write"])
    full = rc.run_cost(_case())
    assert {"sound", "heat"} <= set(full)
    assert full["total"][1] == pytest.approx(full["dem"][1] + full["sound"] + full["heat"] + full["write"])


def test_field_sound_costs_cells_times_steps_times_windows():
    one = _case('acoustic.method="field"', "acoustic.field_windows=1")
    two = _case('acoustic.method="field"', "acoustic.field_windows=2")
    n, nt = field_size(one)
    kwave = rc.FIELD_S_PER_CELL_STEP * n**3 * nt
    assert rc.run_cost(two)["sound"] - rc.run_cost(one)["sound"] == pytest.approx(kwave, rel=1e-12)
    analytic = rc.run_cost(_case('acoustic.method="analytic"'))["sound"]
    assert rc.run_cost(one)["sound"] == pytest.approx(analytic + kwave, rel=1e-12)


def test_heat_scales_with_its_steps_and_grows_with_the_bed():
    base = rc.run_cost(_case("thermal.duration=7200.0"))["heat"]
    assert rc.run_cost(_case("thermal.duration=3600.0"))["heat"] == pytest.approx(base / 2, rel=1e-12)
    small = rc.run_cost(_case("particles.count=10"))["heat"]
    assert small == pytest.approx(720 * (rc.HEAT_FIXED_S_PER_STEP + rc.HEAT_S_PER_STEP_17K * (10 / 17048) ** 2))
    assert rc.run_cost(_case("particles.count=8000"))["heat"] > base > small


def test_check_prints_the_whole_run():
    text = format_case(_case())
    line = next(x for x in text.splitlines() if "whole run" in x)
    assert "sound ≈" in line and "heat ≈" in line and "writing ≈" in line and "docs/cost_estimate.md" in line


@pytest.mark.parametrize("overrides", [(), ('acoustic.method="field"',), ("thermal.ambient_temperature=330", 'acoustic.method="field"'),
                                       ("dem.stiffness_scale=0.01", 'acoustic.method="field"')])
def test_estimated_sound_step_is_the_one_the_run_takes(overrides):
    # the estimate and the recorder share sound_sample_every; they part only if their DEM step does
    from coupling.case import run_time_step
    from coupling.case.formulas import sound_step
    from coupling.stages.sound import sample_plan
    case = _case(*overrides)
    dt, _, _ = run_time_step(case.drive.frequency, case.dem.record_rate, case.dem.time_step)
    assert sound_step(case) == pytest.approx(sample_plan(case, dt).dt, rel=1e-12)


def test_wall_calibration_adds_its_k_wave_run_to_the_sound_stage():
    plain = _case('acoustic.wall_model="modal"')
    calibrated = _case('acoustic.wall_model="modal"', 'acoustic.wall_field="calibrate"')
    from coupling.stages.sound_wall_field import calibration_grid
    _, grid, samples = calibration_grid(calibrated)
    assert grid.nt == 2 * samples
    extra = rc.run_cost(calibrated)["sound"] - rc.run_cost(plain)["sound"]
    assert extra == pytest.approx(rc.WALL_FIELD_S_PER_CELL_STEP * grid.n**3 * grid.nt, rel=1e-12)
