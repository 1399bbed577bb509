"""Sound generated inside the cup and sound radiated (coupling.stages.sound_ledger, acoustic.interior)
against independently computed answers."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import spherical_jn, spherical_yn

from acoustic.interior import boundary_layer_absorption, interior_shares
from acoustic.sources import band_energies
from coupling.case import resolve_case
from coupling.stages.dem import build
from coupling.stages.sound import SoundRecorder, wall_plate
from coupling.stages.sound_ledger import FATES, sound_ledger
from dem.simulation import Simulation

EDGES = (20.0, 20e3, 50e3)
RADIUS = 1e-3
V = 1.0  # m/s, each ball: 2 m/s approach


def pair_case():
    """Two steel balls, no gravity, in a still cup wide enough that neither reaches a wall."""
    return resolve_case({
        "case": {"name": "pair", "seed": 1, "physics": ["dem", "acoustic"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2 * RADIUS, "count": 2},
        "container": {"material": "pmma", "inner_diameter": 40e-3, "inner_height": 20e-3,
                      "wall_thickness": 5e-3, "lid": True},
        "drive": {"frequency": 100.0, "amplitude": 1e-12, "transient_periods": 0, "analysis_periods": 1},
        "interactions": {"steel_304/steel_304": {"restitution": 0.99, "sliding_friction": 0.3,
                                                 "rolling_friction": 0.0}},
        "dem": {"gravity": 0.0, "stiffness_scale": 1.0},
        "acoustic": {"f_max": 1.0e6, "segment": 2.0e-4},
    })


def hertz_force(case, t):
    """Elastic Hertz force of the head-on impact, from its own ODE: m* δ'' = -(4/3) E* √R* δ^1.5."""
    pm = case.particle_material
    m = pm.density * 4 / 3 * math.pi * RADIUS**3
    m_eff, r_eff = m / 2, RADIUS / 2
    e_eff = pm.youngs_modulus / (2 * (1 - pm.poisson_ratio**2))
    k = 4 / 3 * e_eff * math.sqrt(r_eff)
    contact = lambda s, y: y[0]
    contact.terminal, contact.direction = True, -1
    sol = solve_ivp(lambda s, y: [y[1], -k / m_eff * max(y[0], 0.0) ** 1.5], (0, 1e-3), [0.0, 2 * V],
                    events=contact, dense_output=True, rtol=1e-10, atol=1e-16, max_step=1e-8)
    t_c = float(sol.t_events[0][0])
    delta = np.where((t >= 0) & (t <= t_c), np.clip(sol.sol(np.clip(t, 0, t_c))[0], 0, None), 0.0)
    return k * delta**1.5, t_c, m


def rigid_sphere_resistance(omega, a, rho, c):
    """R_rad = 2W/|U|² of a translating rigid sphere from the exact far field
    p = iωρU cosθ h1(kr)/(k h1'(ka)) (|h1(kr)| -> 1/(kr)): R = (4π/3) ρc / (k² |h1'(ka)|²)."""
    k = omega / c
    x = k * a
    dh1 = spherical_jn(1, x, derivative=True) + 1j * spherical_yn(1, x, derivative=True)
    return 4 * math.pi / 3 * rho * c / (k**2 * np.abs(dh1) ** 2)


@pytest.fixture(scope="module")
def pair():
    case = pair_case()
    _, t_c, _ = hertz_force(case, np.zeros(1))
    dt = t_c / 400
    model, _ = build(case, dt)
    gap = 20 * V * dt
    x = np.array([[-RADIUS - gap, 0.0, 10e-3], [RADIUS + gap, 0.0, 10e-3]])
    sim = Simulation(model, x, velocities=np.array([[V, 0.0, 0.0], [-V, 0.0, 0.0]]))
    rec = SoundRecorder(case, dt)
    sim.run(int(1.5 * t_c / dt) + 60, force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    return case, rec


def test_interior_source_energy_of_a_ball_ball_impact_is_the_rigid_sphere_radiation(pair):
    """Koss & Alfredson (J. Sound Vib. 27, 1973) / Akay (JASA 64, 1978): each ball of a Hertz impact
    radiates as a rigid sphere with acceleration F/m; the two radiate independently."""
    case, rec = pair
    assert not rec.wall_f2.any()  # no wall touched: the impact is the only source
    led = sound_ledger(case, rec, rec.duration)
    got = band_energies(rec.freq, led.interior[0], EDGES)
    dt = 2e-9
    t = np.arange(-2e-6, 40e-6, dt)
    force, t_c, m = hertz_force(case, t)
    nfft = 1 << 20
    freq = np.fft.rfftfreq(nfft, dt)
    F = np.abs(np.fft.rfft(force, nfft)) * dt
    keep = (freq > 0) & (freq <= 1.0e6)
    freq, F = freq[keep], F[keep]
    w = 2 * math.pi * freq
    medium = rec.medium
    # per ball dE/df = 2 R_rad |A(ω)|²/ω² (one-sided), two balls
    ref = band_energies(freq, 2 * 2 * rigid_sphere_resistance(w, RADIUS, medium.rho, medium.c)
                        * F**2 / (m**2 * w**2), EDGES)
    err = got[1:] / ref[1:] - 1
    # e = 0.99: 1 % less energy than the elastic pulse, and the dashpot skews the pulse; measured
    # +2.0 %, -0.9 %, -1.2 % in the three bands above 20 Hz
    assert (np.abs(err) <= 0.05).all(), err
    # and none of it is lost in the books: all of it is generated inside, and it goes somewhere
    bands = led.bands(EDGES)
    np.testing.assert_allclose(bands["generated"][0], bands["radiated"][0] + bands["absorbed"][0], rtol=1e-12)


def test_boundary_layer_absorption_is_kuttruffs_smooth_wall_value():
    f = np.array([1e3, 1e4, 1e5])
    alpha = boundary_layer_absorption(f)  # air at 20 °C
    np.testing.assert_allclose(alpha, 1.8e-4 * np.sqrt(f), rtol=0.05)


def test_interior_shares_are_the_absorption_areas_ratios():
    tau = np.array([1e-3, 1e-5])
    areas = (1e-3, 4e-3, 1e-3)
    s = interior_shares(tau, areas, 0.02, np.array([2e-4, 2e-3]))
    np.testing.assert_allclose(sum(s.values()), 1.0, rtol=1e-14)
    total = tau * 6e-3 + 0.02 * 6e-3 + np.array([2e-4, 2e-3])
    np.testing.assert_allclose(s["transmitted_side"], tau * 4e-3 / total, rtol=1e-12)
    np.testing.assert_allclose(s["absorbed_bed"], np.array([2e-4, 2e-3]) / total, rtol=1e-12)
    # no absorption, no opening: all of it gets out, whatever the wall
    lossless = interior_shares(tau, areas, 0.0, np.zeros(2))
    np.testing.assert_allclose(lossless["transmitted_bottom"] + lossless["transmitted_side"]
                               + lossless["transmitted_lid"], 1.0, rtol=1e-14)


def test_wall_variants_close_and_a_blocked_bottom_radiates_less():
    """A ball hitting the bottom (tests/coupling/test_sound.py's impact): every variant of the
    wall closes its books, and blocking the bottom removes its outer face from the room."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_sound import record_impact
    case, rec = record_impact(1.0)
    plate = wall_plate(case)
    free = sound_ledger(case, rec, rec.duration).bands(EDGES)
    for kw in ({"bottom": "blocked"}, {"lid": True}, {"wall": plate.__class__(**{**plate.__dict__, "eta": 0.06})}):
        b = sound_ledger(case, rec, rec.duration, **kw).bands(EDGES)
        np.testing.assert_allclose(b["generated"], b["radiated"] + b["absorbed"], rtol=1e-12)
        np.testing.assert_allclose(b["interior"], sum(b[k] for k in FATES), rtol=1e-12)
        assert (b["generated"] >= b["radiated"]).all()
    # the bottom was the only wall driven: blocked, the wall path reaches the room only through the
    # interior (here the open top), and its outer face is no sound in the air
    blocked = sound_ledger(case, rec, rec.duration, bottom="blocked").bands(EDGES)
    assert (blocked["direct"][1] == 0).all() and (blocked["radiated"][1, 1:] < free["radiated"][1, 1:]).all()
    np.testing.assert_allclose(blocked["generated"][1], 0.5 * free["generated"][1], rtol=1e-12)
    np.testing.assert_allclose(blocked["radiated"][1], blocked["opening"][1] + blocked["transmitted"][1], rtol=1e-12)
    # with a lid the interior's sound gets out only through the walls' mass law
    closed = sound_ledger(case, rec, rec.duration, lid=True).bands(EDGES)
    closed_blocked = sound_ledger(case, rec, rec.duration, lid=True, bottom="blocked").bands(EDGES)
    assert (closed["opening"] == 0).all()
    assert (closed_blocked["radiated"][1, 1:] < 0.1 * closed["radiated"][1, 1:]).all()
