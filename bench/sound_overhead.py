"""What sampling forces for the sound stage costs the DEM's analysis window, before and after.

Each run is ``coupling.stages.dem.run_dem`` in a fresh interpreter with the code under test
first on sys.path: a case with acoustic off (no force samples) or on (a SoundRecorder fed every
``plan.every`` steps, flushed at the end). The figure is the analysis window's process time per
drive period (``times["cpu"]["analysis"]``); the overhead is on / off - 1. With ``--baseline DIR``
(a copy of older code, e.g. ``git archive a3bfa35 | tar -x -C /tmp/base``) the old and new code
run in turn, on and off, ``--repeat`` rounds interleaved, so a change of the shared machine's
load falls on all of them alike. Each "on" run also prints a digest of the recorder's spectra
(particles path, per-wall |F|², modal energies where present) and its impact counts, so old
and new code can be checked to give the same numbers on the same bed.

Usage: python bench/sound_overhead.py [--baseline DIR] [--repeat 3] [--case cases/quickstart.toml]
       [--periods 1 3] [--set key=value ...] [--json out.json] [--no-floor]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import subprocess
import sys

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

WORKER = r'''
import hashlib, json, sys, time
root, case_path, mode, tp, ap = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
sound = mode != "0"  # "2": force samples taken, handed to a callback that does nothing (the DEM's floor)
overrides = json.loads(sys.argv[6])
sys.path.insert(0, root)
import numpy as np
from coupling.case import load_case
from coupling.stages.dem import run_dem, step_plan
import coupling
assert coupling.__file__.startswith(root), coupling.__file__
phys = ["dem", "acoustic"] if sound else ["dem"]
case = load_case(case_path, [f"case.physics={json.dumps(phys)}", f"drive.transient_periods={tp}",
                             f"drive.analysis_periods={ap}"] + overrides)
rec = None
if sound:
    from coupling.stages.sound import SoundRecorder
    rec = SoundRecorder(case, step_plan(case).time_step)
null = (lambda f: None) if mode == "2" else None
spent = [0.0]


def timed(f):  # process time inside the recorder's call: the part of the overhead that is Python
    t = time.process_time()
    rec(f)
    spent[0] += time.process_time() - t


dem = run_dem(case, on_forces=null or (timed if rec else None), force_every=rec.plan.every if rec else 0)
if null:
    rec = None
out = {"analysis_cpu": dem.times["cpu"]["analysis"], "transient_cpu": dem.times["cpu"].get("transient", 0.0),
       "periods": ap, "n": int(dem.model.count)}
if rec is not None:
    out["callback_cpu"] = spent[0]
    t = time.process_time()
    rec.flush()
    out["flush_cpu"] = time.process_time() - t
    parts = [rec.particles, rec.wall_f2]
    if rec.modal is not None:
        parts += [np.asarray(v) for v in vars(rec.modal).values() if isinstance(v, np.ndarray)]
    h = hashlib.sha256()
    for p in parts:
        h.update(np.ascontiguousarray(p, dtype=np.float64).tobytes())
    out.update(digest=h.hexdigest()[:16], segments=rec.segments, particles_sum=float(rec.particles.sum()),
               wall_sum=float(rec.wall_f2.sum()),
               impacts=None if rec.separator is None else rec.separator.impacts,
               held=None if rec.separator is None else rec.separator.held_contacts)
print(json.dumps(out))
'''


def run(root: Path, case: Path, sound, tp: int, ap: int, overrides: list[str]) -> dict:
    mode = {False: "0", True: "1", "floor": "2"}[sound]
    p = subprocess.run([sys.executable, "-c", WORKER, str(root), str(case), mode, str(tp), str(ap),
                        json.dumps(overrides)], capture_output=True, text=True, cwd=root)
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-3000:])
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="a copy of older code to run beside this one")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", type=Path, default=ROOT / "cases" / "quickstart.toml")
    ap.add_argument("--periods", type=int, nargs=2, default=(1, 3), metavar=("TRANSIENT", "ANALYSIS"))
    ap.add_argument("--set", action="append", default=[], help="a case override, key=value")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-floor", action="store_true", help="skip the floor runs (samples to a callback that does nothing)")
    args = ap.parse_args(argv)
    roots = ([("before", args.baseline.resolve())] if args.baseline else []) + [("after", ROOT)]
    rows = []
    for r in range(args.repeat):
        for name, root in roots:
            for sound in (False, True) if args.no_floor else (False, "floor", True):
                res = run(root, args.case.resolve(), sound, *args.periods, args.set)
                res.update(code=name, sound=sound, round=r)
                rows.append(res)
                print(json.dumps(res), flush=True)
    print(f"\n{args.case.name}, {args.periods[0]} + {args.periods[1]} periods, {args.repeat} rounds; analysis CPU s "
          "per period: sound off, floor (samples taken, a callback that does nothing), on; the overhead on - off "
          "(and on/off - 1); the recorder's own calls and its flush per period")
    get = lambda name, r, s: next(x for x in rows if x["code"] == name and x["round"] == r and x["sound"] == s)
    ov = {name: [] for name, _ in roots}
    for name, _ in roots:
        for r in range(args.repeat):
            off, on = get(name, r, False), get(name, r, True)
            fl = off if args.no_floor else get(name, r, "floor")
            n = on["periods"]
            po, pf, pn = off["analysis_cpu"] / n, fl["analysis_cpu"] / n, on["analysis_cpu"] / n
            ov[name].append(pn - po)
            print(f"  {name} round {r}: off {po:.3f}  floor {pf:.3f}  on {pn:.3f}  overhead {pn - po:.3f} "
                  f"({100 * (pn / po - 1):+.0f} %)  recorder {on['callback_cpu'] / n:.3f} + flush "
                  f"{on['flush_cpu'] / n:.3f}  digest {on.get('digest')}")
    if len(roots) == 2:
        ratio = np.array(ov["before"]) / np.array(ov["after"])
        print(f"  overhead before / after per round: {', '.join(f'{x:.2f}' for x in ratio)}; "
              f"medians {np.median(ov['before']):.3f} / {np.median(ov['after']):.3f} s per period = "
              f"{np.median(ov['before']) / np.median(ov['after']):.2f}x")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
