""""auto" drive periods on small DEM beds: a relaxing bed ends not steady and says why, a
shaken bed ends steady and converged within its caps, with the verdict in energy.nc."""

import sys
from pathlib import Path

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from test_pipeline import small_case  # noqa: E402

from coupling.case import resolve_case
from coupling.pipeline import run_case


def case(name, gamma, drive, convergence):
    # 0.5 t_R: the step at which the thresholds of coupling.analysis.steady were measured
    c = small_case(name, time_step_fraction=0.5)
    c["drive"].update(gamma=gamma, **drive)
    c["convergence"] = convergence
    return resolve_case(c)


def test_a_relaxing_bed_at_the_transient_cap_ends_not_steady_with_the_reason(tmp_path, caplog):
    """60 balls just poured, Γ = 1: the bed still compacts (its stored energy falls by tens of
    per cent of the input work over the tested blocks), so an auto transient capped at the
    fewest periods a block test needs (33) ends not steady, and the run says so once."""
    c = case("relaxing", 1.0, {"transient_periods": "auto", "analysis_periods": 8},
             {"max_transient_periods": 33})
    r = run_case(c, tmp_path, progress=False)
    e = r.energy
    assert int(e.steady) == 0 and int(e.transient_periods) == 33 and int(e.analysis_periods) == 8
    reason = str(e.steady_reason.values)
    assert "transient not over after 33 periods" in reason
    assert "raise convergence.max_transient_periods to about 66" in reason
    assert e.steady.attrs["flag_meanings"] == "not_steady steady"
    lines = [m for m in caplog.messages if "steady = 0" in m]
    assert len(lines) == 1 and "\n" not in lines[0]


def test_a_shaken_bed_with_auto_windows_ends_steady_and_converged_within_its_caps(tmp_path):
    """Γ = 3: the measured bed is steady after about 13 periods; at a 10 % tolerance the
    window stops after 8 or more whole blocks, and energy.nc's books are those of that window."""
    c = case("shaken", 3.0, {"transient_periods": "auto", "analysis_periods": "auto"},
             {"tolerance": 0.1, "max_transient_periods": 40, "max_analysis_periods": 40})
    r = run_case(c, tmp_path, progress=False)
    e = r.energy
    assert int(e.steady) == 1 and int(e.converged) == 1, str(e.steady_reason.values)
    assert str(e.steady_reason.values) == ""
    t, n, m = int(e.transient_periods), int(e.analysis_periods), int(e.response_period_multiple)
    assert 9 <= t < 40 and 8 <= n < 40 and n % m == 0
    d = xr.load_dataset(r.directory / "dem.nc")
    # the window is n whole periods: its first and last samples are n periods apart
    assert abs(float(d.time[-1] - d.time[0]) * c.drive.frequency - n) < 1e-6
    assert abs(float(e.closure_relative)) < 5e-3
    # a steady window has a distribution: its rows sum to 1, collision and the springs' row lie
    # in [0, 1], and other (stored change + closure) is 0 within its 95 % half-width
    assert e.attrs["share_reason"] == ""
    share, hw = e.share.to_series(), e.share_half_width.to_series()
    defined = share.dropna()
    assert set(defined.index) >= {"collision", "spring_exchange", "other"}
    assert abs(defined.sum() - 1.0) < 1e-12
    for form in ("collision", "spring_exchange"):
        assert 0.0 <= share[form] <= 1.0, form
    # measured here: other 0.038 ± 0.036 (the window's stored energy fell by 3.8 % of the supply
    # over 15 periods, within the transient test's 5 %). The half-width takes the stored energy's
    # swings as telescoping (coupling.analysis.intervals, balance_interval); it was ± 0.100 when
    # they were batched as independent. One window is one draw: other lies within twice its
    # 95 % half-width (about 4 standard errors), and a bias of the books would break that.
    assert abs(share["other"]) <= max(2 * hw["other"], abs(float(e.closure_relative))) and 0 < hw["other"] < 0.2


def test_the_window_recorder_thins_evenly_when_the_window_length_is_not_known():
    """An auto window's snapshots: 20 to 40 of them, evenly spaced, whatever the length; the
    heat books still span the whole window."""
    from types import SimpleNamespace

    import numpy as np

    from coupling.record.window import WindowRecorder
    for total in (7, 100, 1001, 5000):
        r = WindowRecorder(None, count=20)
        for k in range(total):
            r(SimpleNamespace(time=float(k), x=np.zeros((2, 3)), container_z=0.0,
                              heat_particle=np.full(2, float(k)), heat_wall=np.zeros((2, 3))))
        times = np.array(r.times)
        assert min(total, 20) <= times.size < 40
        assert times[0] == 0.0 and np.all(np.diff(times) == r.every)
        assert r.first[0] == 0.0 and r.last[0] == total - 1


def test_an_auto_window_records_what_a_fixed_window_of_its_length_records(tmp_path):
    """The step that closes each auto period opens the next: the samples and the force
    samples the sound stage gets must be those of a fixed window of the same length, bit
    for bit (dem.nc and acoustic.nc), and so must the books."""
    auto = case("auto_window", 3.0, {"transient_periods": 2, "analysis_periods": "auto"},
                {"tolerance": 0.1, "max_analysis_periods": 40})
    auto = auto.with_overrides(['case.physics=["dem", "acoustic"]'])
    a = run_case(auto, tmp_path, progress=False)
    n = int(a.energy.analysis_periods)
    assert int(a.energy.converged) == 1 and 8 <= n < 40
    fixed = auto.with_overrides([f"drive.analysis_periods={n}", "case.name=fixed_window"])
    b = run_case(fixed, tmp_path, progress=False)
    for name in ("dem.nc", "acoustic.nc"):
        x, y = (xr.load_dataset(r.directory / name) for r in (a, b))
        assert set(x.data_vars) == set(y.data_vars)
        for v in x.data_vars:
            assert (x[v].values == y[v].values).all() or (x[v].dtype.kind == "f" and
                                                           np.array_equal(x[v].values, y[v].values, equal_nan=True)), \
                f"{name}:{v}"
    assert float(a.energy.input_work) == float(b.energy.input_work)
