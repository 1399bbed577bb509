"""The paper's Fig. 6 as a sweep: vibration states and energy shares over (f, Γ).

Runs the points of a sweep file that are not done yet (default cases/fig6_sweep_fast.toml,
the 28 points of Fig. 6 at the fast preset and 10 + 10 periods) through `graindamp sweep`'s
machinery, then writes docs/fig6.md: the state map against what the paper says of it, each
point's input power, ledger shares, sound and heat, the classifier's measures and wall times,
and docs/img/<sweep>_states.png and _shares.png. Usage:

    python bench/fig6_sweep.py [--sweep cases/fig6_sweep_fast.toml] [--out out] [--workers 2] [--no-run]

--no-run writes the doc from the points already done (the others are listed as missing).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import xarray as xr  # noqa: E402

from coupling import sweep as sweep_mod  # noqa: E402
from coupling.output import cf  # noqa: E402
from coupling.report.figures import state_map_figure, sweep_share_figure  # noqa: E402

DOC = ROOT / "docs" / "fig6.md"

# The paper's five measured states that lie on the Fig. 6 grid (state d, 25 Hz, does not).
PAPER_POINTS = {(50.0, 0.8): "a, solid-like", (250.0, 1.2): "b, micro-vibration",
                (150.0, 6.0): "c, intermediate", (100.0, 6.0): "e, gas-like"}


def paper_expectation(gamma: float) -> str | None:
    """What the paper's Fig. 6 text says of a row; None where it names no single state."""
    if gamma < 1.0:
        return "solid-like"       # "when the reduced acceleration is 0.8 ... solid-like state" at every f
    if gamma < 2.0:
        return "micro-vibration"  # "when the reduced acceleration increases to 1.2 ... micro-vibration"
    return None                   # 2.5 and 6: strong or gas-like at low f, intermediate as f rises


def _point_row(point, directory: Path) -> dict:
    d = directory / point.name
    manifest = json.loads((d / "manifest.json").read_text())
    e = xr.load_dataset(d / "energy.nc")
    row = {"f": float(point.case.drive.frequency), "gamma": float(point.case.drive.gamma),
           "state": cf.text(e, "vibration_state"), "steady": bool(int(e.steady)) if "steady" in e else True,
           "input_power": float(e.input_power), "loss_factor": float(e.loss_factor),
           "stored_over_input": float(e.stored_energy_change / e.input_work),
           "closure": float(e.closure_relative),
           "lift": float(cf.number(e, "state_lift")), "flight": float(cf.number(e, "state_flight_fraction")),
           "coordination": float(cf.number(e, "state_coordination")),
           "temperature_ratio": float(cf.number(e, "state_temperature_ratio")),
           "wall_time": float(manifest["wall_time"]["total"]), "cpu_time": float(sum(manifest["cpu_time"].values())),
           "end": (d / "manifest.json").stat().st_mtime}
    for form in ("collision", "acoustic", "spring_exchange", "other"):
        row[form] = float(e.share.sel(form=form))
        row[f"{form}_hw"] = float(e.share_half_width.sel(form=form))
    row["thermal"] = float(e.thermal_share)
    row["share_reason"] = e.attrs.get("share_reason", "")
    for name in ("loss_factor", "paper_acoustic_ratio", "paper_thermal_ratio"):
        row[name] = float(e[name])
    row["heat_stored"] = float(e.heat_stored) if "heat_stored" in e else math.nan
    acoustic = d / "acoustic.nc"
    if acoustic.is_file():
        a = xr.load_dataset(acoustic)
        lw = a.sound_power_level
        # both paths radiate into the room: their powers add
        row["L_W"] = float(10 * math.log10(sum(10 ** (float(v) / 10) for v in lw.values)))
        # points run before coupling.stages.wall_events compressed held wall contacts at softened stiffness
        row["sound_prefix"] = point.case.dem.stiffness_scale < 1 and "wall_held_contacts" not in a.attrs
    else:
        row["L_W"] = math.nan
    return row


def _bed(case) -> str:
    p, c = case.particles, case.container
    text = (f"{p.total_mass * 1e3:.4g} g of {p.diameter * 1e3:.3g} mm {p.material} balls ({p.count:,}) in a "
            f"{'closed' if c.lid else 'open'} {c.material} cup of Φ{c.inner_diameter * 1e3:.3g} mm; "
            f"physics {' + '.join(case.physics)}")
    if "thermal" in case.physics:
        text += f", {case.thermal.duration / 3600:.3g} h of heat"
    return text


def _shown(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def _g(x, digits=3) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


def _pct(x) -> str:
    return "–" if not math.isfinite(x) else f"{100 * x:.3g} %"


def _share(r, form) -> str:
    """A share ± its 95 % half-width; 'n/a' where the window has no distribution (note column says why)."""
    v, h = r[form], r[f"{form}_hw"]
    if not math.isfinite(v):
        return "n/a"
    return f"{100 * v:.3g} ± {100 * h:.2g} %" if math.isfinite(h) else _pct(v)


def _state_map(sweep, rows: dict) -> list[str]:
    fs = sorted({p.case.drive.frequency for p in sweep.points})
    gs = sorted({p.case.drive.gamma for p in sweep.points})
    lines = ["| Γ \\ f (Hz) | " + " | ".join(f"{f:g}" for f in fs) + " | the paper's text |",
             "|---|" + "---|" * len(fs) + "---|"]
    for g in gs:
        cells = []
        for f in fs:
            r = rows.get((float(f), float(g)))
            if r is None:
                cells.append("(not run)")
                continue
            cell = r["state"]
            expected = paper_expectation(g)
            if expected is not None and cell != expected:
                cell = f"**{cell}**"
            if (float(f), float(g)) in PAPER_POINTS:
                cell += f" (paper {PAPER_POINTS[(float(f), float(g))]})"
            cells.append(cell)
        expected = paper_expectation(g) or "strong or gas-like at low f, intermediate as f rises"
        lines.append(f"| {g:g} | " + " | ".join(cells) + f" | {expected} |")
    return lines


def _agreement(rows: dict) -> list[str]:
    lines = []
    for label, gamma in (("0.8", 0.8), ("1.2", 1.2)):
        got = [r for (f, g), r in rows.items() if g == gamma]
        if got:
            ok = sum(r["state"] == paper_expectation(gamma) for r in got)
            lines.append(f"- Γ {label}: {ok} of {len(got)} points labelled {paper_expectation(gamma)}, as the paper says.")
    for gamma in (2.5, 6.0):
        got = sorted((f, r["state"]) for (f, g), r in rows.items() if g == gamma)
        if got:
            seq = ", ".join(f"{f:g} Hz {s}" for f, s in got)
            lines.append(f"- Γ {gamma:g}: {seq}.")
    named = [(k, v) for k, v in PAPER_POINTS.items() if k in rows]
    if named:
        ok = sum(rows[k]["state"] == v.split(", ")[1] for k, v in named)
        lines.append(f"- The paper's own states on the grid: {ok} of {len(named)} labelled as the paper labels them "
                     "(the same runs the classifier's thresholds were placed on, so no test of it).")
    relaxing = sorted(k for k, r in rows.items() if abs(r["stored_over_input"]) > 0.2)
    if relaxing:
        lines.append(f"- {len(relaxing)} of {len(rows)} windows are far from steady (|stored / W_in| > 0.2: the bed "
                     "was still giving back its transient's energy): "
                     + ", ".join(f"{f:g} Hz Γ {g:g}" for f, g in relaxing)
                     + ". Their labels and shares describe a relaxing bed, and want longer transients.")
    return lines


def write_doc(sweep, out_dir: Path, rows: dict, missing: list[str], elapsed: float | None, workers: int,
              doc: Path = DOC) -> None:
    img = doc.parent / "img"
    img.mkdir(parents=True, exist_ok=True)
    ds = xr.load_dataset(sweep.directory(out_dir) / "sweep.nc")
    figures = []
    for suffix, make in (("states", state_map_figure), ("shares", sweep_share_figure)):
        path = img / f"{sweep.name}_{suffix}.png"
        try:
            make(ds, path, title=f"{sweep.name}: {len(rows)} of {len(sweep.points)} points")
            figures.append(path)
        except Exception as exc:  # a figure that cannot be drawn must not lose the measured tables
            print(f"figure {path.name} not drawn: {exc}", file=sys.stderr)
    fid = sorted({p.case.fidelity for p in sweep.points})
    periods = sorted({(p.case.drive.transient_periods, p.case.drive.analysis_periods) for p in sweep.points})
    cpu = sum(r["cpu_time"] for r in rows.values())
    wall = sum(r["wall_time"] for r in rows.values())
    span = None
    if rows:
        span = max(r["end"] for r in rows.values()) - min(r["end"] - r["wall_time"] for r in rows.values())
    out = [
        "# Fig. 6 of the paper as a sweep: vibration states and shares over (f, Γ)",
        "",
        f"Measured by `bench/fig6_sweep.py --sweep {_shown(sweep.source)}` "
        f"on {_dt.date.today().isoformat()} (2-core CPU, no GPU): {len(sweep.points)} points "
        f"({' × '.join(f'{a.key} {len(a.values)}' for a in sweep.axes)}), base {sweep.base.name} "
        f"({_bed(sweep.points[0].case)}), fidelity {', '.join(fid)}, "
        f"{', '.join(f'{t} + {a}' for t, a in periods)} periods.",
        "",
        f"Points done: {len(rows)} of {len(sweep.points)}"
        + (f"; missing: {', '.join(missing)}" if missing else "") + ".",
        f"Cost: {wall / 3600:.3g} h of point wall time in all ({cpu / 3600:.3g} CPU-hours)"
        + (f"; {span / 3600:.3g} h from the first point's start to the last one's end" if span else "")
        + f" on {workers} single-threaded dask workers (wall times include whatever else shared the cores; "
          "CPU time does not)"
        + (f"; this invocation ran {elapsed / 3600:.3g} h" if elapsed else "") + ".",
        "",
        "## The state map",
        "",
        "Labels from `coupling/analysis/states.py`, whose thresholds were placed on the five states of "
        "docs/vibration_states.md (fast preset, 10 + 10 periods); every other point here is a "
        "prediction. Bold: a label the paper's text contradicts.",
        "",
        *_state_map(sweep, rows),
        "",
        *_agreement(rows),
        "",
    ]
    out += [f"![{p.stem}](img/{p.name})" for p in figures]
    out += [
        "",
        "## Every point",
        "",
        "Shares: the energy distribution of the window (docs/physics.md §7), fractions of the energy "
        "supplied ± 95 % half-width, collision + acoustic + spring exchange + other = 1; thermal = heat "
        "still stored after 2 h over the heat generated (part of collision). n/a: the window is not steady "
        "or its input work is ≤ 0 (note: energy.nc's share_reason). "
        "`stored / W_in` is the bed's stored-energy change over the window over the input work: near "
        "zero for a steady window, negative while the bed is still losing the transient's energy. "
        "lift: peak-to-peak excursion of the bed's centre of mass relative to the bottom, in "
        "diameters; flight: fraction of record intervals in which the bottom felt no impulse; "
        "coordination: particle-particle contacts per particle.",
        "",
        "| f (Hz) | Γ | state | P_in (W) | loss factor | collision | acoustic | spring exchange | other | thermal "
        "| stored / W_in | L_W (dB) | heat 2 h (J) | lift / d | flight | coordination | wall (s) | note |",
        "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    stale = [k for k, r in rows.items() if r.get("sound_prefix")]
    for (f, g) in sorted(rows):
        r = rows[(f, g)]
        lw = _g(r["L_W"]) + ("†" if r.get("sound_prefix") else "")
        out.append(f"| {f:g} | {g:g} | {r['state']} | {_g(r['input_power'], 4)} | {_g(r['loss_factor'])} | "
                   + " | ".join(_share(r, k) for k in ("collision", "acoustic", "spring_exchange", "other"))
                   + f" | {_pct(r['thermal'])} | {_g(r['stored_over_input'])} | {lw} | "
                   f"{_g(r['heat_stored'], 4)} | {_g(r['lift'])} | {_g(r['flight'])} | {_g(r['coordination'])} | "
                   f"{r['wall_time']:.0f} | {r['share_reason'].replace('|', '/')} |")
    if stale:
        out += ["", f"† {len(stale)} point(s) ran before the sound stage kept held wall contacts off the compressed "
                "clock (coupling.stages.wall_events): at the fast preset their sound power level and acoustic share read "
                "about 7 dB (5 times) high (docs/held_contacts.md). The motion, the other shares and the heat are "
                "not affected."]
    out += ["", "The paper's ratios (cot φ, a loss factor; Q_A/Q and Q_H/Q against the paper's Q of eq. 38): "
            "ratios, not a distribution (docs/energy_distribution.md says why they leave 0–1):", "",
            "| f (Hz) | Γ | cot φ | Q_A / Q | Q_H / Q |", "|---:|---:|---:|---:|---:|"]
    for (f, g) in sorted(rows):
        r = rows[(f, g)]
        out.append(f"| {f:g} | {g:g} | " + " | ".join(_g(r[k]) for k in
                                                      ("loss_factor", "paper_acoustic_ratio", "paper_thermal_ratio")) + " |")
    text = "\n".join(out) + "\n"
    tmp = doc.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(doc)
    print(text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweep", default=str(ROOT / "cases" / "fig6_sweep_fast.toml"))
    ap.add_argument("--out", default=str(ROOT / "out"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-run", action="store_true")
    ap.add_argument("--doc", default=str(DOC), help="where to write the markdown (figures go to its img/)")
    args = ap.parse_args()
    sweep = sweep_mod.load_sweep(args.sweep)
    elapsed = None
    if not args.no_run:
        t0 = time.perf_counter()
        sweep_mod.run_sweep(sweep, args.out, workers=args.workers)
        elapsed = time.perf_counter() - t0
    points_dir = sweep.points_dir(args.out)
    rows, missing, records = {}, [], []
    for p in sweep.points:
        rec = sweep_mod.done_record(p, points_dir / p.name)
        if rec is None:
            missing.append(p.name.split("__", 1)[-1])
            records.append(sweep_mod.point_record(p.name, "failed", "not run yet", ran=False))
            continue
        records.append(rec)
        rows[(float(p.case.drive.frequency), float(p.case.drive.gamma))] = _point_row(p, points_dir)
    if args.no_run:
        from coupling.output.files import write_dataset
        write_dataset(sweep_mod.combine(sweep, args.out, records), sweep.directory(args.out) / "sweep.nc")
    write_doc(sweep, Path(args.out), rows, missing, elapsed, args.workers, Path(args.doc))

if __name__ == "__main__":
    main()
