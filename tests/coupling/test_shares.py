"""The energy distribution (coupling.analysis.share) and its 95 % intervals over response blocks
(coupling.analysis.blocks): definitions on synthetic books, coverage over seeds, NaN with a reason
where a window has no distribution, and the blocks of a real run against its window totals."""

import numpy as np
import pytest
import xarray as xr

from coupling.analysis.blocks import Blocks, Verdict, response_blocks, window_verdict, with_power_intervals
from coupling.analysis.intervals import MIN_BATCHES
from coupling.analysis.share import FORMS, with_share
from dem.ledger import CONTACTS, MECHANISMS

# true split of the energy supplied per block: collision by (mechanism, contact), other (mean 0 +
# noise: stored-energy change of a bounded stored energy), and 1.7 % of the supply released by the springs (as in states c-e)
SPLIT = np.array([[0.40, 0.15], [0.02, 0.01], [0.25, 0.10], [0.04, 0.03]])
RELEASE = 0.017


def synthetic(seed, n_blocks=20, *, sound=0.0, spread=0.08):
    """Books of a steady window of n_blocks response blocks: (energy.nc books, Blocks)."""
    rng = np.random.default_rng(seed)
    supplied = 1e-3 * (1.0 + spread * rng.standard_normal(n_blocks))        # J per block
    diss = supplied[:, None, None] * SPLIT * (1.0 + 0.05 * rng.standard_normal((n_blocks, 4, 2)))
    # a steady bed's stored energy fluctuates about its mean, bounded (measured on the 17k bed in
    # state e: the spread of E_end - E_start does not grow with the window), so its block changes
    # are differences of one stationary series and telescope; 2 % of a block's supply each
    level = 1e-3 * 0.02 / np.sqrt(2.0) * rng.standard_normal(n_blocks + 1)
    stored = np.diff(level)
    exchange = np.stack([-RELEASE * supplied, np.zeros(n_blocks)], axis=1)   # released, pp contacts
    w_in = diss.sum(axis=(1, 2)) + stored + exchange.sum(axis=1)          # the balance, r = 0
    blocks = Blocks(1, np.full(n_blocks, 0.01), w_in, diss, exchange, stored)
    e = xr.Dataset(
        {"input_work": ((), w_in.sum()), "dissipation": (("mechanism", "contact"), diss.sum(axis=0)),
         "stored_energy_change": ((), stored.sum()), "closure_residual": ((), 0.0),
         "spring_stiffness_exchange": (("contact",), exchange.sum(axis=0)),
         "input_power": ((), w_in.sum() / (0.01 * n_blocks), {"units": "W", "long_name": "mean input power"})},
        coords={"mechanism": list(MECHANISMS), "contact": list(CONTACTS)},
        attrs={"window_start": 0.0, "window_end": 0.01 * n_blocks})
    if sound:
        e["acoustic_energy"] = (("band", "path"), np.full((1, 2), sound / 2))
    return e, blocks


STEADY = Verdict(1, True, "")


def test_rows_follow_the_ledger_and_sum_to_one():
    e, blocks = synthetic(0, sound=2e-6)
    s = with_share(e, blocks, STEADY)
    x = float(e.spring_stiffness_exchange.sum())
    supplied = float(e.input_work) - x  # the springs released energy: a source beside W_in
    assert float(s.energy_supplied) == pytest.approx(supplied, rel=1e-14)
    d = float(e.dissipation.sum())
    expect = {"collision": (d - 2e-6) / supplied, "acoustic": 2e-6 / supplied, "air_drag": 0.0, "spring_exchange": 0.0,
              "other": float(e.stored_energy_change) / supplied}
    for f in FORMS:
        assert float(s.share.sel(form=f)) == pytest.approx(expect[f], rel=1e-12, abs=1e-15), f
    assert float(s.share.sum()) == pytest.approx(1.0, rel=1e-14)
    assert float(s.spring_release_share) == pytest.approx(-x / supplied, rel=1e-12)
    assert float(s.collision_share.sum()) == pytest.approx(float(s.share.sel(form="collision")), rel=1e-12)
    assert s.attrs["share_reason"] == ""
    hw = s.share_half_width.values
    hw = dict(zip(FORMS, hw))
    assert np.isfinite(list(hw.values())).all() and all(hw[f] > 0 for f in ("collision", "acoustic", "other"))
    assert hw["spring_exchange"] == 0.0 and hw["air_drag"] == 0.0
    assert s.share.attrs["ancillary_variables"] == "share_half_width"
    assert s.share_half_width.attrs["units"] == "1" and "95 %" in s.share_half_width.attrs["long_name"]


def test_absorbing_springs_are_a_row():
    e, blocks = synthetic(1)
    e["spring_stiffness_exchange"] = -e.spring_stiffness_exchange  # absorbed instead of released
    blocks = Blocks(1, blocks.duration, blocks.input_work - 2 * blocks.spring_exchange.sum(axis=1),
                    blocks.dissipation, -blocks.spring_exchange, blocks.stored_change)
    e["input_work"] = ((), blocks.input_work.sum())
    s = with_share(e, blocks, STEADY)
    assert float(s.energy_supplied) == pytest.approx(float(e.input_work), rel=1e-14)
    assert float(s.share.sel(form="spring_exchange")) == pytest.approx(
        float(e.spring_stiffness_exchange.sum() / e.input_work), rel=1e-12)
    assert float(s.spring_release_share) == 0.0
    assert float(s.share.sum()) == pytest.approx(1.0, rel=1e-14)
    assert float(s.share_half_width.sel(form="spring_exchange")) > 0


def test_share_interval_covers_the_true_share_in_95_percent_of_seeds():
    # 20 independent blocks per window: the delta-method interval of ΣD/ΣE should cover the
    # true collision share (SPLIT.sum()) and the true other share (0) in ~95 % of windows
    true = {"collision": SPLIT.sum(), "other": 0.0}
    hits = {f: 0 for f in true}
    seeds = 600
    for seed in range(seeds):
        e, blocks = synthetic(seed)
        s = with_share(e, blocks, STEADY)
        for f, t in true.items():
            hits[f] += abs(float(s.share.sel(form=f)) - t) <= float(s.share_half_width.sel(form=f))
    for f in true:
        # binomial standard error at 95 % over 600 seeds is 0.9 %: 91-98.5 % is 4 of them
        assert 0.91 <= hits[f] / seeds <= 0.985, (f, hits[f] / seeds)


def test_power_half_widths_are_those_of_the_block_means():
    e, blocks = synthetic(3)
    out = with_power_intervals(e, blocks)
    p = blocks.input_work / blocks.duration
    q = blocks.stored_change / blocks.duration
    from scipy import stats
    # 20 blocks of independent noise: batches of one block (the lag-1 test passes); the blocks'
    # W - ΔE give t(0.975, 19) s/√20, and the telescoped end points t √2 s_E / 20 beside it
    t = stats.t.ppf(0.975, 19)
    inner = t * (p - q).std(ddof=1) / np.sqrt(p.size)
    ends = t * np.sqrt(2.0) * np.concatenate([[0.0], np.cumsum(q)]).std(ddof=1) / p.size
    assert float(out.input_power_half_width) == pytest.approx(np.hypot(inner, ends), rel=1e-9)
    assert out.input_power.attrs["ancillary_variables"] == "input_power_half_width"
    assert out.dissipation_power.dims == ("mechanism", "contact")
    np.testing.assert_allclose(out.dissipation_power.values, e.dissipation.values / 0.2, rtol=1e-14)
    hw = out.dissipation_power_half_width.values
    assert np.isfinite(hw).all() and (hw > 0).all() and out.dissipation_power_half_width.attrs["units"] == "W"


@pytest.mark.parametrize("verdict, work, needle", [
    (Verdict(1, False, "per-period input power drifts by -15 %"), 1.0, "window not steady (per-period input power"),
    (STEADY, -1.0, "≤ 0"),
    (Verdict(0, False, "no response analysis"), 1.0, "no response analysis"),
])
def test_a_window_without_a_distribution_gives_nan_and_the_reason(verdict, work, needle):
    e, blocks = synthetic(4)
    e["input_work"] = e.input_work * work
    s = with_share(e, blocks, verdict)
    assert needle in s.attrs["share_reason"]
    for v in ("share", "share_half_width", "collision_share", "collision_share_half_width",
              "spring_release_share"):
        assert np.isnan(s[v].values).all(), v


def test_window_verdict_reads_variables_or_attributes():
    a = xr.Dataset(attrs={"response_period_multiple": 2, "steady": 0, "steadiness_warning": "drifts"})
    assert window_verdict(a) == Verdict(2, False, "drifts")
    v = xr.Dataset({"response_period_multiple": ((), 4), "steady": ((), 1), "steady_reason": ((), "")})
    assert window_verdict(v) == Verdict(4, True, "")
    assert window_verdict(xr.Dataset()).multiple == 0


# ---------------------------------------------------------------- a real run's blocks


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_pipeline import small_case
    from coupling.case import resolve_case
    from coupling.pipeline import run_case
    c = small_case("blocks")
    c["drive"].update(transient_periods=1, analysis_periods=10)
    return run_case(resolve_case(c), tmp_path_factory.mktemp("blocks"), progress=False)


def test_blocks_of_a_run_add_up_to_its_window(run):
    e, d = run.energy, run.dem
    m = int(e.response_period_multiple)
    blocks = response_blocks(d, 50, m)
    assert blocks.count == 10 // m and int(e.response_blocks) == blocks.count
    if blocks.count * m == 10:  # whole window in blocks: their books are the window's
        assert blocks.input_work.sum() == pytest.approx(float(e.input_work), rel=1e-12)
        np.testing.assert_allclose(blocks.dissipation.sum(axis=0), e.dissipation.values, rtol=1e-12)
        assert blocks.stored_change.sum() == pytest.approx(float(e.stored_energy_change), rel=1e-9, abs=1e-15)
    hw = np.append(float(e.input_power_half_width), e.dissipation_power_half_width.values)
    if blocks.count >= MIN_BATCHES:
        assert np.isfinite(hw).all() and (hw > 0).all()
    else:  # too few blocks to say
        assert np.isnan(hw).all()


def test_a_relaxing_run_has_nan_shares_and_says_why(run):
    e = run.energy
    assert int(e.steady) == 0 and "stored energy changes by" in str(e.steady_reason.values)
    assert e.attrs["share_reason"].startswith("window not steady (")
    assert np.isnan(e.share.values).all() and np.isnan(e.collision_share.values).all()
    # the books and the paper's ratios stay: they do not need a steady window
    assert np.isfinite(float(e.input_power)) and np.isfinite(float(e.loss_factor))
