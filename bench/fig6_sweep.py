"""The paper's Fig. 6 as a sweep: vibration states and energy shares over (f, Γ).

Runs points of a sweep file (default cases/fig6_sweep_fast.toml, the 28 points of Fig. 6 at the
fast preset with auto windows) through `graindamp sweep`'s machinery, then writes docs/fig6.md:
the state map against what the paper says of it, each point's input power, ledger shares, sound
and heat, the classifier's measures and costs, and docs/img/<sweep>_states.png and _shares.png.

Each finished point leaves one small result file, bench/results/fig6/<sweep>/<point>.json (the
row this page shows, the resolved case it ran, and the date, machine and commit), which is
committed: the page is built from those files, and a point whose file records the case it
resolves to now is not run again. So a grid that costs more than one session resumes, on any
machine, from committed state; ``--max-points`` sizes an invocation. Usage:

    python bench/fig6_sweep.py [--sweep cases/fig6_sweep_fast.toml] [--out out] [--workers 2]
                               [--max-points N] [--points F:G,F:G] [--no-run]

``--points`` runs those (f, Γ) points only; ``--no-run`` rebuilds the doc from the result files
(and from finished point folders under --out that have none yet).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import math
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from bench._provenance import commit, machine  # noqa: E402
from bench._results import save_json  # noqa: E402
from coupling import sweep as sweep_mod  # noqa: E402
from coupling.output import cf  # noqa: E402
from coupling.pipeline import recorded_case_matches  # noqa: E402
from coupling.report.figures import state_map_figure, sweep_share_figure  # noqa: E402

DOC = ROOT / "docs" / "fig6.md"
RESULTS = ROOT / "bench" / "results" / "fig6"
FORMS = ("collision", "acoustic", "spring_exchange", "other")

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
           "state": cf.text(e, "vibration_state"), "steady": bool(int(cf.number(e, "steady", 1))),
           "input_power": float(e.input_power),
           "stored_over_input": float(e.stored_energy_change / e.input_work),
           "closure": float(e.closure_relative),
           "steady_reason": cf.text(e, "steady_reason"),
           "transient_periods": int(cf.number(e, "transient_periods", -1)),
           "analysis_periods": int(cf.number(e, "analysis_periods", -1)),
           "input_power_hw": float(cf.number(e, "input_power_half_width", math.nan)),
           "lift": float(cf.number(e, "state_lift")), "flight": float(cf.number(e, "state_flight_fraction")),
           "lift_over_amplitude": float(cf.number(e, "state_lift_over_amplitude", math.nan)),
           "enduring_coordination": float(cf.number(e, "state_enduring_coordination", math.nan)),
           "coordination": float(cf.number(e, "state_coordination")),
           "temperature_ratio": float(cf.number(e, "state_temperature_ratio")),
           "wall_time": float(manifest["wall_time"]["total"]), "cpu_time": float(sum(manifest["cpu_time"].values())),
           "end": (d / "manifest.json").stat().st_mtime}
    for form in FORMS:
        row[form] = float(e.share.sel(form=form))
        row[f"{form}_hw"] = float(e.share_half_width.sel(form=form))
    row["share_reason"] = e.attrs.get("share_reason", "")
    # a point run without heat or sound has none of their numbers
    for key, name in (("thermal", "thermal_share"), ("loss_factor", "loss_factor"), ("heat_stored", "heat_stored"),
                      ("paper_acoustic_ratio", "paper_acoustic_ratio"), ("paper_thermal_ratio", "paper_thermal_ratio")):
        row[key] = float(cf.number(e, name, math.nan))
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


def _key(point) -> tuple[float, float]:
    return float(point.case.drive.frequency), float(point.case.drive.gamma)


def result_path(sweep, point) -> Path:
    return RESULTS / sweep.name / f"{point.name}.json"


def save_result(sweep, point, directory: Path) -> dict:
    """The point's row, its resolved case and where it was measured, written atomically."""
    d = directory / point.name
    manifest = json.loads((d / "manifest.json").read_text())
    row = _point_row(point, directory)
    made = _dt.datetime.fromtimestamp(row["end"], _dt.timezone.utc).date().isoformat()
    res = {"point": point.name, "row": row, "case": manifest["case"],
           "measured": {"date": made, "machine": machine(), "commit": commit()}}
    save_json(result_path(sweep, point), res)
    return res


def load_results(sweep) -> tuple[dict, list[str]]:
    """Rows of the points whose result file records the case the point resolves to now, and
    the names of those whose file records another case (stale: run again)."""
    rows, stale = {}, []
    for p in sweep.points:
        path = result_path(sweep, p)
        if not path.is_file():
            continue
        res = json.loads(path.read_text())
        if recorded_case_matches(res.get("case"), p.case):
            rows[_key(p)] = dict(res["row"], measured=res["measured"])
        else:
            stale.append(p.name)
    return rows, stale


def rows_dataset(sweep, rows: dict) -> xr.Dataset:
    """What the report's sweep figures read (vibration_state, share, share_half_width,
    thermal_share, share_reason, status) on the (f, Γ) grid, from the rows; points without a
    row are 'not run'."""
    fs = sorted({_key(p)[0] for p in sweep.points})
    gs = sorted({_key(p)[1] for p in sweep.points})
    shape = (len(fs), len(gs))
    share = np.full(shape + (len(FORMS),), np.nan)
    half = np.full_like(share, np.nan)
    thermal = np.full(shape, np.nan)
    state = np.full(shape, "", dtype=object)
    reason = np.full(shape, "", dtype=object)
    status = np.full(shape, "failed", dtype=object)
    for (f, g), r in rows.items():
        i, j = fs.index(f), gs.index(g)
        share[i, j] = [r[k] for k in FORMS]
        half[i, j] = [r[f"{k}_hw"] for k in FORMS]
        thermal[i, j], state[i, j], reason[i, j], status[i, j] = r["thermal"], r["state"], r["share_reason"], "ok"
    dims = ("drive_frequency", "drive_gamma")
    return xr.Dataset(
        {"share": (dims + ("form",), share), "share_half_width": (dims + ("form",), half),
         "thermal_share": (dims, thermal), "vibration_state": (dims, state.astype(str)),
         "share_reason": (dims, reason.astype(str)), "status": (dims, status.astype(str))},
        coords={"drive_frequency": ("drive_frequency", fs, {"units": "Hz"}),
                "drive_gamma": ("drive_gamma", gs, {"units": "1"}), "form": list(FORMS)})


def _bed(case) -> str:
    p, c = case.particles, case.container
    text = (f"{p.total_mass * 1e3:.4g} g of {p.diameter * 1e3:.3g} mm {p.material} balls ({p.count:,}) in a "
            f"{'closed' if c.lid else 'open'} {c.material} cup of Φ{c.inner_diameter * 1e3:.3g} mm; "
            f"physics {' + '.join(case.physics)}")
    if "acoustic" in case.physics:
        text += f", {case.acoustic.wall_model} wall model"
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
    unsteady = sorted(k for k, r in rows.items() if not r["steady"])
    if unsteady:
        lines.append(f"- {len(unsteady)} of {len(rows)} windows are not steady (coupling.analysis.steady; the note "
                     "column gives the test that failed): " + ", ".join(f"{f:g} Hz Γ {g:g}" for f, g in unsteady)
                     + ". Their labels and shares describe a bed still changing.")
    return lines


def write_doc(sweep, rows: dict, missing: list[str], elapsed: float | None, workers: int,
              doc: Path = DOC) -> None:
    img = doc.parent / "img"
    img.mkdir(parents=True, exist_ok=True)
    ds = rows_dataset(sweep, rows)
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
    where = sorted({(r["measured"]["date"], r["measured"]["commit"]) for r in rows.values() if "measured" in r})
    machines = sorted({r["measured"]["machine"].split(", load")[0] for r in rows.values() if "measured" in r})
    out = [
        "# Fig. 6 of the paper as a sweep: vibration states and shares over (f, Γ)",
        "",
        f"Made by `bench/fig6_sweep.py --sweep {_shown(sweep.source)}` on {_dt.date.today().isoformat()} at "
        f"commit {commit()} from the result files in bench/results/fig6/{sweep.name}/: "
        f"{len(sweep.points)} points ({' × '.join(f'{a.key} {len(a.values)}' for a in sweep.axes)}), base "
        f"{sweep.base.name} ({_bed(sweep.points[0].case)}), fidelity {', '.join(fid)}, "
        f"{', '.join(f'{t} + {a}' for t, a in periods)} periods"
        + (" (auto: until steady, then until the 95 % interval of ⟨P_in⟩ is within the convergence tolerance, "
           "within the caps)" if any("auto" in map(str, q) for q in periods) else "") + ".",
        "",
        "Measured " + ("; ".join(f"on {d} at {c}" for d, c in where) or "nowhere yet")
        + (f", on {'; '.join(machines)}" if machines else "") + ".",
        "",
        f"Points done: {len(rows)} of {len(sweep.points)}"
        + (f"; missing: {', '.join(missing)}" if missing else "") + ".",
        f"Cost: {cpu / 3600:.3g} CPU-hours in all ({wall / 3600:.3g} h of point wall time, which includes whatever "
        f"else shared the cores); single-threaded points, {workers} at a time"
        + (f"; this invocation ran {elapsed / 3600:.3g} h" if elapsed else "") + ". "
        "Each point's result is kept, so the grid resumes where it stopped, on any machine.",
        "",
        "## The state map",
        "",
        "Labels from `coupling/analysis/states.py`, whose thresholds were placed and checked on a 2000-ball, "
        "two-layer bed (docs/vibration_states.md); on a deeper bed they are predictions outside that "
        "range (on the paper's 17-layer bed its depth check read states c and e as micro-vibration). "
        "Bold: a label the paper's text contradicts.",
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
        "periods: transient + analysis periods the auto windows used; P_in ± its 95 % half-width. "
        "The classifier's measures (docs/physics.md §8): lift / A, the peak-to-peak excursion of the bed's "
        "centre of mass in the cup over the cup's amplitude; Z_e, particle pairs per particle that stay "
        "within 2 % of a diameter of touching over one period; flight, the fraction of the window in which "
        "the walls carry under 10 % of the bed's weight.",
        "",
        "| f (Hz) | Γ | state | steady | periods | P_in (W) | loss factor | collision | acoustic | spring exchange "
        "| other | thermal | stored / W_in | L_W (dB) | heat 2 h (J) | lift / A | Z_e | flight | CPU (s) | note |",
        "|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    stale = [k for k, r in rows.items() if r.get("sound_prefix")]
    for (f, g) in sorted(rows):
        r = rows[(f, g)]
        lw = _g(r["L_W"]) + ("†" if r.get("sound_prefix") else "")
        hw = r.get("input_power_hw", math.nan)
        p_in = _g(r["input_power"], 4) + (f" ± {hw:.2g}" if math.isfinite(hw) else "")
        steady = "yes" if r["steady"] else "no"
        note = r["share_reason"] or ("" if r["steady"] else r.get("steady_reason", ""))
        out.append(f"| {f:g} | {g:g} | {r['state']} | {steady} | {r.get('transient_periods', '?')} + "
                   f"{r.get('analysis_periods', '?')} | {p_in} | {_g(r['loss_factor'])} | "
                   + " | ".join(_share(r, k) for k in FORMS)
                   + f" | {_pct(r['thermal'])} | {_g(r['stored_over_input'])} | {lw} | "
                   f"{_g(r['heat_stored'], 4)} | {_g(r.get('lift_over_amplitude', math.nan))} | "
                   f"{_g(r.get('enduring_coordination', math.nan))} | {_g(r['flight'])} | "
                   f"{r['cpu_time']:.0f} | {note.replace('|', '/')} |")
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


def _chosen(sweep, text: str | None) -> set | None:
    if not text:
        return None
    keys = set()
    for item in text.split(","):
        try:
            f, g = (float(v) for v in item.split(":"))
        except ValueError:
            raise SystemExit(f"--points: {item!r} is not F:G (drive frequency in Hz : Γ)")
        if (f, g) not in {_key(p) for p in sweep.points}:
            raise SystemExit(f"--points: ({f:g} Hz, Γ {g:g}) is not a point of {sweep.name}")
        keys.add((f, g))
    return keys


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweep", default=str(ROOT / "cases" / "fig6_sweep_fast.toml"))
    ap.add_argument("--out", default=str(ROOT / "out"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-points", type=int, default=None, help="run at most this many points now")
    ap.add_argument("--points", default=None, help="F:G,F:G: run these points only")
    ap.add_argument("--no-run", action="store_true")
    ap.add_argument("--doc", default=str(DOC), help="where to write the markdown (figures go to its img/)")
    args = ap.parse_args(argv)
    sweep = sweep_mod.load_sweep(args.sweep)
    points_dir = sweep.points_dir(args.out)
    rows, stale = load_results(sweep)
    chosen = _chosen(sweep, args.points)
    todo = [p for p in sweep.points if _key(p) not in rows and (chosen is None or _key(p) in chosen)]
    if args.max_points is not None:
        todo = todo[:max(0, args.max_points)]
    elapsed = None
    if todo and not args.no_run:
        t0 = time.perf_counter()
        sweep_mod.run_sweep(dataclasses.replace(sweep, points=tuple(todo)), args.out, workers=args.workers)
        elapsed = time.perf_counter() - t0
    # a finished point folder without a result file (this run's, or one killed before its file)
    for p in sweep.points:
        if _key(p) not in rows and sweep_mod.done_record(p, points_dir / p.name) is not None:
            save_result(sweep, p, points_dir)
    rows, stale = load_results(sweep)
    if stale:
        print(f"{len(stale)} result file(s) record another case and were left out: {', '.join(stale)}",
              file=sys.stderr)
    missing = [p.name.split("__", 1)[-1] for p in sweep.points if _key(p) not in rows]
    write_doc(sweep, rows, missing, elapsed, args.workers, Path(args.doc))


if __name__ == "__main__":
    main()
