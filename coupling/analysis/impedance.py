"""The virtual impedance head: power flow, dynamic mass and loss factor from f(t) and v(t).

Pure functions on NumPy arrays (no DEM import). They implement the paper's steady-state power
flow method (docs/physics.md §4, paper eq. 15–19) on the signals a DEM run records: time ``t``, container
velocity ``v``, container acceleration ``a`` and the force the bed exerts on the container
``F_bed,z``; plus the detection of a response period longer than the drive period, the choice of
the analysis window, a steadiness test and the check of the energy books.

Sign conventions
----------------
*z is up.* ``F_bed,z`` is the force **the bed exerts on the container** (the DEM's ``bed_force``,
z component). The shaker force ``f`` is the force **the shaker exerts on the container**, i.e. the
force an impedance head between shaker and container reads, positive upward. Newton's law for the
rigid container of mass ``M_c``::

    M_c a = f + F_bed,z − M_c g      ⇒      f = M_c a − F_bed,z + M_c g .

(docs/physics.md §4 writes ``f = M_c a_c + F_bed→container,z``; with F_bed→container the force *on* the
container that is a sign slip — it holds for the force the container exerts on the bed,
−F_bed,z. This module follows Newton's law.) With this sign the power the shaker puts into the
container + bed is ``f·v``; over whole periods of a periodic container motion ``⟨M_c a v⟩ = 0``
and ``⟨f v⟩ = −⟨F_bed,z v⟩``, the work of the container on the bed, which is the ledger's W_in.

Static weight
-------------
In the periodic steady state the bed's momentum is periodic, so over whole response periods
``⟨F_bed,z⟩ = −W`` (the container carries the bed's weight W on average) and ``⟨a⟩ = 0``. Hence

- ``static_weight="carried"`` (the shaker also carries the static load, as a real shaker
  does): ``f = M_c a − F_bed,z + M_c g``, whose mean is ``M_c g + W``;
- ``static_weight="tared"`` (the head is zeroed under the static load, as a force sensor
  normally is): ``f = M_c a − F_bed,z − W``, mean zero.

A constant force does no work over whole periods (∫ v dt = Δz = 0) and is orthogonal to every
harmonic bin k ≥ 1 of a window of whole periods, so the choice changes only the DC term: P_in,
the dynamic mass and the loss factor are the same. The DC term is kept as a diagnostic
(``ImpedanceHead.static_load_mismatch``): a mean that is not the static load means the bed's
momentum is not periodic over the window (transient, or a window that is not a whole number
of response periods).

Phasors and the Fourier coefficient
-----------------------------------
A signal is written ``x(t) = X₀ + Σ_k Re(X_k e^{i k ω t})`` (engineering e^{+iωt} convention);
``X_k`` is the complex amplitude (peak, not RMS). On a window of whole periods sampled uniformly,
``X_k = (2/M) Σ_n x_n e^{−i k ω t_n}`` is the exact DFT bin: a sinusoid at k f is recovered to
rounding, with no leakage. ``φ = arg(F V*) = φ_F − φ_V`` is wrapped to (−π, π].

- P_in = ½|F||V| cos φ = ½ Re(F V*)            (eq. 15)
- m    = |F| sin φ / (ω|V|) = Im(F V*)/(ω|V|²)  (eq. 18)
- α_c  = cot φ = Re(F V*)/Im(F V*)            (eq. 19; eq. 17 with E = ½ m |V|²)

A pure mass, f = M a, has F = iωM V: F leads V by 90°, φ = +π/2, m = M > 0, α_c = 0. A spring
gives m = −k/ω² < 0; a dashpot φ = 0 and α_c = ±inf (sin φ = 0: the result is inf, not an error).

The time-domain ``⟨f v⟩`` is the mean of the sampled product over the window. When v is a pure
sinusoid at f (the prescribed drive) it equals eq. 15 *on the same samples* to rounding whatever
f contains (the discrete orthogonality of the DFT), so eq. 15 vs ⟨f v⟩ only tests that v is
sinusoidal and the window whole; the informative comparison is with the DEM ledger, which
integrates the work every time step: their difference is the error of sampling an impulsive
bed force at the record rate (``energy_balance_mismatch``).

Response period
---------------
When the bed lifts off every second cycle (high Γ) the response repeats after 2T (or 3T, 4T):
the force then has sub-harmonics at f/2 (f/3, …), which leak into the f bin unless the window
holds a whole number of response periods. ``detect_response_period`` compares the force with
itself shifted by L drive periods, L = 1..4, through the normalised mismatch

    D_L² = ⟨(f(t + L T) − f(t))²⟩ / (2 var f)        (= 1 − autocorrelation at lag L T)

which is 0 for an L T-periodic signal, ≈ 1 for an unrelated one, and for a component carrying a
fraction e of the AC energy at f/2 gives D₁² = 2e. The response period is the smallest L whose
D_L² exceeds the best lag's by at most 2 e_min, e_min = 0.005 (a sub-harmonic of 10 % of the
fundamental's amplitude; a smaller one leaks less than ~1 % into the f bin of a window of ≥ 9
periods: leakage ≈ amplitude / (π n/2)). Additive noise raises all D_L alike and cancels in
the difference. If even the best lag leaves D_min > 0.5 (correlation below 0.75) no repeating
response is found (``periodic=False``, multiple 1: a gas-like bed needs many periods instead).

Steady state
------------
``assess_steadiness`` takes P_in per drive period (⟨f v⟩ over each period), averages it over
blocks of one response period (a period-2 bed alternates a high and a low period: that is the
response, not unsteadiness) and fits a straight line over the J blocks:

- relative drift d = slope × (window duration) / |mean|, with its standard error σ_d;
- relative standard error of the mean s_m = (residual scatter / |mean|) / √J.

Steady ⇔ J ≥ 5, s_m ≤ 1 % and no significant drift beyond 2 %: not (|d| > 2 % and |d| > 2 σ_d).
Why these numbers: a linear drift d puts the window mean d/2 away from the end-of-window power,
so 2 % keeps that bias at 1 %; s_m ≤ 1 % knows the mean to 1 %; 1 % is the level at which P_in
and the ledger are compared and the paper's energy shares are given in whole percent. The 2σ
significance test (~95 %) keeps a stationary but noisy window from being called drifting; its
price is that, at the s_m limit (σ_d ≈ √12 s_m ≈ 3.5 %), a drift below ~7 % goes unseen —
``drift_uncertainty`` is reported so a caller can ask for more. J ≥ 5 leaves 3 degrees of
freedom for the scatter after the two-parameter fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
import math

import numpy as np

__all__ = [
    "PowerFlow", "ResponsePeriod", "Steadiness", "ImpedanceHead",
    "shaker_force", "fourier_coefficient", "power_flow", "power_per_period",
    "detect_response_period", "window_periods", "last_periods", "assess_steadiness",
    "energy_balance_mismatch", "analyse_impedance_head",
    "N_HARMONICS", "SUBHARMONIC_ENERGY", "APERIODIC_MISMATCH",
    "DRIFT_TOLERANCE", "STANDARD_ERROR_TOLERANCE", "DRIFT_SIGNIFICANCE", "MIN_BLOCKS",
]

N_HARMONICS = 10                 # harmonic content reported at k f, k = 1..10
SUBHARMONIC_ENERGY = 0.005       # e_min: AC energy fraction at f/L that makes the response L-periodic
APERIODIC_MISMATCH = 0.5         # D_min above this: no repeating response
DRIFT_TOLERANCE = 0.02           # relative drift of per-period power over the window
STANDARD_ERROR_TOLERANCE = 0.01  # relative standard error of the window mean
DRIFT_SIGNIFICANCE = 2.0         # drift counts only beyond this many standard errors
MIN_BLOCKS = 5                   # response periods needed for the straight-line fit
_TIME_RTOL = 1e-6                # uniform-sampling / period-consistency check on t


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class PowerFlow:
    """Power flow at the drive frequency over a window of whole drive periods.

    Complex amplitudes are peak phasors, x(t) = Re(X e^{iωt}), phase referenced to t = 0.
    """
    frequency: float                  # f, Hz
    periods: int                      # drive periods in the window
    samples_per_period: int
    force_amplitude: complex          # F, N
    velocity_amplitude: complex       # V, m/s
    phase: float                      # φ = φ_F − φ_V, rad, in (−π, π]
    input_power: float                # eq. 15, ½|F||V|cos φ, W
    input_power_time_domain: float    # ⟨f v⟩ over the window's samples, W
    dynamic_mass: float               # eq. 18, |F| sin φ / (ω|V|), kg
    loss_factor: float                # eq. 19, cot φ (±inf when sin φ = 0)
    mean_force: float                 # DC term of f, N
    harmonic_orders: tuple            # (1, ..., N_HARMONICS)
    harmonic_amplitudes: tuple        # |F_k| at k f, N; nan at or above Nyquist
    subharmonic_half: float           # |F| at f/2, N; nan unless periods is even
    subharmonic_third: float          # |F| at f/3, N; nan unless periods is a multiple of 3


@dataclass(frozen=True)
class ResponsePeriod:
    """Response period as a multiple of the drive period, from period-to-period mismatch."""
    multiple: int                     # response period / drive period (1 when not periodic)
    periodic: bool                    # False: no lag ≤ max_multiple repeats the signal
    lags: tuple                       # lags tested, in drive periods
    mismatch: tuple                   # D_L for each lag (0: identical, ≈1: unrelated)


@dataclass(frozen=True)
class Steadiness:
    """Steadiness of the per-period input power over the window (criterion: module docstring)."""
    steady: bool
    warning: str | None               # human-readable reason when not steady, else None
    mean_power: float                 # W
    relative_drift: float             # slope × duration / |mean|
    drift_uncertainty: float          # standard error of relative_drift
    relative_scatter: float           # residual standard deviation / |mean|, per block
    relative_standard_error: float    # relative_scatter / √blocks
    blocks: int                       # response periods used
    response_multiple: int            # drive periods per block


@dataclass(frozen=True)
class ImpedanceHead:
    """Everything ``analyse_impedance_head`` finds."""
    power_flow: PowerFlow
    response: ResponsePeriod
    steadiness: Steadiness
    window_start: float               # s, time of the first sample of the analysis window
    period_power: tuple               # ⟨f v⟩ per drive period of the window, W
    expected_mean_force: float        # static load: M_c g + W (carried) or 0 (tared), N
    static_load_mismatch: float       # (mean_force − expected) / W  (nan when W = 0)


# ----------------------------------------------------------------------------- helpers
def _as_1d(x, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-d array (got shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains nan or inf")
    return arr


def _periods(n_samples: int, samples_per_period: int) -> int:
    if int(samples_per_period) != samples_per_period or samples_per_period < 2:
        raise ValueError(f"samples_per_period must be an integer ≥ 2 (got {samples_per_period!r})")
    n, rem = divmod(n_samples, int(samples_per_period))
    if rem or n == 0:
        raise ValueError(f"{n_samples} samples are not a whole number of periods of "
                         f"{samples_per_period} samples (trim the window to n × {samples_per_period})")
    return n


def _sampling(t: np.ndarray, frequency: float, samples_per_period: int | None) -> int:
    """Samples per period from t and f (checked against the given value, if any)."""
    if not (frequency > 0 and math.isfinite(frequency)):
        raise ValueError(f"frequency must be > 0 (got {frequency!r})")
    if t.size < 2:
        raise ValueError("need at least two time samples")
    dt = np.diff(t)
    step = (t[-1] - t[0]) / (t.size - 1)
    if step <= 0 or np.max(np.abs(dt - step)) > _TIME_RTOL * step:
        raise ValueError("t must be uniformly sampled and increasing")
    spp = 1.0 / (frequency * step)
    n = int(round(spp))
    if abs(spp - n) > _TIME_RTOL * spp:
        raise ValueError(f"the sample interval {step:.6g} s does not divide the period 1/f = "
                         f"{1 / frequency:.6g} s ({spp:.6f} samples per period)")
    if samples_per_period is not None and int(samples_per_period) != n:
        raise ValueError(f"samples_per_period = {samples_per_period} but t and f give {n}")
    return n


def _bin(harmonic, periods: int) -> int:
    """DFT bin of harmonic × f in a window of `periods` periods, or ValueError."""
    h = Fraction(harmonic).limit_denominator(1000) if not isinstance(harmonic, Fraction) else harmonic
    if abs(float(h) - float(harmonic)) > 1e-12 or h < 0:
        raise ValueError(f"harmonic must be a non-negative rational number (got {harmonic!r})")
    j = h * periods
    if j.denominator != 1:
        raise ValueError(f"a window of {periods} periods has no DFT bin at {h} f: "
                         f"use a multiple of {h.denominator} periods")
    return int(j)


# ----------------------------------------------------------------------------- signals
def shaker_force(acceleration, bed_force_z, container_mass: float, gravity: float,
                 bed_weight: float = 0.0, *, static_weight: str = "carried") -> np.ndarray:
    """Force of the shaker on the container, N, positive up (Newton's law, module docstring).

    ``"carried"``: f = M_c a − F_bed,z + M_c g;  ``"tared"``: f = M_c a − F_bed,z − W.
    """
    a = _as_1d(acceleration, "acceleration")
    fb = _as_1d(bed_force_z, "bed_force_z")
    if a.shape != fb.shape:
        raise ValueError(f"acceleration and bed_force_z differ in length ({a.size} vs {fb.size})")
    if not container_mass > 0:
        raise ValueError(f"container_mass must be > 0 (got {container_mass!r})")
    if static_weight == "carried":
        static = container_mass * gravity
    elif static_weight == "tared":
        static = -bed_weight
    else:
        raise ValueError(f"static_weight must be 'carried' or 'tared' (got {static_weight!r})")
    return container_mass * a - fb + static


def fourier_coefficient(x, samples_per_period: int, harmonic=1) -> complex:
    """Complex amplitude of x at harmonic × f over a window of whole periods (exact DFT bin).

    x[n] ≈ X₀ + Σ Re(X_k e^{2πi k n / samples_per_period}): the phase is referenced to the first
    sample. ``harmonic`` may be 0 (the mean, not doubled), an integer, or a fraction such as
    ``Fraction(1, 2)`` for f/2 (the window must then hold a multiple of 2 periods). ValueError
    if the length is not a whole number of periods, the window has no bin at that frequency,
    or the frequency is at or above the Nyquist frequency.
    """
    x = _as_1d(x, "x")
    n_per = _periods(x.size, samples_per_period)
    j = _bin(harmonic, n_per)
    m = x.size
    if j == 0:
        return complex(np.mean(x))
    if 2 * j >= m:
        raise ValueError(f"harmonic {harmonic} is at or above the Nyquist frequency of "
                         f"{samples_per_period} samples per period")
    phase = 2.0 * np.pi * ((j * np.arange(m, dtype=np.int64)) % m) / m   # exact argument reduction
    return complex(2.0 / m * np.dot(x, np.exp(-1j * phase)))


def power_flow(t, velocity, force, frequency: float, samples_per_period: int | None = None) -> PowerFlow:
    """Eq. 15, 18, 19, the time-domain ⟨f v⟩ and the harmonic content of f over the window.

    ``t`` uniformly sampled over a whole number of drive periods (samples per period from t and
    f; if ``samples_per_period`` is given it must agree). Phases are referenced to t = 0.
    """
    t = _as_1d(t, "t")
    v = _as_1d(velocity, "velocity")
    f = _as_1d(force, "force")
    if not (t.size == v.size == f.size):
        raise ValueError(f"t, velocity and force differ in length ({t.size}, {v.size}, {f.size})")
    spp = _sampling(t, frequency, samples_per_period)
    n_per = _periods(t.size, spp)
    omega = 2.0 * np.pi * frequency
    to_t0 = np.exp(-1j * omega * t[0])            # window phase → phase referenced to t = 0
    F = fourier_coefficient(f, spp, 1) * to_t0
    V = fourier_coefficient(v, spp, 1) * to_t0
    if abs(V) == 0.0:
        raise ValueError("the velocity has no component at the drive frequency")
    fv = F * np.conj(V)
    with np.errstate(divide="ignore", invalid="ignore"):
        loss = float(np.float64(fv.real) / np.float64(fv.imag))
    harm = []
    for k in range(1, N_HARMONICS + 1):
        harm.append(abs(fourier_coefficient(f, spp, k)) if 2 * k * n_per < t.size else float("nan"))

    def sub(q):
        return abs(fourier_coefficient(f, spp, Fraction(1, q))) if n_per % q == 0 else float("nan")

    return PowerFlow(
        frequency=float(frequency), periods=n_per, samples_per_period=spp,
        force_amplitude=complex(F), velocity_amplitude=complex(V),
        phase=float(np.angle(fv)),
        input_power=0.5 * float(fv.real),
        input_power_time_domain=float(np.mean(f * v)),
        dynamic_mass=float(fv.imag) / (omega * abs(V) ** 2),
        loss_factor=loss,
        mean_force=float(np.mean(f)),
        harmonic_orders=tuple(range(1, N_HARMONICS + 1)),
        harmonic_amplitudes=tuple(float(h) for h in harm),
        subharmonic_half=float(sub(2)), subharmonic_third=float(sub(3)),
    )


def power_per_period(force, velocity, samples_per_period: int) -> np.ndarray:
    """⟨f v⟩ over each drive period of the window, W (one value per period)."""
    f = _as_1d(force, "force")
    v = _as_1d(velocity, "velocity")
    if f.size != v.size:
        raise ValueError(f"force and velocity differ in length ({f.size} vs {v.size})")
    n = _periods(f.size, samples_per_period)
    return (f * v).reshape(n, int(samples_per_period)).mean(axis=1)


# ----------------------------------------------------------------------------- response period
def detect_response_period(force, samples_per_period: int, *, max_multiple: int = 4,
                           subharmonic_energy: float = SUBHARMONIC_ENERGY,
                           aperiodic_mismatch: float = APERIODIC_MISMATCH) -> ResponsePeriod:
    """Response period of the force in drive periods (criterion: module docstring).

    Lags L = 1..min(max_multiple, periods − 1) are tested; the window should hold at least
    2 × max_multiple periods for the larger lags to be compared over several periods.
    """
    x = _as_1d(force, "force")
    spp = int(samples_per_period)
    n_per = _periods(x.size, spp)
    if n_per < 2:
        raise ValueError("period detection needs at least 2 drive periods")
    lags = tuple(range(1, min(int(max_multiple), n_per - 1) + 1))
    var = float(np.var(x))
    if var == 0.0:
        return ResponsePeriod(multiple=1, periodic=True, lags=lags, mismatch=tuple(0.0 for _ in lags))
    d2 = np.array([np.mean((x[L * spp:] - x[:-L * spp]) ** 2) / (2.0 * var) for L in lags])
    d2_min = float(d2.min())
    mismatch = tuple(float(np.sqrt(v)) for v in d2)
    if math.sqrt(d2_min) > aperiodic_mismatch:
        return ResponsePeriod(multiple=1, periodic=False, lags=lags, mismatch=mismatch)
    multiple = next(L for L, v in zip(lags, d2) if v <= d2_min + 2.0 * subharmonic_energy)
    return ResponsePeriod(multiple=int(multiple), periodic=True, lags=lags, mismatch=mismatch)


def window_periods(available_periods: int, response_multiple: int = 1) -> int:
    """Drive periods the analysis window should hold: the largest whole number of response
    periods that fits in ``available_periods`` (ValueError if not even one fits)."""
    if int(response_multiple) != response_multiple or response_multiple < 1:
        raise ValueError(f"response_multiple must be an integer ≥ 1 (got {response_multiple!r})")
    n = (int(available_periods) // int(response_multiple)) * int(response_multiple)
    if n == 0:
        raise ValueError(f"{available_periods} drive periods hold no whole response period "
                         f"of {response_multiple} drive periods")
    return n


def last_periods(x, samples_per_period: int, periods: int) -> np.ndarray:
    """The last ``periods`` drive periods of x (the end of a run is furthest from the transient)."""
    x = np.asarray(x)
    m = int(periods) * int(samples_per_period)
    if m <= 0 or m > x.shape[0]:
        raise ValueError(f"cannot take {periods} periods of {samples_per_period} samples "
                         f"from {x.shape[0]} samples")
    return x[x.shape[0] - m:]


# ----------------------------------------------------------------------------- steady state
def assess_steadiness(period_power, response_multiple: int = 1, *,
                      drift_tolerance: float = DRIFT_TOLERANCE,
                      standard_error_tolerance: float = STANDARD_ERROR_TOLERANCE,
                      drift_significance: float = DRIFT_SIGNIFICANCE,
                      min_blocks: int = MIN_BLOCKS) -> Steadiness:
    """Is the per-period input power steady over the window? (criterion: module docstring)

    ``period_power`` is ⟨f v⟩ per drive period (``power_per_period``); its length must be a
    whole number of response periods (``window_periods``).
    """
    p = _as_1d(period_power, "period_power")
    r = int(response_multiple)
    if r < 1 or p.size % r:
        raise ValueError(f"{p.size} periods are not a whole number of response periods of {r}")
    blocks = p.reshape(-1, r).mean(axis=1)
    J = blocks.size
    mean = float(blocks.mean())
    scale = abs(mean)
    nan = float("nan")
    if J < 3:
        return Steadiness(False, f"only {J} response period(s) of {r} drive period(s): at least "
                          f"{min_blocks} are needed to judge steadiness", mean, nan, nan, nan, nan, J, r)
    j = np.arange(J, dtype=float) - (J - 1) / 2.0
    sxx = float(np.sum(j * j))
    slope = float(np.sum(j * (blocks - mean)) / sxx)
    resid = blocks - mean - slope * j
    s_res = float(np.sqrt(np.sum(resid ** 2) / (J - 2)))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = lambda x: float(np.float64(x) / np.float64(scale)) if (scale > 0 or x != 0) else 0.0
        drift = rel(slope * J)
        drift_err = rel(s_res / math.sqrt(sxx) * J)
        scatter = rel(s_res)
    sem = scatter / math.sqrt(J)

    problems = []
    if J < min_blocks:
        problems.append(f"only {J} response periods (need ≥ {min_blocks})")
    if scale == 0.0 and (slope != 0.0 or s_res != 0.0):
        problems.append("the mean input power is zero, so relative drift and scatter are undefined")
    else:
        if abs(drift) > drift_tolerance and abs(drift) > drift_significance * drift_err:
            problems.append(f"per-period input power drifts by {100 * drift:+.2g} % (± {100 * drift_err:.2g} %) "
                            f"over the window (tolerance {100 * drift_tolerance:.2g} %): the transient "
                            f"has not died out, run more transient periods")
        if sem > standard_error_tolerance:
            problems.append(f"the window mean is known only to {100 * sem:.2g} % (tolerance "
                            f"{100 * standard_error_tolerance:.2g} %; scatter {100 * scatter:.2g} % per "
                            f"response period over {J}): analyse more periods (drive.analysis_periods)")
    warning = None
    if problems:
        warning = f"input power not steady (mean {mean:.4g} W): " + "; ".join(problems)
    return Steadiness(steady=not problems, warning=warning, mean_power=mean, relative_drift=drift,
                      drift_uncertainty=drift_err, relative_scatter=scatter,
                      relative_standard_error=sem, blocks=J, response_multiple=r)


def energy_balance_mismatch(input_power: float, dissipation_rate: float, stored_energy_rate: float) -> float:
    """Relative mismatch of the energy books: (dissipation + dE_stored/dt − P_in) / |P_in|.

    Positive when the ledger accounts for more power than the impedance head put in. All three
    in W, over the same window. When P_in = 0 the result is 0 if the others are 0 too, else
    ±inf.
    """
    p, d, s = float(input_power), float(dissipation_rate), float(stored_energy_rate)
    excess = d + s - p
    if p == 0.0:
        return 0.0 if excess == 0.0 else math.copysign(math.inf, excess)
    return excess / abs(p)


# ----------------------------------------------------------------------------- all together
def analyse_impedance_head(t, velocity, acceleration, bed_force_z, container_mass: float,
                           frequency: float, samples_per_period: int, gravity: float,
                           bed_weight: float, *, static_weight: str = "carried",
                           max_multiple: int = 4) -> ImpedanceHead:
    """Shaker force, response period, analysis window, power flow and steadiness in one call.

    The response period is detected on all the samples given; the analysis window is then the
    last whole number of response periods (``window_periods``), on which the power flow, the
    per-period power and the steadiness are computed.
    """
    t = _as_1d(t, "t")
    v = _as_1d(velocity, "velocity")
    if t.size != v.size:
        raise ValueError(f"t and velocity differ in length ({t.size} vs {v.size})")
    spp = _sampling(t, frequency, samples_per_period)
    f = shaker_force(acceleration, bed_force_z, container_mass, gravity, bed_weight,
                     static_weight=static_weight)
    if f.size != t.size:
        raise ValueError(f"t and the force signals differ in length ({t.size} vs {f.size})")
    n_avail = _periods(t.size, spp)
    if n_avail < 2:
        # a one-period window (drive.analysis_periods = 1 is a valid case) has no second
        # period to compare with: analyse it as one drive period, not shown to repeat
        response = ResponsePeriod(multiple=1, periodic=False, lags=(), mismatch=())
    else:
        response = detect_response_period(f, spp, max_multiple=max_multiple)
    n_win = window_periods(n_avail, response.multiple)
    tw, vw, fw = (last_periods(x, spp, n_win) for x in (t, v, f))
    pf = power_flow(tw, vw, fw, frequency, spp)
    pp = power_per_period(fw, vw, spp)
    steady = assess_steadiness(pp, response.multiple)
    expected = container_mass * gravity + bed_weight if static_weight == "carried" else 0.0
    mismatch = (pf.mean_force - expected) / bed_weight if bed_weight else float("nan")
    return ImpedanceHead(power_flow=pf, response=response, steadiness=steady,
                         window_start=float(tw[0]), period_power=tuple(float(x) for x in pp),
                         expected_mean_force=float(expected), static_load_mismatch=float(mismatch))
