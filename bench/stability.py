"""Numerical stability at the extremes: where each scheme stops being acceptable.

    python bench/stability.py [--quick] [--out out/stability]

Measures, on this machine, and writes docs/stability.md (every number in it comes from the run):

* A. binary impacts: the realised restitution of a head-on impact of two 2 mm steel balls
  against the requested e, over the time step (in Rayleigh times t_R), impact speed, contact
  softening and where the first touch falls between two steps. The error depends on e and on
  the steps the contact lasts, t_c / dt, only; this sets the soft bound of coupling/case/resolve.py
  (MIN_STEPS_PER_CONTACT) and, with B, the hard one (MAX_TIME_STEP_FRACTION).
* B. the energy ledger of vibrated beds over dt / t_R, at the fast and standard presets, past
  the hard bound too (validation lifted for these rows, marked "forced").
* C. the matrix of extremes (Γ, f, e, μ, size, dt, stiffness, gravity, one ball, an empty
  cup, a ball never touched, a run that diverges) on a 200-ball bed: what ran, the closure,
  any non-finite value in the outputs beyond the documented undefined ones, the exit status
  (0 ok, 2 refused, 3 unstable) with its message, and the wall time.
* D. the heat stage's time step from 1 s to 3600 s over one hour of shaking.
* E. the k-Wave air field's Courant number cfl = c dt / dx around its bound acoustic.field.CFL_MAX.

--quick runs a reduced set (for checking the script, not for the document).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import math
import os
from pathlib import Path
import platform
import sys
import time
import traceback
import warnings

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "stability"))

from coupling.output import checkpoint  # noqa: E402
import coupling.case.resolve as case_mod  # noqa: E402
from coupling.case import (MAX_TIME_STEP_FRACTION, MIN_STEPS_PER_CONTACT, hertz_contact_time,  # noqa: E402
                           min_steps_per_contact, resolve_case)
from coupling.case.errors import CaseError  # noqa: E402
from dem.errors import InstabilityError  # noqa: E402
from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time  # noqa: E402
from stability_support import UNDEFINED, audit, burst_run  # noqa: E402

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
R = 1.0e-3
TOLERANCE = 0.05  # realised restitution within 5 % of the requested: the soft bound's criterion


@contextlib.contextmanager
def forced_time_step(limit=2.0):
    """Lift the hard time-step bound (to measure what it protects against)."""
    old = case_mod.MAX_TIME_STEP_FRACTION
    case_mod.MAX_TIME_STEP_FRACTION = limit
    try:
        yield
    finally:
        case_mod.MAX_TIME_STEP_FRACTION = old


@contextlib.contextmanager
def forced_cfl(limit=10.0):
    from acoustic import field
    old = field.CFL_MAX
    field.CFL_MAX = limit
    try:
        yield
    finally:
        field.CFL_MAX = old


# ------------------------------------------------------------------------------------------
# A. binary impacts
# ------------------------------------------------------------------------------------------

def impact(e: float, v: float, dt: float, scale: float, phase: float) -> float:
    """Realised restitution of a head-on steel-steel impact at relative speed v (gravity off);
    inf when the run diverged or the balls never separated."""
    from dem.simulation import Simulation
    fr = Friction(e, 0.3, 0.01)
    model = build_model([R, R], STEEL, PMMA, fr, fr, Container(0.036, 0.0375), Drive(0.0, 0.0), dt,
                        gravity=0.0, stiffness_scale=scale)
    gap = v * dt * (5.0 + phase)
    zc = 0.5 * 0.0375
    x = np.array([[-R - gap / 2, 0.0, zc], [R + gap / 2, 0.0, zc]])
    u = np.array([[v / 2, 0.0, 0.0], [-v / 2, 0.0, 0.0]])
    sim = Simulation(model, x, u, np.zeros_like(x))
    t_c = hertz_contact_time(R, STEEL.density, STEEL.youngs_modulus * scale, STEEL.poisson_ratio, v)
    touched = False
    try:
        for _ in range(int(20 * t_c / dt) + 50):
            sim.step(record=True)
            s = sim.sample()
            overlap = 2 * R - (s.x[1, 0] - s.x[0, 0])
            touched |= overlap > 0
            if touched and overlap < 0:
                sim.run(3)
                sim.step(record=True)
                s = sim.sample()
                return float((s.v[1, 0] - s.v[0, 0]) / v)
    except InstabilityError:
        pass
    return math.inf


def restitution_study(quick: bool):
    es = (0.1, 0.5, 0.92) if quick else (0.05, 0.1, 0.3, 0.5, 0.7, 0.92, 0.99)
    fractions = (0.2, 0.5, 1.0) if quick else (0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 0.94, 1.0, 1.2, 1.5)
    speeds = (1.0,) if quick else (0.3, 1.0, 3.0)
    scales = (0.01, 1.0)
    phases = np.linspace(0.0, 1.0, 2 if quick else 4, endpoint=False)
    points = []  # (e, scale, v, fraction, steps per contact, max |error|)
    t0 = time.perf_counter()
    for scale in scales:
        t_r = rayleigh_time(R, STEEL, scale)
        for v in speeds:
            t_c = hertz_contact_time(R, STEEL.density, STEEL.youngs_modulus * scale, STEEL.poisson_ratio, v)
            for e in es:
                for fr in fractions:
                    errs = [abs(impact(e, v, fr * t_r, scale, float(ph)) / e - 1.0) for ph in phases]
                    points.append((e, scale, v, fr, t_c / (fr * t_r), max(errs)))
    print(f"A. {len(points)} impact settings in {time.perf_counter() - t0:.0f} s", flush=True)
    return {"es": es, "fractions": fractions, "speeds": speeds, "points": points}


def steps_needed(points, e):
    """(most steps per contact of an impact of restitution e that missed TOLERANCE, fewest
    steps above which every measured impact is within it); nan where there is none."""
    rows = sorted((p[4], p[5]) for p in points if p[0] == e)
    fail = [n for n, err in rows if not err <= TOLERANCE]
    worst = max(fail) if fail else math.nan
    above = [n for n, _ in rows if not n <= worst]
    return worst, (min(above) if above else math.nan)


# ------------------------------------------------------------------------------------------
# B, C: pipeline runs
# ------------------------------------------------------------------------------------------

def bed(name, count=200, diameter=2.0e-3, inner=(20.0e-3, 16.0e-3), frequency=100.0, gamma=3.0,
        fidelity="fast", physics=("dem",), transient=1, analysis=3):
    return {
        "case": {"name": name, "seed": 3, "physics": list(physics), "fidelity": fidelity},
        "particles": {"material": "steel_304", "diameter": diameter, "count": count},
        "container": {"material": "pmma", "inner_diameter": inner[0], "inner_height": inner[1],
                      "wall_thickness": 3.0e-3, "lid": True},
        "drive": {"frequency": frequency, "gamma": gamma, "transient_periods": transient,
                  "analysis_periods": analysis},
        "dem": {"settle_time": 0.1},
    }


def pairs(**kw):
    return {"steel_304/steel_304": dict(kw), "steel_304/pmma": dict(kw)}


def stroke(case, amplitude):
    del case["drive"]["gamma"]
    case["drive"]["amplitude"] = amplitude
    return case


def run_row(label, what, case, out, *, forced=False, no_work=False):
    """Run one case the way `graindamp run` would and describe what happened."""
    from coupling.pipeline import run_case
    row = {"label": label, "what": what, "closure": math.nan, "throughput": math.nan, "nan": "",
           "status": "", "message": "", "wall": math.nan, "warned": False}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with forced_time_step() if forced else contextlib.nullcontext():
                c = resolve_case(case, out)
            row["warned"] = any("steps" in w for w in c.warnings)
            res = run_case(c, out, progress=False)
        e = res.energy
        row.update(closure=float(e.closure_relative), throughput=float(e.closure_relative_throughput),
                   status="0 ok", input_work=float(e.input_work))
    except CaseError as exc:
        row.update(status="2 refused", message=str(exc))
    except InstabilityError as exc:
        row.update(status="3 unstable", message=str(exc))
    except Exception as exc:  # a crash is a finding of this study, not a reason to stop it
        row.update(status="1 crashed", message=f"{type(exc).__name__}: {exc}")
        traceback.print_exc()
    row["wall"] = time.perf_counter() - t0
    directory = Path(out) / case["case"]["name"]
    if directory.exists() and row["status"] != "2 refused":
        problems = audit(directory, case["case"]["physics"], no_work=no_work)
        problems = [p for p in problems if not p.startswith("no .nc files")]
        row["nan"] = "; ".join(problems) if problems else "none"
    print(f"  {label:28s} {row['status']:11s} closure {row['closure']:+.2e}  {row['wall']:6.1f} s  "
          f"{row['nan'] or '-'}  {row['message'][:90]}", flush=True)
    return row


def closure_study(out, quick: bool):
    fractions = (0.2, 0.5, 1.0, 1.5) if quick else (0.1, 0.2, 0.3, 0.5, 0.7, 0.94, 1.0, 1.2, 1.5, 2.0)
    drives = ((100.0, 6.0), (20.0, 6.0))
    series = []
    print("B. closure over dt / t_R (60-ball bed, 3 periods)", flush=True)
    for fidelity in ("fast", "standard"):
        for f, g in drives:
            if fidelity == "standard" and f < 50:
                continue  # 1.4 million steps per run at 0.1 t_R: beyond this study's budget
            for e in ((0.92,) if quick else (0.1, 0.92)):
                rows = []
                for fr in fractions:
                    if fidelity == "standard" and fr < 0.2:
                        continue
                    c = bed(f"B_{fidelity}_{f:g}_{e}_{fr}", count=60, inner=(14.0e-3, 12.0e-3), frequency=f,
                            gamma=g, fidelity=fidelity, transient=1, analysis=2)
                    c["dem"]["time_step_fraction"] = fr
                    c["interactions"] = pairs(restitution=e)
                    r = run_row(c["case"]["name"], "", c, out, forced=fr > MAX_TIME_STEP_FRACTION)
                    rows.append((fr, r))
                series.append({"fidelity": fidelity, "frequency": f, "gamma": g, "e": e, "rows": rows})
    return series


def matrix(out, quick: bool):
    rows = []
    add = lambda label, what, case, **kw: rows.append(run_row(label, what, case, out, **kw))
    print("C. the matrix (200 balls of 2 mm in a 20 x 16 mm cup, fast preset unless noted)", flush=True)
    add("base", "100 Hz, Γ 3, e 0.92, μ 0.3, 0.5 t_R", bed("C_base"))
    for g in ((0.1, 10.0) if quick else (0.1, 0.5, 1.0, 2.0, 4.0, 6.0, 10.0)):
        add(f"gamma {g:g}", f"100 Hz, Γ {g:g}", bed(f"C_gamma_{g:g}", gamma=g))
    c = stroke(bed("C_f5", frequency=5.0, transient=0, analysis=1), 15e-3)
    add("f 5 Hz", "5 Hz, 15 mm stroke (Γ 1.5), 1 period", c)
    for f in (() if quick else (20.0, 50.0, 200.0)) + (300.0,):
        c = bed(f"C_f{f:g}", frequency=f)
        a = 3.0 * 9.79 / (2 * math.pi * f) ** 2
        a_text = f"{a * 1e3:.3g} mm" if a >= 1e-3 else f"{a * 1e6:.3g} µm"
        add(f"f {f:g} Hz", f"{f:g} Hz, Γ 3 ({a_text} stroke)", c)
    for e in ((0.1, 0.99) if quick else (0.1, 0.3, 0.5, 0.7, 0.99)):
        c = bed(f"C_e{e}")
        c["interactions"] = pairs(restitution=e)
        add(f"e {e:g}", f"restitution {e:g} (pp and pw)", c)
    for mu in (0.0, 1.0):
        c = bed(f"C_mu{mu}")
        c["interactions"] = pairs(sliding_friction=mu)
        add(f"mu {mu:g}", f"sliding friction {mu:g}", c)
    add("d 1 mm", "800 balls of 1 mm (same mass as 100 of 2 mm)", bed("C_d1", count=800, diameter=1.0e-3))
    add("d 5 mm", "13 balls of 5 mm in a 30 x 25 mm cup", bed("C_d5", count=13, diameter=5.0e-3, inner=(30e-3, 25e-3)))
    for fr in (0.5, 1.0, 1.5):
        c = bed(f"C_dt{fr}")
        c["dem"]["time_step_fraction"] = fr
        add(f"dt {fr:g} t_R", f"time step {fr:g} Rayleigh times", c)
    c = bed("C_dt1.5_forced")
    c["dem"]["time_step_fraction"] = 1.5
    add("dt 1.5 t_R forced", "1.5 t_R with validation lifted", c, forced=True)
    c = bed("C_stiff_fast")
    c["dem"]["stiffness_scale"] = 0.1
    add("stiffness x10 (fast)", "stiffness_scale 0.1 (fast's 0.01 x 10)", c)
    if not quick:
        c = bed("C_stiff_std", count=60, inner=(14.0e-3, 12.0e-3), fidelity="standard", transient=1, analysis=2)
        c["dem"]["stiffness_scale"] = 10.0
        add("stiffness x10 (standard)", "60 balls, standard preset, stiffness_scale 10", c)
    add("zero gravity", "g = 0, 0.1 mm stroke at 100 Hz", _zero_g(bed("C_g0")))
    add("one ball", "a single ball, all three physics",
        _with(bed("C_one", count=1, physics=("dem", "thermal", "acoustic")), thermal={"duration": 600.0, "time_step": 60.0}))
    untouched = _zero_g(bed("C_untouched", count=1, physics=("dem", "thermal", "acoustic")), 1e-6)
    add("ball never touched", "one ball, g = 0, 1 µm stroke: no input work",
        _with(untouched, thermal={"duration": 600.0, "time_step": 60.0}), no_work=True)
    add("empty cup", "particles.count = 0", _with(bed("C_empty"), particles={"count": 0}))
    c = bed("C_unstable", count=60, inner=(14.0e-3, 12.0e-3), frequency=20.0, gamma=6.0, transient=1, analysis=2)
    c["dem"]["time_step_fraction"] = 1.0
    c["interactions"] = pairs(restitution=0.1)
    add("e 0.1 at 1 t_R, 20 Hz", "e 0.1, 1 t_R, 20 Hz Γ 6 (1 m/s impacts)", c)
    c = bed("C_all", physics=("dem", "thermal", "acoustic"))
    add("all physics", "base bed, dem + thermal + acoustic", _with(c, thermal={"duration": 600.0, "time_step": 60.0}))
    rows.append(empty_engine_row())
    return rows


def _zero_g(case, amplitude=1e-4):
    case["dem"]["gravity"] = 0.0
    return stroke(case, amplitude)


def _with(case, **sections):
    for k, v in sections.items():
        case.setdefault(k, {}).update(v)
    return case


def empty_engine_row():
    """dem.Simulation with no particles (the case layer refuses an empty cup; the engine must not)."""
    from dem.simulation import Simulation
    t0 = time.perf_counter()
    fr = Friction(0.92, 0.3, 0.01)
    model = build_model(np.zeros(0), STEEL, PMMA, fr, fr, Container(0.01, 0.016), Drive(100.0, 1e-4), 1e-6)
    samples = []
    try:
        sim = Simulation(model, np.zeros((0, 3)))
        sim.run(10000, record_every=100, on_sample=samples.append)
        finite = all(np.isfinite([s.kinetic_translational, s.elastic, s.potential]).all()
                     and np.isfinite(s.ledger).all() for s in samples)
        status, msg = "0 ok", f"{len(samples)} samples, all books zero: {all(not s.ledger.any() for s in samples)}"
        nan = "none" if finite else "non-finite samples"
    except Exception as exc:
        status, msg, nan = "1 crashed", f"{type(exc).__name__}: {exc}", ""
    row = {"label": "empty cup (engine)", "what": "dem.Simulation, 0 particles, 10 ms driven",
           "closure": math.nan, "throughput": math.nan, "nan": nan, "status": status, "message": msg,
           "wall": time.perf_counter() - t0, "warned": False}
    print(f"  {row['label']:28s} {status:11s} {msg}", flush=True)
    return row


# ------------------------------------------------------------------------------------------
# D. heat time step, E. acoustic cfl
# ------------------------------------------------------------------------------------------

def heat_study(out, quick: bool):
    import xarray as xr
    from coupling.pipeline import run_case
    steps = (60.0, 3600.0) if quick else (1.0, 10.0, 60.0, 600.0, 3600.0)
    print("D. heat time step over 3600 s (60-ball bed)", flush=True)
    rows = []
    for dt in steps:
        c = bed(f"D_heat{dt:g}", count=60, inner=(14.0e-3, 12.0e-3), physics=("dem", "thermal"), analysis=2)
        c["thermal"] = {"duration": 3600.0, "time_step": dt}
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_case(resolve_case(c, out), out, progress=False)
        wall = time.perf_counter() - t0
        th = xr.load_dataset(r.directory / "thermal.nc")
        e = r.energy
        t_inf = c.get("thermal", {}).get("ambient_temperature", 293.15)
        temps = np.concatenate([th.particle_temperature_final.values, th.container_temperature_final.values])
        problems = audit(r.directory, ("dem", "thermal"))
        rows.append({"dt": dt, "stored": float(e.heat_stored), "generated": float(e.heat_generated),
                     "residual": float(e.heat_budget_residual), "rise_max": float(temps.max() - t_inf),
                     "rise_min": float(temps.min() - t_inf), "nan": "; ".join(problems) or "none",
                     "wall": wall, "heat_wall": r.manifest["wall_time"].get("heat", math.nan)})
        print(f"  dt {dt:6g} s  stored {rows[-1]['stored']:.5g} J  min rise {rows[-1]['rise_min']:+.3g} K  "
              f"{wall:.1f} s  {rows[-1]['nan']}", flush=True)
    return rows


def cfl_study(quick: bool):
    from acoustic import field as F
    cfls = (0.3, 1.0, 1.2) if quick else (0.3, 0.5, 0.7, 0.9, 1.0, 1.05, 1.1, 1.15, 1.2, 1.5, 2.0)
    print("E. k-Wave cfl (32³, ppw 3 at 80 kHz, 20 kHz burst, 400 µs)", flush=True)
    rows = []
    for cfl in cfls:
        try:
            F.grid_for(80e3, n=32, ppw=3, cfl=cfl, duration=400e-6)
            refused = ""
        except ValueError as exc:
            refused = str(exc)
        t0 = time.perf_counter()
        with forced_cfl():
            g, res, peak, analytic = burst_run(cfl)
        finite = bool(np.isfinite(peak).all() and all(np.isfinite(p).all() for p in res.surface.p))
        rows.append({"cfl": cfl, "nt": g.nt, "energy": res.energy() / analytic,
                     "quiet": peak[-1] / peak.max(), "finite": finite, "refused": refused,
                     "wall": time.perf_counter() - t0})
        print(f"  cfl {cfl:4g}  E/E_analytic {rows[-1]['energy']:+.4f}  end/peak {rows[-1]['quiet']:.2e}  "
              f"{'refused' if refused else 'allowed'}", flush=True)
    return rows


# ------------------------------------------------------------------------------------------
# the document
# ------------------------------------------------------------------------------------------

def fmt(x, spec="+.2e"):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def err_text(x):
    if isinstance(x, float) and math.isnan(x):
        return "–"
    return "diverged" if not math.isfinite(x) else (f"{x:.3f}" if x < 10 else f"{x:.0f}")


def pct(x):
    if isinstance(x, float) and math.isnan(x):
        return "–"
    return "diverged" if not math.isfinite(x) else f"{100 * x:.0f} %"


def _evidence(A, B, D, E):
    """Sentences for the summary, each built from the measured rows."""
    from acoustic.field import CFL_MAX
    at = {p[:4]: p[5] for p in A["points"]}
    out = {}
    above = [fr for fr in A["fractions"] if fr > MAX_TIME_STEP_FRACTION]
    if above and 1.0 in A["speeds"]:
        fr = above[0]
        parts = [f"{pct(at.get((e, 0.01, 1.0, fr), math.nan))} at e = {e:g}" for e in A["es"] if e in (0.3, 0.5, 0.92)]
        out["impacts"] = (f"at {fr:g} t_R a 1 m/s impact of contacts softened 100× rebounds off the requested e by "
                          + ", ".join(parts))
    unstable, survived = [], []
    for sr in B:
        for fr, r in sr["rows"]:
            tag = f"{sr['fidelity']} {sr['frequency']:g} Hz e {sr['e']:g}"
            if r["status"].startswith("3"):
                unstable.append((fr, tag))
            elif r["status"].startswith("0") and fr > MAX_TIME_STEP_FRACTION:
                survived.append(abs(r["closure"]))
    firsts = {}
    for fr, tag in sorted(unstable):
        firsts.setdefault(tag, fr)
    if firsts:
        out["diverge"] = ("vibrated beds diverged (exit 3) from " + ", ".join(f"{fr:g} t_R ({tag})" for tag, fr in firsts.items()))
    if survived:
        out["survived"] = (f"those that ran past {MAX_TIME_STEP_FRACTION:g} t_R closed their ledgers only to "
                           f"{min(survived):.1e} … {max(survived):.1e}")
    if 0.3 in A["speeds"] and 3.0 in A["speeds"]:
        diffs = [abs(at[(e, 1.0, 3.0, fr)] - at[(e, 0.01, 0.3, fr)]) for e in A["es"] for fr in A["fractions"]
                 if math.isfinite(at[(e, 1.0, 3.0, fr)]) and math.isfinite(at[(e, 0.01, 0.3, fr)])]
        out["similarity"] = (f"a 3 m/s impact at real stiffness and a 0.3 m/s one of contacts softened 100× "
                             f"(both t_c = {hertz_contact_time(R, 7800, 2.06e11, 0.3, 3.0) / rayleigh_time(R, STEEL):.2f} t_R) "
                             f"give errors that differ by at most {max(diffs):.1e} over all e and dt")
    ratios = []
    for sr in B:
        c = {fr: r["closure"] for fr, r in sr["rows"] if r["status"].startswith("0")}
        if 0.5 in c and 1.0 in c and abs(c[0.5]) > 1e-4:
            ratios.append(abs(c[1.0] / c[0.5]))
    if ratios:
        out["growth"] = (f"doubling the step from 0.5 to 1 t_R multiplies the closure by {min(ratios):.1f}–"
                         f"{max(ratios):.1f} (dt² would be 4)")
    preset = {"fast": 0.5, "standard": 0.2}
    for name, fr in preset.items():
        vals = [abs(r["closure"]) for sr in B if sr["fidelity"] == name for f, r in sr["rows"]
                if f == fr and r["status"].startswith("0")]
        if vals:
            out[f"preset_{name}"] = f"{name} preset ({fr:g} t_R): |closure| ≤ {max(vals):.1e}"
    if D:
        out["heat"] = (f"from {D[0]['dt']:g} s to {D[-1]['dt']:g} s steps the heat books close to "
                       f"{max(abs(r['residual']) for r in D):.0e} J, nothing ends below the room (lowest rise "
                       f"{min(r['rise_min'] for r in D):+.3g} K) and the heat stored moves by at most "
                       f"{max(abs(r['stored'] / D[0]['stored'] - 1) for r in D):.1e} relative to the {D[0]['dt']:g} s run")
    good = [r for r in E if r["cfl"] <= CFL_MAX * (1 + 1e-9)]
    bad = [r for r in E if abs(r["energy"] - 1.0) > 0.05]
    if good:
        out["cfl_ok"] = (f"up to cfl {max(r['cfl'] for r in good):g} the closed-surface energy is "
                         f"{min(r['energy'] for r in good):.3f}–{max(r['energy'] for r in good):.3f} of the analytic one")
    if bad:
        b = min(bad, key=lambda r: r["cfl"])
        out["cfl_bad"] = (f"from cfl {b['cfl']:g} it is {b['energy']:.2f} and the box stays loud after the burst "
                          f"({b['quiet']:.0e} of the peak): the PML stops absorbing")
    return out


def write_doc(path, A, B, C, D, E, total, quick):
    from acoustic.field import CFL_MAX
    L = []
    w = L.append
    ev = _evidence(A, B, D, E)
    say = lambda *keys: "; ".join(ev[k] for k in keys if k in ev)
    w("# Numerical stability at the extremes")
    w("")
    w(f"Made by `bench/stability.py`{' --quick' if quick else ''} on {datetime.date.today().isoformat()} "
      f"({platform.machine()}, {os.cpu_count()} cores, shared with other work, so wall times are noisy) "
      f"in {total / 60:.1f} min. Every number below was measured by that run; rerun it after changing "
      "the contact law, the integrator, the heat solver or the field solver.")
    w("")
    w("## The bounds and why")
    w("")
    soft = {e: steps_needed(A["points"], e) for e in A["es"]}
    at = {p[:4]: p[5] for p in A["points"]}
    get = lambda e, scale, v, fr: at.get((e, scale, v, fr), math.nan)
    w(f"* **DEM time step, hard: dt ≤ {MAX_TIME_STEP_FRACTION:g} t_R** (`coupling.case.resolve.MAX_TIME_STEP_FRACTION`; "
      "a larger `dem.time_step` or `dem.time_step_fraction` is refused, exit 2, naming the key, the value "
      f"and the range in Rayleigh times). Measured: {say('impacts', 'diverge', 'survived')}. The bound is 1 "
      "and not lower so that the paper's 1e-6 s (0.94 t_R of a 2 mm steel ball) stays reproducible.")
    w("* **DEM time step, soft (a warning): steps per contact.** The realised restitution depends only on e and "
      f"on t_c / dt, the steps a contact lasts ({say('similarity') or 'table A'}). A case whose 1 m/s "
      "particle–particle impact lasts fewer steps than `MIN_STEPS_PER_CONTACT(e)` carries a one-line warning "
      "(printed on stderr by `graindamp run`, listed by `graindamp check`, kept in manifest.json under "
      "case.warnings). Lower restitution needs more steps: the dashpot's explicit update fails first.")
    w("")
    w("  | e | steps needed (coupling/case/resolve.py) | measured: most steps that missed 5 % | measured: fewest steps above which all are within 5 % |")
    w("  |---|---|---|---|")
    for e in A["es"]:
        w(f"  | {e:g} | {min_steps_per_contact(e):.3g} | {soft[e][0]:.3g} | {soft[e][1]:.3g} |")
    w("")
    presets = []
    for name, fr, scale in (("fast", 0.5, 0.01), ("standard", 0.2, 1.0)):
        n = hertz_contact_time(R, 7800, 2.06e11 * scale, 0.3) / (fr * rayleigh_time(R, STEEL, scale))
        ok = [e for e in A["es"] if min_steps_per_contact(e) <= n]
        presets.append(f"the {name} preset ({fr:g} t_R, stiffness_scale {scale:g}) gives {n:.2g} steps per 1 m/s "
                       f"impact of 2 mm steel, no warning for e ≥ {min(ok):g}" if ok else
                       f"the {name} preset gives {n:.2g} steps, a warning at every e measured")
    w("  For the presets: " + "; ".join(presets) + ".")
    w(f"* **Ledger closure** (table B): {say('growth', 'preset_fast', 'preset_standard')}. PHYSICS.md's healthy "
      "1e-3 is a standard-preset figure; the fast preset trades closure for speed, and faster impacts "
      "(20 Hz against 100 Hz at the same Γ) close worse at the same step.")
    w(f"* **Acoustic field: cfl = c dt / dx ≤ {CFL_MAX:g}** (`acoustic.field.CFL_MAX`; a grid with a larger "
      "step is refused with a ValueError naming cfl and the range). The k-space scheme is exact in time in "
      f"the homogeneous interior, but not with the PML (table E): {say('cfl_ok', 'cfl_bad')}.")
    w(f"* **Heat time step**: BDF2 is unconditionally stable (table D): {say('heat')}.")
    w("")
    w("## A. Realised restitution of a head-on impact (2 mm steel balls)")
    w("")
    w(f"max |e_realised / e − 1| over {len(np.linspace(0, 1, 4, endpoint=False)) if not quick else 2} first-touch "
      "phases; columns dt / t_R. \"diverged\": the balls never separated or the state went non-finite.")
    for scale in (0.01, 1.0):
        for v in A["speeds"]:
            t_c = hertz_contact_time(R, 7800, 2.06e11 * scale, 0.3, v)
            t_r = rayleigh_time(R, STEEL, scale)
            w("")
            w(f"stiffness_scale {scale:g}, impact speed {v:g} m/s: t_c = {t_c / t_r:.2f} t_R")
            w("")
            w("| e | " + " | ".join(f"{fr:g}" for fr in A["fractions"]) + " |")
            w("|---|" + "---|" * len(A["fractions"]))
            w("| steps per contact | " + " | ".join(f"{t_c / (fr * t_r):.3g}" for fr in A["fractions"]) + " |")
            for e in A["es"]:
                w(f"| {e:g} | " + " | ".join(err_text(get(e, scale, v, fr)) for fr in A["fractions"]) + " |")
    w("")
    w("## B. Ledger closure over the time step (60 balls of 2 mm, 14 × 12 mm cup, 1 + 2 periods)")
    w("")
    w("closure_relative = residual / input work of the analysis window; rows above "
      f"{MAX_TIME_STEP_FRACTION:g} t_R ran with validation lifted. \"unstable\": stopped by the run's check "
      "(exit 3).")
    fr_all = sorted({fr for s in B for fr, _ in s["rows"]})
    w("")
    w("| preset | drive | e | " + " | ".join(f"{fr:g}" for fr in fr_all) + " |")
    w("|---|---|---|" + "---|" * len(fr_all))
    for s in B:
        cells = {fr: r for fr, r in s["rows"]}
        def cell(fr):
            r = cells.get(fr)
            if r is None:
                return ""
            if r["status"].startswith("3"):
                return "unstable"
            if not r["status"].startswith("0"):
                return r["status"]
            return f"{r['closure']:+.1e}"
        w(f"| {s['fidelity']} | {s['frequency']:g} Hz Γ {s['gamma']:g} | {s['e']:g} | "
          + " | ".join(cell(fr) for fr in fr_all) + " |")
    w("")
    w("## C. The extremes")
    w("")
    w("200 balls of 2 mm in a 20 × 16 mm PMMA cup, fast preset (0.5 t_R, stiffness 0.01), 100 Hz, Γ 3, e 0.92, "
      "μ 0.3, 1 + 3 periods unless the row says otherwise. Closure: closure_relative; below Γ = 1 the net "
      "input work is a tiny part of the work moved back and forth each period and closure_relative "
      "means nothing, so closure_relative_throughput (residual / Σ|ΔW_in| over the record intervals) is "
      "given too. Non-finite: values in any output file beyond the documented undefined ones (list below). "
      "Warn: the case carried the time-step warning.")
    w("")
    w("| extreme | what ran | exit | closure | closure / throughput | non-finite | warn | wall (s) | message |")
    w("|---|---|---|---|---|---|---|---|---|")
    for r in C:
        msg = r["message"].replace("|", "/")
        w(f"| {r['label']} | {r['what']} | {r['status']} | {fmt(r['closure'])} | {fmt(r['throughput'])} | "
          f"{r['nan'] or '–'} | {'yes' if r['warned'] else ''} | {r['wall']:.1f} | {msg} |")
    w("")
    w("Undefined values, allowed non-finite in the outputs of a healthy run (and nowhere else):")
    w("")
    for k, v in UNDEFINED.items():
        w(f"* `{k}`: {v}")
    w("")
    w("## D. Heat time step (60-ball bed, 3600 s of shaking, BDF2)")
    w("")
    ref = D[0]["stored"]
    w(f"| time step (s) | heat stored (J) | vs {D[0]['dt']:g} s | budget residual (J) | max rise (K) | min rise (K) | non-finite | heat stage (s) |")
    w("|---|---|---|---|---|---|---|---|")
    for r in D:
        w(f"| {r['dt']:g} | {r['stored']:.5g} | {r['stored'] / ref - 1:+.2e} | {r['residual']:+.1e} | "
          f"{r['rise_max']:.4g} | {r['rise_min']:+.3g} | {r['nan']} | {r['heat_wall']:.1f} |")
    w("")
    w("## E. k-Wave air field over the Courant number")
    w("")
    w("32³ grid, ppw 3 at 80 kHz (dx = 1.43 mm), PML 8 cells, a 20 kHz Gaussian burst from a point monopole, "
      "400 µs. Energy: through the closed surface over the analytic free-field energy. Quiet: max |p| at the "
      "end over its peak (the burst has left through the PML long before). Rows above the bound ran with it lifted.")
    w("")
    w("| cfl | steps | energy / analytic | quiet | finite | grid_for |")
    w("|---|---|---|---|---|---|")
    for r in E:
        w(f"| {r['cfl']:g} | {r['nt']} | {r['energy']:+.4f} | {r['quiet']:.1e} | {'yes' if r['finite'] else 'no'} | "
          f"{'refused' if r['refused'] else 'allowed'} |")
    w("")
    Path(path).write_text("\n".join(L) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a reduced set, to check the script")
    ap.add_argument("--out", default=str(ROOT / "out" / "stability"))
    ap.add_argument("--doc", default=str(ROOT / "docs" / "stability.md"))
    ap.add_argument("--render", action="store_true", help="rewrite the document from the last run's results")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "results.npz"  # data only (coupling.output.checkpoint): nothing read back runs code
    if args.render:
        results, why = checkpoint.read(saved, {}, {})
        if results is None:
            raise SystemExit(f"{saved}: {why}; run without --render first")
    else:
        t0 = time.perf_counter()
        results = {"A": restitution_study(args.quick), "B": closure_study(out, args.quick),
                   "C": matrix(out, args.quick), "D": heat_study(out, args.quick), "E": cfl_study(args.quick)}
        results.update(total=time.perf_counter() - t0, quick=args.quick)
        checkpoint.write(saved, {}, results, {})
    write_doc(args.doc, results["A"], results["B"], results["C"], results["D"], results["E"],
              results["total"], results["quick"])
    print(f"wrote {args.doc} ({results['total'] / 60:.1f} min of measurements)")


if __name__ == "__main__":
    main()
