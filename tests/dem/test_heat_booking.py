"""Per-body heat booking (``Model.heat``): what the heat model takes from the DEM.

Each contact's dissipation in a step is booked from the forces and the velocities the
contact law used, split between the two bodies by a given share (thermal effusivity in
the coupling). It must be frame-independent, agree with the energy ledger to the order of
the time step, and change nothing else.
"""

import numpy as np
import pytest

from dem.model import Container, Drive, Elastic, Friction, build_model
from dem.simulation import Simulation

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
R = 1.0e-3


def impact(common_speed=0.0, heat=True, share_pw=0.93):
    fr = Friction(0.5, 0.3, 0.01)
    m = build_model([R, R], STEEL, PMMA, fr, fr, Container(0.036, 0.0375, True), Drive(0.0, 0.0),
                    2.0e-8, gravity=0.0, heat=heat, heat_share_pw=share_pw)
    u = np.array([0.0, 0.0, common_speed])  # along z, perpendicular to the x impact line
    x = [[-R - 1e-6, 0.0, 0.01], [R + 1e-6, 0.0, 0.01]]
    v = [np.array([0.5, 0.05, 0.0]) + u, np.array([-0.5, 0.0, 0.0]) + u]
    sim = Simulation(m, x, v)
    sim.run(2000)
    sim.step(record=True)
    return sim.sample()


def test_pair_heat_is_split_evenly_and_matches_the_ledger():
    s = impact()
    q = s.heat_particle
    ledger_pp = s.ledger[:4].sum()
    assert q.sum() > 0
    # equal materials: half each (share 0.5)
    assert q[0] == pytest.approx(q[1], rel=1e-12)
    # booked with the predicted velocities the law used, the ledger with the kicks' own:
    # they differ at O(dt/t_c); t_c ~ 8 us and dt = 20 ns
    assert q.sum() == pytest.approx(ledger_pp, rel=5e-3)


def test_pair_heat_does_not_depend_on_the_frame():
    a, b = impact(0.0), impact(2.0)
    # the bodies' common motion changes nothing but rounding
    np.testing.assert_allclose(a.heat_particle, b.heat_particle, rtol=1e-9)


def test_wall_heat_share():
    fr = Friction(0.5, 0.3, 0.01)
    m = build_model([R], STEEL, PMMA, fr, fr, Container(0.036, 0.0375, True), Drive(0.0, 0.0),
                    5.0e-8, gravity=0.0, heat=True, heat_share_pw=0.93)
    sim = Simulation(m, [[0.0, 0.0, R + 1e-6]], [[0.1, 0.0, -0.5]])
    sim.run(4000)
    sim.step(record=True)
    s = sim.sample()
    q_p, q_w = s.heat_particle[0], s.heat_wall[0]
    total = q_p + q_w.sum()
    assert q_w[1] == 0 and q_w[2] == 0  # only the bottom was touched
    assert q_p / total == pytest.approx(0.93, rel=1e-12)
    assert total == pytest.approx(s.ledger[4:8].sum(), rel=5e-3)


def test_heat_booking_changes_nothing_else():
    on, off = impact(heat=True), impact(heat=False)
    assert off.heat_particle is None and off.heat_wall is None
    for key in ("x", "v", "w", "ledger"):
        np.testing.assert_array_equal(getattr(on, key), getattr(off, key), err_msg=key)
