"""coupling.analysis.steady on synthetic books with known answers, and the case keys' copies.

The synthetic bed: per-period dissipation P∞ T (1 + a e^(-k/τ)) (1 + σ ε_k), ε_k standard
normal, and stored energy E∞ + B e^(-k/τ) + noise; the input work of period k is the
dissipation plus the change of stored energy, as in the ledger. The steady mean is P∞ exactly.
"""

import math

import numpy as np
import pytest

from coupling.analysis import steady as S
from coupling.case.schema import KEYS, MIN_AUTO_ANALYSIS, MIN_AUTO_TRANSIENT

T = 0.01        # s, drive period
P_INF = 1.0     # W


def books(rng, n, *, a=1.0, tau=8.0, noise=0.05, b=0.1, e_noise=5e-5, period2=False):
    k = np.arange(n + 1)
    e = 0.05 + b * np.exp(-k / tau) + e_noise * rng.standard_normal(n + 1)
    d = P_INF * T * (1.0 + a * np.exp(-k[1:] / tau)) * (1.0 + noise * rng.standard_normal(n))
    if period2:  # lift-off every second period: high and low work alternate, mean unchanged
        d = d * np.where(k[1:] % 2, 1.8, 0.2)
    return d + np.diff(e), e


def true_mean(start, n, *, a=1.0, tau=8.0, b=0.1, **_):
    """The expected <P_in> of the window of periods start+1 .. start+n (1-based as in books)."""
    k = np.arange(start + 1, start + n + 1)
    d = P_INF * T * (1.0 + a * np.exp(-k / tau))
    de = b * (np.exp(-k / tau) - np.exp(-(k - 1) / tau))
    return float((d + de).mean() / T)


def auto_run(seed, cap=400, tol=0.02, **kw):
    """The run_dem loop on synthetic books: transient period by period, then the window."""
    rng = np.random.default_rng(seed)
    w, e = books(rng, 2 * cap + 1, **kw)
    wc = np.concatenate([[0.0], np.cumsum(w)])
    mon = S.SteadyMonitor(T, tol)
    for k in range(cap):
        if mon.add_transient(wc[k], e[k]):
            break
    start = k
    for n in range(1, cap + 1):
        if mon.window_done(w[start:start + n], e[start:start + n + 1]):
            break
    v = S.verdict(w[start:start + n], e[start:start + n + 1], T, multiple=mon.multiple, tolerance=tol,
                  transient=mon.transient_result(), transient_periods=start)
    return start, n, v


@pytest.mark.parametrize("kw, seeds, excess, band", [
    ({}, 400, 0.02, (0.92, 0.98)),
    ({"a": -0.5, "tau": 40.0, "b": -0.1}, 100, 0.03, (0.88, 1.0)),
])
def test_auto_windows_stop_after_the_relaxation_and_cover_the_true_mean(kw, seeds, excess, band):
    """The transient ends once the input power's excess over P∞ has fallen to a few per cent in
    95 % of seeds (τ = 8 periods: below 2 %; τ = 40, slow and from below: below 3 %), each
    window stops with its half-width within the 2 % tolerance, and its interval covers the
    window's true mean in 95 % ± 3 binomial standard deviations of the seeds (400: 92-98 %;
    100: 88-100 %). With τ = 8 that mean is P∞ itself to 1e-3, and P∞ is covered as often;
    with τ = 40 the residual relaxation (≤ 3 %) is of the order of the half-width, and P∞
    is not (measured: 60 %) — the price of a drift test that noise must not stall."""
    a, tau, b = kw.get("a", 1.0), kw.get("tau", 8.0), kw.get("b", 0.1)
    covered, residual, unsteady = [], [], 0
    steady_mean = []
    for seed in range(seeds):
        start, n, v = auto_run(seed, **kw)
        unsteady += not v.steady  # the window's drift test is at 99.9 %
        assert v.converged and v.half_width <= 0.02 * abs(v.mean_power), (seed, v.reason)
        assert n % v.multiple == 0 and n >= S.MIN_ANALYSIS_BLOCKS
        # the input power's excess: dissipation a e^(-k/τ) plus the stored-energy rate
        residual.append(abs(a - b / (tau * T * P_INF)) * math.exp(-start / tau))
        covered.append(abs(v.mean_power - true_mean(start, n, **kw)) <= v.half_width)
        steady_mean.append(abs(v.mean_power - P_INF) <= v.half_width)
    assert unsteady <= 2
    if tau < 10:
        assert band[0] <= np.mean(steady_mean) <= band[1], np.mean(steady_mean)
    assert np.percentile(residual, 95) <= excess
    assert band[0] <= np.mean(covered) <= band[1], np.mean(covered)


def test_a_period_two_bed_is_one_response_per_two_periods_and_steady():
    """Alternating 1.8/0.2 periods (as 0.72/0.08 W of a lifting bed): m = 2, and the blocks
    of two periods make a steady, converged window in whole blocks."""
    for seed in range(20):
        start, n, v = auto_run(seed, period2=True)
        assert v.multiple == 2 and n % 2 == 0
        assert v.steady and v.converged, v.reason
        assert v.mean_power == pytest.approx(P_INF, rel=0.05)


def test_response_multiple_of_clean_and_noisy_series():
    rng = np.random.default_rng(1)
    base = 1.0 + 0.05 * rng.standard_normal(24)
    assert S.response_multiple(base) == 1
    assert S.response_multiple(base * np.tile([1.8, 0.2], 12)) == 2
    assert S.response_multiple(base * np.tile([1.5, 0.3, 1.2], 8)) == 3
    assert S.response_multiple(base * np.tile([1.6, 0.2, 1.9, 0.3], 6)) == 4
    # white noise of any strength is no response period (1e-3 false alarms per test)
    assert sum(S.response_multiple(1.0 + 0.5 * rng.standard_normal(24)) != 1 for _ in range(200)) <= 3


def test_a_relaxing_window_is_not_steady_and_says_what_failed():
    """A window still losing stored energy (ΔE = -20 % of W_in) and drifting fails both tests
    with the numbers in its reason; a fixed window of 3 periods is too short to judge."""
    rng = np.random.default_rng(4)
    w, e = books(rng, 40, a=1.0, tau=30.0, b=0.5, noise=0.02, e_noise=5e-4)
    v = S.verdict(w, e, T)
    assert not v.steady
    assert "stored energy changes by" in v.reason and "drifts by" in v.reason
    assert v.window.stored_ratio < -S.STORED_TOLERANCE
    short = S.verdict(w[:3], e[:4], T)
    assert not short.steady and "too short to judge" in short.reason and "drive.analysis_periods" in short.reason


def test_an_unconverged_window_names_the_cap_and_about_how_many_periods():
    """Half-width ∝ 1/√n: the advice scales the periods by (half-width / tolerance)²."""
    rng = np.random.default_rng(2)
    w, e = books(rng, 40, a=0.0, b=0.0, noise=0.4)
    v = S.verdict(w, e, T, tolerance=0.02, analysis_key="convergence.max_analysis_periods")
    assert v.steady and not v.converged
    need = int(math.ceil(40 * (v.relative_half_width / 0.02) ** 2))
    assert f"raise convergence.max_analysis_periods to about {need}" in v.reason


def test_the_monitor_is_plain_data_and_survives_a_checkpoint(tmp_path):
    from coupling.output import checkpoint
    rng = np.random.default_rng(0)
    w, e = books(rng, 30)
    wc = np.concatenate([[0.0], np.cumsum(w)])
    mon = S.SteadyMonitor(T)
    for k in range(20):
        mon.add_transient(wc[k], e[k])
    classes = {"m": S.SteadyMonitor}
    checkpoint.write(tmp_path / "c.npz", {"format": 1}, {"monitor": mon}, classes)
    back, _ = checkpoint.read(tmp_path / "c.npz", {"format": 1}, classes)
    back = back["monitor"]
    for k in range(20, 30):
        assert mon.add_transient(wc[k], e[k]) == back.add_transient(wc[k], e[k])
    assert repr(vars(mon)) == repr(vars(back))  # repr: NaN equals itself


def test_case_keys_carry_the_module_thresholds():
    """coupling.case cannot import coupling.analysis (tests/test_layout.py): its copies agree."""
    c = KEYS["convergence"]
    assert c["tolerance"].default == S.DEFAULT_TOLERANCE
    assert c["stored_tolerance"].default == S.STORED_TOLERANCE
    assert c["drift_tolerance"].default == S.DRIFT_TOLERANCE
    assert MIN_AUTO_TRANSIENT == S.min_transient_periods() == c["max_transient_periods"].ge
    assert MIN_AUTO_ANALYSIS == S.min_analysis_periods() == c["max_analysis_periods"].ge


def test_the_balance_interval_covers_and_is_narrower_where_stored_energy_swings():
    """A lifting bed: per-block dissipation with 5 % scatter, and a stored energy at the block
    boundaries that swings by 30 % of a block's work about a fixed mean (bounded, as measured on
    the 17k bed in state e). W_j = D_j + ΔE_j. Over 400 seeds of 40 blocks the balance interval
    covers the true mean power in 95 % ± 3 binomial standard deviations (91.7-98.3 %) and is
    at least 3x narrower than batch means over W_j (which still cover, too widely: ≥ 99 %)."""
    from coupling.analysis.intervals import balance_interval, mean_interval
    covered, wide_covered, ratio = 0, 0, []
    seeds, n, p = 400, 40, 1.0
    for seed in range(seeds):
        rng = np.random.default_rng(1000 + seed)
        d = p * (1.0 + 0.05 * rng.standard_normal(n))
        e = 0.3 * p * rng.standard_normal(n + 1)
        w = d + np.diff(e)
        iv, wide = balance_interval(w, np.diff(e)), mean_interval(w)
        assert iv.mean == pytest.approx(w.mean(), rel=1e-14)
        covered += abs(iv.mean - p) <= iv.half_width
        wide_covered += abs(wide.mean - p) <= wide.half_width
        ratio.append(wide.half_width / iv.half_width)
    assert 0.917 <= covered / seeds <= 0.983, covered / seeds
    assert wide_covered / seeds >= 0.99
    assert np.median(ratio) >= 3.0, np.median(ratio)


def test_a_bed_that_falls_into_period_doubling_after_a_short_transient_is_judged_in_blocks_of_two():
    """State e on its 17k bed: 12 transient periods said 1 T, its window alternated. The
    window detects 2 T once it holds more periods than the transient did, and stops
    re-detecting at DETECT_PERIODS; at 2 T the interval is narrower than at 1 T."""
    rng = np.random.default_rng(7)
    mon = S.SteadyMonitor(T, 1e-9)  # a tolerance no window meets: it never stops
    wc = 0.0
    for k in range(12):
        mon.add_transient(wc, 0.05)
        wc += P_INF * T * (1.0 + 0.05 * rng.standard_normal())
    assert mon.multiple == 1 and mon.detected_on == 11
    n = 60
    w = P_INF * T * (1.0 + 0.05 * rng.standard_normal(n)) * np.tile([1.8, 0.2], n // 2)
    e = 0.05 + 5e-5 * rng.standard_normal(n + 1)
    seen = []
    for j in range(1, n + 1):
        mon.window_done(w[:j], e[:j + 1])
        seen.append((j, mon.multiple, mon.detected_on))
    assert all(m == 2 for j, m, _ in seen if j >= 12)
    assert all(d == S.DETECT_PERIODS for j, _, d in seen if j >= S.DETECT_PERIODS)
    assert S.power_interval(w, e, 2, T).half_width < 0.5 * S.power_interval(w, e, 1, T).half_width
