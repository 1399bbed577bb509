"""The narrow-band radiated power (coupling.stages.sound_narrowband_power): harmonic forces of known
amplitude through each wall model's route against the model evaluated independently, the infinite
plate's point-force limit, and a ball held on a shaken bottom end to end, whose bins add up to the
stage's band power."""

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from acoustic.fastpath import coincidence_frequency, plate_mobility, plate_radiation_efficiency
from acoustic.modal_response import ContactPoints, normal_velocity
from acoustic.sources import AIR
from coupling.stages.sound import SoundRecorder
from coupling.stages.sound_narrowband_power import (interior_escape, narrowband_power_variables,
                                                    plate_transfer)

sys.path.insert(0, str(Path(__file__).parent))
from test_sound import impact_case  # noqa: E402
from test_sound_narrowband import PERIODS, held  # noqa: E402,F401  (the held ball's fixture)

FREQ = np.array([50.0, 150.0, 700.0, 1900.0, 2100.0, 4000.0, 7000.0, 9000.0, 15000.0])


def direct_plate_power(f, plate, f1, amplitude, medium=AIR):
    """The finite-plate model (acoustic.fastpath's module doc) for a harmonic point force of
    ``amplitude`` at ``f``, written out: ρ|F|²/(4πc m''²) below coincidence, plus the reverberant
    field ρc S σ <v²> with ω η m'' S <v²> = ½|F|² Re Y, times (f/f1)⁴/(1 + (f/f1)⁴)."""
    F2 = amplitude**2
    drive = np.where(f < coincidence_frequency(plate, medium), medium.rho * F2 / (4 * math.pi * medium.c * plate.m2**2), 0.0)
    S = plate.lx * plate.ly
    v2 = 0.5 * F2 * plate_mobility(plate) / (2 * math.pi * f * plate.eta * plate.m2 * S)
    rev = medium.rho * medium.c * S * plate_radiation_efficiency(f, plate, medium) * v2
    x4 = (f / f1) ** 4
    return (drive + rev) * x4 / (1 + x4)


@pytest.fixture(scope="module")
def plate_recorder():
    case = impact_case(lid=True, container=(72.0e-3, 37.5e-3, 5.0e-3))
    return case, SoundRecorder(case, 1.0e-6)


def test_plate_route_gives_the_finite_plate_power_of_a_harmonic_force(plate_recorder):
    """Per N² of mean-square force (|F|² = 2 F_rms²), on every wall, across the walls' first modes
    (2.0 and 4.8 kHz) and coincidence (12.0 kHz for the case's PMMA, E = 1.2 GPa): within 1e-9."""
    _, rec = plate_recorder
    for w in range(3):
        got = plate_transfer(FREQ, rec.plates[w], rec.mode_frequency[w], "plate", rec.medium)
        want = direct_plate_power(FREQ, rec.plates[w], rec.mode_frequency[w], math.sqrt(2.0), rec.medium)
        np.testing.assert_allclose(got, want, rtol=1e-9)


def test_infinite_plate_route_far_below_coincidence_is_the_point_force_power_of_cremer_heckl(plate_recorder):
    """P = ρ0 F_rms² / (2π c0 m''²) per side for a point force on an infinite thin plate far below
    coincidence (Cremer, Heckl & Petersson §4.3; f_c = 12.0 kHz here): within 0.5 % to f_c/24
    (measured 7.4e-5 at 100 Hz, 1.9e-3 at 500 Hz), the wall's mode factor set aside (f1 → 0)."""
    _, rec = plate_recorder
    p = rec.plates[0]
    f = np.array([50.0, 100.0, 200.0, 500.0])
    heckl = rec.medium.rho / (2 * math.pi * rec.medium.c * p.m2**2)
    got = plate_transfer(f, p, 1e-6, "infinite_plate", rec.medium)
    np.testing.assert_allclose(got, heckl, rtol=5e-3)
    assert got[1] == pytest.approx(heckl, rel=1e-3)


def _record_lines(rec, lines, n):
    """n samples of the recorder's clock carrying A sin(2π f t) on the given walls, each f on a bin."""
    t = np.arange(n) * rec.load_dt
    load = np.zeros((n, 3))
    for wall, b, amplitude in lines:
        load[:, wall] += amplitude * np.sin(2 * math.pi * b / (n * rec.load_dt) * t)
    rec._load, rec._load_n = load, n
    return b / (n * rec.load_dt)


def test_a_recorded_harmonic_force_radiates_the_plate_models_power_in_its_bin(plate_recorder):
    """A line of 0.3 N on the side at bin 37 (1850 Hz) of a 20 ms record (the whole record through the periodogram):
    its bin holds the model's power of a 0.3 N harmonic times (1 + the interior share that leaves),
    within 1e-9; every other bin nothing."""
    case, rec = plate_recorder
    n = int(round(0.02 / rec.load_dt))  # bins of 50 Hz
    f = _record_lines(rec, [(1, 37, 0.3)], n)
    out = narrowband_power_variables(case, rec)
    P = out["narrowband_power"][1]
    got = P[1, 37]
    want = direct_plate_power(f, rec.plates[1], rec.mode_frequency[1], 0.3) * (1 + interior_escape(case, rec, [f])[0])
    assert got == pytest.approx(want, rel=1e-9)
    others = np.delete(P.ravel(), 1 * P.shape[1] + 37)
    assert others.max() < 1e-20 * got
    assert out["narrowband_power_total"][1][37] == pytest.approx(got, rel=1e-12)
    assert out["narrowband_power_level"][2]["reference"] == "1 pW"
    assert out["narrowband_power_level"][1][1, 37] == pytest.approx(10 * math.log10(got / 1e-12), abs=1e-9)


@pytest.fixture(scope="module")
def modal_recorder(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("GRAINDAMP_CACHE", str(tmp_path_factory.mktemp("cache")))
    case = impact_case(lid=True, container=(24.0e-3, 12.0e-3, 3.0e-3), acoustic=(("wall_model", "modal"),))
    case = dataclasses.replace(case, drive=dataclasses.replace(case.drive, frequency=400.0))  # bins to 20 kHz
    rec = SoundRecorder(case, 1.0e-6)
    from coupling.stages.sound_modal import case_cup_modes
    modes = case_cup_modes(case)
    yield case, rec, modes
    mp.undo()


def _composite_gauss(a, b, pieces, order=3):
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(a, b, pieces + 1)
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * np.diff(edges)
    return (mid[:, None] + half[:, None] * x).ravel(), (half[:, None] * w).ravel()


def test_modal_route_gives_the_modal_power_of_a_harmonic_force_at_the_mean_contact_point(modal_recorder):
    """A harmonic normal force on the lid whose window mean lies 3:1 on two patches (at their
    centres), near and below the lid's first axisymmetric mode: the route's power is that of the
    force split 3:1 between the two points, coherently. The lid's is the Rayleigh integral of the
    modal velocity, W = (ρc k²/4π) ∫∫ Re(v v̄') sinc(k|x − x'|) dS dS', and the side's ρc S σ <|v|²>/2,
    both computed here from acoustic.modal_response.normal_velocity on quadratures of their own
    (the route: face Gauss points per mesh edge, an FFT over φ, a spline through Rayleigh matrices
    570 Hz apart); the clamped bottom nothing. Within 1e-4 (measured: lid 4.0e-6 and 1.7e-7, side
    5.7e-7 and 3.0e-7 at 1783 and 6000 Hz)."""
    case, rec, modes = modal_recorder
    eta = case.acoustic.wall_loss_factor
    o, n_p = rec.patches.offsets, rec.patches.count
    centre = rec.patches.centre[o[2]:n_p]
    r_c = np.hypot(centre[:, 0], centre[:, 1])
    near = o[2] + np.array([int(np.argmin(r_c)), int(np.argmin(np.abs(r_c - 0.5 * case.container.inner_radius)))])
    share = np.array([0.75, 0.25])
    rec._column_sum = np.zeros(rec.patches.columns)
    rec._column_sum[near] = 2.0 * share   # the window's mean lid force, 3:1 on two patches, at their centres
    n = 20000
    dfb = 1.0 / (n * rec.load_dt)
    axial = modes.frequency[modes.harmonic == 0]
    b_near = int(round(axial[0] / dfb)) + 3
    b_low = int(round(0.3 * axial[0] / dfb))
    assert b_near * dfb < 20e3
    t = np.arange(n) * rec.load_dt
    A = (0.2, 0.5)
    rec._load, rec._load_n = np.zeros((n, 3)), n
    for a, b in zip(A, (b_low, b_near)):
        rec._load[:, 2] += a * np.cos(2 * math.pi * b * dfb * t)
    out = narrowband_power_variables(case, rec)
    P = out["narrowband_power"][1]
    xc, yc = rec.patches.centre[near].T
    at = ContactPoints(np.hypot(xc, yc), np.arctan2(yc, xc), np.full(2, case.container.inner_height),
                       np.array([[0.0, 0.0, 1.0]] * 2))
    faces = {f[0]: f for f in modes.cup.outer_faces()}
    rho_c = rec.medium.rho * rec.medium.c
    for a, b in zip(A, (b_low, b_near)):
        f = b * dfb
        k = 2 * math.pi * f / rec.medium.c
        escape = 1 + interior_escape(case, rec, [f])[0]
        # lid: Rayleigh double integral on a polar grid
        _, (r0, z0), (r1, _), nrm = faces["lid"]
        r, wr = _composite_gauss(r0, r1, 32)
        th = 2 * math.pi * np.arange(24) / 24
        R, TH = np.meshgrid(r, th, indexing="ij")
        w = (wr * r)[:, None].repeat(th.size, axis=1).ravel() * (2 * math.pi / th.size)
        grid = ContactPoints(R.ravel(), TH.ravel(), np.full(R.size, z0), np.tile(nrm, (R.size, 1)))
        v = normal_velocity(modes, at, a * share[None, :], np.array([f]), eta, grid)[0]
        x = np.stack([R.ravel() * np.cos(TH.ravel()), R.ravel() * np.sin(TH.ravel())], axis=1)
        d = np.linalg.norm(x[:, None] - x[None], axis=2)
        vw = v * w
        lid = rho_c * k**2 / (4 * math.pi) * np.real(vw @ np.sinc(k * d / math.pi) @ np.conj(vw))
        # side: mean square normal velocity over the face
        _, (rs, za), (_, zb), nrm = faces["side"]
        z, wz = _composite_gauss(za, zb, 32)
        Z, TH = np.meshgrid(z, th, indexing="ij")
        grid = ContactPoints(np.full(Z.size, rs), TH.ravel(), Z.ravel(), np.tile(nrm, (Z.size, 1)))
        v = normal_velocity(modes, at, a * share[None, :], np.array([f]), eta, grid)[0]
        mean_v2 = np.sum(np.abs(v.reshape(Z.shape)) ** 2 * wz[:, None]) / (th.size * (zb - za))
        area = 2 * math.pi * rs * (zb - za)
        side = 0.5 * rho_c * area * float(plate_radiation_efficiency(np.array([f]), rec.plates[1], rec.medium)[0]) * mean_v2
        assert P[2, b] / escape == pytest.approx(lid, rel=1e-4), (f, P[2, b] / escape / lid - 1)
        assert P[1, b] / escape == pytest.approx(side, rel=1e-4), (f, P[1, b] / escape / side - 1)
        assert P[0, b] < 1e-12 * P[2, b]


def test_modal_route_splined_and_in_blocks_of_bins_gives_the_powers_of_a_rayleigh_integral_at_every_bin(
        modal_recorder, monkeypatch):
    """A random record on all three walls (the window's force spread over every patch), 241 bins to
    20 kHz: with the Rayleigh matrices splined (R/f² through points 570 Hz apart and 4 to the
    octave) in one block, and in blocks of 64 bins each with its own spline, the side's and lid's
    powers are those of a Rayleigh integral at every bin within 1e-4 (measured 6.8e-6 and 3.1e-5,
    near 20 kHz); no bin is lost at the blocks' edges; the clamped bottom radiates rounding only."""
    import coupling.stages.sound_narrowband_power as route
    case, rec, _ = modal_recorder
    rng = np.random.default_rng(5)
    n = 4000
    rec._load, rec._load_n = rng.normal(size=(n, 3)), n
    rec._column_sum = np.zeros(rec.patches.columns)
    rec._column_sum[:rec.patches.count] = rng.uniform(0, 1, rec.patches.count)
    power = lambda: narrowband_power_variables(case, rec)["narrowband_power"][1]
    whole = power()
    monkeypatch.setattr(route, "MODAL_BLOCK_BYTES", 1)
    blocks = power()
    monkeypatch.setattr(route, "RAYLEIGH_STEP", 0)
    exact = power()
    assert exact.shape[1] == 241 and (exact[1:, 1:] > 0).all()
    np.testing.assert_allclose(whole[1:], exact[1:], rtol=1e-4, atol=0)
    np.testing.assert_allclose(blocks[1:], exact[1:], rtol=1e-4, atol=0)
    assert max(whole[0].max(), blocks[0].max()) < 1e-20 * exact[1:].max()


def test_bins_add_up_to_the_stages_band_power_of_the_same_force():
    """A periodic force of 40 harmonics (random amplitudes and phases) on one patch of the bottom and
    one of the side, fed to the stage as one segment of the whole record and to the narrow band as
    the wall totals: with case bands whose edges lie on the empty bins midway between harmonics (each
    line's bin and its empty neighbours inside one band), the bins of each band sum to its band_power of the wall
    path within 1e-9 (the stage's trapezoid over the bins is then the plain sum). One patch per
    wall: the stage adds patches incoherently and the total force adds them coherently."""
    from coupling.stages.sound import acoustic_dataset
    T, m = 0.02, 2                                   # 2 "periods" of 100 Hz: bins of 50 Hz
    cup = (72.0e-3, 37.5e-3, 5.0e-3)
    df = SoundRecorder(impact_case(container=cup, acoustic=(("segment", T), ("wall_model", "plate"))), 1.0e-6).freq[1]
    edges = [float(j * df) for j in (3, 9, 21, 39, 61)]  # on bins between the lines (bins k m)
    case = impact_case(container=cup, acoustic=(("segment", T), ("band_edges", edges), ("wall_model", "plate")))
    rec = SoundRecorder(case, 1.0e-6)
    n = rec.plan.segment_samples
    dt = rec.plan.dt
    assert rec.load_dt == dt
    rng = np.random.default_rng(3)
    t = np.arange(n) * dt
    forces = np.zeros((n, rec.patches.columns))
    walls = np.zeros((n, 3))
    patches = [7, rec.patches.offsets[1] + 3]        # one on the bottom, one on the side
    for k in range(1, 41):
        f = k * m / (n * dt)
        for p in patches:
            line = rng.uniform(0.01, 0.1) * np.cos(2 * math.pi * f * t + rng.uniform(0, 2 * math.pi))
            forces[:, p] += line
            walls[:, rec.patches.wall_of[p]] += line
    rec.add_wall_segment(forces, n * dt)
    rec._load, rec._load_n = walls, n
    ds = acoustic_dataset(case, rec, n * dt, {})
    f = ds.narrowband_frequency.values
    band_of = np.searchsorted(edges, f, side="right")
    nb = ds.narrowband_power_total.values
    stage = ds.band_power.sel(path="wall").values
    sums = np.bincount(band_of, weights=nb, minlength=len(edges) + 1)
    np.testing.assert_allclose(sums[:len(edges)], stage[:len(edges)], rtol=1e-9)
    assert 4950.0 < f[-1] <= 5000.0 and stage[-1] > 0  # 50 harmonics kept; the last band is open above
    bottom = np.bincount(band_of, weights=ds.narrowband_power.sel(wall="bottom").values, minlength=len(edges) + 1)
    assert 0 < bottom[2] < sums[2]


def test_held_ball_bins_hold_the_plate_power_of_its_force(held):
    """The ball held on the bottom (test_sound_narrowband's fixture: 4 periods of 100 Hz, the
    stage's segments one period): the 100 Hz bin holds the plate model's power of the recorded
    force's mean square there, within 1e-9, the largest bin, and the stage's 100 Hz bin within
    1e-3 (measured 3e-4: its last segment is zero-padded). The open cup's lid radiates nothing."""
    case, rec, ds = held
    P = ds.narrowband_power
    assert P.attrs["units"] == "W" and P.attrs["wall_model"] == "plate"
    f = ds.narrowband_frequency.values
    k = PERIODS
    ms = 10 ** (ds.wall_force_level.sel(wall="bottom").values[k] / 10)
    want = direct_plate_power(f[k], rec.plates[0], rec.mode_frequency[0], math.sqrt(2 * ms)) \
        * (1 + interior_escape(case, rec, [f[k]])[0])
    assert float(P.sel(wall="bottom")[k]) == pytest.approx(want, rel=1e-9)
    assert int(np.argmax(ds.narrowband_power_total.values)) == k
    s = ds.spectrum.sel(path="wall")
    stage = float(s.sel(frequency=100.0, method="nearest")) * float(s.frequency[1] - s.frequency[0])
    assert float(ds.narrowband_power_total[k]) == pytest.approx(stage, rel=1e-3)
    assert float(P.sel(wall="lid").max()) == 0.0
    assert np.isnan(ds.narrowband_power_level.sel(wall="lid").values).all()


def test_the_radiated_narrow_band_is_written_as_cf_and_drawn(held, tmp_path):
    """acoustic.nc reads back with the radiated bins, their units and reference, and passes the CF
    rules; the report's sound figure gains a third row (the radiated narrow band)."""
    import xarray as xr
    from cf_rules import file_problems
    from coupling.output.files import write_dataset
    from PIL import Image
    from coupling.report.figures import spectra_figure
    _, _, ds = held
    write_dataset(ds, tmp_path / "acoustic.nc")
    assert file_problems(tmp_path / "acoustic.nc") == []
    with xr.open_dataset(tmp_path / "acoustic.nc") as back:
        np.testing.assert_array_equal(back.narrowband_power.values, ds.narrowband_power.values)
        assert back.narrowband_power.dims == ("wall", "narrowband_frequency")
        assert back.narrowband_power_total.attrs["units"] == "W"
        lv = back.narrowband_power_level_total
        assert lv.attrs["units"] == "dB" and lv.attrs["reference"] == "1 pW"
        k = PERIODS
        assert float(lv[k]) == pytest.approx(10 * math.log10(float(back.narrowband_power_total[k]) / 1e-12), abs=1e-9)
        with Image.open(spectra_figure(back, tmp_path / "sound_spectra.png")) as im:
            w, h = im.size
        without = back.drop_vars([v for v in back.data_vars if v.startswith("narrowband_power")])
        with Image.open(spectra_figure(without, tmp_path / "without.png")) as im:
            w0, h0 = im.size
    assert w == w0 and h == pytest.approx(1.5 * h0, rel=0.02)  # three rows of panels instead of two


@pytest.fixture(scope="module")
def held_modal(tmp_path_factory):
    """The held ball of test_sound_narrowband on a modal cup, resting at a bottom patch's centre."""
    from coupling.stages.dem import build
    from coupling.stages.sound import acoustic_dataset
    from coupling.stages.sound_modal import case_cup_modes
    from dem.simulation import Simulation
    from test_sound import shaken_ball_case
    mp = pytest.MonkeyPatch()
    mp.setenv("GRAINDAMP_CACHE", str(tmp_path_factory.mktemp("cache")))
    case = shaken_ball_case(1.0)
    case = dataclasses.replace(case, acoustic=dataclasses.replace(case.acoustic, wall_model="modal"))
    dt = 1.0e-6
    model, _ = build(case, dt)
    sim = Simulation(model, np.array([[2.5e-3, 2.5e-3, 1.0e-3]]))
    sim.run(int(round(0.01 / dt)))
    rec = SoundRecorder(case, dt)
    window = PERIODS / case.drive.frequency
    sim.run(int(round(window / dt)), force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    ds = acoustic_dataset(case, rec, window, {})
    modes = case_cup_modes(case)
    mp.undo()
    return case, rec, ds, modes


def test_held_ball_on_a_modal_cup_radiates_the_modal_power_of_its_force_at_its_point(held_modal):
    """End to end through the DEM: the ball rests at (2.5, 2.5) mm, a patch centre, so the window's
    mean distribution (the recorder's column sums) puts the bottom's whole force there. The 100 Hz
    bin holds the side's ρc S σ <|v|²>/2 (an open cup's radiating face) of the modal velocity of the
    recorded line's amplitude at that point, times (1 + the interior share that leaves), within
    1e-4 (measured 4.2e-6); the clamped bottom radiates nothing."""
    case, rec, ds, modes = held_modal
    P = ds.narrowband_power
    assert P.attrs["wall_model"] == "modal"
    k = PERIODS
    f = float(ds.narrowband_frequency[k])
    amplitude = math.sqrt(2 * 10 ** (ds.wall_force_level.sel(wall="bottom").values[k] / 10))
    assert amplitude == pytest.approx(case.drive.gamma * case.particle_material.density * 4 / 3 * math.pi * 1e-9 * case.dem.gravity, rel=0.01)
    at = ContactPoints(np.array([math.hypot(2.5e-3, 2.5e-3)]), np.array([math.pi / 4]), np.zeros(1),
                       np.array([[0.0, 0.0, -1.0]]))
    _, (rs, za), (_, zb), nrm = {face[0]: face for face in modes.cup.outer_faces()}["side"]
    z, wz = _composite_gauss(za, zb, 32)
    th = 2 * math.pi * np.arange(24) / 24
    Z, TH = np.meshgrid(z, th, indexing="ij")
    grid = ContactPoints(np.full(Z.size, rs), TH.ravel(), Z.ravel(), np.tile(nrm, (Z.size, 1)))
    v = normal_velocity(modes, at, np.array([[amplitude]]), np.array([f]), case.acoustic.wall_loss_factor, grid)[0]
    mean_v2 = np.sum(np.abs(v.reshape(Z.shape)) ** 2 * wz[:, None]) / (th.size * (zb - za))
    sigma = float(plate_radiation_efficiency(np.array([f]), rec.plates[1], rec.medium)[0])
    side = 0.5 * rec.medium.rho * rec.medium.c * 2 * math.pi * rs * (zb - za) * sigma * mean_v2
    want = side * (1 + interior_escape(case, rec, [f])[0])
    assert float(P.sel(wall="side")[k]) == pytest.approx(want, rel=1e-4)
    assert float(P.sel(wall="bottom").max()) < 1e-20 * float(P.sel(wall="side").max())
