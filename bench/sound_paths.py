"""Sound generated inside the cup against sound radiated to the room, and the wall path's sensitivity.

Runs one small bed once (cases/quickstart.toml: 2000 steel balls of 2 mm in the paper's closed
PMMA cup, 100 Hz, Γ 6, fast preset, DEM and sound only, a fixed 5 + 5 periods) and keeps the
sound recorder's record of the analysis window (the balls' dipole spectrum and each wall's |F(ω)|²;
cached in out/sound_paths/ by case identity). The record is then booked by
coupling.stages.sound_ledger for each variant of the wall, without running the DEM again:

- the wall's loss factor η 0.02, 0.03 (default), 0.06;
- the PMMA modulus: 1.204 GPa (the paper's DEM value, graindamp's pmma) against 3.3 GPa (a
  handbook value for cast PMMA); the contact forces stay those of the DEM's modulus;
- the bottom radiating freely into the room (graindamp's plate model) against blocked by the
  shaker table;
- the lid on against off (the open top then takes the interior sound at α = 1; the record is
  the closed cup's, so the balls' contacts are those of a bed under a lid).

Writes docs/sound_paths.md and the numbers bench/paper_claims.py reads,
bench/results/sound_paths/quickstart.json. Usage: python bench/sound_paths.py
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from bench._provenance import commit, stamp  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.stages.sound import SoundRecorder, band_labels, wall_plate  # noqa: E402
from coupling.stages.sound_ledger import sound_ledger  # noqa: E402

OUT = ROOT / "out" / "sound_paths"
DOC = ROOT / "docs" / "sound_paths.md"
RESULTS = ROOT / "bench" / "results" / "sound_paths"
PERIODS = (5, 5)
HANDBOOK_E = 3.3e9  # Pa, cast PMMA (the upper end of the 2.4-3.3 GPa handbooks give)
KEPT = ("particles", "wall_f2", "duration", "wall_duration", "radius")


def scene():
    return load_case(ROOT / "cases" / "quickstart.toml",
                     [f"drive.transient_periods={PERIODS[0]}", f"drive.analysis_periods={PERIODS[1]}",
                      'case.physics=["dem", "acoustic"]'])


def record(case) -> tuple[SoundRecorder, dict]:
    """The recorder of the scene's analysis window, and the run's facts (input work, window, cost)."""
    from coupling.pipeline import run_case
    from coupling.stages.dem import step_plan

    path, ident_file = OUT / "record.npz", OUT / "record.json"
    ident = json.dumps(case.identity(), sort_keys=True, default=str)
    rec = SoundRecorder(case, step_plan(case).time_step)
    if not (path.is_file() and ident_file.is_file() and json.loads(ident_file.read_text())["identity"] == ident):
        run_dir = OUT / "run"
        if run_dir.exists():
            shutil.rmtree(run_dir)
        t0 = time.perf_counter()
        result = run_case(case, run_dir, progress=False, resume=False)
        wall = time.perf_counter() - t0
        done = result.stages["sound"]
        energy = result.energy
        facts = {"identity": ident, "input_work": float(energy.input_work),
                 "window": float(energy.window_end - energy.window_start), "wall_time": wall,
                 "particles": int(done.radius.size), "steady": int(energy.get("steady", -1))}
        OUT.mkdir(parents=True, exist_ok=True)
        np.savez(path, freq=done.freq, **{k: np.asarray(getattr(done, k)) for k in KEPT})
        ident_file.write_text(json.dumps(facts))
    facts = json.loads(ident_file.read_text())
    data = np.load(path)
    assert np.array_equal(data["freq"], rec.freq)
    for k in KEPT:
        setattr(rec, k, data[k] if data[k].ndim else float(data[k]))
    return rec, facts


def variants(case):
    wall = wall_plate(case)
    with_ = lambda **kw: dataclasses.replace(wall, **kw)
    return [
        ("graindamp's default: η 0.03, E 1.204 GPa, bottom free, lid on", {}),
        ("η 0.02", {"wall": with_(eta=0.02)}),
        ("η 0.06", {"wall": with_(eta=0.06)}),
        ("E 3.3 GPa (handbook)", {"wall": with_(E=HANDBOOK_E)}),
        ("bottom blocked by the shaker table", {"bottom": "blocked"}),
        ("lid off", {"lid": False}),
        ("E 3.3 GPa, bottom blocked", {"wall": with_(E=HANDBOOK_E), "bottom": "blocked"}),
    ]


def fmt(x):
    return "0" if x == 0 else f"{x:.3g}"


def db(x):
    return "–" if not x > 0 else f"{10 * math.log10(x):.1f}"


def main():
    case = scene()
    rec, facts = record(case)
    window = facts["window"]
    edges = list(case.acoustic.band_edges)
    labels = band_labels(edges)
    p_in = facts["input_work"] / window
    rows, base = [], None
    for name, kw in variants(case):
        b = sound_ledger(case, rec, window, **kw).bands(edges)
        rows.append((name, b))
        base = base or b
    lid_share = float(rec.wall_f2[2].sum() / rec.wall_f2.sum()) if rec.wall_f2.sum() > 0 else 0.0
    W = lambda e: e / window
    lines = [
        "# Sound generated inside the cup and sound radiated to the room", "",
        stamp("bench/sound_paths.py"), "",
        f"Scene: `cases/quickstart.toml` ({facts['particles']} steel balls of 2 mm, the paper's closed PMMA cup "
        f"Φ72 × 37.5 mm, 5 mm wall, 100 Hz, Γ 6), fast preset, DEM and sound only, {PERIODS[0]} + {PERIODS[1]} "
        f"periods (analysis window {window:.4g} s; the run took {facts['wall_time']:.0f} s of wall time; "
        f"input power {p_in:.4g} W; the window is {'steady' if facts['steady'] == 1 else 'not steady, too short to be'}"
        " by coupling.analysis.steady: a comparison of variants on one recorded window, not a converged "
        "share). Every variant books the same recorded window "
        "(coupling.stages.sound_ledger, docs/physics.md §6.8): *generated* is the sound put into the air "
        "(the balls' dipoles into the cup's air; both faces of the walls), *radiated* what reaches the room. "
        f"Powers in W over the window, shares of the input power in parentheses. The lid carried "
        f"{lid_share:.3g} of the walls' |F|² in this run.", "",
        "## Both paths, by band", "",
        "| variant | band | generated (W) | radiated (W) | radiated / generated | (dB) |",
        "|---|---|---|---|---|---|",
    ]
    for name, b in rows:
        g, r = b["generated"].sum(axis=0), b["radiated"].sum(axis=0)
        for i, lab in enumerate(labels):
            if i == 0:
                continue  # below 20 Hz: nothing resolved at 1 kHz bins
            lines.append(f"| {name if i == 1 else ''} | {lab} | {fmt(W(g[i]))} ({g[i] / facts['input_work']:.2g}) | "
                         f"{fmt(W(r[i]))} ({r[i] / facts['input_work']:.2g}) | {fmt(r[i] / g[i]) if g[i] else '–'} | "
                         f"{db(r[i] / g[i]) if g[i] else '–'} |")
    lines += ["", "## By path, graindamp's default", "",
              "| path | band | generated inside the cup (W) | generated outside (W) | radiated (W) | "
              "absorbed in the bed (W) | absorbed by the cup (W) | radiated / generated |",
              "|---|---|---|---|---|---|---|---|"]
    for p, path in enumerate(("particles", "wall")):
        for i, lab in enumerate(labels):
            if i == 0:
                continue
            g = base["generated"][p, i]
            lines.append(f"| {path if i == 1 else ''} | {lab} | {fmt(W(base['interior'][p, i]))} | "
                         f"{fmt(W(base['direct'][p, i]))} | {fmt(W(base['radiated'][p, i]))} | "
                         f"{fmt(W(base['absorbed_bed'][p, i]))} | {fmt(W(base['absorbed_cup'][p, i]))} | "
                         f"{fmt(base['radiated'][p, i] / g) if g else '–'} |")
    lines += ["", "## The balls' sound through the cup, each variant", "",
              "radiated / generated of the particles path (the balls' dipoles inside the cup), dB", "",
              "| variant | " + " | ".join(labels[1:]) + " |", "|---" * len(labels) + "|"]
    for name, b in rows:
        lines.append(f"| {name} | " + " | ".join(db(b["radiated"][0, i] / b["generated"][0, i])
                                                  for i in range(1, len(labels))) + " |")
    g, r = base["generated"].sum(axis=0), base["radiated"].sum(axis=0)
    aud, ultra = labels.index(f"{edges[0]:g}-{edges[1]:g} Hz"), len(labels) - 1
    lines += ["", "## Reading", "",
              f"- Generated, both paths: audible {fmt(W(g[aud]))} W against {fmt(W(g[2:].sum()))} W above "
              f"{edges[1]:g} Hz (ratio {g[aud] / g[2:].sum():.3g}); radiated: {fmt(W(r[aud]))} W against "
              f"{fmt(W(r[2:].sum()))} W (ratio {r[aud] / r[2:].sum():.3g}).",
              f"- The balls' dipoles generate {fmt(W(base['generated'][0, 2:].sum()))} W above {edges[1]:g} Hz, "
              f"{base['generated'][0, 2:].sum() / base['generated'][0].sum():.3g} of their sound; the closed cup lets "
              f"{fmt(base['radiated'][0, 2:].sum() / base['generated'][0, 2:].sum())} of it out "
              f"({db(base['radiated'][0, 2:].sum() / base['generated'][0, 2:].sum())} dB).",
              "- The variants change the plate the recorded forces drive (and the interior's sinks); the "
              "forces themselves are those of the DEM run, at the case's modulus.", ""]
    DOC.write_text("\n".join(lines))
    save({"scene": f"quickstart, {facts['particles']} balls, 100 Hz Γ 6, fast, {PERIODS[0]} + {PERIODS[1]} periods",
          "steady": int(facts["steady"] == 1), "input_power": p_in,
          "generated_above_20k_fraction": float(g[2:].sum() / g.sum()),
          "radiated_above_20k_fraction": float(r[2:].sum() / r.sum()),
          "balls_generated_above_20k_fraction": float(base["generated"][0, 2:].sum() / base["generated"][0].sum()),
          "generated_audible_share": float(g[aud] / facts["input_work"]),
          "measured_at": {"commit": commit()}})
    print("\n".join(lines))


def save(res: dict) -> None:
    """The numbers bench/paper_claims.py reads, as a small committed result file."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=RESULTS, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(res, f, indent=1)
    os.replace(tmp, RESULTS / "quickstart.json")


if __name__ == "__main__":
    main()
