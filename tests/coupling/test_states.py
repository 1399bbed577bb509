"""The vibration-state measures (coupling.analysis.states) against analytic and constructed
cases, and the classifier's label under softened contacts on a small DEM bed."""

import math

import numpy as np
import pytest

from coupling.analysis import states as S


def test_completely_inelastic_bed_flies_one_whole_period_at_gamma_sqrt_1_plus_pi2():
    # leaving at Γ sin θ0 = 1 with speed Γ cos θ0 (units g/ω², 1/ω), a flight of exactly one
    # period lands where it left: v0 2π - (2π)²/2 = 0, so Γ cos θ0 = π and Γ² = 1 + π². Just
    # below it the bed lands a little before the next take-off (at it, landing and take-off
    # coincide and the model is marginal)
    gamma = math.sqrt(1 + math.pi ** 2) - 1e-3
    assert S.inelastic_bed_flight(gamma) == pytest.approx(1.0, abs=1e-3)
    assert S.inelastic_bed_flight(gamma) < 1.0
    assert S.inelastic_bed_flight(0.8) == 0.0


def _inelastic_period_one(gamma):
    """Takeoff and landing phases of the period-one inelastic bed, solved here on a fine grid."""
    th0 = math.asin(1 / gamma)
    t = np.linspace(th0 + 1e-6, th0 + 2 * math.pi, 400001)
    gap = gamma * math.sin(th0) + gamma * math.cos(th0) * (t - th0) - 0.5 * (t - th0) ** 2 - gamma * np.sin(t)
    return th0, t[np.argmax(gap < 0)]


@pytest.mark.parametrize("gamma", [1.2, 2.0, 3.0])
def test_flight_fraction_of_a_synthetic_bouncing_bed(gamma):
    # centre-of-mass velocity of an inelastic bed over 5 periods sampled 50 times a period; the
    # interval-mean wall force is M (Δv / Δt + g): zero in flight, the landing's impulse in
    # its interval, M (g + a_plate) on the plate
    th0, th1 = _inelastic_period_one(gamma)
    M, g, omega = 0.065, 9.79, 2 * math.pi * 100.0
    theta = np.linspace(0, 10 * math.pi, 251)
    ph = (theta - th0) % (2 * math.pi)
    flying = ph < th1 - th0
    # velocities in units of g / ω
    v = np.where(flying, gamma * math.cos(th0) - ph, gamma * np.cos(theta))
    dt = (theta[1] - theta[0]) / omega
    force = M * (np.diff(v) * g / omega / dt + g)
    expected = (th1 - th0) / (2 * math.pi)
    assert S.inelastic_bed_flight(gamma) == pytest.approx(expected, abs=2e-3)
    # an interval counts as flight only when it lies wholly in it: the record resolves 1/50 of
    # the period at each end
    assert S.flight_fraction(force, M * g) == pytest.approx(expected, abs=2 / 50)
    assert S.flight_fraction(M * g * np.ones(50), M * g) == 0.0


def _cubic(n, d):
    i = np.arange(n)
    return np.stack(np.meshgrid(i, i, i, indexing="ij"), -1).reshape(-1, 3).astype(float) * d


def test_enduring_coordination_counts_only_contacts_that_last():
    n, d = 4, 2e-3
    x = _cubic(n, d)
    # a simple-cubic block: 3 n² (n - 1) touching pairs, 6 (n - 1) / n per particle
    z_e, z_g = S.enduring_coordination(np.stack([x, x]), d / 2)
    assert z_e == pytest.approx(6 * (n - 1) / n) and z_g == pytest.approx(6 * (n - 1) / n)
    # odd x-columns slide up half a diameter: x-neighbours part (gap 0.118 d), y and z pairs stay
    y = x.copy()
    y[(np.round(x[:, 0] / d) % 2) == 1, 2] += d / 2
    z_e, z_g = S.enduring_coordination(np.stack([x, y]), d / 2)
    assert z_e == pytest.approx(4 * (n - 1) / n)
    assert z_g == pytest.approx((6 + 4) * (n - 1) / n / 2)
    # within the tolerance (a gap of 1 % of d, or an overlap of 0.5 % d from a contact spring)
    # a pair counts; a gap of 3 % does not
    for scale, touching in ((1.01, True), (0.995, True), (1.03, False)):
        z_e, _ = S.enduring_coordination(np.stack([x * scale] * 2), d / 2)
        assert (z_e == pytest.approx(6 * (n - 1) / n)) is touching and (z_e == 0.0) is not touching


def _square_bed(m, layers, d):
    """A simple-square stack of m × m columns and ``layers`` layers, touching, on the floor z = 0,
    with the floor area that top_count reads as m² balls a layer."""
    x = np.stack(np.meshgrid(np.arange(m), np.arange(m), np.arange(layers), indexing="ij"), -1).reshape(-1, 3) * d
    x[:, 2] += d / 2
    return x.astype(float), m * m * 2 * math.sqrt(3) * (d / 2) ** 2


@pytest.mark.parametrize("layers", [2, 6])
def test_enduring_ratio_is_depth_free_where_z_e_is_not(layers):
    m, d = 6, 2e-3
    x, area = _square_bed(m, layers, d)
    top = S.top_count(len(x), area, d / 2)
    assert top == 2 * m * m  # the top two layers
    h = 4 * (m - 1) / m  # in-layer partners per particle of an m × m square layer
    # at rest: Z_e grows with depth (in-layer pairs, plus 2 (L - 1) / L vertical), the ratio is 1
    z_e, _ = S.enduring_coordination(np.stack([x, x]), d / 2)
    assert z_e == pytest.approx(h + 2 * (layers - 1) / layers)
    rest = S.rest_coordination(x, d / 2, area)
    below = 1.0 if layers > 2 else 0.0  # a neighbour under the second layer, or the floor (not counted)
    assert rest == pytest.approx(h + 1 + below / 2)
    assert S.top_coordination(np.stack([x, x]), d / 2, top) / rest == pytest.approx(1.0)
    # the top layer flies off (its balls 3 d apart, 10 d up): its pairs all break in the next frame
    y = x.copy()
    up = np.round(x[:, 2] / d - 0.5) == layers - 1
    y[up] = y[up] * np.array([3.0, 3.0, 0.0]) + np.array([0.0, 0.0, (layers + 10) * d])
    ratio = S.top_coordination(np.stack([x, y]), d / 2, top) / rest
    assert ratio == pytest.approx((h + below) / (2 * (h + 1 + below / 2)))
    # 0.385 at 2 layers, 0.448 at 6: within 0.07 of each other, a fifth of the width of the
    # classifier's intermediate band (GAS_RATIO 0.27 to MICRO_RATIO 0.62), the difference being
    # the floor, whose contacts are not counted; the whole bed's Z_e over its count at rest
    # would read 0.385 and 0.822
    assert abs(ratio - (h / (2 * (h + 1)))) <= 0.07
    z_e_flown, _ = S.enduring_coordination(np.stack([x, y]), d / 2)
    whole = z_e_flown / (h + 2 * (layers - 1) / layers)
    assert whole == pytest.approx(0.385 if layers == 2 else 0.822, abs=1e-3)


def test_half_period_profile_packing_and_top_energy():
    d, area = 2e-3, 1e-3
    count = np.array([100.0, 100.0, 50.0, 0.0])
    ke = np.array([1.0, 1.0, 3.0, 0.0]) * count * 1e-6  # J: 3x the energy per particle on top
    packing, top = S.half_period_profile(count, ke, diameter=d, floor_area=area, top_share=0.1)
    phi = count * (math.pi * d ** 3 / 6) / (area * d)
    assert packing == pytest.approx((count * phi).sum() / count.sum())
    # the top tenth (25 particles) lies in the top bin: 3e-6 J each over the mean 1.4e-6
    assert top == pytest.approx(3.0 / ((100 + 100 + 150) / 250))


def test_shaking_strength_is_gamma_times_amplitude_over_diameter():
    f, gamma, g, d = 100.0, 6.0, 9.79, 2e-3
    omega = 2 * math.pi * f
    a = gamma * g / omega ** 2
    assert S.shaking_strength(a, omega, g, d) == pytest.approx(gamma * a / d, rel=1e-12)


def _small_bed(gamma, scale, frequency=100.0):
    return {"case": {"name": f"soft{scale}", "seed": 3, "physics": ["dem"], "fidelity": "fast"},
            "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 300},
            "container": {"material": "pmma", "inner_diameter": 20.0e-3, "inner_height": 20.0e-3,
                          "wall_thickness": 3.0e-3, "lid": True},
            "drive": {"frequency": frequency, "gamma": gamma, "transient_periods": 3, "analysis_periods": 2},
            "dem": {"settle_time": 0.05, "time_step_fraction": 0.5, "stiffness_scale": scale}}


# Γ 3 read micro-vibration by Z_e (3.1-3.3 lasting pairs per particle: over round 3's 1.7) and
# reads intermediate by the ratio of round 4 (0.55-0.59 of the count at rest, under MICRO_RATIO)
@pytest.mark.parametrize("gamma, label", [(0.8, "solid-like"), (3.0, "intermediate")])
def test_label_unchanged_when_contacts_are_softened_tenfold(tmp_path, gamma, label):
    from coupling.case import resolve_case
    from coupling.pipeline import run_case

    got = {}
    # 0.03: the softest rung fidelity = "auto" allows a 2-layer bed at 100 Hz (contact resonance
    # >= 5.86 f); this 4-layer bed gets real stiffness from auto, but the measures must not care
    for scale in (0.03, 0.3):  # contacts 10x stiffer: the contact time 2.5x shorter
        e = run_case(resolve_case(_small_bed(gamma, scale)), tmp_path / str(scale), progress=False).energy
        got[scale] = str(e.vibration_state.values)
    assert got == {0.03: label, 0.3: label}


def test_period_excursion_ignores_drift():
    f, spp, periods = 50.0, 50, 6
    t = np.arange(periods * spp + 1) / (spp * f)
    z = 3e-6 * np.sin(2 * np.pi * f * t) - 2e-5 * t / t[-1]  # 6 µm a period, sinking 20 µm over the window
    # each period: the sine's 6 µm (sampled 50 times a period: its crests fall 0.2 % short)
    # plus at most one period's sinking
    assert 0.997 * 6e-6 <= S.period_excursion(z, t, f) <= 6e-6 + 2e-5 / periods
    assert S.period_excursion(3e-6 * np.sin(2 * np.pi * f * t), t, f) == pytest.approx(6e-6, rel=3e-3)
    assert np.ptp(z) > 3 * S.period_excursion(z, t, f)


def test_classify_reads_its_measures_in_the_stated_order():
    base = {"lift_over_amplitude": 2.0, "flight_fraction": 0.3, "lift": 0.1, "enduring_ratio": 0.4,
            "enduring_coordination": 7.8}  # a deep bed's Z_e: not read
    label = lambda **kw: S.classify({**base, **kw})
    assert label(lift_over_amplitude=0.1, flight_fraction=0.0) == "solid-like"
    # rides with the cup but leaves its floor (a bouncing bed near Γ = 1): not solid-like
    assert label(lift_over_amplitude=0.1, enduring_ratio=1.2) == "micro-vibration"
    assert label(lift=0.6, enduring_ratio=1.2) == "strong"  # lift decides before contacts
    assert label(enduring_ratio=S.MICRO_RATIO) == "micro-vibration"
    assert label() == "intermediate"
    assert label(enduring_ratio=0.2) == "gas-like"
    assert label(enduring_ratio=float("nan")) == "intermediate"  # no frames, or no bed at rest
