"""Steady state, detected: the response period, the end of a transient, the length of a window.

NumPy (and SciPy's t and F distributions) on the exact per-drive-period books of the DEM
ledger, with no DEM import: the input
work of each period W_k and the stored energy E (kinetic + rotational + potential + elastic)
at each period's end. The ledger integrates every step, so these books carry no sampling
error; only the bed's own fluctuation.

Response period
---------------
A bed that lifts off every second cycle takes its work in alternate periods (0.72, 0.08,
0.64, 0.03 W, ...): that is its response, not noise. :func:`response_multiple` groups the
last ``DETECT_PERIODS`` periods' work by phase k mod m, m = 1..4, as nested models: an m
replaces the one kept so far (starting from 1) where the kept one divides it and its extra
phase means are significant (F test, p < ``PHASE_SIGNIFICANCE``). A multiple of the true
period fits as well as the period itself, so each must beat its divisor, not m = 1: tested
against m = 1 with a 25 % margin on the within-phase variance (the rule before), a period-2
series of 24 periods came out as period 4 in 7.7 % of 2000 seeds at 5 % scatter, 1.0 % with
nested tests. The price: a period-4 series (1.6, 0.2, 1.9, 0.3) at 15 % scatter is called
period 2 in 80 % of seeds (44 % before), an error on the safe side, as blocks of two periods
of alternating size widen the interval, never narrow it. Every later test works in
*blocks* of m periods, counted back from the latest period, so that a block is one response.

Transient over
--------------
:func:`transient_test` over the last 2K blocks, K = max(``TEST_BLOCKS``, J/4) of the J whole
blocks so far (the span grows with the transient: a drift test over a fixed span misses a
relaxation much slower than the span):

- stored energy: |E_end − E_start| / W_in over the 2K blocks ≤ ``STORED_TOLERANCE``;
- drift: the mean block power of the last K blocks against the K before,
  d = (P_recent − P_before) / |P|, counts if |d| > ``DRIFT_TOLERANCE`` *and* the two-sample t
  statistic exceeds the 95 % Student quantile (2K − 2 degrees of freedom), so that a noisy
  steady bed is not held in its transient by its own scatter; and whatever its significance
  beyond ``DRIFT_LIMIT`` = 10 %: the first periods of a launched bed scatter so widely that
  the t test let the 2000-ball quickstart end its transient at the first chance, 9 periods,
  with its power up 47 % between the halves.

The transient is over at the first period end where both pass. The same two tests over the
analysis window (its first half of blocks against its second, and ΔE over the whole window)
say whether the window is steady; there the t test is at 99.9 % (``WINDOW_DRIFT_CONFIDENCE``),
as it is made once: at 95 % one steady window in 20 whose drift tolerance is below its noise
would be called drifting (measured: seed 102 of the synthetic relaxation, a +4 % difference
over 70 + 70 blocks of 10 % scatter, t = 2.03). ``DRIFT_LIMIT`` is the transient's only: in a
window a large drift without significance is scatter, which the interval already reports.

Window long enough
------------------
The window's mean input power ⟨P_in⟩ gets a 95 % interval from batch means over its blocks,
taken through the energy balance (:func:`coupling.analysis.intervals.balance_interval`: the
blocks' W − ΔE, whose stored-energy swings telescope); an "auto" window stops at the first
whole block, after at least ``MIN_ANALYSIS_BLOCKS`` blocks, where the half-width over
|⟨P_in⟩| is at most ``convergence.tolerance``.
The response period is detected again on the window's latest ``DETECT_PERIODS`` periods as
the window grows (:meth:`SteadyMonitor.window_done`): a bed may fall into period doubling after
its transient has ended.

Thresholds, measured
--------------------
Per-period books of 60 steel balls of 2 mm in a 14 mm cup, 100 Hz, Γ = 1, 2, 3, 6, fast
preset at 0.5 t_R, 300 periods each (docs/physics.md, "Steady state, detected", has the table):

- ``STORED_TOLERANCE`` = 0.05: in the steady tails of the Γ = 2, 3, 6 beds |ΔE| / W_in has a
  median of 0.02-0.03 over 8 periods (95th percentile 0.06-0.10) and 0.010-0.017 over 16
  (0.03-0.05): the kinetic energy at a period's end fluctuates by a fair part of a period's
  input work. At 0.05 a steady bed fails the test in 12-30 % of 8-period spans, which delays
  its end by a few periods; the compacting Γ = 1 bed gives 0.1-0.7 over its first 80 periods
  (the tests let it end at 245 periods; the 100 after drift by −73 %, which the window's
  verdict reports).
  With these thresholds the Γ = 2, 3, 6 beds end their transients after 15, 15 and 21 periods.
- ``DRIFT_TOLERANCE`` = 0.02: the bias a linear drift d puts on a window mean is d/2, so 2 %
  keeps it at the 1 % at which shares are quoted.
- ``TEST_BLOCKS`` = 4: with 4 + 4 blocks the t test has 6 degrees of freedom (t = 2.45); the
  fewest periods an auto transient can take is then 1 + 8 m.
- ``MIN_ANALYSIS_BLOCKS`` = 8: on synthetic stationary books (300 seeds, 5 % scatter per
  period) the stopped window's interval covered the mean in 93.7 % of seeds from 8 blocks on
  and 92.3 % from 5; at 15 % scatter the windows are long and both cover 95 %.
- The 2000-ball quickstart at Γ = 6 (fast preset) shows why ``DRIFT_LIMIT`` exists (above).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from coupling.analysis.intervals import MIN_BATCHES, balance_interval

__all__ = ["MULTIPLES", "DETECT_PERIODS", "PHASE_SIGNIFICANCE", "TEST_BLOCKS",
           "STORED_TOLERANCE", "DRIFT_TOLERANCE", "MIN_ANALYSIS_BLOCKS", "DEFAULT_TOLERANCE",
           "min_transient_periods", "min_analysis_periods", "response_multiple", "blocks", "BlockTest",
           "transient_test", "window_test", "Verdict", "verdict", "SteadyMonitor"]

MULTIPLES = (1, 2, 3, 4)      # response periods tested, in drive periods
DETECT_PERIODS = 24           # the latest periods the response period is detected on
PHASE_SIGNIFICANCE = 1e-3     # F test p-value below which phase means differ
TEST_BLOCKS = 4               # K: blocks per half of the transient's drift test
STORED_TOLERANCE = 0.05       # |ΔE_stored| / W_in over the tested blocks
DRIFT_TOLERANCE = 0.02        # relative change of block-mean power between the halves
DRIFT_LIMIT = 0.1             # a change beyond this counts whatever its significance
DRIFT_CONFIDENCE = 0.95       # two-sided level of the transient's drift t test (repeated each period)
WINDOW_DRIFT_CONFIDENCE = 0.999  # the window's (one verdict: a steady window fails it 1 time in 1000)
MIN_ANALYSIS_BLOCKS = 8       # an auto window is judged from this many blocks on
DEFAULT_TOLERANCE = 0.02      # convergence.tolerance: 95 % half-width / |<P_in>|


def min_transient_periods() -> int:
    """The fewest periods an auto transient can be judged in at the largest multiple: one
    period to start the books, 2K blocks of max(MULTIPLES)."""
    return 1 + 2 * TEST_BLOCKS * max(MULTIPLES)


def min_analysis_periods() -> int:
    """The fewest periods an auto window can stop at, at the largest multiple."""
    return MIN_ANALYSIS_BLOCKS * max(MULTIPLES)


def _within(w: np.ndarray, m: int) -> float:
    """Sum of squares of ``w`` about its phase means, phases k mod m (rows: cycles)."""
    x = w.reshape(-1, m)
    return float(((x - x.mean(axis=0)) ** 2).sum())


def response_multiple(work) -> int:
    """Response period in drive periods from per-period input work (module docstring).

    Nested phase models: starting from m = 1, each m of MULTIPLES that refines the one kept so
    far (the kept one divides it) replaces it where its extra phase means explain the work
    significantly better (F test, p < ``PHASE_SIGNIFICANCE``), on the latest periods both
    models can use. A period-2 bed is then never called period 4 by chance: 4 must beat 2,
    not just 1."""
    w = np.asarray(work, dtype=float).ravel()[-DETECT_PERIODS:]
    n = w.size
    kept = 1
    for m in MULTIPLES[1:]:
        if m % kept:
            continue
        use = (n // m) * m
        if use < 2 * m or use - m < 2:
            continue
        x = w[n - use:]
        rss_m, rss_k = _within(x, m), _within(x, kept)
        gain = rss_k - rss_m
        if rss_m == 0.0:
            kept = m if gain > 0.0 else kept
            continue
        f = (gain / (m - kept)) / (rss_m / (use - m))
        if float(stats.f.sf(f, m - kept, use - m)) < PHASE_SIGNIFICANCE:
            kept = m
    return kept


def blocks(work, stored, m: int):
    """The whole blocks of m periods counted back from the latest: (block work, stored energy
    at the block boundaries). ``stored`` has one more entry than ``work`` (its start)."""
    w = np.asarray(work, dtype=float).ravel()
    e = np.asarray(stored, dtype=float).ravel()
    if e.size != w.size + 1:
        raise ValueError(f"stored energy needs one value more than the periods ({e.size} vs {w.size})")
    j = w.size // m
    start = w.size - j * m
    return w[start:].reshape(j, m).sum(axis=1), e[start::m]


@dataclass(frozen=True)
class BlockTest:
    """The two steadiness tests over a span of blocks: numbers and the verdict."""

    passed: bool
    judged: bool              # False: too few blocks to say
    blocks: int
    stored_ratio: float       # (E_end − E_start) / W_in over the span
    drift: float              # (P_late − P_early) / |P| between the span's halves
    drift_t: float            # its t statistic
    drift_critical: float     # the t quantile it is compared with
    problem: str              # "" when passed

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@functools.lru_cache(maxsize=None)
def _t_quantile(p: float, dof: int) -> float:
    return float(stats.t.ppf(p, dof))


def _two_halves(bw: np.ndarray, half: int, period_time: float, confidence: float):
    early, late = bw[-2 * half:-half] / period_time, bw[-half:] / period_time
    mean = float(np.concatenate([early, late]).mean())
    diff = float(late.mean() - early.mean())
    pooled = (float(early.var(ddof=1)) + float(late.var(ddof=1))) / 2.0 if half > 1 else 0.0
    se = math.sqrt(2.0 * pooled / half)
    t = abs(diff) / se if se > 0 else (math.inf if diff != 0 else 0.0)
    crit = _t_quantile(0.5 + confidence / 2.0, max(2 * half - 2, 1))
    drift = diff / abs(mean) if mean != 0 else (0.0 if diff == 0 else math.inf)
    return drift, t, crit


def _test(bw, be, half: int, period_time: float, stored_tolerance: float, drift_tolerance: float,
          confidence: float, limit: float) -> BlockTest:
    n = bw.size
    if half < 2 or n < 2 * half:
        return BlockTest(False, False, n, math.nan, math.nan, math.nan, math.nan,
                         f"{n} blocks cannot be judged (need ≥ {max(2 * half, 4)})")
    bw, be = bw[-2 * half:], be[-(2 * half + 1):]
    w_in = float(bw.sum())
    d_e = float(be[-1] - be[0])
    ratio = d_e / w_in if w_in > 0 else math.inf
    drift, t, crit = _two_halves(bw, half, period_time, confidence)
    problems = []
    if w_in <= 0:
        problems.append(f"input work over the last {2 * half} blocks is {w_in:.3g} J (≤ 0)")
    elif abs(ratio) > stored_tolerance:
        problems.append(f"stored energy changes by {100 * ratio:+.3g} % of the input work over the last "
                        f"{2 * half} blocks (tolerance {100 * stored_tolerance:.3g} %)")
    if abs(drift) > drift_tolerance and (t > crit or abs(drift) > limit):
        why = f"t = {t:.3g} > {crit:.3g}" if t > crit else f"beyond {100 * limit:.3g} % whatever its t = {t:.3g}"
        problems.append(f"block-mean input power drifts by {100 * drift:+.3g} % between the halves of the last "
                        f"{2 * half} blocks (tolerance {100 * drift_tolerance:.3g} %, {why})")
    return BlockTest(not problems, True, n, ratio, drift, t, crit, "; ".join(problems))


def transient_test(work, stored, m: int, period_time: float, *, test_blocks: int = TEST_BLOCKS,
                   stored_tolerance: float = STORED_TOLERANCE,
                   drift_tolerance: float = DRIFT_TOLERANCE) -> BlockTest:
    """Is the transient over at the latest period? (tests of the module docstring, over the
    last 2K blocks of m periods; ``period_time``: the drive period, s)."""
    bw, be = blocks(work, stored, m)
    # a drift d between the halves of S periods of an exponential relaxation leaves ~ d 2τ/S to come
    half = max(int(test_blocks), bw.size // 4)
    return _test(bw, be, half, m * period_time, stored_tolerance, drift_tolerance, DRIFT_CONFIDENCE, DRIFT_LIMIT)


def window_test(work, stored, m: int, period_time: float, *, stored_tolerance: float = STORED_TOLERANCE,
                drift_tolerance: float = DRIFT_TOLERANCE) -> BlockTest:
    """The same tests over a whole window: its whole blocks, first half against second half
    (of an odd number, the first block is left out of both tests)."""
    bw, be = blocks(work, stored, m)
    return _test(bw, be, bw.size // 2, m * period_time, stored_tolerance, drift_tolerance, WINDOW_DRIFT_CONFIDENCE,
                 math.inf)


@dataclass(frozen=True)
class Verdict:
    """One steadiness verdict for an analysis window, auto or fixed."""

    steady: bool              # the transient is over and the window passes its block tests
    converged: bool           # the 95 % half-width of <P_in> is within the tolerance
    reason: str               # "" when steady and converged: else which test failed, by how much, what to do
    multiple: int             # response period, drive periods per block
    transient_periods: int    # drive periods before the window
    analysis_periods: int     # drive periods in the window (a whole number of blocks when steady)
    mean_power: float         # W, <P_in> over the window's blocks
    half_width: float         # W, 95 % half-width of <P_in> (NaN: too few blocks)
    tolerance: float          # the relative half-width asked for
    window: BlockTest
    transient: BlockTest | None   # the transient's last test (None: fixed transient, not judged)

    @property
    def relative_half_width(self) -> float:
        return self.half_width / abs(self.mean_power) if self.mean_power else math.nan


def power_interval(work, stored, m: int, period_time: float):
    """<P_in> over the whole blocks of m periods and its 95 % interval, through the energy
    balance (coupling.analysis.intervals.balance_interval)."""
    bw, be = blocks(work, stored, m)
    scale = 1.0 / (m * period_time)
    return balance_interval(bw * scale, np.diff(be) * scale)


def verdict(work, stored, period_time: float, *, multiple: int | None = None, tolerance: float = DEFAULT_TOLERANCE,
            transient: BlockTest | None = None, transient_periods: int = 0, transient_key: str = "",
            analysis_key: str = "", stored_tolerance: float = STORED_TOLERANCE,
            drift_tolerance: float = DRIFT_TOLERANCE) -> Verdict:
    """The verdict on a window of per-period ``work`` (n) and ``stored`` energy (n + 1).

    ``multiple``: the response period (an auto window's, fixed when it stopped), else detected
    on the window. ``transient``: an auto transient's last test (its failure makes the window
    unsteady); ``transient_key``/``analysis_key`` name the cap the advice raises ("" for a
    fixed count: the advice then names drive.*_periods)."""
    w = np.asarray(work, dtype=float).ravel()
    m = response_multiple(w) if multiple is None else int(multiple)
    wt = window_test(w, stored, m, period_time, stored_tolerance=stored_tolerance, drift_tolerance=drift_tolerance)
    iv = power_interval(w, stored, m, period_time)
    rel = iv.relative
    converged = bool(np.isfinite(rel) and rel <= tolerance)
    reasons = []
    if transient is not None and not transient.passed:
        cap = transient_key or "drive.transient_periods"
        reasons.append(f"transient not over after {transient_periods} periods ({transient.problem}): "
                       f"raise {cap} to about {2 * max(transient_periods, 1)}")
    if not wt.judged:
        need = max(4, MIN_BATCHES) * m
        reasons.append(f"window of {w.size} periods holds {wt.blocks} blocks of {m}: too short to judge "
                       f"(set {analysis_key or 'drive.analysis_periods'} ≥ {need}, or \"auto\")")
    elif not wt.passed:
        reasons.append(f"window not steady: {wt.problem}")
    if wt.judged and not converged:
        j = wt.blocks
        if np.isfinite(rel):
            more = int(math.ceil(j * m * (rel / tolerance) ** 2))
            reasons.append(f"<P_in> known to ±{100 * rel:.3g} % (tolerance {100 * tolerance:.3g} %) over {j} blocks: "
                           f"raise {analysis_key or 'drive.analysis_periods'} to about {more}")
        else:
            reasons.append(f"<P_in> has no interval over {j} blocks: raise "
                           f"{analysis_key or 'drive.analysis_periods'} to at least {max(2, MIN_BATCHES) * m * 2}")
    steady = bool(wt.passed and (transient is None or transient.passed))
    return Verdict(steady=steady, converged=converged, reason="; ".join(reasons), multiple=m,
                   transient_periods=int(transient_periods), analysis_periods=int(w.size),
                   mean_power=iv.mean, half_width=iv.half_width, tolerance=tolerance, window=wt, transient=transient)


class SteadyMonitor:
    """The auto decisions of one run, period by period; plain data, so a checkpoint holds it.

    ``add_transient(work_cumulative, stored)`` after each transient period end: the first call
    starts the books. ``transient_over`` is set at the first period where the tests pass.
    ``window_done(work, stored)`` on the window's books so far says whether an auto window may
    stop there."""

    detected_on = 0  # a checkpoint written before this attribute restores without it

    def __init__(self, period_time: float, tolerance: float = DEFAULT_TOLERANCE,
                 stored_tolerance: float = STORED_TOLERANCE, drift_tolerance: float = DRIFT_TOLERANCE):
        self.period_time = float(period_time)
        self.tolerance = float(tolerance)
        self.stored_tolerance = float(stored_tolerance)
        self.drift_tolerance = float(drift_tolerance)
        self.work_cumulative: list = []
        self.stored: list = []
        self.multiple = 1
        self.detected_on = 0      # periods the multiple was detected on (at most DETECT_PERIODS)
        self.transient_over = False
        self.last_test: dict | None = None
        self.relative_half_width = math.nan

    @property
    def transient_work(self) -> np.ndarray:
        return np.diff(np.asarray(self.work_cumulative, dtype=float))

    def add_transient(self, work_cumulative: float, stored: float) -> bool:
        """Book one transient period end; True once the transient is over."""
        self.work_cumulative.append(float(work_cumulative))
        self.stored.append(float(stored))
        w = self.transient_work
        if w.size >= 2 * MULTIPLES[0]:
            self.multiple = response_multiple(w)
            self.detected_on = min(w.size, DETECT_PERIODS)
        test = transient_test(w, self.stored, self.multiple, self.period_time,
                              stored_tolerance=self.stored_tolerance, drift_tolerance=self.drift_tolerance)
        self.last_test = test.as_dict()
        self.transient_over = bool(test.passed)
        return self.transient_over

    def transient_result(self) -> BlockTest | None:
        return None if self.last_test is None else BlockTest(**self.last_test)

    def window_done(self, work, stored, min_blocks: int = MIN_ANALYSIS_BLOCKS) -> bool:
        """Whether an auto window of these per-period books may stop: whole blocks, at least
        ``min_blocks`` of them, and the interval of <P_in> within the tolerance."""
        w = np.asarray(work, dtype=float).ravel()
        # a response detected on fewer than DETECT_PERIODS transient periods is detected again
        # on the window while the window holds more periods than it was detected on: the
        # paper's state e on its 17k bed (fast preset) ended its transient after 12 periods,
        # detected as 1 T; its window's periods are 2 T, and at 1 T the interval of its
        # 200-period window was 2.1x too wide. Detection stops at DETECT_PERIODS so that it
        # is not retried (and falsely alarmed) every period of a long window.
        if (self.detected_on < DETECT_PERIODS and w.size > self.detected_on
                and w.size >= 2 * max(MULTIPLES)):
            self.multiple = response_multiple(w)
            self.detected_on = min(w.size, DETECT_PERIODS)
        m = self.multiple
        if w.size % m or w.size // m < min_blocks:
            return False
        rel = power_interval(w, stored, m, self.period_time).relative
        self.relative_half_width = float(rel)
        return bool(np.isfinite(rel) and rel <= self.tolerance)
