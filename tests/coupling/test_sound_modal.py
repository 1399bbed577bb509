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
    trapezoid rule on a 2 Hz grid; x the lid's centre, where the ball hits (0.7 mm from the
    centre of the patch it hits: the patch's moment columns carry the offset). The restitution
    0.99 (|F|² 1 % low) and the linear interpolation of |F|² between the recorder's 5 kHz bins
    (0.3-0.7 % low) and the first-order shift from the patch centre to the axis (second-order
    error: an n = 0 shape is even in r) leave it within 3 % for every n = 0 mode that moves the
    axis (measured −0.8, +1.1, +1.3 %; at the patch centre alone 0.5-2.1 % low); the n ≥ 1 modes,
    which cannot move the axis, take less than 1e-4 of the energy (at the patch centre alone
    1.2 %), and the torsional n = 0 mode none."""
    case, rec, modes, hz = lid_impact
    tf = hz.t_c / 2000
    t = np.arange(0, 3 * hz.t_c, tf)
    freq, F = force_history_spectrum(hertz_force_pulse(t, hz), tf, nfft=1 << 18)
    pts = patch_points(rec.patches)
    hit = rec.patches.offsets[2] + np.argmax(np.abs(rec.patch_force).sum(axis=0)[rec.patches.offsets[2]:rec.patches.count])
    assert pts.z[hit] == case.container.inner_height and pts.r[hit] < 1e-3
    phi = modes.shapes_at(np.zeros(1), np.zeros(1), np.array([case.container.inner_height]))[:, 2, 0]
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
    assert got[~axial].sum() < 1e-4 * got.sum()
    moves = axial & (expected > 1e-20 * expected.max())
    assert got[axial & ~moves].sum() < 1e-20 * got.sum()
    err = got[moves] / expected[moves] - 1
    assert moves.sum() == 3 and (np.abs(err) < 0.03).all(), err


@pytest.fixture(scope="module")
def lid_dataset(lid_impact):
    case, rec, _, _ = lid_impact
    return acoustic_dataset(case, rec, 1e-3, {})


def test_acoustic_dataset_carries_the_modal_velocity_and_energy(lid_impact, lid_dataset, tmp_path):
    """acoustic.nc gains the faces' velocity PSD, its surface mean and each mode's mean kinetic
    energy; the lid's blow moves lid and side, which radiate, while the clamped bottom face
    cannot move."""
    case, rec, modes, _ = lid_impact
    ds = lid_dataset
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
    case = impact_case(acoustic=(("f_max", 1.0e6), ("segment", 2.0e-4), ("wall_model", "modal")))
    pm, wm = case.particle_material, case.wall_material
    hz = hertz_impact(1.0, 1e-3, pm.density, pm.youngs_modulus, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus, nu2=wm.poisson_ratio)
    dt = hz.t_c / 400
    model, _ = build(case, dt)
    v0 = np.array([0.5, -0.3, -1.0])
    sim = Simulation(model, np.array([[4e-3, 3e-3, 1e-3 + 20 * dt]]), velocities=v0[None, :])
    rec = SoundRecorder(case, dt, block=block, modal=False)  # the modal model's record, no modes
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
    others = np.delete(impulse[:3 * p.count], [hit, p.count + 2 * hit, p.count + 2 * hit + 1])
    assert np.abs(others).max() == 0
    # the normal force's moments about the patch centre: the impulse times the contact's offset
    # (the ball's centre at first touch; it slides 0.03 mm while in contact)
    moment = impulse[3 * p.count + 2 * hit:3 * p.count + 2 * hit + 2]
    touch = np.array([4e-3, 3e-3]) + v0[:2] * 20 * dt
    np.testing.assert_allclose(moment, impulse[hit] * (touch - p.centre[hit]), rtol=0,
                               atol=0.02 * impulse[hit] * p.p)


def test_an_off_centre_force_drives_the_modes_as_at_its_true_point(lid_impact):
    """A unit normal force off a patch centre (on the lid and on the side), entered as the recorder
    enters it (a 1 in the patch's normal column, its offset d in the moment columns), against the
    generalized forces on all 26 modes below 20 kHz of the force at its true point: the error is of
    second order in d (halving d divides it by 3.7-3.9, measured) and at every d at least 2 times
    smaller than the patch centre's alone. At d = (0.4, −0.3) mm it is within 1.5 % of the largest
    generalized force (0.9 % measured; the centre alone 6 % and 11 %); at the full (1.6, −1.2) mm
    13-15 % (centre 27-48 %): this small cup's 5 mm patches are more than half its shortest
    bending half wavelength (8.5 mm at 20 kHz; the paper's cup: 11 mm)."""
    from acoustic.modal_response import ContactPoints, modal_coupling
    from coupling.stages.sound_modal import patch_coupling

    case, rec, modes, _ = lid_impact
    p = rec.patches
    C = patch_coupling(modes, p)
    R, H = p.R, p.H
    lid = p.offsets[2] + int(np.argmin(np.hypot(*(p.centre[p.offsets[2]:] - [4e-3, 2e-3]).T)))
    side = p.offsets[1] + p.nz + 1
    errors = []
    for scale in (1.0, 0.5, 0.25):
        d = scale * np.array([1.6e-3, -1.2e-3])
        xl = p.centre[lid] + d
        true = [ContactPoints(np.array([np.hypot(*xl)]), np.array([np.arctan2(xl[1], xl[0])]), np.array([H]),
                              np.array([[0.0, 1.0]])),
                ContactPoints(np.array([R]), np.array([p.centre[side, 0] + d[0] / R]),
                              np.array([p.centre[side, 1] + d[1]]), np.array([[1.0, 0.0]]))]
        row = []
        for patch, point in zip((lid, side), true):
            entry = np.zeros(p.columns)
            entry[patch] = 1.0
            entry[3 * p.count + 2 * patch:3 * p.count + 2 * patch + 2] = d
            want = modal_coupling(modes, point)[:, 0]
            first = np.abs(C @ entry - want).max() / np.abs(want).max()
            centre = np.abs(C[:, patch] - want).max() / np.abs(want).max()
            assert centre > 2 * first
            row.append(first)
        errors.append(row)
    errors = np.array(errors)
    assert (errors[-1] < 0.015).all(), errors
    ratio = errors[:-1] / errors[1:]
    assert ((ratio > 3.3) & (ratio < 4.5)).all(), ratio


def test_report_draws_the_modes_and_the_wall_velocity_of_a_modal_run(lid_impact, lid_dataset, tmp_path, monkeypatch):
    """`graindamp report`'s modal figures (coupling.report.modes_figure) for the lid impact's
    acoustic.nc: the wall velocity spectrum, and the six lowest mode shapes, the modes solved
    again from the recorded case, which are those the run used; a record whose modes differ gets
    no shapes, and says why."""
    from coupling.report.modes_figure import first_section_modes, modal_figures

    case, rec, modes, _ = lid_impact
    monkeypatch.setenv("GRAINDAMP_CACHE", str(tmp_path / "cache"))
    ds = lid_dataset
    drawn, skipped = modal_figures(ds, case.to_dict(), tmp_path)
    assert [p.name for p, _ in drawn] == ["wall_velocity.png", "cup_modes.png"] and skipped == []
    for p, _ in drawn:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    picks = first_section_modes(modes, 6)
    lowest = sorted(set(modes.section.tolist()), key=lambda s: modes.section_frequency[s])[:6]
    assert picks == lowest
    other = ds.assign_coords(mode_frequency=("mode", ds["mode_frequency"].values * 1.01))
    drawn, skipped = modal_figures(other, case.to_dict(), tmp_path / "other")
    assert [p.name for p, _ in drawn] == ["wall_velocity.png"] and "mode shapes" in skipped[0]
