"""Command line: ``graindamp check|run|sweep|report``.

Exit status (docs/cases.md), each with one line on stderr and never a traceback:

- 0: success.
- 1: ``sweep``: some point is unstable, failed or interrupted (the table says which); or
  the dask scheduler cannot be reached.
- 2: a bad case or sweep file, or a bad option value (``error: <key> = <value>: <allowed>``);
  ``report``: DIR is neither a run nor a sweep directory.
- 3: ``run`` stopped for instability (``unstable: <diagnosis>``); the partial dem.nc and the
  manifest are kept.
- 4: an output path that cannot be used or a file that cannot be read or written
  (``error: <path>: <cause>``): ``--out ""``; a file where DIR or DIR/<name> should be a
  folder; DIR/<name> a symbolic link (a run clears its folder, so it refuses to follow one)
  or a folder of files no run wrote; no write permission or a read-only file system (found
  by a probe file before any compute); a full disk; another run or sweep writing into the
  same folder (its lock is held); for ``report``, a corrupt or truncated energy.nc, sweep.nc
  or manifest.json.
- 130 and 143: stopped by SIGINT (Ctrl-C) or SIGTERM. ``run`` finishes its drive period and
  writes a checkpoint first (a second signal stops at once); ``sweep`` has each running point
  do so. The line says where the checkpoint is; running the same command again resumes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from coupling import interrupt
from coupling.case import FIDELITY_CHOICES, Case, load_case
from coupling.case.errors import CaseError
from coupling.case.resolve import wall_model_origin
from coupling.output.files import package_version
from coupling.output.run_folder import OutputError, check_out_dir, io_line

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_CASE = 2
EXIT_UNSTABLE = 3
EXIT_IO = 4


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="graindamp",
        description="Coupled DEM + heat + acoustics simulator of vibrated particle dampers.",
    )
    parser.add_argument("--version", action="version", version=f"graindamp {package_version()}")
    noise = parser.add_mutually_exclusive_group()
    noise.add_argument("-q", "--quiet", action="store_const", dest="verbosity", const=-1, default=0,
                       help="warnings and errors only: no progress bars or lines")
    noise.add_argument("-v", "--verbose", action="store_const", dest="verbosity", const=1,
                       help="also debugging lines")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    def common(p):
        p.add_argument("case", metavar="CASE", help="case file (TOML)")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                       help="override one key with a dotted TOML path, e.g. --set drive.gamma=2.5 (repeatable)")
        p.add_argument("--fidelity", choices=FIDELITY_CHOICES, default=None,
                       help="override case.fidelity")
        p.add_argument("--name", default=None, metavar="NAME",
                       help="override case.name, so that a --set variant writes DIR/NAME/ instead of "
                            "replacing the case's own run")

    p_check = sub.add_parser("check", help="validate and print the resolved case, or every point of a sweep file "
                                          "with the sweep's total cost (no compute)")
    common(p_check)
    p_run = sub.add_parser("run", help="run a case and write DIR/<case.name>/")
    common(p_run)
    p_run.add_argument("--out", default="out", metavar="DIR", help="output directory (default: out)")
    p_run.add_argument("--checkpoint-every", type=float, default=None, metavar="SECONDS",
                       help="wall time between DEM checkpoints, written at the end of a drive period "
                            "(default: 300; 0: every period)")
    p_sweep = sub.add_parser("sweep", help="run the points of a sweep file on dask and write DIR/<sweep name>/sweep.nc")
    p_sweep.add_argument("sweep", metavar="SWEEP", help="sweep file (TOML): base case, [set], [axes]")
    p_sweep.add_argument("--out", default="out", metavar="DIR", help="output directory (default: out)")
    p_sweep.add_argument("--workers", type=int, default=2, metavar="N",
                         help="worker processes of the local cluster (default: 2)")
    p_sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="run on an existing dask scheduler instead (its workers must see DIR), "
                              "e.g. tls://host:8786")
    for option, what in (("--tls-ca-file", "the CA certificate"), ("--tls-cert", "this client's certificate"),
                         ("--tls-key", "this client's private key")):
        p_sweep.add_argument(option, default=None, metavar="PEM",
                             help=f"{what} for a tls:// --scheduler (PEM file; all three together)")
    p_sweep.add_argument("--checkpoint-every", type=float, default=None, metavar="SECONDS",
                         help="wall time between each point's DEM checkpoints (default: 300; 0: every period)")
    p_report = sub.add_parser("report", help="figures and a markdown/HTML summary from existing outputs")
    p_report.add_argument("directory", metavar="DIR", help="a run directory (DIR/<case.name>) or a sweep directory")
    return parser


def _checkpoint_every(args) -> dict:
    """run_case's checkpoint_every when --checkpoint-every was given (its default stays in one place)."""
    every = args.checkpoint_every
    if every is None:
        return {}
    if not math.isfinite(every) or every < 0:
        raise CaseError("--checkpoint-every", every, "must be a number of seconds ≥ 0 (0: every drive period)")
    return {"checkpoint_every": every}


def _overrides(args) -> list[str]:
    overrides = list(args.overrides)
    if args.fidelity is not None:
        overrides.append(f'case.fidelity="{args.fidelity}"')
    if args.name is not None:
        overrides.append(f"case.name={json.dumps(args.name)}")  # a TOML basic string; the case checks the name
    return overrides


# ------------------------------------------------------------------------------------------
# check
# ------------------------------------------------------------------------------------------


def _duration(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return str(seconds)
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.3g} h"
    if seconds < 365.25 * 86400:
        return f"{seconds / 86400:.3g} days"
    return f"{seconds / (365.25 * 86400):.3g} years"


def _softening(scale: float) -> str:
    if scale >= 1.0:
        return ""
    # Hertz contact time scales as E*^(-2/5)
    return f": contacts last {scale ** -0.4:.2g}× longer than with the real stiffness"


def _periods(value, bounds) -> str:
    return f"auto ({bounds[0]}..{bounds[1]})" if value == "auto" else str(value)


def _auto_lines(case: Case) -> list:
    """What "auto" drive periods will do, and the cost they span."""
    d, cv = case.drive, case.convergence
    if not (d.transient_auto or d.analysis_auto):
        return []
    cost = case.cost_estimate()
    parts = []
    if d.transient_auto:
        parts.append(f"the transient ends when |ΔE_stored| / W_in ≤ {cv.stored_tolerance:g} and the block-mean input "
                     f"power drifts ≤ {cv.drift_tolerance:g} (else at {cv.max_transient_periods} periods, not steady)")
    if d.analysis_auto:
        parts.append(f"the window ends when the 95 % interval of ⟨P_in⟩ is within ±{100 * cv.tolerance:g} % (else at "
                     f"{cv.max_analysis_periods} periods, not converged)")
    return [f"auto        {'; '.join(parts)}",
            f"            {d.fewest_periods}..{d.total_periods} driven periods: DEM ≈ "
            f"{_duration(cost['fewest_estimated_seconds_shaken'])} to {_duration(cost['estimated_seconds_shaken'])} "
            "shaken (the cost line below is the most)"]


def _whole_cost_line(case: Case) -> str:
    """The other stages' estimated CPU time and the whole run's range (coupling.case.run_cost)."""
    from coupling.case.run_cost import run_cost

    cost = run_cost(case)
    parts = [f"{name} ≈ {_duration(cost[key])}" for key, name in (("sound", "sound"), ("heat", "heat"),
                                                                   ("write", "writing")) if key in cost]
    lo, hi = cost["total"]
    return (f"{', '.join(parts)}; whole run ≈ {_duration(lo)} to {_duration(hi)} of CPU "
            "(error measured in docs/cost_estimate.md)")


def _auto_fidelity_lines(case: Case) -> list:
    """What fidelity "auto" chose and why."""
    if not case.auto_fidelity:
        return []
    from coupling.case.auto_fidelity import summary_lines

    return [f"{'fidelity' if i == 0 else '':<12}{line}" for i, line in enumerate(summary_lines(case.auto_fidelity))]


def _cup_modes(case: Case) -> float:
    """Modes of the case's cup below acoustic.modal_f_max, by the plate estimate check bounds."""
    from coupling.case.resolve import estimated_cup_modes
    c = case.container
    return estimated_cup_modes(case.wall_material, c.inner_radius, c.inner_height, c.wall_thickness, c.lid,
                               case.acoustic.modal_f_max)


def format_case(case: Case) -> str:
    """Human-readable summary of a resolved case (what ``graindamp check`` prints)."""
    p, c, d, dem = case.particles, case.container, case.drive, case.dem
    pm, wm = case.particle_material, case.wall_material
    cost = case.cost_estimate()
    pp, pw = case.particle_particle, case.particle_wall
    lines = [
        f"case        {case.name}" + (f"   ({case.source})" if case.source else ""),
        f"physics     {', '.join(case.physics)}   fidelity {case.fidelity}   seed {case.seed}",
        f"particles   N = {p.count} × {p.material}, d = {p.diameter * 1e3:.4g} mm, "
        f"total mass {p.total_mass * 1e3:.4g} g, solid fraction {p.solid_fraction:.3f} of the container"
        + (f", packing {p.packing}" if p.packing else ""),
        f"container   {c.material}, Φ{c.inner_diameter * 1e3:.4g} mm × {c.inner_height * 1e3:.4g} mm inside, "
        f"wall {c.wall_thickness * 1e3:.3g} mm, {'lid' if c.lid else 'open top'}, mass {c.mass * 1e3:.4g} g",
        f"drive       f = {d.frequency:g} Hz (ω = {d.omega:.5g} rad/s), Γ = {d.gamma:.4g}, "
        f"A = {d.amplitude:.4g} m, {_periods(d.transient_periods, d.transient_range)} transient + "
        f"{_periods(d.analysis_periods, d.analysis_range)} analysis periods",
        *_auto_lines(case),
        f"contacts    particle–particle e = {pp.restitution:g}, μs = {pp.sliding_friction:g}, μr = {pp.rolling_friction:g}; "
        f"particle–wall e = {pw.restitution:g}, μs = {pw.sliding_friction:g}, μr = {pw.rolling_friction:g} "
        f"(restitution mapping {dem.restitution_mapping})",
        f"materials   {pm.name}: ρ = {pm.density:g} kg/m³, E = {pm.youngs_modulus:.4g} Pa, ν = {pm.poisson_ratio:g}; "
        f"{wm.name}: ρ = {wm.density:g} kg/m³, E = {wm.youngs_modulus:.4g} Pa, ν = {wm.poisson_ratio:g}",
        f"dem         dt = {dem.time_step:.4g} s = {dem.time_step_fraction:.3g} t_R, t_R = {dem.rayleigh_time:.4g} s "
        f"(stiffness_scale {dem.stiffness_scale:g}{_softening(dem.stiffness_scale)}), skin {dem.skin:g} d, g = {dem.gravity:g} m/s², "
        f"device {dem.device}, threads {_threads(dem.threads)}",
        *_auto_fidelity_lines(case),
        f"            record {dem.record_rate:g} Hz, settle {dem.settle_time:g} s (tolerance {dem.settle_tolerance:g}), "
        + (f"then {dem.compaction_taps} compaction taps from Γ {dem.compaction_gamma:g} and a second settle, "
           if dem.compaction == "taps" else "")
        + f"KE-vs-height phases {', '.join(f'{x:g}' for x in dem.ke_phases) or 'none'}",
        f"steps       {cost['n_steps']} DEM steps = {cost['settle_steps']} settle + {cost['drive_steps']} driven; "
        f"{cost['particle_steps']:.4g} particle-steps",
        f"cost        DEM ≈ {_duration(cost['estimated_seconds_shaken'])} (a shaken, mostly flying bed) to "
        f"{_duration(cost['estimated_seconds'])} (a dense bed, {cost['assumed_particle_steps_per_s']:.3g} particle-steps/s) "
        f"on one core, with {1e6 * cost['step_floor_s']:.3g} µs per step of overhead (bench/dem_throughput.py, "
        f"bench/dem_overhead.py)",
        "            " + _whole_cost_line(case),
    ]
    if "thermal" in case.physics:
        t = case.thermal
        lines.append(f"thermal     {t.duration:g} s of shaking, ambient {t.ambient_temperature:g} K, step {t.time_step:g} s")
        bottom = (f"shaker (h_c {t.contact_conductance:g} W/(m² K), table {t.shaker_temperature:g} K)"
                  if t.bottom == "shaker" else t.bottom)
        lines.append(f"            outer faces: bottom {bottom}, side {t.side}, top {t.top}")
    if "acoustic" in case.physics:
        a = case.acoustic
        lines.append(f"acoustic    band edges {', '.join(f'{x:g}' for x in a.band_edges)} Hz, records to {a.f_max:g} Hz, "
                     f"wall model {a.wall_model}"
                     + (f" ({a.wall_support}, modes to {a.modal_f_max:g} Hz: about {_cup_modes(case):.0f} by the "
                        "plate estimate)" if a.wall_model == "modal" else "")
                     + f" [{wall_model_origin(case)}]"
                     + f", method {a.method}"
                     + (f" ({a.field_windows} k-Wave window(s) of {a.field_window * 1e3:g} ms, grid {a.grid_spacing * 1e3:g} mm, "
                        f"PML {a.pml_size}: they calibrate the particles path, the balls' own sound, 1e-6 to 5e-6 of "
                        "what leaves the closed cup in the states of docs/energy_distribution.md; the wall path is the wall model's"
                        + (", calibrated by its own k-Wave run" if getattr(a, "wall_field", "off") == "calibrate" else "")
                        + ")" if a.method == "field" else ""))
    if case.warnings:
        lines.append("warnings")
        lines.extend(f"  - {w}" for w in case.warnings)
    else:
        lines.append("warnings    none")
    return "\n".join(lines)


def format_sweep(sweep, workers: int = 2) -> str:
    """What ``graindamp check SWEEP`` prints: every point with its DEM cost, the total, the warnings."""
    costs = [p.case.cost_estimate() for p in sweep.points]
    axis_w = [max(len(a.key), *(len(f"{v:g}" if isinstance(v, float) else str(v)) for v in a.values))
              for a in sweep.axes]
    lines = [
        f"sweep       {sweep.name}   ({sweep.source}), base {sweep.base.name}",
        f"set         {', '.join(sweep.settings) or 'nothing'}",
        "axes        " + " × ".join(f"{a.key} ({len(a.values)})" for a in sweep.axes) + f" = {len(sweep.points)} points",
        "",
        "  ".join(f"{a.key:>{w}}" for a, w in zip(sweep.axes, axis_w))
        + f"  {'N':>7}  {'fidelity':<9} {'DEM steps':>10}  {'particle-steps':>14}  DEM cost on one core (shaken – dense)",
    ]
    for point, cost in zip(sweep.points, costs):
        shown = [f"{v:g}" if isinstance(v, float) else str(v) for v in point.values]
        lines.append("  ".join(f"{t:>{w}}" for t, w in zip(shown, axis_w))
                     + f"  {point.case.particles.count:>7}  {point.case.fidelity:<9} {cost['n_steps']:>10}  "
                       f"{cost['particle_steps']:>14.4g}  {_duration(cost['estimated_seconds_shaken'])} – "
                       f"{_duration(cost['estimated_seconds'])}")
    shaken = sum(c["estimated_seconds_shaken"] for c in costs)
    dense = sum(c["estimated_seconds"] for c in costs)
    lines += [
        "",
        f"total       {sum(c['particle_steps'] for c in costs):.4g} particle-steps; DEM ≈ {_duration(shaken)} – "
        f"{_duration(dense)} of one core, ≈ {_duration(shaken / workers)} – {_duration(dense / workers)} on "
        f"{workers} workers if the points share them evenly (heat and sound stages not included; "
        "points already done are not run again)",
    ]
    seen: dict[str, int] = {}
    for point in sweep.points:
        for w in point.case.warnings:
            seen[w] = seen.get(w, 0) + 1
    if seen:
        lines.append("warnings")
        lines.extend(f"  - {w} ({n} of {len(sweep.points)} points)" for w, n in seen.items())
    else:
        lines.append("warnings    none")
    return "\n".join(lines)


def _cmd_check(args) -> int:
    from coupling.sweep import is_sweep_file, load_sweep

    if is_sweep_file(args.case):
        if _overrides(args):
            raise CaseError("--set", " ".join(_overrides(args)),
                            "a sweep file is checked as written; put overrides in its [set] table")
        print(format_sweep(load_sweep(args.case)))
        return EXIT_OK
    case = load_case(args.case, _overrides(args))
    print(format_case(case))
    return EXIT_OK


# ------------------------------------------------------------------------------------------
# run
# ------------------------------------------------------------------------------------------


def _threads(threads) -> str:
    """dem.threads as check shows it: "auto" with the count it gives here."""
    if threads != "auto":
        return str(threads)
    from coupling.stages.dem import run_threads
    return f"auto ({run_threads(threads)} on this machine)"


def _cmd_run(args) -> int:
    every = _checkpoint_every(args)
    case = load_case(args.case, _overrides(args))
    for w in case.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.verbosity >= 0:
        shaken, dense = case.cost_estimate()["estimated_seconds_shaken"], case.cost_estimate()["estimated_seconds"]
        print(f"estimate: DEM ≈ {_duration(shaken)} to {_duration(dense)}, " + _whole_cost_line(case), file=sys.stderr)
    # one instability type per physics package, each a diagnosis on one line and exit 3
    # (imported here: the physics packages are heavy, and a bare install may lack them)
    unstable: tuple[type[BaseException], ...] = ()
    try:
        from dem.errors import InstabilityError
    except ImportError:
        pass
    else:
        unstable += (InstabilityError,)
    try:
        from thermal.errors import ThermalInstability
    except ImportError:
        pass
    else:
        unstable += (ThermalInstability,)
    try:
        from coupling.pipeline import run_case
    except ModuleNotFoundError as exc:
        if exc.name in ("coupling.pipeline",):
            print("error: the run pipeline (coupling.pipeline) is not available in this installation", file=sys.stderr)
            return EXIT_FAILURE
        raise
    check_out_dir(args.out)  # Path("") would be the working directory
    out_dir = Path(args.out)
    try:
        # -q: no bars either; otherwise bars in a terminal and log lines without one
        with interrupt.handlers():
            result = run_case(case, out_dir, progress=False if args.verbosity < 0 else None, **every)
    except unstable as exc:
        print(f"unstable: {exc}", file=sys.stderr)
        return EXIT_UNSTABLE
    where = result if isinstance(result, (str, Path)) else out_dir / case.name
    print(f"outputs in {where}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------
# sweep
# ------------------------------------------------------------------------------------------


def _cmd_sweep(args) -> int:
    from coupling.sweep import load_sweep, run_sweep, scheduler_security

    every = _checkpoint_every(args)
    check_out_dir(args.out)
    sweep = load_sweep(args.sweep)
    security = scheduler_security(args.tls_ca_file, args.tls_cert, args.tls_key)
    try:
        with interrupt.handlers():
            result = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                               checkpoint_every=every.get("checkpoint_every"), security=security)
    except OSError as exc:
        if isinstance(exc, OutputError) or exc.filename is not None:
            raise  # a path: main's I/O error
        print(f"error: {exc}", file=sys.stderr)  # no scheduler at that address
        return EXIT_FAILURE
    width = max(len("point"), *(len(r["name"]) for r in result.records))
    print(f"{'point':<{width}}  {'status':<8}  {'run':<7}  {'wall time':>9}  message")
    for r in result.records:
        message = " ".join(r["message"].split())
        message = message if len(message) <= 100 else message[:99] + "…"
        print(f"{r['name']:<{width}}  {r['status']:<8}  {'ran' if r['ran'] else 'kept':<7}  "
              f"{_duration(r['wall_time']):>9}  {message}".rstrip())
    n_ok = sum(r["status"] == "ok" for r in result.records)
    print(f"{n_ok} of {len(result.records)} points ok; combined dataset {result.directory / 'sweep.nc'}")
    return EXIT_OK if result.all_ok else EXIT_FAILURE


# ------------------------------------------------------------------------------------------
# report
# ------------------------------------------------------------------------------------------


def _cmd_report(args) -> int:
    from coupling.report.summary import NotAReportDirectory, make_report

    try:
        written = make_report(args.directory)
    except NotAReportDirectory as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_CASE
    summary = next((p for p in written if p.name == "summary.html"), None)
    print(f"report: {len(written)} files in {written[0].parent}" + (f"; open {summary}" if summary else ""))
    return EXIT_OK


def _interrupted(exc: interrupt.Interrupted) -> str:
    """The one line of a run or sweep stopped by a signal: where its work is kept."""
    head = f"interrupted ({exc.signal_name})"
    points = getattr(exc, "points", None)
    if points is not None:  # a sweep
        if not points:
            return f"{head}: no point had a checkpoint; run the same command again to continue the sweep"
        return (f"{head}: {len(points)} point(s) checkpointed under {exc.checkpoint}; run the same command "
                "again to resume them (finished points are kept)")
    if exc.checkpoint is None:
        return f"{head} before the first checkpoint; run the same command again to start afresh"
    return f"{head}: checkpoint in {exc.checkpoint}; run the same command again to resume"


def main(argv=None) -> int:
    parser = _build_parser()
    args = parser.parse_args(argv)
    from coupling.progress import configure_logging
    configure_logging(args.verbosity)
    try:
        if args.command == "check":
            return _cmd_check(args)
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "sweep":
            return _cmd_sweep(args)
        if args.command == "report":
            return _cmd_report(args)
        parser.error(f"unknown command {args.command!r}")
    except CaseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_CASE
    except OSError as exc:  # output paths, and files report reads (OutputError names the path)
        print(f"error: {io_line(exc)}", file=sys.stderr)
        return EXIT_IO
    except interrupt.Interrupted as exc:
        print(_interrupted(exc), file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
