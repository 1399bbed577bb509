"""Frames, the virtual camera, VTU snapshots and ``graindamp report``, on a tiny run."""

import json
import math
import shutil
import subprocess
import sys
from types import SimpleNamespace

import meshio
import numpy as np
import pytest
import xarray as xr
from PIL import Image

from coupling.report.camera import SideView, camera_strip, energy_norm
from coupling.case import resolve_case
from coupling.cli import main
from coupling.record.frames import FrameRecorder
from coupling.pipeline import run_case
from coupling.report.summary import make_report
from coupling.output.vtu import SERIES_TIMES, series_times
from coupling.report.figures import STATES, state_codes

R, H, T_WALL = 7.0e-3, 12.0e-3, 3.0e-3


def tiny_case(name="tiny"):
    return {
        "case": {"name": name, "seed": 3, "physics": ["dem", "thermal"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 60},
        "container": {"material": "pmma", "inner_diameter": 2 * R, "inner_height": H,
                      "wall_thickness": T_WALL, "lid": True},
        "drive": {"frequency": 100.0, "gamma": 3.0, "transient_periods": 1, "analysis_periods": 2},
        "dem": {"settle_time": 0.1, "time_step_fraction": 0.2},
        "thermal": {"duration": 600.0, "time_step": 10.0},
    }


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    case = resolve_case(tiny_case())
    result = run_case(case, tmp_path_factory.mktemp("run"), progress=False)
    return case, result


@pytest.fixture(scope="module")
def report(run):
    return make_report(run[1].directory)


# ------------------------------------------------------------------------ frames

def test_frame_recorder_keeps_one_period_at_a_steady_rate():
    n = 3
    mass = np.array([1.0, 2.0, 3.0])
    rec = FrameRecorder(5, 100.0, 0.01, mass=mass, radius=1e-3)
    # 10 samples per period over 1.5 periods, the first before the window
    for k in range(-1, 16):
        t = 0.01 + k * 1e-3
        zc = 1e-4 * math.sin(2 * math.pi * 100 * t)
        x = np.column_stack([np.zeros(n), np.zeros(n), 1e-3 * np.arange(1, n + 1) + zc])
        v = np.tile([0.0, 0.0, 0.1 * (k + 2)], (n, 1))
        w = np.tile([0.0, 10.0 * k, 0.0], (n, 1))
        fw = np.zeros((n, 3, 3))
        fw[:, 0, 2], fw[:, 1, 0] = 0.5 * k, 0.25  # bottom pushes up, side sideways
        fp = np.tile([0.0, -0.125, -0.5 * k], (n, 1))  # the other balls' force
        rec(SimpleNamespace(time=t, container_z=zc, x=x, v=v, w=w,    # the Sample fields a frame reads
                            wall_force_on_particles=fw, contact_force=fp + fw.sum(axis=1)))
    ds = rec.dataset()
    # stride round(10 / 5) = 2: frames at 0, 2, 4, 6, 8 ms of the period, not at 10 ms
    np.testing.assert_allclose(ds.time.values, 0.01 + np.arange(0, 10, 2) * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ds.phase.values, [0.0, 0.2, 0.4, 0.6, 0.8], atol=1e-9)
    # container frame: the lab height less the container displacement
    np.testing.assert_allclose(ds.position.values[:, :, 2], np.tile(1e-3 * np.arange(1, n + 1), (5, 1)), rtol=1e-6)
    speed = 0.1 * (np.arange(0, 10, 2) + 2)
    np.testing.assert_allclose(ds.kinetic_energy.values, 0.5 * mass[None, :] * speed[:, None] ** 2, rtol=1e-6)
    assert ds.kinetic_energy.attrs["units"] == "J" and ds.position.attrs["units"] == "m"
    kept = np.arange(0, 10, 2)
    np.testing.assert_allclose(ds.spin.values[:, :, 1], np.tile(10.0 * kept[:, None], (1, n)))
    np.testing.assert_allclose(ds.wall_contact_force.values[:, 0, :], np.column_stack(
        [np.full(5, 0.25), np.zeros(5), 0.5 * kept]))   # summed over the walls
    np.testing.assert_allclose(ds.particle_contact_force.values[:, 1, :], np.column_stack(
        [np.zeros(5), np.full(5, -0.125), -0.5 * kept]), rtol=0, atol=1e-6)   # the walls' taken out


def test_frames_nc_spans_one_period_in_the_container_frame(run):
    case, result = run
    d = result.directory
    f = xr.load_dataset(d / "frames.nc")
    dem = xr.load_dataset(d / "dem.nc")
    spp = result.manifest["fidelity_knobs"]["samples_per_period"]
    stride = max(1, round(spp / 40))
    assert f.sizes["frame"] == math.ceil(spp / stride)
    assert f.sizes["particle"] == case.particles.count
    period = 1.0 / case.drive.frequency
    t = f.time.values
    assert t[0] == pytest.approx(float(result.energy.window_start), abs=1e-12)
    assert t[-1] < t[0] + period - 1e-12
    np.testing.assert_allclose(np.diff(t), stride * period / spp, rtol=1e-9)
    for v in f.data_vars:
        assert "units" in f[v].attrs, v
    x = f.position.values.astype(float)
    rad = f.radius.values
    r = np.hypot(x[..., 0], x[..., 1])
    # soft contacts overlap the walls by a small fraction of a radius
    slack = 0.05 * rad.max()
    assert np.all(r + rad <= R + slack)
    assert np.all(x[..., 2] - rad >= -slack)
    assert np.all(x[..., 2] + rad <= H + slack)
    # the same state as dem.nc at the same instants: lab kinetic energy, and potential energy
    # m g z with z = container-frame height + container displacement
    at = dem.sel(time=t, method="nearest")
    np.testing.assert_allclose(at.time.values, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f.kinetic_energy.sum("particle").values, at.kinetic_energy_translational.values,
                               rtol=1e-5)
    m, g = f.mass.values, case.dem.gravity
    z_lab = x[..., 2] + f.container_z.values[:, None]
    np.testing.assert_allclose((m * g * z_lab).sum(axis=1), at.potential_energy.values, rtol=1e-5)
    k = int(np.argmax(np.abs(f.container_z.values)))
    wrong = float((m * g * x[k, :, 2]).sum())
    assert abs(wrong - float(at.potential_energy[k])) > 100 * 1e-5 * abs(float(at.potential_energy[k]))


# ------------------------------------------------------------------------ camera

def _synthetic_frames(ys, kes, radius=2.0e-3):
    """One frame of particles at x = 0, z = 5 mm (container frame) with depths ys."""
    n = len(ys)
    rec = FrameRecorder(1, 100.0, 0.0, mass=np.ones(n), radius=radius,
                        container={"inner_radius": R, "inner_height": H, "wall_thickness": T_WALL, "lid": True})
    x = np.column_stack([np.zeros(n), ys, np.full(n, 5.0e-3)])
    v = np.column_stack([np.sqrt(2.0 * np.asarray(kes)), np.zeros(n), np.zeros(n)])
    rec(SimpleNamespace(time=0.0, container_z=0.0, x=x, v=v, w=np.zeros_like(v),
                        wall_force_on_particles=np.zeros((n, 3, 3)), contact_force=np.zeros((n, 3))))
    return rec.dataset()


def _pixel(view, x_mm, z_mm):
    view.fig.canvas.draw()
    img = np.asarray(view.fig.canvas.buffer_rgba())
    px, py = view.ax.transData.transform((x_mm, z_mm))
    return img[img.shape[0] - 1 - int(round(py)), int(round(px)), :3].astype(int)


@pytest.mark.parametrize("near", [0, 1])
def test_camera_draws_true_radii_nearest_in_front(near):
    kes = [1e-6, 1e-3]
    ys = [-1e-3, 1e-3] if near == 0 else [1e-3, -1e-3]   # the camera looks along +y
    ds = _synthetic_frames(ys, kes)
    view = SideView(ds, lab_frame=False, colorbar=False, label=False, dpi=100)
    try:
        view.draw(0)
        expect = (np.array(view.cmap(view.norm(kes[near]))[:3]) * 255).astype(int)
        other = (np.array(view.cmap(view.norm(kes[1 - near]))[:3]) * 255).astype(int)
        assert np.abs(expect - other).max() > 60            # the two colours are distinguishable
        # centre, and just inside the 2 mm radius: the nearer particle's colour
        for z_mm in (5.0, 5.0 + 1.8, 5.0 - 1.8):
            assert np.abs(_pixel(view, 0.0, z_mm) - expect).max() <= 6, z_mm
        # just outside the radius: background
        assert _pixel(view, 0.0, 5.0 + 2.3).min() >= 250
    finally:
        import matplotlib.pyplot as plt
        plt.close(view.fig)


def test_energy_norm_is_logarithmic_and_ignores_particles_at_rest():
    ke = np.r_[np.zeros(10), np.logspace(-9, -5, 200)]
    n = energy_norm(ke)
    assert n.vmax == pytest.approx(1e-5)
    assert 1e-9 <= n.vmin < 1e-8
    assert energy_norm(np.zeros(5)).vmin > 0          # a bed at rest still renders


def test_camera_gif_has_every_frame_and_shows_the_bed(run, report):
    d = run[1].directory
    frames = xr.load_dataset(d / "frames.nc")
    gif = d / "report" / "camera.gif"
    assert gif in report
    with Image.open(gif) as im:
        assert im.n_frames == frames.sizes["frame"]
        images = []
        for k in (0, im.n_frames // 2):
            im.seek(k)
            images.append(np.asarray(im.convert("RGB")).astype(int))
    for a in images:
        coloured = np.ptp(a, axis=2) > 40      # saturated pixels: the discs, not the grey/black lines
        assert coloured.mean() > 0.01
        assert len(np.unique(a.reshape(-1, 3), axis=0)) > 20
    assert np.abs(images[0] - images[1]).sum(axis=2).astype(bool).mean() > 0.001   # the bed moves


def test_camera_strip_png(run, tmp_path):
    frames = xr.load_dataset(run[1].directory / "frames.nc")
    p = camera_strip(frames, tmp_path / "strip.png", count=8)
    with Image.open(p) as im:
        a = np.asarray(im.convert("RGB")).astype(int)
    assert (np.ptp(a, axis=2) > 40).mean() > 0.01


# ------------------------------------------------------------------------ VTU

def test_particles_vtu_round_trip(run):
    case, result = run
    d = result.directory
    m = meshio.read(d / "particles.vtu")
    f = xr.load_dataset(d / "frames.nc").isel(frame=-1)
    th = xr.load_dataset(d / "thermal.nc")
    n = case.particles.count
    assert m.points.shape == (n, 3)
    assert [c.type for c in m.cells] == ["vertex"] and m.cells[0].data.shape == (n, 1)
    np.testing.assert_array_equal(m.point_data["radius"], np.full(n, case.particles.radius))
    np.testing.assert_allclose(m.points, f.position.values, rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.point_data["kinetic_energy"], f.kinetic_energy.values, rtol=1e-7)
    assert m.point_data["velocity"].shape == (n, 3)
    np.testing.assert_array_equal(m.point_data["temperature"], th.particle_temperature_final.values)
    np.testing.assert_array_equal(m.point_data["id"], np.arange(n))
    np.testing.assert_array_equal(m.point_data["spin"], f.spin.values)
    np.testing.assert_array_equal(m.point_data["wall_contact_force"], f.wall_contact_force.values)
    np.testing.assert_array_equal(m.point_data["particle_contact_force"], f.particle_contact_force.values)


def test_particles_pvd_is_every_frame_in_time_order(run):
    import xml.etree.ElementTree as ET
    case, result = run
    d = result.directory
    frames = xr.load_dataset(d / "frames.nc")
    sets = ET.parse(d / "particles.pvd").getroot().find("Collection").findall("DataSet")
    assert len(sets) == frames.sizes["frame"] > 1
    assert [float(s.get("timestep")) for s in sets] == frames.time.values.tolist()
    for k in (0, len(sets) - 1):
        m = meshio.read(d / sets[k].get("file"))
        np.testing.assert_allclose(m.points, frames.position.values[k], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(m.point_data["spin"], frames.spin.values[k])
        np.testing.assert_array_equal(m.point_data["particle_contact_force"], frames.particle_contact_force.values[k])
        assert "temperature" not in m.point_data   # the heat run's end belongs to the last frame only
    # frames.nc's wall forces are the walls' force on the balls (not the balls' on the walls):
    # contacts only push, so with this shallow bed never at the lid their z sum is never downward
    fz = frames.wall_contact_force.sel(component="z").sum("particle").values
    weight = float(frames.mass.sum()) * case.dem.gravity
    assert fz.mean() > 0 and (fz >= -1e-9 * weight).all()
    # the balls' forces on each other cancel over the bed (Newton's third law), to float32 rounding
    fp = frames.particle_contact_force.values.astype(float)
    assert np.abs(fp).max() > 1e-3 * weight
    np.testing.assert_allclose(fp.sum(axis=1), 0.0, atol=1e-5 * np.abs(fp).max())


def _signed(p, a, b, c, d):
    return np.einsum("ij,ij->i", p[b] - p[a], np.cross(p[c] - p[a], p[d] - p[a])) / 6.0


def test_container_vtu_is_the_revolved_cup(run):
    from thermal.container import ContainerGeometry, container_mesh
    case, result = run
    d = result.directory
    th = xr.load_dataset(d / "thermal.nc")
    m = meshio.read(d / "container.vtu")
    cells = {c.type: c.data for c in m.cells}
    p = m.points
    sectors = 48
    elements = container_mesh(ContainerGeometry(R, H, T_WALL, lid=True)).t.shape[1]
    # every Q2 element is 2 x 2 cells of the node grid, each revolved into `sectors` cells
    assert sum(len(c) for c in cells.values()) == 4 * elements * sectors
    hexes, wedges = cells["hexahedron"], cells["wedge"]
    # VTK orientation: positive volumes, computed from one corner of each cell
    assert np.all(_signed(p, *hexes[:, [0, 1, 3, 4]].T) > 0)
    assert np.all(_signed(p, *wedges[:, [0, 2, 1, 3]].T) > 0)
    vol = sum(np.abs(_signed(p, *hexes[:, t].T)).sum() for t in
              [(0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6)])
    vol += sum(np.abs(_signed(p, *wedges[:, t].T)).sum() for t in [(0, 1, 2, 5), (0, 1, 5, 4), (0, 4, 5, 3)])
    exact = math.pi * ((R + T_WALL) ** 2 * (H + 2 * T_WALL) - R**2 * H)
    polygon = sectors / (2 * math.pi) * math.sin(2 * math.pi / sectors)     # inscribed polygon
    assert vol == pytest.approx(exact * polygon, rel=1e-9)
    # every node's final temperature is there, at its (r, z)
    temp = m.point_data["temperature"]
    final = th.container_temperature_final.values
    assert set(np.unique(temp)) == set(np.unique(final))
    hottest = int(np.argmax(final))
    at = np.isclose(np.hypot(p[:, 0], p[:, 1]), float(th.r[hottest]), atol=1e-12) \
        & np.isclose(p[:, 2], float(th.z[hottest]), atol=1e-12)
    assert at.any() and np.all(temp[at] == final[hottest])


def test_series_times_keep_the_first_and_last_and_spread_the_rest():
    assert series_times(5).tolist() == [0, 1, 2, 3, 4]
    k = series_times(121)
    assert len(k) == SERIES_TIMES and k[0] == 0 and k[-1] == 120 and set(np.diff(k)) == {5}


def test_container_pvd_is_the_field_at_the_thermometer_times(run):
    """container.pvd read back: one revolved cup per kept time of thermal.nc, at those times; the
    heat run starts at ambient and ends on container.vtu's field; between, each file holds
    thermal.nc's container_temperature at that time, whose capacity-weighted mean is the
    recorded container_temperature_mean."""
    import xml.etree.ElementTree as ET
    from coupling.output.cf import number
    case, result = run
    d = result.directory
    th = xr.load_dataset(d / "thermal.nc")
    sets = ET.parse(d / "container.pvd").getroot().find("Collection").findall("DataSet")
    keep = series_times(th.sizes["time"])
    times = th.time.values[keep]
    assert len(sets) == len(times) == min(th.sizes["time"], SERIES_TIMES) > 2
    assert keep[0] == 0 and keep[-1] == th.sizes["time"] - 1
    assert [float(s.get("timestep")) for s in sets] == times.tolist()
    assert times[-1] == pytest.approx(case.thermal.duration, abs=1e-9)
    final = meshio.read(d / "container.vtu")
    t_inf = number(th, "ambient_temperature")
    every = th.container_temperature.transpose("time", "dof").values
    field = every[keep]
    first = last = None
    for k in range(len(sets)):
        m = meshio.read(d / sets[k].get("file"))
        np.testing.assert_array_equal(m.points, final.points)     # one mesh for every time
        assert set(np.unique(m.point_data["temperature"])) == set(np.unique(field[k]))
        np.testing.assert_array_equal(m.point_data["temperature_rise"], m.point_data["temperature"] - t_inf)
        first = m if k == 0 else first
        last = m
    np.testing.assert_allclose(first.point_data["temperature"], t_inf, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(last.point_data["temperature"], final.point_data["temperature"])
    np.testing.assert_array_equal(field[-1], th.container_temperature_final.values)
    assert field[-1].max() > t_inf + 1e-6            # the cup did warm
    # each time's field is that time's: its heat-capacity weighted mean (the FEM mass matrix of
    # the case's cup, built again here) is the recorded container_temperature_mean
    from coupling.stages.heat import _container
    cup = _container(case, 2.0e-3, 3)        # build_heat_model's default mesh
    np.testing.assert_array_equal(cup.doflocs[0], th.r.values)
    cap = np.asarray(cup.mass.sum(axis=0)).ravel()
    mean = every @ cap / cap.sum()
    np.testing.assert_allclose(mean, th.container_temperature_mean.values, rtol=1e-12)
    assert np.ptp(mean) > 1e-6


# ------------------------------------------------------------------------ report

RUN_FILES = {"ke_profile.png", "ledger.png", "paper_ratios.png", "temperature.png", "ir_outer_surface.png",
             "ir_bed_top.png", "camera.gif", "camera_strip.png", "summary.md", "summary.html"}


def test_report_writes_figures_and_says_what_it_skipped(run, report):
    case, result = run
    out = result.directory / "report"
    has_share = "share" in result.energy
    assert {p.name for p in report} == RUN_FILES | ({"shares.png"} if has_share else set())
    assert all(p.parent == out and p.stat().st_size > 0 for p in report)
    md = (out / "summary.md").read_text()
    html = (out / "summary.html").read_text()
    state = str(result.energy.vibration_state.values)
    assert f"vibration state: **{state}**" in md and f"<strong>{state}</strong>" in html
    assert f"{float(result.energy.input_work):.4g} J" in md
    assert "N = 60 × steel_304" in md
    for name in RUN_FILES - {"summary.md", "summary.html"}:
        assert f"({name})" in md and f'src="{name}"' in html, name
    # no acoustic stage in this run: named, not silently missing
    assert "sound spectra: no acoustic.nc" in md
    assert ("Energy distribution (share of the energy supplied" in md) == has_share
    reason = result.energy.attrs.get("share_reason", "")
    if has_share and reason:  # a short window: the table says why it has no distribution
        assert f"n/a ({reason})" in md
    # the window's verdict is at the top, and the classifier's measures carry their units
    assert "analysis window: **steady**" in md or "analysis window: **not steady**: " in md
    assert "contacts per particle" in md and "particle diameters" in md


def test_report_skips_an_absent_share(run, tmp_path):
    src = run[1].directory
    d = tmp_path / "old_run"
    d.mkdir()
    for f in ("manifest.json", "dem.nc"):
        shutil.copy(src / f, d)
    xr.load_dataset(src / "energy.nc").drop_vars(["share"], errors="ignore").to_netcdf(d / "energy.nc")
    written = {p.name for p in make_report(d)}
    assert written == {"ke_profile.png", "ledger.png", "paper_ratios.png", "summary.md", "summary.html"}
    md = (d / "report" / "summary.md").read_text()
    assert "share bars (paper Fig. 5d): energy.nc has no `share` variable with dim (form)" in md
    assert "no thermal.nc" in md and "no frames.nc" in md


def test_report_draws_shares_and_sound_when_present(run, tmp_path):
    src = run[1].directory
    d = tmp_path / "with_sound"
    d.mkdir()
    shutil.copy(src / "manifest.json", d)
    e = xr.load_dataset(src / "energy.nc")
    forms = ["collision", "acoustic", "air_drag", "spring_exchange", "other"]
    e["share"] = (("form",), np.array([0.70, 0.02, 0.0, 0.0, 0.28]), {"units": "1", "definition_other": "stored + closure"})
    e["share_half_width"] = (("form",), np.array([0.031, 0.0012, 0.0, 0.0, 0.029]), {"units": "1"})
    e["thermal_share"] = ((), 0.5)
    e = e.assign_coords(form=forms)
    e.attrs["share_reason"] = ""
    e.to_netcdf(d / "energy.nc")
    f = np.linspace(10.0, 80e3, 400)
    xr.Dataset(
        {"spectrum": (("path", "frequency"), np.stack([1e-9 / (1 + f / 5e4), 1e-10 * np.exp(-f / 2e4)]),
                      {"units": "J Hz-1"}),
         "band_energy": (("band", "path"), np.array([[1e-7, 2e-6], [3e-6, 1e-6]]), {"units": "J"})},
        coords={"path": ["particles", "wall"], "frequency": f, "band": ["20 Hz-20 kHz", "20-50 kHz"]},
    ).assign(sound_power_level=("path", [41.2, 63.74]), sound_power_level_a=("path", [30.0, 55.5]),
             sound_power_level_a_total=((), 55.6)).to_netcdf(d / "acoustic.nc")
    m = json.loads((d / "manifest.json").read_text())
    m["case"]["warnings"] = ["fidelity fast: softened contacts are 32 % off on input power at 250 Hz"]
    (d / "manifest.json").write_text(json.dumps(m))
    written = {p.name for p in make_report(d)}
    assert {"ledger.png", "shares.png", "sound_spectra.png", "summary.md", "summary.html"} <= written
    assert not written & {"temperature.png", "camera.gif", "ke_profile.png"}
    md = (d / "report" / "summary.md").read_text()
    assert "| collision | 70.00 ± 3.10 % |" in md and "| acoustic | 2.00 ± 0.12 % |" in md
    assert "| sum of the rows | 100.00 % |" in md
    assert "| thermal: still stored as heat (part of collision) | 50.00 % |" in md
    assert "- other: stored + closure" in md
    assert "no thermal.nc" in md and "no frames.nc" in md and "no dem.nc" in md
    assert "| L_W, wall path | 63.7 dB re 1 pW |" in md and "| L_WA, both paths | 55.6 dB re 1 pW |" in md
    assert "- **warning**: fidelity fast: softened contacts are 32 % off" in md


def test_paper_ratios_are_drawn_as_the_datasets_ratios_on_a_log_axis(run):
    import matplotlib.pyplot as plt
    from coupling.report.figures import paper_ratio_plot
    e = run[1].energy.copy()
    e["loss_factor"] = ((), 0.0933, {"units": "1"})
    e["paper_acoustic_ratio"] = ((), 0.0092, {"units": "1"})
    e["paper_acoustic_ratio_half_width"] = ((), 0.002, {"units": "1"})
    e["paper_thermal_ratio"] = ((), -1.88, {"units": "1"})
    fig = paper_ratio_plot(e)
    try:
        ax = fig.axes[0]
        line = next(a for a in ax.get_lines() if a.get_gid() == "paper_ratios")
        # the dataset's own numbers, in the paper's order, a negative one at its magnitude
        np.testing.assert_array_equal(line.get_xdata(), [0.0933, 0.0092, 1.88])
        assert ax.get_xscale() == "log"
        ticks = [t.get_text() for t in ax.get_yticklabels()]
        assert ticks == ["α_c = cot φ  (eq. 19)", "α_a = Q_A / Q  (eq. 28)", "α_h = Q_H / Q  (eq. 36)"]
        texts = [t.get_text() for t in fig.texts + ax.texts] + [ax.get_xlabel()]
        assert any("Q (eq. 38)" in t for t in texts) and any("-1.88" in t for t in texts)
        assert not any("%" in t for t in texts), texts   # ratios, never per cent of the input
        bars = [c for c in ax.collections if c.get_segments()]
        (seg,) = bars[0].get_segments()
        np.testing.assert_allclose(seg[:, 0], [0.0092 - 0.002, 0.0092 + 0.002])  # the 95 % interval
    finally:
        plt.close(fig)


def test_sound_figure_marks_the_drive_harmonics_and_leaves_the_dc_band_out():
    import matplotlib.pyplot as plt
    from coupling.report.figures import narrowband_axes, unresolved_bands
    f = np.arange(0.0, 5001.0, 25.0)
    level = np.stack([-20 - 0.01 * f, np.full(f.size, -60.0), np.full(f.size, np.nan)])
    ds = xr.Dataset(
        {"wall_force_level": (("wall", "narrowband_frequency"), level,
                              {"units": "dB", "reference": "1 N", "drive_frequency": 100.0, "resolution": 25.0}),
         "wall_force_rms": (("wall",), [0.5, 0.01, 0.0], {"units": "N"}),
         "band_energy": (("band", "path"), np.ones((4, 2)), {"units": "J"}),
         "band_edges": (("band_edge",), [20.0, 20e3, 50e3])},
        coords={"wall": ["bottom", "side", "lid"], "narrowband_frequency": f,
                "frequency": np.arange(0.0, 150e3, 1000.0), "band": ["<20", "20-20k", "20k-50k", ">50k"],
                "path": ["particles", "wall"]})
    # the band below the first bin above DC is an interpolation to the DC bin: not resolved
    np.testing.assert_array_equal(unresolved_bands(ds), [True, False, False, False])
    fig, ax = plt.subplots()
    try:
        narrowband_axes(ax, ds)
        lines = ax.get_lines()
        assert [ln.get_label().split(" ")[0] for ln in lines] == ["bottom", "side"]  # the lid carried nothing
        np.testing.assert_array_equal(lines[0].get_xdata(), f[1:])                     # bins above DC
        assert "mean 0.1 N" in lines[0].get_label()                                    # 10^(-20/20) from the DC bin
        (marks,) = [c for c in ax.collections if "harmonics" in str(c.get_label())]
        np.testing.assert_allclose([s[0, 0] for s in marks.get_segments()], 100.0 * np.arange(1, 51))
        assert "f/4" in ax.get_title() and ax.get_ylabel() == "force level per bin (dB re 1 N)"
    finally:
        plt.close(fig)


def _sweep(directory):
    f = np.array([20.0, 50.0, 100.0])
    g = np.array([0.8, 1.2, 2.5, 6.0])
    states = np.array([["solid-like", "micro-vibration", "intermediate", "strong"],
                       ["solid-like", "micro-vibration", "strong", "gas-like"],
                       ["solid-like", "", "intermediate", "gas-like"]])
    status = np.where(states == "", "unstable", "ok")
    share = np.random.default_rng(0).dirichlet(np.ones(4), (3, 4))
    share[1, 2] = [0.6, 0.01, 0.0, 0.39]
    reason = np.full(states.shape, "", dtype="<U40")
    reason[0, 0] = "window not steady (drifts)"
    share[states == ""] = np.nan
    share[0, 0] = np.nan
    ds = xr.Dataset(
        {"vibration_state": (("drive_frequency", "drive_gamma"), states),
         "status": (("drive_frequency", "drive_gamma"), status),
         "share_reason": (("drive_frequency", "drive_gamma"), reason),
         "input_power": (("drive_frequency", "drive_gamma"), np.where(states == "", np.nan, 0.1),
                         {"units": "W"}),
         "share": (("drive_frequency", "drive_gamma", "form"), share, {"units": "1"}),
         "share_half_width": (("drive_frequency", "drive_gamma", "form"), 0.05 * share, {"units": "1"})},
        coords={"drive_frequency": f, "drive_gamma": g,
                "form": ["collision", "acoustic", "spring_exchange", "other"]},
        attrs={"sweep": "fig6"})
    directory.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(directory / "sweep.nc")
    return ds


def test_sweep_report_gives_the_state_map(tmp_path):
    ds = _sweep(tmp_path / "fig6")
    written = {p.name: p for p in make_report(tmp_path / "fig6")}
    assert set(written) == {"state_map.png", "shares.png", "summary.md", "summary.html"}
    codes = state_codes(ds.vibration_state)
    assert int(codes.sel(drive_frequency=50.0, drive_gamma=2.5)) == STATES.index("strong")
    assert int(codes.sel(drive_frequency=100.0, drive_gamma=1.2)) == -1
    with Image.open(written["state_map.png"]) as im:
        a = np.asarray(im.convert("RGB")).astype(int)
    # each of the five state colours and the no-result grey fill part of the map
    from coupling.report.figures import MISSING_COLOUR, STATE_COLOURS
    for hexc in STATE_COLOURS + [MISSING_COLOUR]:
        rgb = np.array([int(hexc[i:i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(a - rgb).max(axis=2) <= 3).mean() > 0.003, hexc
    md = written["summary.md"].read_text()
    assert "| 50 | 2.5 | strong | 0.1 | 60.00 ± 3.00 % | 1.00 ± 0.05 % | 0.00 ± 0.00 % | 39.00 ± 1.95 % |" in md
    # a point without a distribution says why, in every share column
    assert "| 20 | 0.8 | solid-like | 0.1 | " + " | ".join(["n/a (window not steady (drifts))"] * 4) + " |" in md
    assert "| 100 | 1.2 | no result (unstable) |" in md


def test_cli_report(tmp_path, capsys):
    _sweep(tmp_path / "s")
    assert main(["report", str(tmp_path / "s")]) == 0
    assert "summary.html" in capsys.readouterr().out
    empty = tmp_path / "empty"
    empty.mkdir()
    r = subprocess.run([sys.executable, "-m", "coupling.cli", "report", str(empty)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "not a run directory" in lines[0]
