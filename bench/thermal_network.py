"""Thermal benchmarks: the network solver alone, and the whole heat stage on the paper's bed.

1. *Network solver* (thermal only): 2 h of a synthetic 17 048-particle network plus the PMMA
   cup at Δt = 10 s. Random positions in the bed volume (packing fraction 0.6), links to the
   nearest neighbours (mean coordination as asked), contact and near-neighbour conductances
   from thermal.conductance (overlaps −0.5 µm … 20 nm), mixing links for D_self = 1e-7 m²/s,
   wall links for balls near the side and bottom, particle–air links on the free surface,
   0.5 W of dissipation, natural convection and radiation on all outer faces.
2. *Heat stage* (coupling.stages.heat.run_heat): the paper's bed, 17 048 balls of 2 mm in the
   Φ72 × 37.5 mm PMMA cup with its lid, a DEM-like window of K = 20 snapshots, 2 h at
   Δt = 10 s (BDF2), from the snapshots to thermal.nc and the energy.nc variables. The bed is
   a settled DEM bed of 17 048 balls from the DEM's bed cache when one is there (``--bed
   auto``, the default; or ``--bed FILE`` with an .npz holding ``positions`` or a CSV of x, y, z
   in m), else a touching HCP lattice (0.5 µm overlaps; up to 12 linked neighbours, 9.8 on
   average once jostled, against 6.8 in the settled bed, so its timing is pessimistic).
   Snapshots: the bed jostled by a random walk of 20 µm per snapshot (D_self ≈ 2e-8 m²/s)
   plus 0.3 µm of jitter, one snapshot per drive period at 100 Hz. Sources: 0.45 W spread
   over the particles, 0.05 W of bottom-wall dissipation of which the PMMA keeps 7 %; input
   power 0.8 W.

Prints both tables and writes docs/performance_thermal.md. Usage:

    .venv/bin/python bench/thermal_network.py [--quick] [--bed auto|lattice|FILE] [--json out.json]

(``--quick``: 30 min of heat instead of 2 h.) Times on a shared machine are noisy: the
report gives the load average at the start.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
from pathlib import Path
import platform
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from thermal.conductance import (particle_air_conductance, particle_particle_conductance,  # noqa: E402
                                 particle_wall_conductance)
from thermal.container import ContainerGeometry, ContainerModel  # noqa: E402
from thermal.network import AmbientLinks, Links, ParticleNetwork, WallLinks, mixing_conductance  # noqa: E402
from thermal.solver import ThermalSolver  # noqa: E402

N = 17048
RADIUS = 1.0e-3
DOC = ROOT / "docs" / "performance_thermal.md"


# ------------------------------------------------------------------ 1. network solver

def build(coordination: float, seed: int = 1):
    rng = np.random.default_rng(seed)
    geom = ContainerGeometry()
    r_in = geom.inner_radius - RADIUS
    height = N * (4 / 3 * math.pi * RADIUS**3) / 0.6 / (math.pi * geom.inner_radius**2)
    pts = []
    while sum(len(p) for p in pts) < N:
        x = np.column_stack([rng.uniform(-r_in, r_in, N), rng.uniform(-r_in, r_in, N),
                             rng.uniform(RADIUS, height, N)])
        pts.append(x[np.hypot(x[:, 0], x[:, 1]) < r_in])
    x = np.concatenate(pts)[:N]
    k = max(int(round(coordination / 1.26)), 1)      # kNN union: coordination ≈ 1.26 k
    dist, idx = cKDTree(x).query(x, k + 1)
    i = np.repeat(np.arange(N), k)
    j = idx[:, 1:].ravel()
    pairs = np.unique(np.sort(np.column_stack([i, j]), axis=1), axis=0)
    ell = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    overlap = rng.uniform(-5e-7, 2e-8, len(pairs))
    h = particle_particle_conductance(RADIUS, RADIUS, overlap, 16.2, 16.2).total
    cap = np.full(N, 7800.0 * 4 / 3 * math.pi * RADIUS**3 * 500.0)
    h_mix = mixing_conductance(pairs[:, 0], pairs[:, 1], np.maximum(ell, 2 * RADIUS), cap, 1e-7)
    links = Links(pairs[:, 0], pairs[:, 1], h + h_mix)
    rr = np.hypot(x[:, 0], x[:, 1])
    side = np.nonzero(rr > r_in - RADIUS)[0]
    bottom = np.nonzero(x[:, 2] < 2 * RADIUS)[0]
    wp = np.concatenate([side, bottom])
    wr = np.concatenate([np.full(side.size, geom.inner_radius), rr[bottom]])
    wz = np.concatenate([x[side, 2], np.zeros(bottom.size)])
    hw = particle_wall_conductance(RADIUS, rng.uniform(0, 5e-8, wp.size), 16.2, 0.19).total
    top = np.nonzero(x[:, 2] > height - 2 * RADIUS)[0]
    amb = AmbientLinks(top, 0.5 * particle_air_conductance(2 * RADIUS))
    net = ParticleNetwork(cap, links, amb)
    source = np.full(N, 0.5 / N)
    return net, WallLinks(wp, wr, wz, hw), source, geom


def bench_network(coordination: float, dt: float, duration: float) -> dict:
    t0 = time.perf_counter()
    net, wall_links, source, geom = build(coordination)
    t_links = time.perf_counter() - t0
    t0 = time.perf_counter()
    cup = ContainerModel(geom)
    solver = ThermalSolver(net, cup, wall_links, particle_source=source)
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    solver.run(duration, dt)
    t_run = time.perf_counter() - t0
    b = solver.budget
    return {
        "particles": N, "links": len(net.links), "mean_coordination": 2 * len(net.links) / N,
        "wall_links": len(wall_links), "container_dofs": int(cup.n), "unknowns": int(solver.n),
        "dt_s": dt, "duration_s": duration, "steps": int(round(duration / dt)),
        "time_links_s": t_links, "time_setup_s": t_setup, "time_run_s": t_run,
        "factorizations": solver.n_factorizations,
        "budget_J": b.as_dict(), "budget_relative_residual": b.relative_residual,
        "particle_rise_mean_K": float(solver.particle_temperature.mean() - 293.15),
        "container_rise_max_K": float(solver.container_temperature.max() - 293.15),
    }


# ------------------------------------------------------------------ 2. heat stage

def paper_case(duration: float, dt: float):
    from coupling.case import resolve_case
    return resolve_case({
        "case": {"name": "bench_heat", "seed": 1, "physics": ["dem", "thermal"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2 * RADIUS, "count": N},
        "container": {"material": "pmma", "inner_diameter": 72e-3, "inner_height": 37.5e-3,
                      "wall_thickness": 5e-3, "lid": True},
        "drive": {"frequency": 100.0, "gamma": 6.0, "transient_periods": 20, "analysis_periods": 20},
        "thermal": {"duration": duration, "time_step": dt, "ambient_temperature": 293.15},
    }, ROOT)


def hcp_bed(overlap: float = 5e-7, inner_radius: float = 0.036) -> np.ndarray:
    """N touching balls on HCP sites (spacing 2R − overlap), bottom layer on the bottom face."""
    s = 2 * RADIUS - overlap
    rmax = inner_radius - RADIUS + overlap
    nxy = int(math.ceil(rmax / s)) + 2
    ii, jj = np.meshgrid(np.arange(-nxy, nxy + 1), np.arange(-nxy, nxy + 1), indexing="ij")
    base = np.stack([(ii + 0.5 * jj) * s, jj * s * math.sqrt(3.0) / 2.0], axis=-1).reshape(-1, 2)
    shifts = [np.zeros(2), np.array([0.5 * s, s / (2 * math.sqrt(3.0))])]
    out, have, layer = [], 0, 0
    while have < N:
        xy = base + shifts[layer % 2]
        xy = xy[np.hypot(xy[:, 0], xy[:, 1]) <= rmax]
        out.append(np.column_stack([xy, np.full(len(xy), RADIUS - overlap + layer * s * math.sqrt(2 / 3))]))
        have += len(xy)
        layer += 1
    return np.vstack(out)[:N]


def find_bed(spec: str):
    """(positions, description) of the bed to benchmark."""
    if spec == "lattice":
        return hcp_bed(), "touching HCP lattice (0.5 µm overlaps)"
    if spec != "auto":
        p = Path(spec)
        if p.suffix == ".npz":
            x = np.load(p)["positions"]
        else:
            x = np.loadtxt(p, delimiter=",", skiprows=1, usecols=(0, 1, 2))
        if x.shape != (N, 3):
            raise SystemExit(f"--bed {spec}: {x.shape[0]} particles, the paper's bed has {N}")
        return x, f"bed from {p.name}"
    cache = Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "beds"
    for f in sorted(cache.glob("*.npz")) if cache.is_dir() else []:
        try:
            x = np.load(f)["positions"]
        except Exception:
            continue
        r = np.hypot(x[:, 0], x[:, 1])
        if x.shape == (N, 3) and r.max() < 0.036 and x[:, 2].min() > 0.5 * RADIUS:
            return x, f"settled DEM bed from the bed cache ({f.name})"
    return hcp_bed(), "touching HCP lattice (0.5 µm overlaps; no settled bed in the cache)"


def heat_window(x0: np.ndarray, stiffness_scale: float, k: int = 20, seed: int = 0):
    from coupling.stages.heat import HeatWindow
    rng = np.random.default_rng(seed)
    pos = x0[None] + np.cumsum(rng.normal(0.0, 2e-5, (k, N, 3)), axis=0) \
        + rng.normal(0.0, 3e-7, (k, N, 3))
    pos[..., 2] = np.maximum(pos[..., 2], RADIUS - 5e-7)
    r = np.hypot(pos[..., 0], pos[..., 1])
    lim = 0.036 - RADIUS + 5e-7
    f = np.where(r > lim, lim / np.maximum(r, 1e-300), 1.0)
    pos[..., 0] *= f
    pos[..., 1] *= f
    power = rng.uniform(0.5, 1.5, N)
    power *= 0.45 / power.sum()
    wall = np.zeros((N, 3))
    bottom = x0[:, 2] < 1.2 * RADIUS
    wall[bottom, 0] = 0.05 * 0.07 / bottom.sum()
    power[bottom] += 0.05 * 0.93 / bottom.sum()
    return HeatWindow(pos, np.arange(k) * 0.01, np.full(N, RADIUS), power, wall, 0.8, stiffness_scale)


def bench_heat_stage(bed: str, duration: float, dt: float) -> dict:
    from coupling.stages.heat import run_heat
    case = paper_case(duration, dt)
    x0, what = find_bed(bed)
    win = heat_window(x0, case.dem.stiffness_scale)
    t0 = time.perf_counter()
    res = run_heat(case, win)
    total = time.perf_counter() - t0
    a, e = res.attrs, {k: float(v[1]) for k, v in res.energy.items()}
    ds = res.thermal
    return {
        "bed": what, "particles": N, "snapshots": win.k, "duration_s": duration, "dt_s": dt,
        "steps": int(math.ceil(duration / dt - 1e-9)),
        "pair_links": a["pair_links"], "wall_contact_links": a["wall_contact_links"],
        "air_links": a["air_links"], "mixing_links": a["mixing_links"],
        "mean_coordination": a["mean_coordination"], "unknowns": a["unknowns"],
        "factorizations": a["factorizations"], "self_diffusion_m2_s": a["self_diffusion_m2_s"],
        "time_links_s": a["time_links_s"], "time_container_s": a["time_container_s"],
        "time_setup_s": a["time_setup_s"], "time_solve_s": a["time_solve_s"],
        "time_outputs_s": a["time_outputs_s"], "time_total_s": total,
        "heat_budget_relative_residual": a["heat_budget_relative_residual"],
        "particle_rise_mean_K": float(ds.particle_temperature_final.mean()) - 293.15,
        "ir_rise_mean_K": float(ds.ir_surface_temperature_mean[-1]) - 293.15,
        "air_rise_K": float(ds.air_temperature[-1]) - 293.15,
        "energy_J": {k: v for k, v in e.items() if not k.startswith("alpha")},
        "alpha_h_paper": e["alpha_h_paper"], "alpha_h_budget": e["alpha_h_budget"],
    }


# ------------------------------------------------------------------ report

def report(net: dict, heat: dict, quick: bool) -> str:
    day = _dt.date.today().isoformat()
    import scipy
    lines = [
        "# Heat model performance",
        "",
        f"Measured by `bench/thermal_network.py{' --quick' if quick else ''}` on {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, SciPy {scipy.__version__}, {day}; "
        f"load average {net['load_average']:.2f} at the start (a shared machine: absolute times are noisy).",
        "",
        "## Heat stage: `coupling.stages.heat.run_heat` on the paper's bed",
        "",
        f"{heat['particles']} balls of 2 mm in the Φ72 × 37.5 mm PMMA cup with lid; {heat['bed']}; "
        f"K = {heat['snapshots']} snapshots; {heat['duration_s'] / 3600:g} h at Δt = {heat['dt_s']:g} s "
        f"(BDF2, {heat['steps']} steps).",
        "",
        "| phase | time (s) |",
        "|---|---:|",
        f"| links from the snapshots (pairs, walls, exposure, diffusion, ordering) | {heat['time_links_s']:.2f} |",
        f"| container FEM, sources, probes | {heat['time_container_s']:.2f} |",
        f"| solver setup | {heat['time_setup_s']:.2f} |",
        f"| time stepping ({heat['factorizations']} factorisations) | {heat['time_solve_s']:.2f} |",
        f"| outputs (thermal.nc, energy variables) | {heat['time_outputs_s']:.2f} |",
        f"| **total** | **{heat['time_total_s']:.2f}** |",
        "",
        "| quantity | value |",
        "|---|---:|",
        f"| pair links (union over the snapshots) | {heat['pair_links']} |",
        f"| mean linked neighbours per particle | {heat['mean_coordination']:.2f} |",
        f"| wall contact links | {heat['wall_contact_links']} |",
        f"| particle–air links (to the interior air node) | {heat['air_links']} |",
        f"| mixing links | {heat['mixing_links']} (D_self = {heat['self_diffusion_m2_s']:.3g} m²/s) |",
        f"| unknowns (particles + air node + FEM dofs) | {heat['unknowns']} |",
        f"| heat budget relative residual | {heat['heat_budget_relative_residual']:.1e} |",
        f"| mean particle rise | {heat['particle_rise_mean_K']:.2f} K |",
        f"| outer side wall (IR) mean rise | {heat['ir_rise_mean_K']:.2f} K |",
        f"| interior air rise | {heat['air_rise_K']:.2f} K |",
        f"| heat stored / convected / radiated | {heat['energy_J']['heat_stored']:.0f} / "
        f"{heat['energy_J']['heat_convected']:.0f} / {heat['energy_J']['heat_radiated']:.0f} J |",
        f"| heat stored, paper's thermometers | {heat['energy_J']['heat_stored_paper']:.0f} J |",
        f"| α_h paper / budget | {heat['alpha_h_paper']:.3f} / {heat['alpha_h_budget']:.3f} |",
        "",
        "The time stepping is one SuperLU solve per step with the factors of the nested-dissection "
        "ordered system (`coupling.stages.heat.OrderedThermalSolver`), plus a refactorisation when an outer "
        "face's exchange coefficient drifts by more than 15 %.",
        "",
        "## Network solver alone: `thermal.solver.ThermalSolver`",
        "",
        f"Synthetic network: {net['particles']} random positions, {net['links']} links (mean coordination "
        f"{net['mean_coordination']:.2f}), {net['wall_links']} wall links, {net['container_dofs']} FEM dofs; "
        f"{net['duration_s'] / 3600:g} h at Δt = {net['dt_s']:g} s ({net['steps']} steps, SuperLU's own ordering).",
        "",
        "| phase | time (s) |",
        "|---|---:|",
        f"| links | {net['time_links_s']:.2f} |",
        f"| container + solver setup | {net['time_setup_s']:.2f} |",
        f"| run ({net['factorizations']} factorisations) | {net['time_run_s']:.2f} |",
        "",
        f"Budget relative residual {net['budget_relative_residual']:.1e}; mean particle rise "
        f"{net['particle_rise_mean_K']:.2f} K; container maximum rise {net['container_rise_max_K']:.2f} K.",
        "",
    ]
    return "\n".join(lines)


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coordination", type=float, default=6.0, help="network bench: mean coordination")
    ap.add_argument("--dt", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=7200.0)
    ap.add_argument("--quick", action="store_true", help="30 min of heat instead of the duration")
    ap.add_argument("--bed", default="auto", help="auto | lattice | FILE (.npz positions or CSV x,y,z)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/performance_thermal.md")
    args = ap.parse_args()
    duration = 1800.0 if args.quick else args.duration
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    net = bench_network(args.coordination, args.dt, duration)
    net["load_average"] = load
    print("network solver:", json.dumps(net, indent=2))
    heat = bench_heat_stage(args.bed, duration, args.dt)
    print("heat stage:", json.dumps(heat, indent=2))
    text = report(net, heat, args.quick)
    print(text)
    if not args.no_doc:
        DOC.parent.mkdir(parents=True, exist_ok=True)
        DOC.write_text(text)
        print(f"wrote {DOC.relative_to(ROOT)}")
    out = {"network": net, "heat_stage": heat}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
