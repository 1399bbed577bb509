"""The fast preset's wall-path sound: compressing held contacts or not, against standard fidelity.

For each of the paper's states c, d, e this runs the fast preset (10 + 10 periods, DEM and
sound only) once and records every particle-wall contact of the analysis window (key, wall
patch, normal force per sound sample; cached in out/held_contacts/). The records are then
replayed through the wall path of coupling.stages.sound in several ways:

- `compress all`: the whole patch force compressed in time by c = s^(2/5), as the sound stage
  did before coupling.stages.wall_events;
- `held kept, factor F`: contacts longer than F Hertz times of a 1 cm/s impact kept on the real
  clock (coupling.stages.wall_events), with or without their landings compressed.

Each is compared, as band power of the wall path, with the standard-fidelity run of the same
state that bench/energy_distribution.py left in out/energy_distribution/. Writes
docs/held_contacts.md. Usage:

    python bench/held_contacts.py [--states c,d,e] [--factors 1.5,3,5]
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

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from acoustic.sources import band_energies  # noqa: E402
from coupling.output import cf  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.stages.sound import SoundRecorder, band_labels, held_contact_threshold  # noqa: E402
from coupling.stages.wall_events import WallImpactSeparator  # noqa: E402

CASES = {"c": "state_c_intermediate", "d": "state_d_strong", "e": "state_e_gas_like"}
OUT = ROOT / "out" / "held_contacts"
DOC = ROOT / "docs" / "held_contacts.md"
PERIODS = (10, 10)


def fast_case(state):
    return load_case(ROOT / "cases" / f"{CASES[state]}.toml",
                     ['case.fidelity="fast"', f"drive.transient_periods={PERIODS[0]}",
                      f"drive.analysis_periods={PERIODS[1]}", 'case.physics=["dem", "acoustic"]'])


def record(state) -> dict:
    """The analysis window's particle-wall contacts of the fast run (cached by case identity)."""
    from coupling.stages.dem import run_dem, step_plan

    case = fast_case(state)
    path, stamp = OUT / f"contacts_{state}.npz", OUT / f"contacts_{state}.json"
    ident = json.dumps(case.identity(), sort_keys=True, default=str)
    if path.is_file() and stamp.is_file() and stamp.read_text() == ident:
        return dict(np.load(path))
    dt = step_plan(case).time_step
    rec = SoundRecorder(case, dt, separate_held=False)
    keys, patches, forces, counts = [], [], [], []

    def on_forces(f):
        k, p, fn = rec.wall_contacts(f)
        keys.append(k.astype(np.int64))
        patches.append(p.astype(np.int32))
        forces.append(fn)
        counts.append(len(fn))
        return rec(f)

    t0 = time.process_time()
    run_dem(case, on_forces=on_forces, force_every=rec.plan.every)
    data = {"keys": np.concatenate(keys), "patch": np.concatenate(patches), "force": np.concatenate(forces),
            "counts": np.array(counts), "dt_dem": dt, "every": rec.plan.every, "cpu": time.process_time() - t0}
    OUT.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, **data)
    tmp.replace(path)
    stamp.write_text(ident)
    return data


def replay(state, data, factor=None, split_landings=True) -> tuple[np.ndarray, dict]:
    """Wall-path band power (W, before the room) of the recorded window, one way or another."""
    case = fast_case(state)
    dt_dem, every = float(data["dt_dem"]), int(data["every"])
    rec = SoundRecorder(case, dt_dem, separate_held=False)
    ns, c, n = rec.plan.segment_samples, rec.plan.compression, rec.patches.columns
    counts, keys, patch, force = data["counts"], data["keys"], data["patch"], data["force"]
    offsets = np.concatenate([[0], np.cumsum(counts)])
    info = {}
    if factor is None:  # the whole patch force, compressed
        for s0 in range(0, len(counts), ns):
            seg = np.zeros((ns, n))
            for j, k in enumerate(range(s0, min(s0 + ns, len(counts)))):
                a, b = offsets[k], offsets[k + 1]
                seg[j] = np.bincount(patch[a:b], weights=force[a:b], minlength=n) / c
            rec.add_wall_segment(seg, min(ns, len(counts) - s0) * every * dt_dem)  # DEM time the segment holds
    else:
        max_samples = math.ceil(held_contact_threshold(case, factor=factor) / (every * dt_dem))
        sep = WallImpactSeparator(n, c, max_samples, ns, split_landings=split_landings,
                                  normal_columns=rec.patches.count)
        for k in range(len(counts)):
            a, b = offsets[k], offsets[k + 1]
            sep.push(keys[a:b], patch[a:b], force[a:b])
            for seg in sep.segments():
                rec.add_wall_segment(seg, ns * rec.plan.dt)
        rest, valid = sep.finish()
        for j, seg in enumerate(rest):
            rec.add_wall_segment(seg, (valid if j == len(rest) - 1 else ns) * rec.plan.dt)
        info = {"impacts": sep.impacts, "held": sep.held_contacts}
    window = len(counts) * every * dt_dem
    energy = band_energies(rec.freq, rec.spectrum["wall"] * window / rec.wall_duration, case.acoustic.band_edges)
    return energy / window, info


def standard_power(state):
    """Wall-path band power of the standard run in out/energy_distribution/ (the longest there)."""
    runs = sorted((ROOT / "out" / "energy_distribution").glob(f"{state}_standard_*/{CASES[state]}/acoustic.nc"))
    if not runs:
        return None, None
    best = max(runs, key=lambda p: float(cf.number(xr.load_dataset(p), "window")))
    a = xr.load_dataset(best)
    return (a.band_energy.sel(path="wall") / float(cf.number(a, "window"))).values, best.parent.parent.name


def db(x):
    return "–" if not (x > 0) else f"{10 * math.log10(x):+.1f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", default="c,d,e")
    ap.add_argument("--factors", default="1.5,3,5")
    args = ap.parse_args()
    factors = [float(x) for x in args.factors.split(",")]
    variants = [("compress all (before coupling.stages.wall_events)", None, False)]
    variants += [(f"held kept, factor {f:g}, landings softened", f, False) for f in factors]
    variants += [(f"held kept, factor {f:g}, landings compressed" + (" (the default)" if f == 3 else ""), f, True)
                 for f in factors]
    edges = fast_case("e").acoustic.band_edges
    labels = band_labels(edges)[1:]
    lines = []
    for state in args.states.split(","):
        ref, ref_run = standard_power(state)
        data = record(state)
        head = [f"## State {state}: {CASES[state]}", "",
                f"Fast preset {PERIODS[0]} + {PERIODS[1]} periods, {len(data['counts'])} sound samples, "
                f"{len(data['force']):,} contact samples"
                + (f" (DEM {float(data['cpu']):.0f} CPU s)" if math.isfinite(float(data["cpu"])) else "")
                + f"; reference: {ref_run}.", "",
                "| wall path | " + " | ".join(f"{lab} (dB vs standard)" for lab in labels) + " | impacts | held |",
                "|---|" + "---:|" * (len(labels) + 2)]
        if ref is not None:
            head.append("| standard fidelity (W) | " + " | ".join(f"{x:.3g}" for x in ref[1:]) + " | | |")
        rows = []
        for name, factor, split in variants:
            power, info = replay(state, data, factor, split)
            ratio = power[1:] / ref[1:] if ref is not None else [math.nan] * len(labels)
            rows.append(f"| {name} | " + " | ".join(db(r) for r in ratio)
                        + f" | {info.get('impacts', '')} | {info.get('held', '')} |")
            print(state, name, power, flush=True)
        lines += head + rows + [""]
    text = "\n".join([
        "# The fast preset's wall-path sound: held contacts",
        "",
        f"Measured by `bench/held_contacts.py` on {_dt.date.today().isoformat()} (2-core CPU, no GPU) on the paper's "
        "bed (17,048 steel balls of 2 mm, 557 g, closed PMMA cup). Each row replays the same recorded contacts of one "
        "fast-preset run through the wall path (plate model and stiffness roll-off of coupling.stages.sound), a different way "
        "each; figures are the band power against standard fidelity's run of the same state, in dB. The standard runs "
        "are short (5 + 10 periods for c and e, 2 + 3 for d: docs/energy_distribution.md), so each reference carries "
        "its own window's scatter.",
        "",
        "Why: softened contacts last s^(-2/5) times too long, and the sound stage compresses them back. Balls held "
        "against a wall by the bed's weight and drive-rate load are no softening artefact; compressing them moves the "
        "drive harmonics up by 1/c = 6.3 with 6.3 times the amplitude, into the band where the walls radiate "
        "(tests/coupling/test_sound.py: a ball held on a shaken bottom came out 25 times its analytic audible energy). "
        "coupling.stages.wall_events keeps contacts longer than F Hertz times of a 1 cm/s impact on the real clock and "
        "compresses the rest; the landing that starts a held contact (its first peak above a straight loading ramp) "
        "can be compressed with the impacts.",
        "",
        *lines,
        "The factor 3 with landings compressed is what coupling.stages.sound uses (HELD_CONTACT_FACTOR). It was chosen on "
        "states c and e; d was measured after. The spread between factors shows how much of a bed's wall sound comes "
        "from contacts lasting a few Hertz times, which neither clock describes exactly: fast-preset sound levels are "
        "an estimate to within a few dB, and standard fidelity is the answer to quote.",
    ]) + "\n"
    DOC.parent.mkdir(parents=True, exist_ok=True)
    tmp = DOC.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(DOC)
    print(text)


if __name__ == "__main__":
    main()
