"""DEM extremes through the pipeline: each runs with its ledger closed and no undefined value
in its outputs, or stops with a diagnosis (InstabilityError, exit 3), or is refused before
any compute (CaseError, exit 2) naming the key, the value and the allowed range.

Measured values quoted in the comments are closure_relative of the same tiny runs on the
development machine (deterministic there); stability_support.py explains the tolerances.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from coupling import cli
from coupling.case import resolve_case
from coupling.case.errors import CaseError
from dem.errors import InstabilityError

from stability_support import audit, closure_tolerance, same_restitution, tiny_case


ALL = ["dem", "thermal", "acoustic"]
SHORT_HEAT = {"duration": 600.0, "time_step": 60.0}


def assert_closed(result, fraction=0.5):
    e = result.energy
    assert float(e.input_work) > 0
    closure = float(e.closure_relative)
    assert abs(closure) <= closure_tolerance(fraction), closure
    assert result.manifest["status"] == "ok"


def step_warning(result) -> bool:
    return any("Rayleigh" in w and "steps" in w for w in result.manifest["case"]["warnings"])


# ------------------------------------------------------------------------------ time step

def test_time_step_half_rayleigh_all_physics(run):
    # the fast preset's own step; thermal and acoustic too, so every output file is audited
    r = run(tiny_case("dt0.5", case={"physics": ALL}, thermal=SHORT_HEAT))
    assert_closed(r, 0.5)  # measured 2.4e-3
    assert not step_warning(r)
    assert {p.name for p in r.directory.glob("*.nc")} >= {"dem.nc", "energy.nc", "thermal.nc", "acoustic.nc"}
    assert audit(r.directory, ALL) == []


def test_time_step_one_rayleigh_runs_closed_with_a_warning(run):
    r = run(tiny_case("dt1", dem={"time_step_fraction": 1.0}))
    assert_closed(r, 1.0)  # measured 1.1e-2 (tolerance 2e-2)
    # softened steel at 1 t_R: 3.6 steps per 1 m/s contact, fewer than the 4.1 that e = 0.92 needs
    assert step_warning(r)
    assert audit(r.directory) == []


CASE_TOML = """
[case]
name = "refused"
physics = ["dem"]
fidelity = "fast"
[particles]
material = "steel_304"
diameter = 2.0e-3
count = 60
[container]
material = "pmma"
inner_diameter = 14.0e-3
inner_height = 12.0e-3
[drive]
frequency = 100.0
gamma = 3.0
transient_periods = 1
analysis_periods = 2
"""


def refused(tmp_path, capsys, *overrides):
    path = tmp_path / "refused.toml"
    path.write_text(CASE_TOML)
    out = tmp_path / "out"
    argv = ["run", str(path), "--out", str(out)]
    for o in overrides:
        argv += ["--set", o]
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert rc == cli.EXIT_BAD_CASE, err
    assert not out.exists()  # refused before any compute
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_time_step_one_and_a_half_rayleigh_is_refused(tmp_path, capsys):
    line = refused(tmp_path, capsys, "dem.time_step_fraction=1.5")
    assert "dem.time_step_fraction = 1.5" in line and "(0, 1]" in line and "Rayleigh" in line
    # the same step given in seconds names dem.time_step and the range in Rayleigh times
    with pytest.raises(CaseError) as info:
        resolve_case(tiny_case("x", dem={"time_step": 1.6e-5}))
    assert info.value.key == "dem.time_step"
    assert "1.6e-05" in str(info.value) and "(0, 1]" in str(info.value) and "t_R" in str(info.value)


def test_dashpot_instability_stops_with_a_diagnosis(run, tmp_path):
    # e = 0.1 at the hard bound, 1 m/s impacts (20 Hz, Γ 6): the dashpot's explicit update
    # pumps energy in (docs/stability.md); the run must stop, not write NaN
    case = tiny_case("boom", drive={"frequency": 20.0, "gamma": 6.0}, dem={"time_step_fraction": 1.0},
                     interactions=same_restitution(0.1))
    with pytest.raises(InstabilityError) as info:
        run(case)
    msg = str(info.value)
    assert ("non-finite state of particle" in msg or "left the container" in msg) and "t = " in msg, msg
    assert "time step" in msg and info.value.time > 0
    out = tmp_path / "boom"
    m = json.loads((out / "manifest.json").read_text())
    assert m["status"] == "unstable" and m["diagnosis"] == msg
    assert not (out / "energy.nc").exists()
    assert audit(out) in ([], [f"no .nc files in {out}"])  # a partial dem.nc, if any, is finite


# ------------------------------------------------------------------------------ open top

def test_balls_thrown_out_of_an_open_cup_stop_the_run_with_exit_3(tmp_path, capsys):
    # 20 Hz, Γ 10, no lid: balls fly several centimetres above a 12 mm cup. The side wall is an
    # infinitely tall tube in the DEM, so the run used to carry on, book no input work once the
    # bed was airborne (closure NaN) and exit 0
    path = tmp_path / "thrown.toml"
    path.write_text(CASE_TOML.replace('name = "refused"', 'name = "thrown"'))
    out = tmp_path / "out"
    rc = cli.main(["run", str(path), "--out", str(out), "--set", "container.lid=false",
                   "--set", "drive.frequency=20.0", "--set", "drive.gamma=10.0", "--set", "dem.settle_time=0.1"])
    err = capsys.readouterr().err
    assert rc == cli.EXIT_UNSTABLE, err
    line, = [x for x in err.splitlines() if x.startswith("unstable: ")]
    # how many, where, and the drive, not the time step, as the cause
    assert " of 60 particles left the open top" in line and "above the rim" in line, line
    assert "A ω = 0.779 m/s" in line and "close the lid" in line and "time step" not in line, line
    manifest = json.loads((out / "thrown" / "manifest.json").read_text())
    assert manifest["status"] == "unstable" and "left the open top" in manifest["diagnosis"]


def test_an_open_cup_whose_balls_stay_near_the_rim_runs(run):
    # 100 Hz, Γ 10, no lid: the balls hop (the highest about 1 mm over the rim, measured) within
    # the 12.7 mm that (A ω)²/2g + 2A + 5 d allows: no escape, and the books close
    r = run(tiny_case("hop", container={"lid": False}, drive={"gamma": 10.0}))
    assert_closed(r)
    assert audit(r.directory) == []


def open_cup(gravity=9.79, frequency=20.0, gamma=10.0, lid=False, n=2):
    """A Simulation of n balls in an open 14 x 12 mm cup (nothing stepped) and its escape height."""
    from dem.model import Container, Drive, Elastic, Friction, build_model
    from dem.simulation import Simulation
    steel, pmma = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37)
    fr = Friction(0.92, 0.3, 0.01)
    omega = 2 * np.pi * frequency
    amplitude = gamma * 9.79 / omega**2
    model = build_model(np.full(n, 1e-3), steel, pmma, fr, fr, Container(7e-3, 12e-3, lid),
                        Drive(frequency, amplitude), 1e-7, gravity=gravity, stiffness_scale=0.01)
    x = np.array([[0.0, 0.0, 1e-3 + 2.1e-3 * k] for k in range(n)])
    return Simulation(model, x), model


def check_at(sim, heights, vz=0.0):
    x = np.zeros((len(heights), 3))
    x[:, 2] = heights
    v = np.zeros_like(x)
    v[:, 2] = vz
    sim._check(SimpleNamespace(time=0.0, container_z=0.0, x=x, v=v))  # the Sample fields the checks read


def test_escape_height_is_the_free_flight_apex_above_the_rim():
    sim, model = open_cup()
    d = model.drive
    reach = 12e-3 + 2 * d.amplitude + 5 * 2e-3 + (d.amplitude * d.omega) ** 2 / (2 * 9.79)
    assert sim.escape_height() == pytest.approx(reach, rel=1e-12)
    check_at(sim, [1e-3, reach - 1e-4], vz=2.0)  # flying high but within reach: no escape
    with pytest.raises(InstabilityError) as info:
        check_at(sim, [1e-3, reach + 1e-4], vz=-0.1)  # beyond it: gone, even on the way down
    assert "1 of 2 particles left the open top" in str(info.value)
    assert f"{reach - 12e-3:.3g} m" in str(info.value)
    # a closed cup has no open top (a ball through the lid is a tunnelling, diagnosed as one)
    closed, _ = open_cup(lid=True)
    check_at(closed, [1e-3, 11e-3])
    with pytest.raises(InstabilityError) as info:
        check_at(closed, [1e-3, 13.5e-3])
    assert "1 of 2 particles left the container (1 through the lid)" in str(info.value)
    assert "time step" in str(info.value)


def test_without_gravity_a_ball_above_the_rim_has_escaped_only_on_its_way_out():
    sim, _ = open_cup(gravity=0.0)
    reach = sim.escape_height()
    assert np.isfinite(reach)
    check_at(sim, [1e-3, reach + 1e-3], vz=-0.01)  # coming back
    with pytest.raises(InstabilityError):
        check_at(sim, [1e-3, reach + 1e-3], vz=0.01)  # nothing will ever bring it back


def test_a_still_open_container_is_not_checked_for_escapes():
    # the settle runs without drive and without lid, from a lattice that may start above the rim
    still, _ = open_cup(gamma=0.0)
    check_at(still, [1e-3, 0.5], vz=1.0)


def test_the_escape_check_leaves_the_trajectory_bit_identical():
    # the checks only read the samples: an open cup sampled with and without them steps the same
    def final(skip_checks):
        sim, _ = open_cup(frequency=100.0, gamma=3.0, n=6)
        if skip_checks:
            sim._check = lambda s: None
        sim.run(3000, record_every=50, on_sample=lambda s: None)
        return sim.sample().x

    assert np.array_equal(final(False), final(True))


# ------------------------------------------------------------------------------ drive

def test_gamma_0_1_closes_on_the_work_moved(run):
    r = run(tiny_case("g0.1", drive={"gamma": 0.1}))
    e = r.energy
    # the bed rides with the container: net work is a tiny part of the work moved each period
    # (7e-11 J of 3.8e-7 J), so closure_relative (-0.12) measures nothing; the throughput does
    assert abs(float(e.input_work)) < 1e-3 * float(e.input_work_throughput)
    assert abs(float(e.closure_relative_throughput)) <= 1e-3  # measured 2.2e-5
    assert audit(r.directory) == []


def test_gamma_10(run):
    r = run(tiny_case("g10", drive={"gamma": 10.0}))
    assert_closed(r)  # measured 2.4e-3
    assert audit(r.directory) == []


def test_5_hz_with_a_15_mm_stroke(run):
    # one period of 0.2 s is 37 000 steps already; a stroke of 15 mm (Γ 1.5) and 0.47 m/s
    drive = {"frequency": 5.0, "amplitude": 15e-3, "transient_periods": 0, "analysis_periods": 1}
    case = tiny_case("f5", drive=drive)
    del case["drive"]["gamma"]
    r = run(case)
    assert_closed(r)  # measured 2.5e-3
    assert audit(r.directory) == []


def test_300_hz_with_a_micrometre_stroke(run):
    r = run(tiny_case("f300", drive={"frequency": 300.0}))
    assert r.manifest["case"]["drive"]["amplitude"] < 1e-5  # Γ 3 at 300 Hz: 8.3 µm
    assert_closed(r)  # measured 7.9e-4
    assert audit(r.directory) == []


# ------------------------------------------------------------------------------ contacts

@pytest.mark.parametrize("e", [0.1, 0.99])
def test_restitution_extremes(run, e):
    r = run(tiny_case(f"e{e}", interactions=same_restitution(e)))
    assert_closed(r)  # measured 1.2e-3 (0.1), 2.2e-3 (0.99)
    # e = 0.1 needs 27 steps per 1 m/s contact for a rebound within 5 %; 0.5 t_R gives 7
    assert step_warning(r) == (e == 0.1)
    assert audit(r.directory) == []


@pytest.mark.parametrize("mu", [0.0, 1.0])
def test_friction_extremes(run, mu):
    pairs = {"steel_304/steel_304": {"sliding_friction": mu}, "steel_304/pmma": {"sliding_friction": mu}}
    r = run(tiny_case(f"mu{mu}", interactions=pairs))
    assert_closed(r)  # measured 3.5e-3 (0), 6.9e-4 (1)
    if mu == 0.0:
        assert float(r.energy.dissipation.sel(mechanism="sliding").sum()) == 0.0
    assert audit(r.directory) == []


def test_stiffness_times_ten(run):
    # the fast preset's 0.01 x 10; t_R and so dt shrink by sqrt(10)
    r = run(tiny_case("stiff", dem={"stiffness_scale": 0.1}))
    assert_closed(r)  # measured 1.2e-3
    assert audit(r.directory) == []


# ------------------------------------------------------------------------------ beds

def test_one_millimetre_balls(run):
    r = run(tiny_case("d1", particles={"diameter": 1.0e-3, "count": 200}))
    assert_closed(r)  # measured 1.2e-3
    assert audit(r.directory) == []


def test_five_millimetre_balls(run):
    r = run(tiny_case("d5", particles={"diameter": 5.0e-3, "count": 4},
                      container={"inner_diameter": 20.0e-3, "inner_height": 20.0e-3}))
    assert_closed(r)  # measured 5.2e-5
    assert audit(r.directory) == []


def test_zero_gravity(run):
    case = tiny_case("g0", dem={"gravity": 0.0})
    del case["drive"]["gamma"]  # Γ = A ω²/g is infinite: the stroke is given instead
    case["drive"]["amplitude"] = 1e-4
    r = run(case)
    assert_closed(r)  # measured 1.0e-3
    assert audit(r.directory) == []


def test_single_particle_all_physics(run):
    r = run(tiny_case("one", case={"physics": ALL}, particles={"count": 1}, thermal=SHORT_HEAT))
    assert r.manifest["dem"]["particles"] == 1
    assert_closed(r)  # measured 7.2e-5
    assert audit(r.directory, ALL) == []


def test_a_ball_the_container_never_touches(run):
    # zero gravity and a 1 µm stroke: the ball floats where it was placed, so there is no input
    # work, no heat and no sound; the books are exactly zero and every share is undefined
    case = tiny_case("untouched", case={"physics": ALL}, particles={"count": 1}, dem={"gravity": 0.0},
                     thermal=SHORT_HEAT)
    del case["drive"]["gamma"]
    case["drive"]["amplitude"] = 1e-6
    r = run(case)
    e = r.energy
    assert float(e.input_work) == 0.0 and float(e.closure_residual) == 0.0
    assert float(e.dissipation.sum()) == 0.0
    # no input work: no distribution, and energy.nc says why
    assert "input work 0 J ≤ 0" in e.attrs["share_reason"] and np.isnan(e.share.values).all()
    assert audit(r.directory, ALL, no_work=True) == []


def test_empty_container_is_refused_and_the_engine_runs_empty(tmp_path, capsys):
    line = refused(tmp_path, capsys, "particles.count=0")
    assert "particles.count = 0" in line and "[1, " in line
    # the engine itself takes an empty container: it moves, books nothing and stays finite
    from dem.model import Container, Drive, Elastic, Friction, build_model
    from dem.simulation import Simulation
    steel, pmma = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37)
    fr = Friction(0.92, 0.3, 0.01)
    model = build_model(np.zeros(0), steel, pmma, fr, fr, Container(7e-3, 12e-3), Drive(100.0, 1e-4), 1e-6)
    sim = Simulation(model, np.zeros((0, 3)))
    samples = []
    sim.run(2000, record_every=100, on_sample=samples.append)
    assert len(samples) == 20 and sim.time == pytest.approx(2e-3)
    for s in samples:
        assert s.kinetic_translational == 0.0 and s.elastic == 0.0 and s.pp_contacts == 0
        assert np.all(s.ledger == 0.0) and np.all(s.bed_force == 0.0)
        assert np.isfinite([s.container_z, s.container_v, s.container_a]).all()
