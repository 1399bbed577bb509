"""The heat stage (coupling.stages.heat): DEM window → links, mixing, sources → hours of heat.

Small synthetic windows (lattices of 63–64 balls of 2 mm in a 14 mm cup; two balls for the
link averages) with a case resolved from a dict. Exact answers computed here: the solver's budget closes to rounding;
zero sources leave every temperature at T∞ bit for bit; a lattice at rest has zero
self-diffusion; a link on for half the snapshots has half the conductance of the same
contact from thermal.conductance; a uniform temperature field makes the paper's
thermometer estimate of the stored heat equal to Σ C ΔT.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from coupling.case import resolve_case
from coupling.stages.heat import (GAP_CUTOFF, HeatWindow, air_exposure, build_heat_model,
                           pair_links, run_heat, self_diffusion,
                           wall_contacts)
from thermal.conductance import (effective_modulus, particle_particle_conductance,
                                 particle_wall_conductance)
from thermal.ordering import fill_reducing_order

R = 1.0e-3                      # m, particle radius
T_INF = 293.15
STEEL_K, PMMA_K = 16.2, 0.19


def case_dict(count, *, lid=True, duration=600.0, time_step=10.0, materials=None,
              inner_diameter=14.0e-3, inner_height=12.0e-3):
    d = {
        "case": {"name": "heat", "seed": 1, "physics": ["dem", "thermal"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2 * R, "count": count},
        "container": {"material": "pmma", "inner_diameter": inner_diameter,
                      "inner_height": inner_height, "wall_thickness": 3.0e-3, "lid": lid},
        "drive": {"frequency": 100.0, "gamma": 3.0 if lid else 0.8,
                  "transient_periods": 1, "analysis_periods": 2},
        "thermal": {"duration": duration, "time_step": time_step, "ambient_temperature": T_INF},
    }
    if materials:
        d["materials"] = materials
    return d


def make_case(count, **kw):
    return resolve_case(case_dict(count, **kw), Path("."))


def lattice(layers=3, overlap=1e-7, rmax=6.0e-3):
    """Simple cubic lattice of touching balls (spacing 2R − overlap), bottom layer on the
    bottom face with the same overlap, columns inside radius rmax."""
    s = 2 * R - overlap
    g = np.arange(-3, 4) * s
    xx, yy = np.meshgrid(g, g, indexing="ij")
    xy = np.column_stack([xx.ravel(), yy.ravel()])
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) <= rmax - R]
    z = R - overlap + np.arange(layers) * s
    return np.vstack([np.column_stack([xy, np.full(len(xy), zi)]) for zi in z])


def window(positions, *, k=None, times=None, power=0.0, wall=None, input_power=None,
           scale=0.01, sound=0.0):
    """A HeatWindow; ``input_power`` defaults to the booked heat plus ``sound`` (a steady
    window: the sources need no scaling)."""
    x = np.asarray(positions, float)
    if x.ndim == 2:
        x = np.repeat(x[None], k or 4, axis=0)
    kk, n, _ = x.shape
    t = np.linspace(0.0, 0.02 * (kk - 1), kk) if times is None else times
    w = np.zeros((n, 3)) if wall is None else wall
    p = np.broadcast_to(power, (n,))
    if input_power is None:
        input_power = float(p.sum() + np.sum(w)) + sound
    return HeatWindow(x, t, np.full(n, R), p, w, input_power, scale, sound)


def moving_window(k=6, seed=0, step=2e-5, lid_power=True):
    """A lattice jostled by a small random walk between snapshots, with particle and wall
    sources."""
    rng = np.random.default_rng(seed)
    x0 = lattice()
    n = len(x0)
    x = x0[None] + np.cumsum(rng.normal(0.0, step, (k, n, 3)), axis=0)
    x[..., 2] = np.maximum(x[..., 2], R - 1e-7)
    wall = np.zeros((n, 3))
    bottom = x0[:, 2] < 1.5 * R
    wall[bottom, 0] = 2e-4
    rr = np.hypot(x0[:, 0], x0[:, 1])
    wall[rr > rr.max() - 0.5 * R, 1] = 1e-4
    if lid_power:
        wall[x0[:, 2] > x0[:, 2].max() - 0.5 * R, 2] = 5e-5
    power = rng.uniform(0.5, 1.5, n) * 2e-3
    return window(x, power=power, wall=wall, input_power=0.5)


# ------------------------------------------------------------------- energy books

@pytest.mark.parametrize("lid", [True, False])
def test_energy_budget_closes_to_rounding(lid):
    win = moving_window(lid_power=lid)
    res = run_heat(make_case(win.n, lid=lid), win)
    e = {k: v[1] for k, v in res.energy.items()}
    heat_in = e["heat_generated"]
    # the booking is scaled to the window's input power (0.5 W, no sound)
    assert heat_in == pytest.approx(0.5 * 600.0, rel=1e-14)
    assert e["heat_source_scale"] == pytest.approx(0.5 / win.booked_power, rel=1e-14)
    # the solver's budget closes to the direct solver's residual (1e-12 or better)
    out = e["heat_stored"] + e["heat_convected"] + e["heat_radiated"]
    assert abs(heat_in - out) <= 1e-8 * heat_in
    assert abs(e["heat_budget_residual"]) <= 1e-8 * heat_in
    parts = e["heat_stored_particles"] + e["heat_stored_air"] + e["heat_stored_container"]
    assert parts == pytest.approx(e["heat_stored"], rel=1e-12)
    assert e["heat_convected"] == pytest.approx(
        e["heat_convected_container"] + e["heat_convected_bed_surface"], rel=1e-14)
    assert e["heat_stored"] > 0 and e["heat_convected"] > 0 and e["heat_radiated"] > 0
    # alpha definitions (paper eq. 36 with Q the input energy of the heat run)
    q_in = win.input_power * 600.0
    assert e["heat_input_energy"] == pytest.approx(q_in, rel=1e-14)
    assert e["alpha_h_paper"] == pytest.approx(e["heat_stored_paper"] / q_in, rel=1e-14)
    assert e["alpha_h_budget"] == pytest.approx(out / q_in, rel=1e-14)
    assert e["thermal_share"] == pytest.approx(e["heat_stored"] / heat_in, rel=1e-14)
    for name, (dims, _, attrs) in res.energy.items():
        assert dims == () and attrs["units"] and attrs["long_name"] and attrs["definition"], name


def test_zero_sources_leave_every_temperature_at_ambient_exactly():
    win = window(lattice(), k=5, power=0.0)
    res = run_heat(make_case(win.n), win)
    ds = res.thermal
    for name in ("particle_temperature_final", "probe_temperature", "container_temperature_final",
                 "ir_outer_side", "particle_temperature_mean", "air_temperature",
                 "outer_surface_temperature_mean"):
        np.testing.assert_array_equal(ds[name].values, T_INF, err_msg=name)
    for name in ("heat_stored", "heat_convected", "heat_radiated", "heat_stored_paper"):
        assert res.energy[name][1] == 0.0, name


# ------------------------------------------------------------------- links and mixing

def test_lattice_at_rest_has_no_self_diffusion_and_no_mixing_links():
    win = window(lattice(), k=6, power=1e-3)
    d = self_diffusion(win)
    assert d.d_self == 0.0 and d.d_used == 0.0
    m = build_heat_model(make_case(win.n), win)
    assert m.n_mixing_links == 0 and not np.any(m.mixing)
    # every link is a lattice contact, present in all snapshots
    np.testing.assert_array_equal(m.pairs.fraction, 1.0)
    assert len(m.pairs) > 0


def test_self_diffusion_ignores_collective_motion():
    rng = np.random.default_rng(4)
    x0 = lattice()
    n = len(x0)
    dr = rng.normal(0.0, 3e-5, (n, 3))
    # remove what the estimator removes, so the expected value is exact
    dr -= dr.mean(axis=0)
    z = x0[:, 2] - x0[:, 2].mean()
    dr[:, 2] -= (z @ dr[:, 2]) / (z @ z) * z
    span = 0.2
    msd = np.mean(np.sum(dr**2, axis=1))
    base = window(np.stack([x0, x0 + dr]), times=np.array([0.0, span]))
    assert self_diffusion(base).d_self == pytest.approx(msd / (6 * span), rel=1e-12)
    # the bed rising 0.3 mm and breathing by 1 % is collective motion, not mixing
    x1 = x0 + dr + np.array([1e-5, -2e-5, 3e-4])
    x1[:, 2] += 0.01 * z
    moved = window(np.stack([x0, x1]), times=np.array([0.0, span]))
    assert self_diffusion(moved).d_self == pytest.approx(msd / (6 * span), rel=1e-9)


def test_mixing_links_reproduce_rho_c_d():
    """With D > 0 every averaged neighbour link carries 6 D C̄/(Z̄ ℓ²) × fraction: on a
    lattice where all links are present the network conductivity Σ H ℓ² /(3V) = (ΣC/V) D
    for the interior nodes (thermal.network); here: each link's value."""
    rng = np.random.default_rng(1)
    x0 = lattice()
    dr = rng.normal(0.0, 1e-6, x0.shape)         # small: the link set stays the lattice's
    win = window(np.stack([x0, x0 + dr]), times=np.array([0.0, 0.1]))
    m = build_heat_model(make_case(win.n), win)
    d = m.diffusion.d_used
    assert d > 0 and m.n_mixing_links == len(m.pairs)
    cap = m.particle_capacity
    z = np.bincount(m.pairs.i, weights=m.pairs.fraction, minlength=win.n) + \
        np.bincount(m.pairs.j, weights=m.pairs.fraction, minlength=win.n)
    i, j = m.pairs.i, m.pairs.j
    expected = m.pairs.fraction * 6 * d * cap[i] / (0.5 * (z[i] + z[j]) * m.pairs.distance**2)
    np.testing.assert_allclose(m.mixing, expected, rtol=1e-12)


def test_a_contact_present_half_the_time_gets_half_the_conductance():
    k = 8
    case = make_case(2)
    delta = 2e-7                                    # DEM overlap (softened), m
    a = np.array([[0.0, 0.0, 3e-3], [2 * R - delta, 0.0, 3e-3]])
    far = np.array([[0.0, 0.0, 3e-3], [2 * R + 0.5 * R, 0.0, 3e-3]])   # beyond the cutoff
    x = np.stack([a if s < k // 2 else far for s in range(k)])
    win = window(x, k=k)
    links = pair_links(win, case)
    assert len(links) == 1
    e_real = effective_modulus(2.06e11, 0.3, 2.06e11, 0.3)
    one = particle_particle_conductance(R, R, delta, STEEL_K, STEEL_K, e_sim=0.01 * e_real,
                                        e_real=e_real, rule="equal_force")
    assert links.conductance[0] == pytest.approx(0.5 * one.total, rel=1e-12)
    assert links.solid[0] == pytest.approx(0.5 * float(one.solid), rel=1e-12)
    assert links.fraction[0] == 0.5 and links.contact_fraction[0] == 0.5
    # the same for a wall: ball 0 rests on the bottom with overlap delta half the time
    xb = x.copy()
    xb[: k // 2, 0, 2] = R - delta
    walls = wall_contacts(window(xb, k=k), case)
    bottom = (walls.particle == 0) & (walls.face == 0)
    e_pw = effective_modulus(2.06e11, 0.3, 1.204e9, 0.37)
    w1 = particle_wall_conductance(R, delta, STEEL_K, PMMA_K, e_sim=0.01 * e_pw, e_real=e_pw)
    assert walls.conductance[bottom][0] == pytest.approx(0.5 * w1.total, rel=1e-12)
    assert walls.z[bottom][0] == 0.0 and walls.r[bottom][0] == pytest.approx(0.0, abs=1e-15)


def test_cutoff_is_a_surface_gap_of_a_tenth_of_the_radius():
    case = make_case(2)
    inside = np.array([[0.0, 0.0, 3e-3], [2 * R + 0.99 * GAP_CUTOFF * R, 0.0, 3e-3]])
    outside = np.array([[0.0, 0.0, 3e-3], [2 * R + 1.01 * GAP_CUTOFF * R, 0.0, 3e-3]])
    assert len(pair_links(window(inside), case)) == 1
    assert len(pair_links(window(outside), case)) == 0


def test_exposure_top_layer_half_interior_none_flight_full():
    x = lattice(layers=3)
    flyer = np.array([[0.0, 0.0, 8.5e-3]])   # 1.5 mm gap to the top layer, 2.5 mm to the lid
    pos = np.vstack([x, flyer])
    win = window(pos, k=3)
    exp = air_exposure(win, make_case(win.n))
    z = pos[:, 2]
    top = np.isclose(z, x[:, 2].max())
    bottom = np.isclose(z, x[:, 2].min())
    mid = ~top & ~bottom
    mid[-1] = False
    top[-1] = False
    np.testing.assert_array_equal(exp[top], 0.5)
    np.testing.assert_array_equal(exp[mid], 0.0)
    np.testing.assert_array_equal(exp[bottom], 0.0)
    assert exp[-1] == 1.0
    # a bed dilated in flight (gaps of 0.3 R, beyond the link cutoff) keeps its interior
    # covered: that air is pore air; a ball hovering 0.5 R above the top layer covers it
    dil = lattice(layers=3, overlap=-0.3 * R)
    hover = np.array([[0.0, 0.0, dil[:, 2].max() + 2.5 * R]])
    pos = np.vstack([dil, hover])
    exp = air_exposure(window(pos, k=2), make_case(len(pos)))
    z = pos[:, 2]
    inner = np.isclose(z, dil[:, 2].max() - 2.3 * R)
    assert inner.sum() > 0
    np.testing.assert_array_equal(exp[inner], 0.0)
    below = (np.hypot(pos[:, 0], pos[:, 1]) < 1e-9) & np.isclose(z, dil[:, 2].max())
    assert exp[below][0] == 0.0 and exp[-1] == 0.5


# ------------------------------------------------------------------- air node and lid

def test_closed_lid_routes_air_heat_through_an_air_node_to_the_cup():
    win = moving_window()
    m = build_heat_model(make_case(win.n, lid=True), win)
    n = win.n
    assert m.air_node == n and m.network.n == n + 1
    assert m.network.ambient.index.size == 0               # nothing goes to the room directly
    to_air = (m.network.links.j == n) | (m.network.links.i == n)
    assert np.count_nonzero(to_air) == np.count_nonzero(m.exposure > 0) > 0
    air_wall = m.wall_links.particle == n
    assert np.count_nonzero(air_wall) > 0
    # head-space coefficient: still air across half the layer, a few W/(m² K)
    assert 1.0 < m.air.h_inner < 30.0
    assert m.air.h_inner == pytest.approx(0.0257 / (0.5 * m.air.layer), rel=0.01)
    # wetted faces: the lid disc and the side wall above the bed surface
    area = np.pi * (7e-3) ** 2 + 2 * np.pi * 7e-3 * (12e-3 - m.air.bed_surface)
    assert m.air.wetted_area == pytest.approx(area, rel=1e-12)
    res = run_heat(make_case(win.n, lid=True), win, model=m)
    assert "air_temperature" in res.thermal
    assert res.energy["heat_convected_bed_surface"][1] == 0.0
    assert res.attrs["air_node"] == 1


def test_open_lid_has_no_air_node_and_air_links_go_to_ambient():
    win = moving_window(lid_power=False)
    case = make_case(win.n, lid=False)
    m = build_heat_model(case, win)
    n = win.n
    assert m.air_node is None and m.air is None and m.network.n == n
    exposed = np.count_nonzero(m.exposure > 0)
    assert exposed > 0 and m.network.ambient.index.size == exposed
    np.testing.assert_allclose(np.sort(m.network.ambient.conductance),
                               np.sort(m.air_conductance[m.exposure > 0]), rtol=1e-15)
    assert np.all(m.wall_links.particle < n)
    res = run_heat(case, win, model=m)
    assert "air_temperature" not in res.thermal
    assert res.energy["heat_convected_bed_surface"][1] > 0.0
    assert res.attrs["air_node"] == 0


def test_wall_power_goes_into_the_container_at_the_contact_points():
    win = moving_window()
    m = build_heat_model(make_case(win.n), win)
    scale = m.sources.scale
    # point loads through the face shape functions conserve power (rows sum to one)
    assert m.wall_source.sum() == pytest.approx(scale * win.wall_power.sum(), rel=1e-12)
    np.testing.assert_allclose(m.particle_source[m.node_of_particle], scale * win.particle_power,
                               rtol=1e-15, atol=0)
    assert m.particle_source[m.air_node] == 0.0


def test_window_shapes_are_checked():
    x = lattice()
    with pytest.raises(ValueError, match="times"):
        HeatWindow(np.repeat(x[None], 3, 0), [0.0, 1.0], R, 0.0, np.zeros((len(x), 3)), 1.0, 1.0)
    with pytest.raises(ValueError, match="wall_power"):
        HeatWindow(np.repeat(x[None], 2, 0), [0.0, 1.0], R, 0.0, np.zeros((len(x), 2)), 1.0, 1.0)


def test_lid_power_without_a_lid_is_refused():
    win = moving_window(lid_power=True)
    with pytest.raises(ValueError, match="lid"):
        build_heat_model(make_case(win.n, lid=False), win)


# ------------------------------------------------------------------- paper view

def test_paper_stored_heat_matches_the_budget_for_a_uniform_temperature():
    """Very conductive balls and cup (k = 1e6 W/(m K)) on a lattice with 1 µm DEM overlaps:
    contact links of ~10 W/K against ~0.02 W/K of surface losses and a cup Biot number
    h t/k ~ 1e-7 make bed and cup isothermal to ~1e-4 of the rise, so C_bed ΔT_probes +
    C_cup ΔT_IR equals Σ C ΔT up to that and the interior air node's 2e-3 J/K (of 8 J/K)."""
    mats = {"steel_304": {"thermal_conductivity": 1.0e6}, "pmma": {"thermal_conductivity": 1.0e6}}
    x = lattice(layers=3, overlap=1e-6)
    win = window(x, k=4, power=2e-3)
    res = run_heat(make_case(win.n, materials=mats), win)
    e = {k: v[1] for k, v in res.energy.items()}
    tp = res.final_particle_temperature
    spread = (tp.max() - tp.min()) / (tp.mean() - T_INF)
    assert spread < 1e-3
    assert e["heat_stored_paper"] == pytest.approx(e["heat_stored"], rel=1e-3)
    # its parts match the solver's parts the same way
    assert e["heat_stored_paper_bed"] == pytest.approx(e["heat_stored_particles"], rel=1e-3)
    assert e["heat_stored_paper_container"] == pytest.approx(e["heat_stored_container"], rel=1e-3)


def test_paper_stored_heat_is_plausible_for_a_uniformly_heated_bed():
    """Real steel and PMMA: the probes read the warm bed, the IR map the cooler outer wall;
    the thermometer estimate stays within a factor of two of Σ C ΔT."""
    win = window(lattice(layers=3), k=4, power=2e-3)
    res = run_heat(make_case(win.n), win)
    ratio = res.energy["heat_stored_paper"][1] / res.energy["heat_stored"][1]
    assert 0.5 < ratio < 2.0


# ------------------------------------------------------------------- outputs

def test_thermal_dataset_has_units_samples_and_writes(tmp_path):
    win = moving_window()
    calls = []
    res = run_heat(make_case(win.n, duration=605.0), win,
                   progress=lambda stage, k, total, t: calls.append((stage, k, total, t)))
    ds = res.thermal
    # samples every 60 s and at the (not whole-minute) end; the last step is shortened
    np.testing.assert_allclose(ds.time.values, np.r_[np.arange(0.0, 601.0, 60.0), 605.0])
    assert calls[-1][0] == "heat" and calls[-1][1] == calls[-1][2] == 61
    assert calls[-1][3] == pytest.approx(605.0)
    for name, var in ds.data_vars.items():
        # UGRID's mesh topology and connectivity (cf_role) are indices, not quantities
        assert ("units" in var.attrs or "cf_role" in var.attrs) and "long_name" in var.attrs, name
    assert ds.probe_temperature.dims == ("time", "probe")
    assert list(ds.probe.values) == ["inside", "bottom"]
    assert ds.ir_outer_side.dims == ("height", "angle")
    assert res.ir_image.dims == ("height", "angle")
    assert ds.particle_temperature_final.shape == (win.n,)
    assert float(ds.particle_temperature_final.mean()) > T_INF
    path = tmp_path / "thermal.nc"
    ds.to_netcdf(path, engine="netcdf4")
    back = xr.load_dataset(path)
    np.testing.assert_array_equal(back.particle_temperature_final.values,
                                  ds.particle_temperature_final.values)
    res.energy_dataset().to_netcdf(tmp_path / "energy.nc", engine="netcdf4")
    back = xr.load_dataset(tmp_path / "energy.nc")
    assert back.heat_stored.attrs["units"] == "J"


def test_solver_order_does_not_change_the_answer():
    """The nested-dissection numbering and its in-order factorisation are bookkeeping:
    SuperLU's own ordering gives the same temperatures to rounding."""
    win = moving_window()
    case = make_case(win.n)
    a = run_heat(case, win)
    b = run_heat(case, win, ordered=False)
    np.testing.assert_allclose(a.final_particle_temperature, b.final_particle_temperature,
                               rtol=0, atol=1e-10)
    order = fill_reducing_order(win.mean_positions, a.model.pairs.i, a.model.pairs.j, leaf=8)
    np.testing.assert_array_equal(np.sort(order), np.arange(win.n))
