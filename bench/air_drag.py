"""The interstitial air's share of the input power and its cost, on small beds (docs/physics.md §3b).

For each bed and each drive of states c, d, e (f, Γ from cases/state_*.toml), one pipeline run
(DEM only, fast fidelity, fixed transient and analysis periods) with ``air.drag`` on reports
energy.nc's ``air_drag / input_work``, the share row and the steadiness verdict. The cost is
timed apart, on the settled-and-driven state of the state-e run: the same steps with and
without the drag, alternated, the best of each taken (other processes share the machine).

    python bench/air_drag.py                 # both beds, states c d e, 20 + 20 periods
    python bench/air_drag.py --periods 10 10 --beds shallow
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from coupling.case import resolve_case  # noqa: E402
from coupling.pipeline import run_case  # noqa: E402

STATES = {"c": (150.0, 6.0), "d": (25.0, 2.5), "e": (100.0, 6.0)}
# 2000 steel balls of 2 mm: the quickstart's bed (72 mm cup, two layers) and the same balls in a
# 25 mm cup, a bed as deep (about 15 layers) as the paper's 17k balls in its 72 mm cup
BEDS = {"shallow": 72.0e-3, "deep": 25.0e-3}


def case(bed: str, state: str, law: str, periods, count: int) -> dict:
    f, gamma = STATES[state]
    return {
        "case": {"name": f"air_{bed}_{state}_{law}", "seed": 0, "physics": ["dem"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": count},
        "container": {"material": "pmma", "inner_diameter": BEDS[bed], "inner_height": 37.5e-3,
                      "wall_thickness": 5.0e-3, "lid": True},
        "drive": {"frequency": f, "gamma": gamma, "transient_periods": periods[0],
                  "analysis_periods": periods[1]},
        "air": {"drag": law},
    }


def share_run(bed, state, law, periods, count, out: Path) -> dict:
    t0 = time.perf_counter()
    r = run_case(resolve_case(case(bed, state, law, periods, count)), out, progress=False)
    wall = time.perf_counter() - t0
    e = xr.load_dataset(r.directory / "energy.nc")
    w_in = float(e.input_work)
    return {"bed": bed, "state": state, "law": law, "input_power": float(e.input_power),
            "air_fraction": float(e.air_drag) / w_in, "share": float(e.share.sel(form="air_drag")),
            "share_hw": float(e.share_half_width.sel(form="air_drag")),
            "steady": bool(int(e.steady)) if "steady" in e else False,
            "reason": str(e.steady_reason.values) if "steady_reason" in e else "",
            "closure": float(e.closure_relative), "wall_s": wall}


def stacked_layers(count: int, radius: float, height: float, r: float = 1.0e-3, gap: float = 0.1e-3):
    """Square layers of balls (spacing 2r + gap), each in the hollows of the one below, bottom up."""
    s = 2.0 * r + gap
    dz = np.sqrt((2.0 * r + 0.5 * gap) ** 2 - 0.5 * s * s)
    grid = np.arange(-radius, radius + s, s)
    pts, z, layer = [], r + 0.5 * gap, 0
    while len(pts) < count:
        if z > height - r:
            raise ValueError(f"{count} balls do not fit the cup")
        X, Y = np.meshgrid(grid + 0.5 * s * (layer % 2), grid + 0.5 * s * (layer % 2))
        keep = np.hypot(X, Y) <= radius - r - 0.5 * gap
        pts.extend((x, y, z) for x, y in zip(X[keep], Y[keep]))
        z += dz
        layer += 1
    return np.array(pts[:count])


def step_cost(count: int, bed: str, steps: int, repeats: int) -> dict:
    """Seconds per step with and without the drag, the same driven bed (state e's drive)."""
    from coupling.stages.dem import build, step_plan
    from dem.simulation import Simulation

    c = resolve_case(case(bed, "e", "di_felice", (1, 1), count))
    plan = step_plan(c)
    model, _ = build(c, plan.time_step)
    from dataclasses import replace
    rng = np.random.default_rng(0)
    lat = stacked_layers(count, 0.5 * BEDS[bed], 37.5e-3)
    v0 = rng.normal(0.0, 0.3, lat.shape)
    out = {}
    sims = {law: Simulation(replace(model, air_drag=law), lat, v0) for law in ("off", "di_felice")}
    for sim in sims.values():
        sim.run(2000)  # compile, shake down
    best = {law: np.inf for law in sims}
    for _ in range(repeats):
        for law, sim in sims.items():
            t0 = time.perf_counter()
            sim.run(steps)
            best[law] = min(best[law], (time.perf_counter() - t0) / steps)
    out.update({f"s_per_step_{k}": v for k, v in best.items()})
    out["ratio"] = best["di_felice"] / best["off"]
    out["rebuilds"] = {k: s.rebuilds for k, s in sims.items()}
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--periods", type=int, nargs=2, default=(20, 20), metavar=("TRANSIENT", "ANALYSIS"))
    p.add_argument("--beds", nargs="+", default=list(BEDS), choices=list(BEDS))
    p.add_argument("--states", nargs="+", default=list(STATES), choices=list(STATES))
    p.add_argument("--law", default="di_felice", choices=("di_felice", "ergun"))
    p.add_argument("--count", type=int, default=2000)
    p.add_argument("--cost-steps", type=int, default=2000)
    p.add_argument("--no-cost", action="store_true")
    a = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for bed in a.beds:
            for state in a.states:
                r = share_run(bed, state, a.law, a.periods, a.count, Path(tmp))
                rows.append(r)
                print(f"{bed} {state}: P_in {r['input_power']:.4g} W, air_drag / W_in {r['air_fraction']:.4%}, "
                      f"share {r['share']:.4%} ± {r['share_hw']:.2%}, steady {r['steady']} {r['reason']!r}, "
                      f"closure {r['closure']:+.1e}, {r['wall_s']:.0f} s", flush=True)
    if not a.no_cost:
        for bed in a.beds:
            c = step_cost(a.count, bed, a.cost_steps, 3)
            print(f"cost {bed}: {c['s_per_step_off'] * 1e3:.3f} ms/step off, {c['s_per_step_di_felice'] * 1e3:.3f} "
                  f"ms/step with drag, ratio {c['ratio']:.3f}, rebuilds {c['rebuilds']}", flush=True)


if __name__ == "__main__":
    main()
