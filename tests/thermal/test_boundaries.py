"""Outer boundaries of the cup (thermal.container.SurfaceExchange, thermal.solver): the bottom
on the shaker table through a contact conductance, insulated faces, and the thermal time
constant τ = C / G.

The test body is a lumped cup: one node of 280 J/K (the bed) tied by 4 kW/K to a cup whose
PMMA has k = 1e6 W/(m K) (Biot number h_c t / k ~ 1e-9), so bed and cup share one temperature
to ~1e-4 of the rise and the answer is the lumped one: with the bottom on a table at excess
θ_c (contact conductance h_c, area A) and every other face insulated,
C dθ/dt = P − h_c A (θ − θ_c), so θ(t) = (θ_c + P/(h_c A)) (1 − e^{−t/τ}) from θ(0) = 0,
τ = C / (h_c A).
"""

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from thermal.air import STEFAN_BOLTZMANN, Air
from thermal.container import ContainerModel, SurfaceExchange, Solid
from thermal.convection import natural_convection_coefficient
from thermal.network import ParticleNetwork, WallLinks
from thermal.solver import ThermalSolver

T_INF = 293.15
H_C = 100.0                     # W/(m² K), bottom–table contact conductance of the tests
CONDUCTIVE_PMMA = Solid(conductivity=1.0e6, density=1190.0, heat_capacity=1420.0, emissivity=0.94)
INSULATED = SurfaceExchange(None, 0.0)


def lumped(exchange, material=CONDUCTIVE_PMMA):
    c = ContainerModel(material=material, element_size=6e-3, wall_elements=1, exchange=exchange)
    g = c.geometry
    links = WallLinks([0, 0, 0, 0], [0.0, 0.02, g.inner_radius, g.inner_radius],
                      [0.0, 0.0, 0.01, 0.03], [1.0e3] * 4)
    return ParticleNetwork(np.array([280.0])), c, links


def on_shaker(t_table=None):
    return {"outer_bottom": SurfaceExchange(None, 0.0, contact=H_C, contact_temperature=t_table),
            "outer_side": INSULATED, "outer_top": INSULATED}


def run(exchange, power, t_end, dt=10.0, sample=60.0):
    net, c, links = lumped(exchange)
    s = ThermalSolver(net, c, links, particle_source=[power], ambient_temperature=T_INF)
    times, stored = [], []

    def rec(x):
        if x.time + 1e-9 >= sample * len(times):
            times.append(x.time)
            stored.append(x.budget.stored)
    s.run(t_end, dt, recorders=[rec])
    return s, np.array(times), np.array(stored)


def test_bottom_on_the_shaker_approaches_p_over_hc_a_exponentially():
    """Heat stored Q(t) = C (P/G)(1 − e^{−t/τ}), G = h_c A_bottom, τ = C/G (≈ 840 s here),
    over 4 τ at Δt = 10 s: within 1e-3 of C P/G (measured 9.3e-5: BDF2's error at Δt = τ/84),
    and the bottom face ends at P/G (1 − e^{−t/τ}) above the table (measured 2.7e-6)."""
    p = 1.0
    s, t, q = run(on_shaker(), p, 3600.0)
    area = s.container.face_area("outer_bottom")
    g = H_C * area
    c = s.heat_capacity
    tau = c / g
    assert s.time_constant() == pytest.approx(tau, rel=1e-12)
    assert 600.0 < tau < 1200.0 and t[-1] > 4 * tau
    exact = c * p / g * (1.0 - np.exp(-t / tau))
    np.testing.assert_allclose(q, exact, rtol=0, atol=1e-3 * c * p / g)
    rise = s.container.mean_face_temperature("outer_bottom", s.theta[1:])
    assert rise == pytest.approx(p / g * (1 - math.exp(-s.time / tau)), rel=1e-3)
    # the budget books the table's heat: source = stored + conducted, to the direct solver's
    # residual (measured 1.6e-9 of the source: k = 1e6 W/(m K) makes the matrix stiff)
    b = s.budget
    assert b.conducted > 0 and b.convected == b.radiated == b.ambient == 0.0
    assert abs(b.source - b.stored - b.conducted) <= 1e-8 * b.source
    assert s.power["conducted"] == pytest.approx(p * (1 - math.exp(-s.time / tau)), rel=2e-3)


def test_a_warmer_table_heats_an_unpowered_cup_to_its_temperature():
    """No sources, table 5 K above the room: θ(t) = 5 K (1 − e^{−t/τ}); the heat comes from
    the table (conducted < 0) and is all stored."""
    s, t, q = run(on_shaker(T_INF + 5.0), 0.0, 3600.0)
    tau = s.heat_capacity / (H_C * s.container.face_area("outer_bottom"))
    np.testing.assert_allclose(q, s.heat_capacity * 5.0 * (1 - np.exp(-t / tau)),
                               rtol=0, atol=1e-3 * s.heat_capacity * 5.0)
    np.testing.assert_allclose(s.theta, 5.0 * (1 - math.exp(-s.time / tau)), rtol=1e-3)
    b = s.budget
    assert b.conducted < 0 and b.source == 0.0
    assert abs(b.stored + b.conducted) <= 1e-8 * b.stored


def test_insulated_everywhere_stores_every_joule():
    s, _, _ = run({f: INSULATED for f in ("outer_bottom", "outer_side", "outer_top")}, 0.7, 1200.0)
    b = s.budget
    assert b.lost == 0.0
    # to the direct solver's residual on the stiff k = 1e6 cup (measured 1.1e-12)
    assert b.stored == pytest.approx(0.7 * 1200.0, rel=1e-8)
    assert s.outer_conductance() == {"ambient": 0.0}
    assert s.time_constant() == math.inf


def test_time_constant_sums_convection_secant_radiation_and_contact():
    """Natural convection + radiation on side and top, the table under the bottom: G from
    the correlations at each face's mean excess and εσ(T̄⁴ − T∞⁴)/(T̄ − T∞), computed here."""
    ex = on_shaker()
    del ex["outer_side"], ex["outer_top"]
    s, _, _ = run(ex, 2.0, 1800.0, dt=30.0)
    air = Air(temperature=T_INF)
    want = H_C * s.container.face_area("outer_bottom")
    for face, orient, length in (("outer_side", "vertical", s.container.geometry.outer_height),
                                 ("outer_top", "up", s.container.geometry.outer_radius / 2)):
        th = s.container.mean_face_temperature(face, s.theta[1:])
        h = natural_convection_coefficient(th, orient, length, air)
        t = T_INF + th
        h_rad = 0.94 * STEFAN_BOLTZMANN * (t**4 - T_INF**4) / th
        want_face = s.container.face_area(face) * (h + h_rad)
        assert s.outer_conductance()[face] == pytest.approx(want_face, rel=1e-9)
        want += want_face
    assert s.time_constant() == pytest.approx(s.heat_capacity / want, rel=1e-9)


def test_time_constant_matches_a_fit_of_the_rise_in_room_air():
    """Natural convection and radiation on every face: G grows with the excess (h ∝ ΔT^¼ on
    the horizontal faces), so the rise is not exactly exponential. A fit Q∞(1 − e^{−t/τ_fit})
    over 5.8 τ agrees with τ = C/G at the end within 10 % (measured: τ = 1850 s, τ_fit 5.7 %
    shorter: near equilibrium the excess relaxes with the tangent d(Gθ)/dθ, which exceeds G
    when G grows with θ)."""
    s, t, q = run(None, 2.0, 3.0 * 3600.0, dt=30.0, sample=120.0)
    tau = s.time_constant()
    (q_inf, tau_fit), _ = curve_fit(lambda x, a, b: a * (1 - np.exp(-x / b)), t, q,
                                    p0=(q[-1], 0.3 * t[-1]))
    assert t[-1] > 5 * tau
    assert tau_fit == pytest.approx(tau, rel=0.10)


def test_bad_exchange_values_are_refused():
    for kw, name in (({"contact": -1.0}, "contact"), ({"contact": math.nan}, "contact"),
                     ({"contact": 10.0, "contact_temperature": 0.0}, "contact_temperature")):
        with pytest.raises(ValueError, match=name):
            SurfaceExchange(None, 0.0, **kw)
