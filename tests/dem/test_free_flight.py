"""The contact-free fast paths of the particle kernel: a particle with no contact skips its
gather, wall loop and ledger update, so these tests hold it to the exact answers.

- Free flight under gravity: velocity Verlet is exact for a constant force, so the position
  after n steps is x0 + v0 t - g t²/2 to rounding, the spin is untouched and the ledger row
  stays exactly zero.
- Recording changes nothing: record steps take the full paths (wall loop, ledger copy) for
  every particle, plain steps the fast ones, so a collision stepped with samples every step
  and with samples every 7th step must give the same bits.
"""

import numpy as np

from dem.model import Container, Drive, Elastic, Friction, build_model
from dem.simulation import Simulation

STEEL = Elastic(density=7800.0, youngs_modulus=2.06e11, poisson_ratio=0.3)
PMMA = Elastic(density=1190.0, youngs_modulus=1.204e9, poisson_ratio=0.37)
FR = Friction(restitution=0.7, sliding_friction=0.3, rolling_friction=0.01)
R = 1.0e-3
BOX = Container(inner_radius=0.036, inner_height=0.0375, lid=True)
G = 9.81


def model(n, gravity=G, dt=1e-7):
    return build_model([R] * n, STEEL, PMMA, FR, FR, BOX, Drive(0.0, 0.0), dt, gravity=gravity)


def test_free_flight_is_exact_and_books_nothing():
    x0 = np.array([[0.0, 0.0, 0.02], [0.01, 0.0, 0.02]])
    v0 = np.array([[0.05, -0.02, 0.3], [0.0, 0.01, -0.1]])
    w0 = np.array([[10.0, -3.0, 5.0], [0.0, 0.0, 0.0]])
    m = model(2)
    sim = Simulation(m, x0, v0, w0)
    n = 4000  # 0.4 ms: the balls stay 8 mm apart and 15 mm above the bottom
    sim.run(n)
    sim.step(record=True)
    s = sim.sample()
    t = s.time
    expected = x0 + v0 * t - 0.5 * G * t**2 * np.array([0.0, 0.0, 1.0])
    assert np.allclose(s.x, expected, rtol=0, atol=1e-15)
    assert np.array_equal(s.w, w0)
    assert not np.any(s.ledger_particle)
    assert s.pp_contacts == 0 and s.pw_contacts == 0


def collision(record_every):
    """Two balls meet obliquely while a third flies past; samples every record_every steps."""
    x = np.array([[-1.05e-3, 0.0, 0.02], [1.05e-3, 0.3e-3, 0.02], [0.0, 0.01, 0.02]])
    u = np.array([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [0.0, -0.2, 0.1]])
    sim = Simulation(model(3), x, u)
    out = []
    sim.run(2101, record_every, on_sample=lambda s: out.append(s))
    return {k: getattr(out[-1], k) for k in ("time", "x", "v", "w", "ledger_particle", "elastic")}, out


def test_recording_rate_does_not_change_the_dynamics():
    every, samples = collision(1)
    sparse, _ = collision(7)
    assert every["time"] == sparse["time"]  # step 2100 is a multiple of 7
    for k in ("x", "v", "w", "ledger_particle"):
        assert np.array_equal(every[k], sparse[k]), k
    # and the balls did collide in the window: dissipation booked, the free ball booked nothing
    assert max(s.pp_contacts for s in samples) == 1
    assert every["ledger_particle"][:2, :4].sum() > 0
    assert not np.any(every["ledger_particle"][2])


def test_both_bodies_of_a_contact_gather_it():
    """Newton's third law through the fast paths: the pair's horizontal momentum stays zero
    (it starts at zero) while both balls have turned round."""
    final, _ = collision(7)
    v = final["v"][:2]
    assert v[0, 0] < 0 < v[1, 0]  # they bounced
    assert abs(v[:, 0].sum()) < 1e-12 and abs(v[:, 1].sum()) < 1e-12
