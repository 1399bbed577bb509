"""Sound sources from the DEM (coupling.stages.sound) against independently computed answers."""

import math

import numpy as np
import pytest
import xarray as xr

from acoustic.fastpath import force_history_spectrum, plate_radiated_energy_spectrum
from acoustic.sources import band_energies, collision_energy_spectrum, hertz_force_pulse, hertz_impact
from coupling.case import resolve_case
from coupling.stages.dem import build
from coupling.stages.sound import SoundRecorder
from dem.simulation import Simulation

EDGES = (20.0, 20e3, 50e3)


def impact_case(scale=1.0, lid=False, container=(20.0e-3, 10.0e-3, 5.0e-3),
                acoustic=(("f_max", 1.0e6), ("segment", 2.0e-4), ("wall_model", "plate"))):
    """One steel ball, no gravity, a still PMMA cup (diameter, height, wall): a lone impact. The
    default ``acoustic`` keys pin the plate wall model the tests of this module check."""
    diameter, height, wall = container
    return resolve_case({
        "case": {"name": "impact", "seed": 1, "physics": ["dem", "acoustic"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 1},
        "container": {"material": "pmma", "inner_diameter": diameter, "inner_height": height,
                      "wall_thickness": wall, "lid": lid},
        "drive": {"frequency": 100.0, "amplitude": 1e-12, "transient_periods": 0, "analysis_periods": 1},
        "interactions": {"pmma/steel_304": {"restitution": 0.99, "sliding_friction": 0.3,
                                            "rolling_friction": 0.0}},
        "dem": {"gravity": 0.0, "stiffness_scale": scale},
        "acoustic": dict(acoustic),
    })


def record_impact(scale, v=1.0):
    """One ball hitting the bottom wall head-on at v, recorded by a SoundRecorder."""
    case = impact_case(scale)
    pm, wm = case.particle_material, case.wall_material
    hz = hertz_impact(v, 1e-3, pm.density, pm.youngs_modulus * scale, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus * scale, nu2=wm.poisson_ratio)
    dt = hz.t_c / 400
    model, _ = build(case, dt)
    sim = Simulation(model, np.array([[0.0, 0.0, 1e-3 + 20 * v * dt]]), velocities=np.array([[0.0, 0.0, -v]]))
    rec = SoundRecorder(case, dt)
    sim.run(int(1.5 * hz.t_c / dt) + 40, force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    return case, rec


@pytest.fixture(scope="module")
def stiff():
    return record_impact(1.0)


def reference(case):
    """Elastic Hertz pulse of the same impact, sampled finely and transformed independently."""
    pm, wm = case.particle_material, case.wall_material
    hz = hertz_impact(1.0, 1e-3, pm.density, pm.youngs_modulus, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus, nu2=wm.poisson_ratio)
    dt = hz.t_c / 2000
    t = np.arange(0, 3 * hz.t_c, dt)
    freq, F = force_history_spectrum(hertz_force_pulse(t, hz), dt, nfft=1 << 18)
    keep = freq <= 1.0e6
    return hz, freq[keep], F[keep]


def test_particle_path_is_the_accelerating_sphere_of_a_hertz_impact(stiff):
    case, rec = stiff
    hz, freq, F = reference(case)
    mass = case.particle_material.density * 4 / 3 * math.pi * 1e-9
    ref = band_energies(freq, collision_energy_spectrum(freq, F, mass, 1e-3, n_balls=1), EDGES)
    got = band_energies(rec.freq, rec.spectrum["particles"], EDGES)
    # e = 0.99 instead of an elastic impact: impulse 0.5 % low, energy 1 % low; above 50 kHz
    # (2.5 % of this ball-PMMA impact's energy, on the steep tail of its spectrum) the dashpot's
    # skew of the pulse shape shows more: 4 % measured
    err = got[1:] / ref[1:] - 1
    assert (np.abs(err) <= [0.03, 0.03, 0.06]).all(), err
    assert got[1:].sum() > 0


def test_wall_path_is_the_plate_driven_by_the_impact_force(stiff):
    case, rec = stiff
    hz, freq, F = reference(case)
    plate = rec.plates[0]
    from acoustic.walls import stiffness_controlled, wall_mode_frequencies
    from coupling.stages.sound import wall_plate
    f1 = wall_mode_frequencies(case.container.inner_radius, wall_plate(case))[0]
    # a clamped disc of the inner radius: 10.22 / (2 pi R^2) sqrt(B / m'')
    B = case.wall_material.youngs_modulus * 5e-3**3 / (12 * (1 - case.wall_material.poisson_ratio**2))
    assert f1 == pytest.approx(10.22 / (2 * math.pi * 0.01**2) * math.sqrt(B / (case.wall_material.density * 5e-3)))
    ref = band_energies(freq, plate_radiated_energy_spectrum(freq, F, plate)[0] * stiffness_controlled(freq, f1),
                        EDGES)
    got = band_energies(rec.freq, rec.spectrum["wall_by_wall"][0], EDGES)
    # the plate weights |F|^2 nearly flat, so the bands around the pulse's first spectral null
    # (1.5 / t_c = 55 kHz here), which the damped pulse's skew fills, differ most: measured
    # -1.9 %, +4.7 %, -3.8 %
    err = got[1:] / ref[1:] - 1
    assert (np.abs(err) <= [0.03, 0.06, 0.06]).all(), err
    assert rec.spectrum["wall_by_wall"][1:].sum() == 0  # side and lid never touched


def test_softened_contacts_are_compressed_back_to_the_hertz_duration(stiff):
    _, rec1 = stiff
    _, rec_soft = record_impact(0.01)
    assert rec_soft.plan.compression == pytest.approx(0.01 ** 0.4)
    e1 = band_energies(rec1.freq, rec1.spectrum["particles"], EDGES)
    es = band_energies(rec_soft.freq, rec_soft.spectrum["particles"], EDGES)
    np.testing.assert_allclose(es[1:], e1[1:], rtol=0.02)
    w1 = band_energies(rec1.freq, rec1.spectrum["wall"], EDGES)
    ws = band_energies(rec_soft.freq, rec_soft.spectrum["wall"], EDGES)
    np.testing.assert_allclose(ws[1:], w1[1:], rtol=0.02)


def test_patches_sum_coherently_inside_and_incoherently_across():
    from coupling.stages.sound import WallPatches
    wp_ = WallPatches(10e-3, 10e-3, 5e-3, lid=True)
    x = np.array([[1e-3, 1e-3, 1e-3], [1.5e-3, 1.2e-3, 1e-3], [-8e-3, -1e-3, 1e-3]])
    wf = np.zeros((3, 3, 3))
    wf[:, 0, 2] = [1.0, 2.0, 4.0]
    fn, patch = wp_.normal_forces(x, 0.0, wf)
    assert patch[0, 0] == patch[1, 0] != patch[2, 0]
    np.testing.assert_allclose(fn[:, 0], [1.0, 2.0, 4.0])
    assert wp_.wall_of[patch[0, 1]] == 1 and wp_.wall_of[patch[0, 2]] == 2


def test_pipeline_writes_acoustic_outputs_and_shares(tmp_path):
    import sys
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from test_pipeline import small_case
    from coupling.pipeline import run_case
    c = small_case("sound")
    c["case"]["physics"] = ["dem", "acoustic"]
    r = run_case(resolve_case(c), tmp_path, progress=False)
    a = xr.load_dataset(r.directory / "acoustic.nc")
    e = xr.load_dataset(r.directory / "energy.nc")
    assert e.acoustic_energy.dims == ("band", "path") and e.acoustic_energy.attrs["units"] == "J"
    np.testing.assert_allclose(e.acoustic_energy.values, a.band_energy.values)
    assert (a.band_energy.values >= 0).all() and float(a.band_energy.sum()) > 0
    # the paper's eq. 28 ratio: all bands and both paths over its eq. 38 Q
    assert float(e.paper_acoustic_ratio) == pytest.approx(float(a.band_energy.sum()) / float(e.input_energy_paper),
                                                          rel=1e-12)
    assert np.isnan(float(e.paper_thermal_ratio)) and "thermal_share" not in e  # no heat stage
    # the ledger: generated = radiated + absorbed (bed, cup, table) in every band and path, and the
    # interior's fates sum to what was generated inside
    gen, rad, absorbed = a.generated_energy.values, a.band_energy.values, a.absorbed_energy.values
    assert gen.sum() > 0 and (gen >= rad).all() and (absorbed >= 0).all()
    # band energies are differences of a cumulative sum over the spectrum (acoustic.sources.band_energies):
    # a band far below its path's total (the modal wall path above its highest mode) keeps the
    # rounding of that total, so the books close to 1e-12 of the path's total
    inner = a.generated_energy_interior.values
    for p in range(gen.shape[1]):  # (band, path)
        np.testing.assert_allclose(gen[:, p], (rad + absorbed)[:, p], rtol=1e-12, atol=1e-12 * gen[:, p].sum())
        np.testing.assert_allclose(a.interior_energy_fate.sum("fate").values[:, p], inner[:, p],
                                   rtol=1e-12, atol=1e-12 * inner[:, p].sum())
    fate = a.interior_energy_fate
    out = (fate.sel(fate="transmitted") + fate.sel(fate="opening")).values
    for p in range(gen.shape[1]):
        np.testing.assert_allclose((rad - (gen - inner))[:, p], out[:, p], rtol=1e-9, atol=1e-12 * gen[:, p].sum())
    np.testing.assert_allclose(e.acoustic_generated_energy.values, gen)
    np.testing.assert_allclose(e.acoustic_generated_interior_energy.values, a.generated_energy_interior.values)
    np.testing.assert_allclose(e.acoustic_radiated_share.values, rad / float(e.input_work))
    share = e.acoustic_generated_share.values
    for p in range(gen.shape[1]):
        np.testing.assert_allclose(share[:, p], (e.acoustic_radiated_share.values + e.acoustic_absorbed_share.values)[:, p],
                                   rtol=1e-12, atol=1e-12 * share[:, p].sum())
    from cf_rules import file_problems
    assert file_problems(r.directory / "acoustic.nc") == [] and file_problems(r.directory / "energy.nc") == []
    resolved = a.third_octave_resolved.values.astype(bool)
    assert resolved.any() and not resolved[a.third_octave_bounds.diff("bounds").values[:, 0]
                                           < float(a.frequency.diff("frequency").max())].any()
    for v in a.data_vars:
        if a[v].dtype.kind == "f":
            # one-third-octave bands narrower than the spectrum's bins are NaN by definition
            x = a[v].values[..., resolved] if a[v].dims[-1:] == ("third_octave",) else a[v].values
            if v == "wall_force_level":  # and so is the level of a wall no ball touched
                x = x[a.wall_force_rms.values > 0]
            if v == "narrowband_power_level":  # and the radiated level of such a wall, and of the DC bin,
                # and of a wall that radiates nothing: the modal cup's bottom, clamped to the table
                x = x[(a.wall_force_rms.values > 0) & (a.narrowband_power.values.sum(axis=-1) > 0)][:, 1:]
            if v == "narrowband_power_level_total":
                x = x[1:]
            assert np.isfinite(x).all(), v


# -- a ball held on a shaken bottom: the drive-rate force must stay at the drive rate ----------


def shaken_ball_case(scale):
    """One steel ball resting on the bottom of a cup shaken at 100 Hz, Γ 0.5: it never leaves,
    so the bottom feels m (g + z_c''(t)) at 100 Hz whatever the contact stiffness."""
    return resolve_case({
        "case": {"name": "held", "seed": 1, "physics": ["dem", "acoustic"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 1},
        "container": {"material": "pmma", "inner_diameter": 20.0e-3, "inner_height": 10.0e-3,
                      "wall_thickness": 5.0e-3, "lid": False},
        "drive": {"frequency": 100.0, "gamma": 0.5, "transient_periods": 1, "analysis_periods": 2},
        "interactions": {"pmma/steel_304": {"restitution": 0.3, "sliding_friction": 0.3, "rolling_friction": 0.0}},
        "dem": {"stiffness_scale": scale},
        # segments of one drive period: the 100 Hz line falls on a bin, without leakage; the plate
        # wall model, which held_reference computes
        "acoustic": {"segment": 0.01, "wall_model": "plate"},
    })


def record_held(scale, separate_held=True):
    case = shaken_ball_case(scale)
    dt = 1.0e-6 * scale ** -0.4
    model, _ = build(case, dt)
    sim = Simulation(model, np.array([[0.0, 0.0, 1.0e-3]]))
    sim.run(int(round(0.01 / dt)))  # one period: the landing on the bottom rings down
    rec = SoundRecorder(case, dt, separate_held=separate_held)
    t0 = sim.time
    sim.run(int(round(0.02 / dt)), force_every=rec.plan.every, on_forces=rec)
    rec.flush()
    return case, rec, t0


def held_reference(case, rec, t0):
    """The plate driven by m (g + z_c''), sampled on the recorder's clock and segments."""
    d = case.drive
    mass = case.particle_material.density * 4 / 3 * math.pi * 1e-9
    dt, ns = rec.plan.dt, rec.plan.segment_samples
    n = int(round(rec.wall_duration / dt))  # the samples the recorder held, in its segments
    t = t0 + np.arange(n) * dt
    force = mass * (case.dem.gravity - d.amplitude * d.omega**2 * np.sin(d.omega * t))
    force = np.concatenate([force, np.zeros(-n % ns)]).reshape(-1, ns)
    f2 = (np.abs(np.fft.rfft(force, axis=1)) ** 2).sum(axis=0) * dt * dt
    from acoustic.walls import stiffness_controlled, wall_mode_frequencies
    from coupling.stages.sound import wall_plate
    spec = plate_radiated_energy_spectrum(rec.freq, np.sqrt(f2), rec.plates[0])[0]
    f1 = wall_mode_frequencies(case.container.inner_radius, wall_plate(case))[0]
    return band_energies(rec.freq, spec * stiffness_controlled(rec.freq, f1), EDGES)


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_a_held_ball_radiates_its_drive_rate_force_at_any_stiffness(scale):
    case, rec, t0 = record_held(scale)
    ref = held_reference(case, rec, t0)
    got = band_energies(rec.freq, rec.spectrum["wall"], EDGES)
    # every band, the clock's segment-edge leakage included (the same segments on both sides):
    # measured within 0.2 % at full stiffness and 0.3-3.7 % softened 100x
    np.testing.assert_allclose(got, ref, rtol=0.05, atol=0)
    if scale < 1:
        assert rec.separator.held_contacts == 1 and rec.separator.impacts == 0
        # compressing the held contact as if it were an impact moves the line to 100 / c = 631 Hz
        # with 1/c the amplitude, which the wall's (f/f1)^4 stiffness roll-off lets through
        _, old, _ = record_held(scale, separate_held=False)
        assert band_energies(old.freq, old.spectrum["wall"], EDGES)[1] > 10 * ref[1]
