"""The modal wall model (coupling.stages.sound_modal, acoustic.wall_model = "modal") on a lone
impact, against the modal answer computed independently from the Hertz pulse."""

import math

import numpy as np
import pytest

from acoustic.fastpath import force_history_spectrum
from acoustic.modal_response import receptance
from acoustic.sources import hertz_force_pulse, hertz_impact
from coupling.stages.dem import build
from coupling.stages.sound import SoundRecorder, acoustic_dataset
from coupling.stages.sound_modal import case_cup_modes, patch_points
from dem.simulation import Simulation

from test_sound import impact_case

CONTAINER = (24.0e-3, 12.0e-3, 3.0e-3)  # 26 modes below 20 kHz, solved in about 2.5 s


@pytest.fixture(scope="module")
def lid_impact(tmp_path_factory):
    """One steel ball hitting the lid's centre head-on at 1 m/s, no gravity, modal wall model."""
    mp = pytest.MonkeyPatch()
    mp.setenv("GRAINDAMP_CACHE", str(tmp_path_factory.mktemp("cache")))
    case = impact_case(lid=True, container=CONTAINER,
                       acoustic=(("f_max", 1.0e6), ("segment", 2.0e-4), ("wall_model", "modal")))
    pm, wm = case.particle_material, case.wall_material
    v = 1.0
    hz = hertz_impact(v, 1e-3, pm.density, pm.youngs_modulus, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus, nu2=wm.poisson_ratio)
    dt = hz.t_c / 400
    model, _ = build(case, dt)
    H = case.container.inner_height
    sim = Simulation(model, np.array([[0.0, 0.0, H - 1e-3 - 20 * v * dt]]), velocities=np.array([[0.0, 0.0, v]]))
    rec = SoundRecorder(case, dt)
    sim.run(int(1.5 * hz.t_c / dt) + 40, force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    modes = case_cup_modes(case)
    mp.undo()
    return case, rec, modes, hz


def test_lid_impact_rings_each_mode_with_the_energy_of_its_share_of_the_pulse(lid_impact):
    """A pulse F(t) at x rings mode k with ∫½q̇² dt = 2∫ ½ω²|H_k|² |F|² φ_k(x)² df (hysteretic
    SDOF), about |F(ω_k)|² φ_k(x)² / (4 η ω_k) (1 % of a peak's energy is in its far tails, where
    F differs). Here F is the elastic Hertz pulse, transformed independently, the integral a
    trapezoid rule on a 2 Hz grid; x the centre of the lid patch hit. The restitution 0.99
    (|F|² 1 % low) and the linear interpolation of |F|² between the recorder's 5 kHz bins
    (0.3-0.7 % low) leave it 0.5-2.1 % low for every mode (measured); the n = 0 modes take
    98.8 % of the energy, the others are moved only by the patch centre's 0.7 mm offset from the
    axis."""
    case, rec, modes, hz = lid_impact
    tf = hz.t_c / 2000
    t = np.arange(0, 3 * hz.t_c, tf)
    freq, F = force_history_spectrum(hertz_force_pulse(t, hz), tf, nfft=1 << 18)
    pts = patch_points(rec.patches)
    hit = rec.patches.offsets[2] + np.argmax(np.abs(rec.patch_force).sum(axis=0)[rec.patches.offsets[2]:rec.patches.count])
    assert pts.z[hit] == case.container.inner_height and pts.r[hit] < 1e-3
    phi = modes.shapes_at(pts.r[hit:hit + 1], pts.theta[hit:hit + 1], pts.z[hit:hit + 1])[:, 2, 0]
    eta = case.acoustic.wall_loss_factor
    wk = 2 * math.pi * modes.frequency
    fine = np.arange(1.0, 60e3, 2.0)
    w = 2 * math.pi * fine
    F2 = np.interp(fine, freq, F) ** 2
    y = F2[:, None] * w[:, None] ** 2 * np.abs(receptance(fine, modes.frequency, eta)) ** 2
    expected = np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(fine)[:, None], axis=0) * phi**2
    df = 1 / (rec.plan.segment_samples * rec.plan.dt)
    got = rec.modal.kinetic_energy.sum(axis=1) * df
    axial = modes.harmonic == 0
    assert got[axial].sum() > 0.98 * got.sum()
    err = got / expected - 1
    assert (err < 0).all() and (err > -0.03).all(), err


def test_acoustic_dataset_carries_the_modal_velocity_and_energy(lid_impact, tmp_path):
    """acoustic.nc gains the faces' velocity PSD, its surface mean and each mode's mean kinetic
    energy; the lid's blow moves lid and side, which radiate, while the clamped bottom face
    cannot move."""
    case, rec, modes, _ = lid_impact
    window = 1e-3
    ds = acoustic_dataset(case, rec, window, {})
    assert list(ds["outer_face"].values) == ["bottom", "side", "lid"]
    assert ds["mode_frequency"].values == pytest.approx(modes.frequency)
    psd = ds["wall_velocity_psd"].values
    area = ds["outer_face_area"].values
    np.testing.assert_allclose(ds["wall_velocity_psd_surface"].values, (psd * area[:, None]).sum(0) / area.sum())
    assert psd[0].max() < 1e-20 * psd[2].max()
    df = 1 / (rec.plan.segment_samples * rec.plan.dt)
    np.testing.assert_allclose(ds["modal_kinetic_energy"].values,
                               rec.modal.kinetic_energy.sum(axis=1) * df / rec.wall_duration)
    by_wall = rec.spectrum["wall_by_wall"]
    assert by_wall[2].sum() > 0 and by_wall[1].sum() > 0 and by_wall[0].max() < 1e-20 * by_wall[2].max()
    # the modal variables follow the outputs' CF rules as written (tests/coupling/cf_rules.py)
    from coupling.output.files import write_dataset
    from cf_rules import file_problems
    write_dataset(ds, tmp_path / "acoustic.nc")
    assert file_problems(tmp_path / "acoustic.nc") == []



def test_a_cup_with_too_many_modes_is_refused_before_any_compute():
    """The paper's cup (182 modes below 20 kHz; the estimate says about 150) is accepted; a 1 m cup
    of 2 mm PMMA would have tens of thousands, and check names acoustic.wall_model."""
    from coupling.case.errors import CaseError
    from coupling.case.resolve import estimated_cup_modes

    paper = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=(("wall_model", "modal"),))
    n = estimated_cup_modes(paper.wall_material, 36e-3, 37.5e-3, 5e-3, True)
    assert 0.6 * 182 < n < 1.2 * 182
    assert paper.acoustic.wall_model == "modal"
    with pytest.raises(CaseError, match="acoustic.wall_model") as err:
        impact_case(lid=True, container=(1.0, 1.0, 2e-3), acoustic=(("wall_model", "modal"),))
    assert "at most 1000 modes below 20000 Hz" in str(err.value)


@pytest.mark.parametrize("block", [1, 64])
def test_recorded_wall_force_columns_carry_the_balls_impulse_normal_and_in_plane(block):
    """A ball hits the bottom off-axis and at a slant (friction 0.3, contacts not softened): the
    record's normal column of the patch hit sums, over the samples, to m Δv_z, and its two in-plane
    columns to −m Δv_x and −m Δv_y (the wall feels the reaction of the friction that turns the
    ball), within 1 % of the impulse (the samples are ~70 per contact); one sample at a time and
    in blocks give the same record."""
    case = impact_case()
    pm, wm = case.particle_material, case.wall_material
    hz = hertz_impact(1.0, 1e-3, pm.density, pm.youngs_modulus, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus, nu2=wm.poisson_ratio)
    dt = hz.t_c / 400
    model, _ = build(case, dt)
    v0 = np.array([0.5, -0.3, -1.0])
    sim = Simulation(model, np.array([[4e-3, 3e-3, 1e-3 + 20 * dt]]), velocities=v0[None, :])
    rec = SoundRecorder(case, dt, block=block)
    seen = []
    add = rec.add_wall_segment
    rec.add_wall_segment = lambda seg, covered: (seen.append(seg.copy()), add(seg, covered))
    sim.run(int(1.5 * hz.t_c / dt) + 40, force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    sim.step(record=True)
    impulse = np.concatenate(seen).sum(axis=0) * rec.plan.dt
    p = rec.patches
    hit = int(np.argmax(np.abs(impulse[:p.count])))
    assert p.wall_of[hit] == 0
    m = pm.density * 4 / 3 * math.pi * 1e-9
    dv = sim.sample().v[0] - v0
    got = np.array([impulse[hit], impulse[p.count + 2 * hit], impulse[p.count + 2 * hit + 1]])
    want = m * np.array([dv[2], -dv[0], -dv[1]])
    assert abs(dv[0]) > 0.05 * abs(dv[2])  # friction did turn it
    np.testing.assert_allclose(got, want, rtol=0, atol=0.01 * np.linalg.norm(want))
    others = np.delete(impulse, [hit, p.count + 2 * hit, p.count + 2 * hit + 1])
    assert np.abs(others).max() == 0
