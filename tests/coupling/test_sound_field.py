"""k-Wave windows in lockstep with the DEM (coupling.stages.sound_field) against the analytic sum."""

import math

import numpy as np
import pytest

from acoustic.sources import hertz_impact
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from test_sound import impact_case as sound_case  # noqa: E402
from coupling.stages.dem import build
from coupling.stages.sound_field import field_windows, outer_surface
from dem.simulation import Simulation


def impact_case(surface="sphere"):
    return sound_case(container=(16.0e-3, 8.0e-3, 2.0e-3), acoustic=(
        ("method", "field"), ("field_windows", 1), ("field_window", 1.0e-3), ("grid_spacing", 1.5e-3),
        ("pml_size", 8), ("measurement_surface", surface)))


@pytest.fixture(scope="module")
def impact_run():
    """One ball's impact on the bottom through one k-Wave window, on the default hemisphere:
    (case, field_windows' output, the particle field's result and its microphone points and
    images as field_windows handed them to mic_exposures)."""
    import coupling.stages.sound_field as sf

    case = impact_case("hemisphere")
    pm, wm = case.particle_material, case.wall_material
    hz = hertz_impact(1.0, 1e-3, pm.density, pm.youngs_modulus, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus, nu2=wm.poisson_ratio)
    dt = hz.t_c / 200
    model, _ = build(case, dt)
    # the ball touches the bottom 30 µs into the window, well before its end
    sim = Simulation(model, np.array([[0.0, 0.0, 1e-3 + 3e-5]]), velocities=np.array([[0.0, 0.0, -1.0]]))
    seen, real = [], sf.mic_exposures
    sf.mic_exposures = lambda result, points, edges, f_top, images=None: (
        seen.append((result, points, images)) or real(result, points, edges, f_top, images))
    try:
        out = field_windows(case, sim)
    finally:
        sf.mic_exposures = real
    return case, out, seen[0]


def test_one_ball_impact_in_the_field_radiates_the_analytic_dipole_energy(impact_run):
    from coupling.stages.sound_field import mic_exposures, microphones

    case, out, (result, _, _) = impact_run
    ratio, e_field, e_ana = out["ratio"], out["field_energy"], out["analytic_energy"]
    assert e_ana[0, 1] > 0 and e_field[0, 1] > 0
    # audible band: the grid resolves it many times over; the point dipole 2 pi rho a^3 A is the
    # small-ka rigid sphere (ka = 0.37 at 20 kHz: 0.5 % more than the sphere)
    assert ratio[0, 1] == pytest.approx(1.0, rel=0.03)  # measured 0.998
    # 20-50 kHz on a 1.5 mm grid (4.6 points per wavelength at 50 kHz): the point dipole radiates
    # 1 + (ka)^4/4 times the rigid sphere, up to +18 % at 50 kHz for a 2 mm ball
    assert 0.97 <= ratio[0, 2] <= 1.10  # measured 1.013
    assert (out["band_method"][0, 1:3] == "k-Wave calibrated").all()
    assert out["band_method"][0, 3] == "analytic"  # above 50 kHz: beyond the window's band edge f_max
    assert (out["band_method"][1] != "k-Wave calibrated").all()  # finite-plate wall: analytic
    # Kirchhoff-Helmholtz to the 20 free-field ISO 3744 positions at 1 m (the "sphere" surface):
    # their energetic mean times 4 pi r^2 / (rho c) is the energy through the closed surface
    # (ISO 3744's own estimate; the 20 positions sample the dipole's cos^2 pattern to a few per cent)
    from acoustic.sources import AIR
    sphere = impact_case("sphere")
    mics, images = microphones(sphere)
    centre = np.array([0.0, 0.0, 0.5 * case.container.inner_height])
    assert images is None and mics.shape == (21, 3)
    assert np.linalg.norm(mics[:-1] - centre, axis=1) == pytest.approx(1.0)
    exposure = mic_exposures(result, mics - centre, list(case.acoustic.band_edges), out["f_top"])
    iso = exposure[:-1].mean(axis=0) * 4 * math.pi / (AIR.rho * AIR.c)
    assert iso[1:3] == pytest.approx(e_field[0, 1:3], rel=0.05)  # measured 0.999, 1.013


def test_hemisphere_over_the_table_hears_the_impact_and_its_image(impact_run):
    """ISO 3744's default surface: the 10 key positions on 1 m over the table plane (the cup's
    outer bottom face), each pressure with that of its mirror point, which is the field of the
    source's image across the rigid plane. The impact is a vertical dipole at height h over the
    plane; its image points the other way, so at a microphone at angle θ from the vertical its
    pressure is −e^(−ik 2h cos θ) times the direct one (far field, r ≫ h), and the key positions
    hear the pair, not the free dipole."""
    import coupling.stages.sound_field as sf
    from acoustic.levels import SURFACES
    from acoustic.power import kirchhoff_helmholtz
    from acoustic.sources import AIR
    from coupling.case.schema import MEASUREMENT_SURFACES

    assert MEASUREMENT_SURFACES == SURFACES
    case, out, (result, points, imgs) = impact_run
    t = case.container.wall_thickness
    mics, images = sf.microphones(case)
    assert mics.shape == (11, 3) and np.allclose(images[:, :2], mics[:, :2])
    assert np.allclose(0.5 * (mics[:, 2] + images[:, 2]), -t)  # mirrored across the table plane
    assert np.linalg.norm(mics[:-1] - [0.0, 0.0, -t], axis=1) == pytest.approx(1.0)
    freq, P = kirchhoff_helmholtz(result, points[:-1], f_max=20e3)
    Q = kirchhoff_helmholtz(result, imgs[:-1], f_max=20e3)[1]
    # the ball's centre over the plane while it touches the bottom, plus half a cell: k-Wave's
    # z-force acts on the staggered z-velocity nodes, dx/2 above the cell centre
    h = 1e-3 + t + 0.5 * result.grid.dx
    cos = (mics[:-1, 2] + t)
    for f0 in (2e3, 5e3, 10e3):
        k = np.argmin(abs(freq - f0))
        expected = -np.exp(-2j * (2 * math.pi * freq[k] / AIR.c) * h * cos)
        assert np.abs(Q[:, k] / P[:, k] - expected).max() < 0.1  # at 2, 5 and 10 kHz
    # the run's exposures are those of the summed pressure (direct alone: half the free
    # field's energy on the hemisphere, as the dipole's pattern is symmetric about its height)
    hemi = out["exposure"][0, :-1].mean(axis=0) * 2 * math.pi / (AIR.rho * AIR.c)
    assert hemi[1] / out["field_energy"][0, 1] == pytest.approx(0.90, abs=0.05)  # measured 0.901


def test_outer_surface_points_lie_on_the_cup_and_sample_it_evenly():
    case = impact_case()
    dx = 1e-3
    pts, wall, nrm, area = outer_surface(case, dx)
    c = case.container
    ro, h = c.inner_radius + c.wall_thickness, c.wall_thickness
    side, bottom = pts[wall == 1], pts[wall == 0]
    np.testing.assert_allclose(np.hypot(side[:, 0], side[:, 1]), ro, rtol=1e-12)
    assert (side[:, 2] > -h).all() and (side[:, 2] < c.inner_height + h).all()
    np.testing.assert_allclose(bottom[:, 2], -h)
    assert (np.hypot(bottom[:, 0], bottom[:, 1]) <= ro).all()
    # about one point per dx² of wall: the grid's own count, independent of the areas handed out
    assert (wall == 0).sum() == pytest.approx(math.pi * ro**2 / dx**2, rel=0.05)
    assert (wall == 1).sum() == pytest.approx(2 * math.pi * ro * (c.inner_height + 2 * h) / dx**2, rel=0.05)
    assert not (wall == 2).any()  # no lid
    # outward normals: radial on the side, down at the bottom
    np.testing.assert_allclose(np.sum(nrm[wall == 1][:, :2] * side[:, :2], axis=1), ro, rtol=1e-12)
    np.testing.assert_allclose(nrm[wall == 0], np.tile([0.0, 0.0, -1.0], ((wall == 0).sum(), 1)))
