"""Virtual impedance head (coupling.analysis.impedance): power flow eq. 15/18/19 on signals with a known
answer, a linear oscillator integrated through its transient, period doubling, steadiness.

Expected values are computed here from the formulas (phasors, complex impedance), never copied
from a previous run.
"""

from __future__ import annotations

from fractions import Fraction
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from coupling.analysis.impedance import (
    PowerFlow,
    analyse_impedance_head,
    assess_steadiness,
    detect_response_period,
    energy_balance_mismatch,
    fourier_coefficient,
    last_periods,
    power_flow,
    power_per_period,
    shaker_force,
    window_periods,
)

G = 9.79            # PHYSICS §1
F_DRIVE = 100.0     # Hz (paper state e)
OMEGA = 2 * np.pi * F_DRIVE
SPP = 50            # dem.record_rate default: 50 samples per period
ROUND = 1e-12       # rounding only: DFT over whole periods of a sampled sinusoid has no leakage


def grid(periods: int, spp: int = SPP, start_period: float = 0.0) -> np.ndarray:
    """Uniform samples of `periods` whole drive periods starting at start_period × T."""
    n0 = round(start_period * spp)
    return (n0 + np.arange(periods * spp)) / (spp * F_DRIVE)


# ----------------------------------------------------------------------------- Fourier bin
def test_fourier_coefficient_recovers_phasor_of_each_harmonic():
    """x = Σ A_k cos(kωt + θ_k): the DFT bin at k f over whole periods is A_k e^{iθ_k} exactly."""
    t = grid(6)
    comps = {1: (2.0, 0.3), 2: (0.5, -1.1), 7: (0.1, 2.9), Fraction(1, 2): (0.7, 0.4), Fraction(1, 3): (0.2, -2.0)}
    x = 0.25 + sum(a * np.cos(float(k) * OMEGA * t + th) for k, (a, th) in comps.items())
    for k, (a, th) in comps.items():
        assert fourier_coefficient(x, SPP, k) == pytest.approx(a * np.exp(1j * th), rel=ROUND, abs=ROUND)
    assert fourier_coefficient(x, SPP, 0) == pytest.approx(0.25, rel=ROUND)
    assert abs(fourier_coefficient(x, SPP, 3)) < ROUND   # absent harmonic: no leakage


def test_fourier_coefficient_rejects_partial_windows_and_missing_bins():
    """An exact bin needs a whole number of periods (and of 2 periods for f/2); below Nyquist."""
    x = np.cos(OMEGA * grid(3))
    with pytest.raises(ValueError, match="whole number of periods"):
        fourier_coefficient(x[:-1], SPP)
    with pytest.raises(ValueError, match="multiple of 2 periods"):
        fourier_coefficient(x, SPP, Fraction(1, 2))
    with pytest.raises(ValueError, match="Nyquist"):
        fourier_coefficient(x, SPP, SPP // 2)


# ----------------------------------------------------------------------------- eq. 15, 18, 19
@pytest.mark.parametrize("phi_f, phi_v", [(0.7, 0.2), (2.5, -0.4), (-1.2, 0.9), (0.0, 1.0)])
def test_power_flow_eq15_18_19_exact_for_known_phasors(phi_f, phi_v):
    """f = |F| cos(ωt + φ_F) + DC + harmonics, v = |V| cos(ωt + φ_V): eq. 15, 18, 19 from the
    phasors to rounding; harmonics and DC do no work, so ⟨f v⟩ equals eq. 15 too."""
    F0, V0 = 3.2, 0.031
    t = grid(12, start_period=3.37)          # window not starting at t = 0: phases still from t = 0
    v = V0 * np.cos(OMEGA * t + phi_v)
    f = 4.0 + F0 * np.cos(OMEGA * t + phi_f) + 0.8 * np.cos(3 * OMEGA * t + 1.0) + 0.3 * np.cos(0.5 * OMEGA * t)
    pf = power_flow(t, v, f, F_DRIVE)
    phi = math.remainder(phi_f - phi_v, 2 * math.pi)
    assert pf.phase == pytest.approx(phi, rel=ROUND, abs=ROUND)
    assert pf.force_amplitude == pytest.approx(F0 * np.exp(1j * phi_f), rel=ROUND)
    assert pf.velocity_amplitude == pytest.approx(V0 * np.exp(1j * phi_v), rel=ROUND)
    assert pf.input_power == pytest.approx(0.5 * F0 * V0 * math.cos(phi), rel=ROUND)
    assert pf.input_power_time_domain == pytest.approx(0.5 * F0 * V0 * math.cos(phi), rel=ROUND)
    assert pf.dynamic_mass == pytest.approx(F0 * math.sin(phi) / (OMEGA * V0), rel=ROUND)
    assert pf.loss_factor == pytest.approx(1.0 / math.tan(phi), rel=ROUND)
    assert pf.mean_force == pytest.approx(4.0, rel=ROUND)
    assert pf.harmonic_amplitudes[0] == pytest.approx(F0, rel=ROUND)
    assert pf.harmonic_amplitudes[2] == pytest.approx(0.8, rel=ROUND)
    assert pf.harmonic_amplitudes[1] < ROUND
    assert pf.subharmonic_half == pytest.approx(0.3, rel=ROUND)
    assert pf.subharmonic_third < ROUND


def test_rigid_mass_has_dynamic_mass_M_and_no_loss():
    """f = M a with v = V cos ωt: F = iωM V leads V by 90°, so m = M > 0 and α_c = cot 90° = 0."""
    M, V0 = 0.25, 0.031
    t = grid(8)
    v = V0 * np.cos(OMEGA * t)
    a = -V0 * OMEGA * np.sin(OMEGA * t)
    pf = power_flow(t, v, shaker_force(a, np.zeros_like(a), M, G), F_DRIVE)
    assert pf.phase == pytest.approx(math.pi / 2, rel=ROUND)
    assert pf.dynamic_mass == pytest.approx(M, rel=ROUND)
    assert abs(pf.loss_factor) < ROUND
    assert abs(pf.input_power) < ROUND * 0.5 * M * OMEGA * V0**2
    assert pf.mean_force == pytest.approx(M * G, rel=ROUND)   # carried static weight: DC only


def test_parallel_mass_spring_dashpot_impedance():
    """Container of mass M tied to ground by a spring k and dashpot c (all at the container's
    velocity): Z = c + k/(iω) + iωM, so m = M − k/ω², α_c = Re Z / Im Z, P_in = ½ c |V|²."""
    M, k, c, V0 = 0.25, 2.0e5, 30.0, 0.02
    t = grid(10)
    x = V0 / OMEGA * np.sin(OMEGA * t)
    v = V0 * np.cos(OMEGA * t)
    a = -V0 * OMEGA * np.sin(OMEGA * t)
    f = M * a + c * v + k * x
    Z = c + k / (1j * OMEGA) + 1j * OMEGA * M
    pf = power_flow(t, v, f, F_DRIVE)
    assert pf.input_power == pytest.approx(0.5 * Z.real * V0**2, rel=ROUND)
    assert pf.dynamic_mass == pytest.approx(Z.imag / OMEGA, rel=ROUND)
    assert pf.loss_factor == pytest.approx(Z.real / Z.imag, rel=ROUND)


def test_shaker_force_sign_from_newton():
    """M_c a = f + F_bed − M_c g: a bed pushing the container down (F_bed < 0) needs more shaker
    force; tared to the static load the mean is zero when ⟨F_bed⟩ = −W."""
    a, fb = np.array([0.0, 2.0]), np.array([-5.0, -5.0])
    M, W = 0.25, 5.0
    assert shaker_force(a, fb, M, G) == pytest.approx(M * a - fb + M * G, rel=ROUND)
    assert shaker_force(a, fb, M, G, W, static_weight="tared") == pytest.approx(M * a, rel=ROUND)


# ----------------------------------------------------------------------------- integrated oscillator
def oscillator_run(periods_transient=30, periods_window=12):
    """Bed = mass m_b on spring k and dashpot c inside a rigid container of mass M_c, container
    driven at v = V cos ωt (Γ = 2), under gravity; integrated from rest (a real transient)."""
    m_b, M_c = 0.557, 0.25
    fn, zeta = 140.0, 0.2
    k = m_b * (2 * np.pi * fn) ** 2
    c = 2 * zeta * math.sqrt(k * m_b)
    V0 = 2.0 * G / OMEGA
    a_c = lambda t: -V0 * OMEGA * np.sin(OMEGA * t)

    def rhs(t, y):                     # y = (u, u̇), u = z_bed − z_container
        u, du = y
        return [du, (-k * u - c * du) / m_b - G - a_c(t)]

    t = grid(periods_window, start_period=periods_transient)
    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-16)
    assert sol.success
    u, du = sol.y
    bed_force = k * u + c * du         # force of the bed on the container (reaction of spring + dashpot)
    K = c + k / (1j * OMEGA)           # spring ∥ dashpot
    Z = 1j * OMEGA * M_c + 1j * OMEGA * m_b * K / (1j * OMEGA * m_b + K)   # M_c + (m_b in series with K)
    return dict(t=t, v=V0 * np.cos(OMEGA * t), a=a_c(t), bed_force=bed_force, M_c=M_c,
                W=m_b * G, Z=Z, V0=V0, decay=zeta * 2 * np.pi * fn * periods_transient / F_DRIVE)


def test_integrated_oscillator_matches_analytic_impedance():
    """A linear mass–spring–dashpot in the container, integrated with solve_ivp through the
    transient: P_in = ½ Re Z |V|², m = Im Z / ω, α_c = Re Z / Im Z with Z = iωM_c + (iωm_b ∥ K)."""
    r = oscillator_run()
    assert r["decay"] > 35                   # ζ ω_n t: free oscillation decayed below e^{-35}
    f = shaker_force(r["a"], r["bed_force"], r["M_c"], G)
    pf = power_flow(r["t"], r["v"], f, F_DRIVE, SPP)
    Z, V0 = r["Z"], r["V0"]
    # 0.1 % was asked; the integrator (rtol 1e-12) and the e^{-35} transient leave ~1e-12, so
    # 1e-6 still has a wide margin and would catch a leak or a sign error far below 0.1 %
    rtol = 1e-6
    assert pf.input_power == pytest.approx(0.5 * Z.real * V0**2, rel=rtol)
    assert pf.input_power_time_domain == pytest.approx(0.5 * Z.real * V0**2, rel=rtol)
    assert pf.dynamic_mass == pytest.approx(Z.imag / OMEGA, rel=rtol)
    assert pf.loss_factor == pytest.approx(Z.real / Z.imag, rel=rtol)
    # static weight: the carried load M_c g + W is the DC term only
    assert pf.mean_force == pytest.approx(r["M_c"] * G + r["W"], rel=rtol)


def test_analyse_impedance_head_on_integrated_oscillator():
    """The whole chain on the oscillator: period 1, steady, static load matched, and the same
    P_in whether the static weight is carried or tared (a constant does no work)."""
    r = oscillator_run()
    Z, V0 = r["Z"], r["V0"]
    args = (r["t"], r["v"], r["a"], r["bed_force"], r["M_c"], F_DRIVE, SPP, G, r["W"])
    head = analyse_impedance_head(*args)
    tared = analyse_impedance_head(*args, static_weight="tared")
    assert head.response.multiple == 1 and head.response.periodic
    assert head.steadiness.steady, head.steadiness.warning
    assert head.power_flow.periods == 12
    assert head.power_flow.input_power == pytest.approx(0.5 * Z.real * V0**2, rel=1e-6)  # as above
    assert abs(head.static_load_mismatch) < 1e-6           # ⟨F_bed⟩ = −W in the periodic state
    assert abs(tared.static_load_mismatch) < 1e-6
    assert tared.power_flow.input_power == pytest.approx(head.power_flow.input_power, rel=ROUND)
    assert tared.power_flow.dynamic_mass == pytest.approx(head.power_flow.dynamic_mass, rel=ROUND)
    # per-period power averages to the window's ⟨f v⟩
    assert np.mean(head.period_power) == pytest.approx(head.power_flow.input_power_time_domain, rel=ROUND)


def test_transient_of_integrated_oscillator_is_flagged_unsteady():
    """Right after start-up (0 transient periods) the bed's free oscillation still decays: the
    per-period power drifts and the steadiness flag says so."""
    r = oscillator_run(periods_transient=0, periods_window=12)
    f = shaker_force(r["a"], r["bed_force"], r["M_c"], G)
    s = assess_steadiness(power_per_period(f, r["v"], SPP))
    assert not s.steady
    assert s.warning and "not steady" in s.warning


# ----------------------------------------------------------------------------- period doubling
def lift_off_force(periods, every=2, noise=0.0, seed=0):
    """Impact force of a bed that lands once every `every` drive periods: a Gaussian pulse per
    landing on top of the container's inertial force, plus white noise."""
    t = grid(periods)
    T = 1 / F_DRIVE
    f = 0.25 * 50.0 * np.cos(OMEGA * t)
    landing = (np.floor(t / T + 1e-9) % every == 0)
    phase = (t / T) % 1.0
    f += 40.0 * landing * np.exp(-0.5 * ((phase - 0.4) / 0.03) ** 2)
    rng = np.random.default_rng(seed)
    return t, f + noise * rng.standard_normal(t.size)


@pytest.mark.parametrize("every", [2, 3, 4])
def test_lift_off_every_nth_cycle_is_detected(every):
    """A bed that lands every 2nd (3rd, 4th) cycle has response period 2T (3T, 4T)."""
    _, f = lift_off_force(24, every=every, noise=0.5)
    rp = detect_response_period(f, SPP)
    assert rp.periodic and rp.multiple == every, rp


def test_subharmonic_component_detected_and_pure_harmonic_with_noise_not():
    """f = cos ωt + 0.3 cos(ωt/2 + 0.5) + harmonics + noise is period 2T (D₁² = 2e ≫ 2 e_min);
    without the sub-harmonic, noise at 20 % of the amplitude does not fake a doubling."""
    t = grid(16)
    rng = np.random.default_rng(1)
    base = np.cos(OMEGA * t) + 0.2 * np.cos(2 * OMEGA * t + 1.0)
    noise = 0.2 * rng.standard_normal(t.size)
    doubled = detect_response_period(base + 0.3 * np.cos(0.5 * OMEGA * t + 0.5) + noise, SPP)
    plain = detect_response_period(base + noise, SPP)
    assert doubled.periodic and doubled.multiple == 2, doubled
    assert plain.periodic and plain.multiple == 1, plain


def test_random_force_is_reported_aperiodic():
    """White noise repeats at no lag: periodic=False (multiple 1, so any whole window is usable)."""
    f = np.random.default_rng(2).standard_normal(16 * SPP)
    rp = detect_response_period(f, SPP)
    assert not rp.periodic and rp.multiple == 1


def test_window_of_whole_response_periods_removes_subharmonic_leakage():
    """With a sub-harmonic, a window of an odd number of periods leaks f/2 into the f bin; the
    window from window_periods (a multiple of 2) gives eq. 15 exactly."""
    t = grid(15)
    v = 0.03 * np.cos(OMEGA * t)
    f = 2.0 * np.cos(OMEGA * t + 0.6) + 1.0 * np.cos(0.5 * OMEGA * t + 0.3)
    exact = 0.5 * 2.0 * 0.03 * math.cos(0.6)
    n = window_periods(15, detect_response_period(f, SPP).multiple)
    assert n == 14
    good = power_flow(last_periods(t, SPP, n), last_periods(v, SPP, n), last_periods(f, SPP, n), F_DRIVE)
    bad = power_flow(t, v, f, F_DRIVE)
    assert good.input_power == pytest.approx(exact, rel=ROUND)
    # leakage of f/2 into the f bin of 15 periods is up to 2b/(π n) = 4 % of |F| (phase-dependent);
    # 1e-3 is far above rounding and well below that bound
    assert abs(bad.input_power / exact - 1) > 1e-3
    assert math.isnan(bad.subharmonic_half) and good.subharmonic_half == pytest.approx(1.0, rel=ROUND)


def test_window_periods_is_a_multiple_of_the_response_period():
    assert window_periods(15, 1) == 15
    assert window_periods(15, 2) == 14
    assert window_periods(15, 4) == 12
    with pytest.raises(ValueError):
        window_periods(3, 4)


# ----------------------------------------------------------------------------- steadiness
def test_steady_per_period_power_is_steady():
    """Stationary power with 0.5 % scatter over 40 periods: s_m ≈ 0.08 % ≪ 1 %, no drift."""
    p = 1.0 + 0.005 * np.random.default_rng(3).standard_normal(40)
    s = assess_steadiness(p)
    assert s.steady and s.warning is None
    assert s.mean_power == pytest.approx(1.0, rel=0.01)


def test_drifting_per_period_power_is_flagged():
    """A 10 % rise over the window (≫ 2 % tolerance, ≫ 2σ_d at 0.5 % scatter) is not steady."""
    J = 40
    p = (1.0 + 0.10 * np.arange(J) / J) * (1.0 + 0.005 * np.random.default_rng(4).standard_normal(J))
    s = assess_steadiness(p)
    assert not s.steady
    assert "drifts" in s.warning
    assert s.relative_drift == pytest.approx(0.10 / 1.05, rel=0.1)   # slope × J / mean; 10 % scatter of the fit


def test_too_noisy_or_too_short_windows_are_not_steady():
    """Scatter 30 % over 10 periods leaves the mean uncertain by ~10 % (> 1 %); 3 periods cannot
    be fitted with a scatter estimate."""
    noisy = assess_steadiness(1.0 + 0.3 * np.random.default_rng(5).standard_normal(10))
    assert not noisy.steady and "known only" in noisy.warning
    short = assess_steadiness([1.0, 1.0, 1.0])
    assert not short.steady and "need" in short.warning


def test_period_doubled_power_is_steady_per_response_period():
    """A period-2 bed alternates high and low per-period power: unsteady per drive period,
    steady per response period of 2."""
    p = np.tile([1.6, 0.4], 20) * (1.0 + 0.002 * np.random.default_rng(6).standard_normal(40))
    assert not assess_steadiness(p, 1).steady
    assert assess_steadiness(p, 2).steady
    with pytest.raises(ValueError):
        assess_steadiness(p[:-1], 2)


# ----------------------------------------------------------------------------- energy books
def test_energy_balance_mismatch():
    """(dissipation + dE/dt − P_in)/|P_in|: zero when the books close, the excess otherwise."""
    assert energy_balance_mismatch(2.0, 1.5, 0.5) == 0.0
    assert energy_balance_mismatch(2.0, 1.5, 0.52) == pytest.approx(0.01, rel=ROUND * 100)
    assert energy_balance_mismatch(2.0, 1.5, 0.48) == pytest.approx(-0.01, rel=ROUND * 100)
    assert energy_balance_mismatch(0.0, 0.0, 0.0) == 0.0
    assert energy_balance_mismatch(0.0, 1.0, 0.0) == math.inf


def test_power_flow_rejects_inconsistent_sampling():
    """t must be uniform, divide the period, and cover whole periods."""
    t = grid(4)
    v = np.cos(OMEGA * t)
    with pytest.raises(ValueError, match="whole number"):
        power_flow(t[:-3], v[:-3], v[:-3], F_DRIVE)
    with pytest.raises(ValueError, match="does not divide"):
        power_flow(t, v, v, F_DRIVE * 1.01)
    with pytest.raises(ValueError, match="samples_per_period"):
        power_flow(t, v, v, F_DRIVE, samples_per_period=SPP + 1)
    assert isinstance(power_flow(t, v, v, F_DRIVE), PowerFlow)
