"""frames.nc's contact forces per ball: the other balls' (``particle_contact_force``) and the
walls' (``wall_contact_force``), as the frame recorder takes them from the DEM's samples.

Independent answers: a settled column of balls on the floor (statics: each ball carries the
weight of those above it), Newton's third law (the pair forces cancel over the bed), and the
velocity-Verlet update (v_{k+1} - v_k = dt/2 (a_k + a_{k+1}), a = F/m - g, with F the
recorded contact force) in a shaken cup with many contacts.
"""

from __future__ import annotations

import math

import numpy as np

from coupling.record.frames import FrameRecorder
from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.simulation import Simulation

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
R = 1.0e-3
G = 9.79


def _sim(x, container, *, e, gamma=0.0, mu_s=0.3, velocities=None, spins=None):
    fr = Friction(e, mu_s, 0.01)
    omega = 2.0 * math.pi * 100.0
    model = build_model(np.full(len(x), R), STEEL, PMMA, fr, fr, container,
                        Drive(100.0, gamma * G / omega**2), 0.2 * rayleigh_time(R, STEEL, 0.01),
                        gravity=G, stiffness_scale=0.01, restitution_mapping="edem")
    return Simulation(model, np.asarray(x, float), velocities, spins)


def _frames(sim, steps, every, samples=None):
    """frames.nc of ``steps`` steps sampled every ``every`` steps (one 'period' spans them all);
    the samples themselves (float64) go to ``samples`` if given."""
    period = steps * sim.dt
    rec = FrameRecorder(steps // every, 1.0 / period, sim.time, mass=sim.model.mass, radius=R)
    keep = (lambda s: None) if samples is None else samples.append
    sim.run(steps + every, record_every=every, on_sample=lambda s: (rec(s), keep(s)))
    return rec.dataset()


def test_a_settled_column_carries_the_weight_of_the_balls_above():
    """Three balls stacked on the axis of a still cup, let go touching and left to ring down:
    at rest the top ball's pair force is its weight upwards, the middle ball's too (2 m g from
    below less m g from above), the bottom ball's the weight of the two above it downwards, and
    the floor carries the column (3 m g); each ball's forces and gravity sum to zero."""
    n = 3
    x = np.column_stack([np.zeros(n), np.zeros(n), R + 2.0 * R * np.arange(n)])
    sim = _sim(x, Container(3.0e-3, 20.0e-3, False), e=0.3)
    sim.run(int(0.03 / sim.dt))   # ~30 ms: the column's contact oscillations die out (e = 0.3)
    f = _frames(sim, 20, 10)
    mg = float(sim.model.mass[0]) * G
    fp = f.particle_contact_force.values[-1].astype(float)
    fw = f.wall_contact_force.values[-1].astype(float)
    speed = float(f.speed.values[-1].max())
    assert speed < 1e-6, f"the column is not at rest ({speed:.3g} m/s)"
    np.testing.assert_allclose(fp[:, 2], [-2.0 * mg, mg, mg], rtol=1e-3)
    np.testing.assert_allclose(fw[:, 2], [3.0 * mg, 0.0, 0.0], rtol=1e-3, atol=1e-9 * mg)
    np.testing.assert_allclose(fp[:, :2], 0.0, atol=1e-9 * mg)   # on the axis: no sideways force
    np.testing.assert_allclose(fp[:, 2] + fw[:, 2] - mg, 0.0, atol=1e-3 * mg)


def test_the_recorded_forces_move_the_balls_and_the_pair_forces_cancel():
    """24 balls shaken at Γ = 8 in a lidded cup, recorded every step: the recorded contact force
    (pairs + walls) is what the integrator kicks with, m (v_{k+1} - v_k)/dt = (F_k + F_{k+1})/2 - m g,
    and the pair forces sum to zero over the bed (Newton's third law), to rounding; frames.nc
    holds them as float32."""
    c = Container(5.0e-3, 9.0e-3, True)
    s = 2.2 * R
    axis = np.arange(-c.inner_radius + 1.1 * R, c.inner_radius - R, s)
    X, Y, Z = np.meshgrid(axis, axis, np.arange(1.1 * R, c.inner_height - R, s), indexing="ij")
    x = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    x = x[np.hypot(x[:, 0], x[:, 1]) < c.inner_radius - 1.1 * R]
    x = x[np.argsort(x[:, 2], kind="stable")][:24]
    rng = np.random.default_rng(2)
    x = x + rng.uniform(-0.05 * R, 0.05 * R, x.shape)
    sim = _sim(x, c, e=0.7, gamma=8.0, velocities=rng.normal(0.0, 0.3, x.shape))
    sim.run(3000)                 # the bed falls and collides
    samples = []
    f = _frames(sim, 400, 1, samples)
    samples = samples[: f.sizes["frame"]]
    m = sim.model.mass[None, :, None]
    force = np.stack([s.contact_force for s in samples])          # float64, N
    fw = np.stack([s.wall_force_on_particles.sum(axis=1) for s in samples])
    fp = force - fw
    v = np.stack([s.v for s in samples])
    # frames.nc holds exactly these pair forces, as float32
    np.testing.assert_array_equal(f.particle_contact_force.values, fp.astype(np.float32))
    np.testing.assert_array_equal(f.wall_contact_force.values, fw.astype(np.float32))
    assert (np.abs(fp).sum(axis=2) > 0).sum() > 100 and (np.abs(fw).sum(axis=2) > 0).sum() > 100
    scale = float(np.abs(force).max())
    # Newton's third law: the pair forces cancel, to rounding
    np.testing.assert_allclose(fp.sum(axis=1), 0.0, atol=1e-12 * scale)
    # the kick, to the rounding of v (float64) divided by dt
    dv_dt = (v[1:] - v[:-1]) / sim.dt
    a = (0.5 * (force[1:] + force[:-1])) / m - np.array([0.0, 0.0, G])
    err = np.abs(dv_dt - a).max()
    tol = 1e-9 * float(np.abs(a).max())
    assert err < tol, (err, tol)
    # and leaving out the pair forces breaks it where balls touch
    wrong = np.abs(dv_dt - ((0.5 * (fw[1:] + fw[:-1])) / m - np.array([0.0, 0.0, G])))
    assert wrong.max() > 1e3 * tol
