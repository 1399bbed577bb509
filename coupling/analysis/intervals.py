"""95 % confidence intervals of window means from batch means over response blocks.

A run's books are exact per drive period (the ledger integrates every step), so a window of
J response blocks gives J block values of each quantity: input work, each dissipation term.
Consecutive blocks of a shaken bed are correlated (a slow mode of the bed can last several
blocks), so blocks are grouped into batches of b consecutive blocks, b doubled while the
lag-1 autocorrelation of the batch means exceeds ``LAG1_THRESHOLD``/√k for k batches (half
its standard error under independence) and at least ``MIN_BATCHES`` batches would remain.
On synthetic AR(1) block series (1500 seeds each) the 95 % interval then covers the true mean
in 95-96 % of seeds for independent blocks (20 or 64 of them), 91-93 % for lag-1 correlation
0.3-0.6; at 2/√k, the usual significance level, coverage fell to 85 % at 0.6. The half-width is Student's
t(0.975, k − 1) · s/√k over the k batch means. Batches are taken from the end of the window
(the part furthest from the transient); a remainder of fewer than b blocks at its start is
left out of the variance but not of the mean.

A ratio of two window totals (a share: dissipation over input work) gets the delta-method
interval of the ratio estimator: with r = ΣD/ΣW, the residuals D_j − r W_j are batched as
above and the half-width is divided by the mean block W.

Input work through the energy balance
-------------------------------------
A block's input work is what it dissipated (and radiated) plus the change of the stored
energy: W_j = D_j + ΔE_j. A lifting bed's stored energy at a block boundary swings by a fair
part of a block's work, from block to block, and those swings telescope: the window mean of W
is the mean of W_j − ΔE_j plus (E_end − E_start)/J, whose spread falls as 1/J, not 1/√J.
Batch means over W_j themselves carry the swings' variance as if it fell as 1/√J (consecutive
ΔE_j are anti-correlated, lag-1 −1/2, which batching never removes: it only grows batches while
the correlation is positive), so the interval comes out too wide and an "auto" window runs
longer than it needs. :func:`balance_interval` therefore batches W_j − ΔE_j and adds, in
quadrature, t·√2·s_E/J for the end-point term (s_E: the spread of the stored energy at the
block boundaries, which also holds any residual drift, so the term errs wide). The mean stays
ΣW/J exactly. On the recorded books of the paper's 17k bed in state e (fast preset, a
200-period window, response period 2) the half-width of ⟨P_in⟩ is 1.10 % this way against
1.43 % from W_j alone (1.7 times fewer periods to a given tolerance); re-played period by
period, an "auto" window would have stopped at ±1.95 % after 30 periods, where the run (at
1.43 % per 200 periods, and with the response taken as 1 T: 3.04 %) went to its 200-period cap.
On synthetic books with stored-energy swings of 30 % of a block's work (tests/coupling/
test_steady.py) it covers the true mean in 95 % of 400 seeds and is 5 times narrower. :func:`ratio_interval` takes the same ΔE_j for its denominator (``stored_change``),
so that a share's interval is not inflated by the swings either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["Interval", "MIN_BATCHES", "CONFIDENCE", "LAG1_THRESHOLD", "batch_size", "mean_interval", "balance_interval",
           "ratio_interval"]

MIN_BATCHES = 5       # fewer batch means give no usable variance (t(0.975, 3) = 3.2)
LAG1_THRESHOLD = 0.5  # x 1/sqrt(k): batches grow while the lag-1 autocorrelation exceeds it
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Interval:
    """A window mean and the half-width of its confidence interval (NaN when undefined)."""

    mean: float
    half_width: float
    batches: int          # k batch means the variance came from
    batch_size: int       # b response blocks per batch

    @property
    def relative(self) -> float:
        """half_width / |mean| (inf for a zero mean with a spread, NaN when undefined)."""
        if not np.isfinite(self.half_width):
            return float("nan")
        if self.mean == 0.0:
            return 0.0 if self.half_width == 0.0 else math.inf
        return self.half_width / abs(self.mean)


def _batches(x: np.ndarray, b: int) -> np.ndarray:
    k = x.size // b
    return x[x.size - k * b:].reshape(k, b).mean(axis=1)


def _lag1(m: np.ndarray) -> float:
    d = m - m.mean()
    den = float(np.dot(d, d))
    return float(np.dot(d[1:], d[:-1]) / den) if den > 0 else 0.0


def batch_size(blocks, min_batches: int = MIN_BATCHES) -> int:
    """Blocks per batch: doubled from 1 while the batch means' lag-1 autocorrelation exceeds
    LAG1_THRESHOLD/√k and ``min_batches`` batches would still remain."""
    x = np.asarray(blocks, dtype=float)
    b = 1
    while x.size // (2 * b) >= min_batches:
        m = _batches(x, b)
        if _lag1(m) <= LAG1_THRESHOLD / math.sqrt(m.size):
            break
        b *= 2
    return b


def _half_width(residual_blocks: np.ndarray, b: int, confidence: float) -> tuple[float, int]:
    m = _batches(residual_blocks, b)
    k = m.size
    if k < 2:
        return float("nan"), k
    s = float(np.std(m, ddof=1))
    return float(stats.t.ppf(0.5 + confidence / 2.0, k - 1) * s / math.sqrt(k)), k


def mean_interval(blocks, *, min_batches: int = MIN_BATCHES, confidence: float = CONFIDENCE,
                  size: int | None = None) -> Interval:
    """Mean of the block values and its confidence half-width (module docstring).

    ``size``: blocks per batch, else chosen by :func:`batch_size`. With fewer than
    ``min_batches`` batches the half-width is NaN: the window is too short to say."""
    x = np.asarray(blocks, dtype=float).ravel()
    if x.size == 0:
        return Interval(float("nan"), float("nan"), 0, 1)
    b = batch_size(x, min_batches) if size is None else int(size)
    mean = float(x.mean())
    hw, k = _half_width(x - mean, b, confidence)
    if k < min_batches:
        hw = float("nan")
    return Interval(mean, hw, k, b)


def _end_point_spread(stored_change: np.ndarray) -> float:
    """√2 × the spread of the stored energy at the block boundaries, from its block changes:
    the spread of E_end − E_start of a stationary window."""
    e = np.concatenate([[0.0], np.cumsum(stored_change)])
    return math.sqrt(2.0) * float(np.std(e, ddof=1)) if e.size > 1 else float("nan")


def balance_interval(work_blocks, stored_change_blocks, *, min_batches: int = MIN_BATCHES,
                     confidence: float = CONFIDENCE, size: int | None = None) -> Interval:
    """Mean block input work and its half-width through the energy balance (module docstring).

    ``stored_change_blocks``: ΔE_j of each block, in the units of ``work_blocks`` (J, or W
    for block powers). ``size``: blocks per batch of W_j − ΔE_j, else chosen for it."""
    w = np.asarray(work_blocks, dtype=float).ravel()
    de = np.asarray(stored_change_blocks, dtype=float).ravel()
    if w.size != de.size:
        raise ValueError(f"work and stored-energy change differ in length ({w.size} vs {de.size})")
    inner = mean_interval(w - de, min_batches=min_batches, confidence=confidence, size=size)
    mean = float(w.mean()) if w.size else float("nan")
    if not np.isfinite(inner.half_width):
        return Interval(mean, float("nan"), inner.batches, inner.batch_size)
    t = float(stats.t.ppf(0.5 + confidence / 2.0, inner.batches - 1))
    ends = t * _end_point_spread(de) / w.size
    return Interval(mean, math.hypot(inner.half_width, ends), inner.batches, inner.batch_size)


def ratio_interval(numerator_blocks, denominator_blocks, *, min_batches: int = MIN_BATCHES,
                   confidence: float = CONFIDENCE, size: int | None = None, stored_change=None,
                   numerator_holds_stored: bool = False) -> Interval:
    """ΣN/ΣD over the blocks and its delta-method half-width (module docstring).

    ``size`` defaults to the batch size of the denominator (the input work), so that every
    share of one window is batched alike. ``stored_change``: the blocks' ΔE_j when the
    denominator is input work, so that its residuals are taken on D_j − ΔE_j and the
    telescoped end-point term is added as in :func:`balance_interval`;
    ``numerator_holds_stored``: the numerator's blocks hold ΔE_j too (the ``other`` row:
    stored-energy change and closure), which telescopes there as well. A zero denominator
    gives NaN."""
    n = np.asarray(numerator_blocks, dtype=float).ravel()
    d = np.asarray(denominator_blocks, dtype=float).ravel()
    if n.size != d.size:
        raise ValueError(f"numerator and denominator differ in length ({n.size} vs {d.size})")
    total = float(d.sum())
    if n.size == 0 or total == 0.0:
        return Interval(float("nan"), float("nan"), 0, 1)
    r = float(n.sum()) / total
    de = None if stored_change is None else np.asarray(stored_change, dtype=float).ravel()
    a = 1.0 if numerator_holds_stored else 0.0  # ΔE_j's coefficient in the numerator
    inner = d if de is None else d - de
    b = batch_size(inner, min_batches) if size is None else int(size)
    hw, k = _half_width(n - r * inner if de is None else (n - a * de) - r * inner, b, confidence)
    if de is not None and np.isfinite(hw) and k >= 2:
        end = abs(a - r) * _end_point_spread(de) / d.size  # (a − r) (E_end − E_start) / J
        hw = math.hypot(hw, float(stats.t.ppf(0.5 + confidence / 2.0, k - 1)) * end)
    hw = hw / abs(total / d.size) if np.isfinite(hw) else hw
    if k < min_batches:
        hw = float("nan")
    return Interval(r, hw, k, b)
