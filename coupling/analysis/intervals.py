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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["Interval", "MIN_BATCHES", "CONFIDENCE", "LAG1_THRESHOLD", "batch_size", "mean_interval", "ratio_interval"]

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


def ratio_interval(numerator_blocks, denominator_blocks, *, min_batches: int = MIN_BATCHES,
                   confidence: float = CONFIDENCE, size: int | None = None) -> Interval:
    """ΣN/ΣD over the blocks and its delta-method half-width (module docstring).

    ``size`` defaults to the batch size of the denominator (the input work), so that every
    share of one window is batched alike. A zero denominator gives NaN."""
    n = np.asarray(numerator_blocks, dtype=float).ravel()
    d = np.asarray(denominator_blocks, dtype=float).ravel()
    if n.size != d.size:
        raise ValueError(f"numerator and denominator differ in length ({n.size} vs {d.size})")
    total = float(d.sum())
    if n.size == 0 or total == 0.0:
        return Interval(float("nan"), float("nan"), 0, 1)
    b = batch_size(d, min_batches) if size is None else int(size)
    r = float(n.sum()) / total
    hw, k = _half_width(n - r * d, b, confidence)
    hw = hw / abs(total / d.size) if np.isfinite(hw) else hw
    if k < min_batches:
        hw = float("nan")
    return Interval(r, hw, k, b)
