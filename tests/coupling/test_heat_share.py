"""The heat stage's sources, thermal share, time constant and outer boundaries
(coupling.stages.heat, case keys thermal.boundary/bottom/side/top/contact_conductance/
shaker_temperature).

Exact answers computed here: the heat generated is (input power − radiated sound) × duration;
a cup insulated on every face under a lid keeps every joule (share 1 to the budget residual);
a lumped cup (bed and PMMA at k = 1e6 W/(m K), so one temperature) on the shaker table with the
other faces insulated stores Q(t) = C P/G (1 − e^{−t/τ}), G = h_c A_bottom, τ = C/G.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import curve_fit

from coupling.case import resolve_case
from coupling.case.errors import CaseError
from coupling.stages.heat import heat_sources, run_heat
from tests.coupling.test_heat_stage import T_INF, case_dict, lattice, moving_window, window

REPO = Path(__file__).resolve().parents[2]
CONDUCTIVE = {"steel_304": {"thermal_conductivity": 1.0e6}, "pmma": {"thermal_conductivity": 1.0e6}}


def make_case(count, thermal=None, **kw):
    d = case_dict(count, **kw)
    d["thermal"].update(thermal or {})
    return resolve_case(d, Path("."))


def books(res):
    return {k: v[1] for k, v in res.energy.items()}


# ------------------------------------------------------------------- sources and share

def test_generated_heat_is_the_dissipated_work_and_the_share_at_most_one():
    """A steady window (the booking sums to input − sound): scale 1, and the heat generated is
    (P_in − P_sound) × duration to rounding. A relaxing window that booked twice that: the
    same heat generated, scale ½."""
    base = moving_window()
    sound = 0.03
    steady = window(base.positions, times=base.times, power=base.particle_power, wall=base.wall_power,
                    sound=sound)
    res = run_heat(make_case(steady.n), steady)
    e = books(res)
    assert e["heat_source_scale"] == pytest.approx(1.0, rel=1e-14)
    dissipated = (steady.input_power - sound) * 600.0
    assert e["heat_generated"] == pytest.approx(dissipated, rel=1e-14)
    assert e["heat_source_power"] == pytest.approx(steady.input_power - sound, rel=1e-14)
    assert e["heat_input_energy"] == pytest.approx(steady.input_power * 600.0, rel=1e-14)
    assert 0.0 < e["thermal_share"] <= 1.0
    assert e["thermal_share"] == pytest.approx(e["heat_stored"] / e["heat_generated"], rel=1e-14)
    assert res.energy["thermal_share"][2]["reason"] == ""
    relaxing = window(base.positions, times=base.times, power=2 * base.particle_power,
                      wall=2 * base.wall_power, input_power=steady.input_power, sound=sound)
    e2 = books(run_heat(make_case(steady.n), relaxing))
    assert e2["heat_source_scale"] == pytest.approx(0.5, rel=1e-14)
    assert e2["heat_booked_power"] == pytest.approx(2 * e["heat_booked_power"], rel=1e-14)
    assert e2["heat_generated"] == pytest.approx(dissipated, rel=1e-14)


@pytest.mark.parametrize("input_power, sound, why", [
    (0.0, 0.0, "input power"), (-0.2, 0.0, "input power"), (0.05, 0.05, "radiated sound")])
def test_no_dissipated_work_means_no_sources_nan_shares_and_a_reason(input_power, sound, why):
    win = window(lattice(), k=3, power=2e-3, input_power=input_power, sound=sound)
    src = heat_sources(win)
    assert why in src.reason and math.isnan(src.scale) and src.total == 0.0
    res = run_heat(make_case(win.n), win)
    e = books(res)
    assert e["heat_generated"] == 0.0 and e["heat_stored"] == 0.0
    assert math.isnan(e["thermal_share"]) and math.isnan(e["heat_source_scale"])
    # the paper's ratios divide by the input energy: undefined without one, else 0
    for name in ("alpha_h_paper", "alpha_h_budget"):
        assert math.isnan(e[name]) if input_power <= 0 else e[name] == 0.0, name
    assert why in res.energy["thermal_share"][2]["reason"]
    assert why in res.attrs["thermal_share_reason"]
    np.testing.assert_array_equal(res.final_particle_temperature, T_INF)


def test_insulated_everywhere_the_share_is_one_to_the_budget_residual():
    win = moving_window()
    res = run_heat(make_case(win.n, {"boundary": "insulated"}), win)
    e = books(res)
    assert e["heat_convected"] == e["heat_radiated"] == e["heat_conducted"] == 0.0
    assert abs(e["thermal_share"] - 1.0) <= abs(e["heat_budget_residual"]) / e["heat_generated"] + 1e-12
    assert abs(e["heat_budget_residual"]) <= 1e-8 * e["heat_generated"]
    assert e["thermal_time_constant"] == math.inf
    assert res.attrs["boundary_bottom"] == res.attrs["boundary_side"] == "insulated"


# ------------------------------------------------------------------- shaker bottom, time constant

@pytest.fixture(scope="module")
def on_shaker():
    """The lumped cup on the table (h_c = 100 W/(m² K)), side and lid insulated, 1 W for 1200 s
    ≈ 5 τ at Δt = 10 s."""
    win = window(lattice(layers=3, overlap=1e-6), k=4, power=1.0 / 63)
    case = make_case(win.n, {"boundary": "insulated", "bottom": "shaker", "contact_conductance": 100.0},
                     materials=CONDUCTIVE, duration=1200.0)
    return run_heat(case, win)


def test_shaker_bottom_follows_the_lumped_exponential(on_shaker):
    """τ ≈ 240 s. Q(t) within 2e-3 of C P/G (measured 9.4e-4: the backward-Euler start-up step
    of BDF2 at Δt = τ/24), the share (C/(G t))(1 − e^{−t/τ}) and the bottom's rise within 2e-3
    (measured 3.8e-5, 1.1e-5), and the table took the rest."""
    res = on_shaker
    e = books(res)
    m = res.model
    area = m.container.face_area("outer_bottom")
    g = 100.0 * area
    c = res.attrs["heat_capacity_total_J_K"]
    assert c == pytest.approx(m.bed_heat_capacity + m.container.heat_capacity_total + m.air.capacity,
                              rel=1e-12)
    tau = c / g
    assert e["thermal_time_constant"] == pytest.approx(tau, rel=1e-12)
    p = e["heat_source_power"]
    assert p == pytest.approx(1.0, rel=1e-12)
    t = res.thermal.time.values
    q = res.thermal.heat_stored.values
    np.testing.assert_allclose(q, c * p / g * (1 - np.exp(-t / tau)), rtol=0, atol=2e-3 * c * p / g)
    share = c / (g * t[-1]) * (1 - math.exp(-t[-1] / tau))
    assert e["thermal_share"] == pytest.approx(share, rel=2e-3)
    # to the direct solver's residual on the stiff k = 1e6 model (measured 2e-9)
    assert e["heat_conducted"] == pytest.approx(e["heat_generated"] - e["heat_stored"], rel=1e-8)
    # near the end the bottom is P/G (1 − e^{−t/τ}) above the table
    rise = float(res.thermal.outer_surface_temperature_mean[-1]) - T_INF
    assert rise == pytest.approx(p / g * (1 - math.exp(-t[-1] / tau)), rel=2e-3)


def test_time_constant_matches_a_fit_of_the_rise(on_shaker):
    """A fit Q∞ (1 − e^{−t/τ_fit}) to the stored heat finds τ within 1 % (measured 1.2e-3)."""
    res = on_shaker
    t, q = res.thermal.time.values, res.thermal.heat_stored.values
    (_, tau_fit), _ = curve_fit(lambda x, a, b: a * (1 - np.exp(-x / b)), t, q, p0=(q[-1], t[-1] / 3))
    assert tau_fit == pytest.approx(books(res)["thermal_time_constant"], rel=0.01)


def test_time_constant_on_steel_and_pmma_is_the_surface_time_scale():
    """Real steel and PMMA in room air, 0.1 W for 4800 s: τ = C/G (measured 360 s) is the time
    scale of the surface-limited rise, which the bed's thermometers follow (a fit of the probes'
    mean rise: measured +1.7 %; within 10 %). The stored heat's fit is slower (measured +44 %):
    the bed's weak links to the wall (it ends 30 K above the room) add a slow part that C/G,
    which counts only the outer conductance, leaves out."""
    win = window(lattice(layers=3, overlap=1e-6), k=4, power=0.1 / 63)
    res = run_heat(make_case(win.n, duration=4800.0), win)
    tau = books(res)["thermal_time_constant"]
    t = res.thermal.time.values
    probes = res.thermal.probe_temperature.values.mean(axis=1) - T_INF
    f = lambda x, a, b: a * (1 - np.exp(-x / b))
    (_, tau_probes), _ = curve_fit(f, t, probes, p0=(probes[-1], t[-1] / 10))
    (_, tau_stored), _ = curve_fit(f, t, res.thermal.heat_stored.values, p0=(1.0, t[-1] / 10))
    assert t[-1] > 10 * tau
    assert tau_probes == pytest.approx(tau, rel=0.10)
    assert tau_stored > 1.2 * tau


# ------------------------------------------------------------------- case keys

@pytest.mark.parametrize("thermal, key", [
    ({"bottom": "shaker"}, "thermal.contact_conductance"),
    ({"bottom": "shaker", "contact_conductance": 0.0}, "thermal.contact_conductance"),
    ({"bottom": "shaker", "contact_conductance": 1e7}, "thermal.contact_conductance"),
    ({"bottom": "shaker", "contact_conductance": 50.0, "shaker_temperature": -3.0}, "thermal.shaker_temperature"),
    ({"side": "shaker"}, "thermal.side"),
    ({"top": "open"}, "thermal.top"),
    ({"boundary": "insulate"}, "thermal.boundary"),
    ({"bottom": 1}, "thermal.bottom"),
])
def test_bad_boundary_values_name_the_key(thermal, key):
    with pytest.raises(CaseError) as err:
        make_case(63, thermal)
    assert str(err.value).startswith(key)


def test_boundary_defaults_and_overrides():
    th = make_case(63).thermal
    assert (th.bottom, th.side, th.top, th.contact_conductance) == ("room", "room", "room", None)
    th = make_case(63, {"boundary": "insulated", "top": "room", "bottom": "shaker",
                        "contact_conductance": 250.0}).thermal
    assert (th.bottom, th.side, th.top) == ("shaker", "insulated", "room")
    assert th.contact_conductance == 250.0 and th.shaker_temperature == T_INF
    case = make_case(63, {"contact_conductance": 250.0})
    assert case.thermal.contact_conductance is None and "unused" in case.warnings[-1]


def test_check_exits_2_naming_the_contact_conductance():
    proc = subprocess.run([sys.executable, "-m", "coupling.cli", "check", "cases/quickstart.toml",
                           "--set", 'thermal.bottom="shaker"', "--set", "thermal.contact_conductance=-5"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: thermal.contact_conductance") and "-5" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_check_prints_the_outer_faces():
    proc = subprocess.run([sys.executable, "-m", "coupling.cli", "check", "cases/quickstart.toml",
                           "--set", 'thermal.boundary="insulated"', "--set", 'thermal.bottom="shaker"',
                           "--set", "thermal.contact_conductance=500"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "outer faces: bottom shaker (h_c 500 W/(m² K), table 293.15 K), side insulated, top insulated" \
        in proc.stdout
