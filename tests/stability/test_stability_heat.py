"""Heat-stage time steps from 1 s to 3600 s: the implicit (BDF2) solver stays bounded, keeps
its books and, even with one step for a whole hour, stays near a fine-step answer."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from stability_support import audit, tiny_case


HEAT = ["dem", "thermal"]


def heated(run, name, time_step, duration):
    r = run(tiny_case(name, case={"physics": HEAT}, thermal={"time_step": time_step, "duration": duration}))
    th = xr.load_dataset(r.directory / "thermal.nc")
    return r, th


def check_bounded(r, th):
    e = r.energy
    generated = float(e.heat_generated)
    assert generated > 0
    # the thermal network's books close to rounding at any step (measured ~1e-14 J of 0.3 J)
    assert abs(float(e.heat_budget_residual)) <= 1e-8 * generated
    assert 0.0 < float(e.heat_stored) <= generated
    t_inf = r.manifest["case"]["thermal"]["ambient_temperature"]
    temps = np.concatenate([th.particle_temperature_final.values, th.container_temperature_final.values])
    # heat only enters: nothing may end below the room (a BDF2 undershoot at a long step would)
    assert temps.min() >= t_inf - 1e-3
    assert audit(r.directory, HEAT) == []


def test_heat_step_of_one_second(run):
    r, th = heated(run, "heat1", 1.0, 600.0)
    check_bounded(r, th)
    ref, _ = heated(run, "heat1_ref", 10.0, 600.0)
    # second order: 1 s and 10 s steps agree to far better than the model's own accuracy
    assert float(r.energy.heat_stored) == pytest.approx(float(ref.energy.heat_stored), rel=1e-3)


def test_heat_step_of_one_hour(run):
    r, th = heated(run, "heat3600", 3600.0, 3600.0)
    check_bounded(r, th)
    ref, _ = heated(run, "heat3600_ref", 60.0, 3600.0)
    # one step for the hour (the PMMA wall relaxes in ~230 s): measured +1.1 % on the heat stored
    assert float(r.energy.heat_stored) == pytest.approx(float(ref.energy.heat_stored), rel=0.03)


HEAT_TOML = """
[case]
name = "heat_nan"
seed = 3
physics = ["dem", "thermal"]
fidelity = "fast"
[particles]
material = "steel_304"
diameter = 2.0e-3
count = 60
[container]
material = "pmma"
inner_diameter = 14.0e-3
inner_height = 12.0e-3
wall_thickness = 3.0e-3
[drive]
frequency = 100.0
gamma = 3.0
transient_periods = 1
analysis_periods = 2
[dem]
settle_time = 0.1
[thermal]
duration = 600.0
time_step = 60.0
"""


def test_a_diverging_heat_stage_exits_3_with_one_line(tmp_path, capsys, monkeypatch):
    # a NaN in the heat solver (here planted after its third step) is an instability of the
    # run, like a DEM blow-up: exit 3 and one line that says when, not a traceback
    from coupling import cli
    from thermal.solver import ThermalSolver

    real_step = ThermalSolver.step

    def poisoned(self, dt):
        real_step(self, dt)
        if self.time > 150.0:
            self.theta[0] = np.nan

    monkeypatch.setattr(ThermalSolver, "step", poisoned)
    path = tmp_path / "heat_nan.toml"
    path.write_text(HEAT_TOML)
    rc = cli.main(["-q", "run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == cli.EXIT_UNSTABLE, err
    assert "Traceback" not in err
    line, = [x for x in err.splitlines() if x.startswith("unstable: ")]
    assert "heat solver: non-finite temperature at t = 180 s (step 3)" in line, line
