"""From a resolved case to a DEM run: model, bed, transient, analysis window, records.

The drive period is resolved by an integer number of steps (the time step is rounded down
so that T/dt is an integer multiple of the record interval): records then fall on the same
phases in every period, and the analysis window spans exactly an integer number of periods,
as the power-flow method (docs/physics.md §4) needs.

``drive.transient_periods`` and ``drive.analysis_periods`` may be "auto": the transient then
runs until the books of its periods pass the steadiness tests, and the window until the
interval of its mean input power is narrow enough, each up to its ``convergence`` cap
(coupling.analysis.steady.SteadyMonitor, fed the sample each period end already gives). Every
run ends with the verdict on its window (DemRun.steadiness), logged as one line when the window
is not steady or not converged.
"""

from __future__ import annotations

from dataclasses import dataclass
import logging
import math
import os
from pathlib import Path
import time as _time
from typing import TYPE_CHECKING

import numpy as np

from dem.errors import InstabilityError
from dem.ledger import INPUT_WORK
from dem.model import Container, Drive, Elastic, Friction, Model, build_model
from dem.packing import Compaction, read_packing, settled_bed
from thermal.network import effusivity, effusivity_share

from coupling import interrupt
from coupling.analysis.states import rest_coordination
from coupling.analysis.steady import SteadyMonitor, Verdict, verdict
from coupling.case import run_time_step
from coupling.case.schema import KEYS, check_number

from coupling.output import checkpoint
from coupling.record.frames import FrameRecorder
from coupling.record.profiles import ProfileRecorder
from coupling.record.series import SeriesRecorder
from coupling.record.window import WindowRecorder

if TYPE_CHECKING:  # dem.simulation imports Warp, which run_dem imports only when it runs
    from dem.simulation import Simulation


def cache_dir() -> Path:
    """Where settled beds are kept: $GRAINDAMP_CACHE, else ~/.cache/graindamp/beds."""
    return Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "beds"


def compaction(case) -> Compaction | None:
    """The bed compaction the case asks for (dem.compaction), or None."""
    d = case.dem
    return Compaction(d.compaction_taps, d.compaction_gamma) if d.compaction == "taps" else None


@dataclass(frozen=True)
class StepPlan:
    """How the DEM steps a case: the step, and the steps and records per drive period."""

    time_step: float          # s, never above the requested dem.time_step
    record_every: int         # steps between records
    steps_per_period: int     # steps per drive period (0 without a drive)
    samples_per_period: int   # records per drive period (0 without a drive)


@dataclass(frozen=True)
class DemRun:
    """What the DEM stage hands the later stages: the run and its recorders, at the window's end."""

    sim: Simulation           # ready to run on (the sound field windows do)
    model: Model
    series: SeriesRecorder    # dem.nc
    profiles: ProfileRecorder
    window: WindowRecorder    # snapshots and heat rates for the heat stage
    frames: FrameRecorder     # frames.nc
    on_forces: object         # the force callback (e.g. a SoundRecorder), as restored from a checkpoint
    times: dict               # wall time per stage (s), and "cpu": process time per stage (s)
    plan: StepPlan
    settle: dict              # the settle report (dem.packing.settled_bed), or the packing file read;
    # with rest_coordination, the top layers' contacts at rest (coupling.analysis.states)
    resumed: bool             # whether the run continued from a checkpoint
    steadiness: Verdict       # coupling.analysis.steady: steady, converged, reason, periods used


def step_plan(case) -> StepPlan:
    """Time step, record interval and step counts for the case.

    A driven case's step fits a whole number of steps into each record interval, so it is the
    request or a little longer; ``check`` validates that step (coupling.case.run_time_step)."""
    d = case.drive
    dt_req = case.dem.time_step
    if d.frequency > 0:
        dt, samples, every = run_time_step(d.frequency, case.dem.record_rate, dt_req)
        per_period = samples * every
    else:
        every = max(1, int(round(1.0 / (case.dem.record_rate * dt_req))))
        dt, per_period, samples = dt_req, 0, 0
    return StepPlan(time_step=dt, record_every=every, steps_per_period=per_period, samples_per_period=samples)


def run_threads(threads) -> int:
    """The DEM's CPU threads for ``dem.threads``: a count as given; "auto" is GRAINDAMP_THREADS
    where it is set, else the cores this process may use (its CPU affinity), at most 64. Read
    when the run starts, in the process that runs it (a sweep's worker takes one: its points
    share the cores, coupling.sweep.run_point)."""
    if threads != "auto":
        return int(threads)
    bounds = KEYS["dem"]["threads"].bounds
    given = os.environ.get("GRAINDAMP_THREADS", "").strip()
    if given:
        try:
            value = int(given)
        except ValueError:
            value = given  # check_number names it as not an integer
        return check_number(value, ("GRAINDAMP_THREADS",), 'the DEM\'s CPU threads for dem.threads = "auto"',
                            integer=True, **bounds)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(bounds["ge"], min(bounds["le"], cores))


def build(case, time_step: float):
    """dem.Model for the case."""
    pm, wm = case.particle_material, case.wall_material
    el = lambda m: Elastic(m.density, m.youngs_modulus, m.poisson_ratio)
    fr = lambda i: Friction(i.restitution, i.sliding_friction, i.rolling_friction)
    if case.particles.packing is not None:
        positions, radius = read_packing(case.particles.packing)
    else:
        positions, radius = None, np.full(case.particles.count, case.particles.radius)
    c = case.container
    # heat is booked per body only when the heat stage will use it; impacts last microseconds,
    # far shorter than diffusion across the contact spot, so a contact's heat splits by the
    # thermal effusivity sqrt(k rho c) of the two bodies (docs/physics.md §5)
    heat = "thermal" in case.physics
    share_pw = float(effusivity_share(
        effusivity(pm.thermal_conductivity, pm.density, pm.heat_capacity),
        effusivity(wm.thermal_conductivity, wm.density, wm.heat_capacity))) if heat else 0.5
    model = build_model(
        radius, el(pm), el(wm), fr(case.particle_particle), fr(case.particle_wall),
        Container(c.inner_radius, c.inner_height, c.lid),
        Drive(case.drive.frequency, case.drive.amplitude), time_step,
        gravity=case.dem.gravity, skin=case.dem.skin_length, stiffness_scale=case.dem.stiffness_scale,
        restitution_mapping=case.dem.restitution_mapping, device=case.dem.device, threads=run_threads(case.dem.threads),
        heat=heat, heat_share_pp=0.5, heat_share_pw=share_pw,
        air_drag=case.air.drag, air_density=case.air.density, air_viscosity=case.air.viscosity)
    return model, positions


def run_dem(case, progress=None, on_forces=None, force_every: int = 0, checkpoint: Path | None = None,
            checkpoint_every: float = 300.0) -> DemRun:
    """Settle (or load) the bed, drive it, record the analysis window.

    ``on_forces`` (e.g. coupling.stages.sound.SoundRecorder) gets the contact forces every
    ``force_every`` steps of the analysis window.
    ``checkpoint``: a file the run's state is written to at the end of a drive period once
    ``checkpoint_every`` seconds of wall time have passed since the last one (0: every period).
    If it holds the state of this same case, the run continues from there and ends with the
    outputs an uninterrupted run gives (the DEM restores bit for bit).
    Returns a DemRun. On an
    instability the partial series is attached to the raised InstabilityError as ``.series``.
    """
    from dem.simulation import Simulation

    plan = step_plan(case)
    model, positions = build(case, plan.time_step)
    d, conv = case.drive, case.convergence
    spp, every = plan.steps_per_period, plan.record_every
    saved = load_checkpoint(checkpoint, case)
    if saved is not None:
        sim = Simulation(model, saved["sim"]["arrays"]["x"])
        sim.restore(saved["sim"])
        times, settle_report, recorders = saved["times"], saved["settle"], saved["recorders"]
        phase, done = saved["phase"], saved["done"]
        on_forces = saved["on_forces"] if saved["on_forces"] is not None else on_forces
    else:
        times = {}
        t0 = _time.perf_counter()
        if positions is None:
            positions, settle_report = settled_bed(
                model, case.seed, cache_dir=cache_dir(), tolerance=case.dem.settle_tolerance,
                max_time=case.dem.settle_time, compaction=compaction(case),
                progress=None if progress is None else (lambda ph, t, r: progress("settle", ph, t, r)))
        else:
            settle_report = {"packing": str(case.particles.packing)}
        # the top layers' contacts at rest: the reference of the vibration state's enduring_ratio
        settle_report = {**settle_report, "rest_coordination": rest_coordination(
            positions, model.radius, math.pi * model.container.inner_radius ** 2)}
        times["settle"] = _time.perf_counter() - t0
        t0 = _time.perf_counter()
        sim = Simulation(model, positions)
        times["build"] = _time.perf_counter() - t0
        recorders, phase, done = {"series": SeriesRecorder()}, "transient", 0
    last_save = _time.perf_counter()

    def save(phase, done, periodic=True):
        """At the end of a drive period: the checkpoint when it is due or a stop was asked
        for (SIGINT, SIGTERM: coupling.interrupt), then the stop itself."""
        nonlocal last_save
        stop = interrupt.requested()
        due = periodic and _time.perf_counter() - last_save >= checkpoint_every
        if checkpoint is not None and (due or stop is not None):
            write_checkpoint(checkpoint, case, {"sim": sim.state(), "times": times, "settle": settle_report,
                                                "recorders": recorders, "phase": phase, "done": done,
                                                "on_forces": on_forces})
            last_save = _time.perf_counter()
        if stop is not None:
            raise interrupt.Interrupted(stop, checkpoint)

    cpu = times.setdefault("cpu", {})  # process time per stage: what a shared machine's load does not inflate
    cpu_mark = [_time.process_time()]

    def clock(stage, t_start):
        times[stage] = times.get(stage, 0.0) + _time.perf_counter() - t_start
        now = _time.process_time()
        cpu[stage] = cpu.get(stage, 0.0) + now - cpu_mark[0]
        cpu_mark[0] = now

    # from here on a signal waits for the end of a drive period, where save() checkpoints
    interrupt.defer()
    try:
        t0 = _time.perf_counter()
        cpu_mark[0] = _time.process_time()
        monitor = recorders.setdefault("monitor", SteadyMonitor(
            d.period, conv.tolerance, conv.stored_tolerance, conv.drift_tolerance))
        if phase == "transient":
            cap = conv.max_transient_periods if d.transient_auto else d.transient_periods
            while done < cap and not (d.transient_auto and monitor.transient_over):
                sim.run(spp - 1)
                sim.step(record=True)
                s = sim.sample()  # instability check once per period, and the period's books
                monitor.add_transient(float(s.ledger[INPUT_WORK]), _stored(s))
                done += 1
                if progress is not None:
                    progress("transient", done, cap if not (d.transient_auto and monitor.transient_over) else done,
                             sim.time, *(_transient_note(monitor),) if d.transient_auto else ())
                clock("transient", t0)
                save("transient", done)
                t0 = _time.perf_counter()
                cpu_mark[0] = _time.process_time()
            times.setdefault("transient", 0.0)
            recorders["transient_periods"] = done
            c = case.container
            recorders.update(
                profiles=ProfileRecorder(mass=model.mass, radius=model.radius, inertia=model.inertia,
                                         height=c.inner_height, diameter=case.particles.diameter,
                                         frequency=d.frequency, t_start=sim.time,
                                         samples_per_period=plan.samples_per_period, phases=case.dem.ke_phases),
                window=WindowRecorder(None if d.analysis_auto else d.analysis_periods * plan.samples_per_period + 1),
                frames=FrameRecorder(frequency=d.frequency, t_start=sim.time, mass=model.mass, radius=model.radius,
                                     container={"inner_radius": c.inner_radius, "inner_height": c.inner_height,
                                                "wall_thickness": c.wall_thickness, "lid": c.lid}))
            phase, done = "analysis", 0
        rec = recorders["series"]
        both = lambda s: (rec(s), recorders["profiles"](s), recorders["window"](s), recorders["frames"](s))
        if not d.analysis_auto:
            for k in range(done, d.analysis_periods):
                sim.run(spp, record_every=every, on_sample=both, force_every=force_every, on_forces=on_forces)
                if progress is not None:
                    progress("analysis", k + 1, d.analysis_periods, sim.time)
                clock("analysis", t0)
                # no periodic save after the last period (the run is about to end), but a stop
                # asked for then is kept: done = analysis_periods resumes to the closing step
                save("analysis", k + 1, periodic=k + 1 < d.analysis_periods)
                t0 = _time.perf_counter()
                cpu_mark[0] = _time.process_time()
            sim.step(record=True)  # closes the window on a whole number of periods
            both(sim.sample())
            clock("analysis", t0)
        else:
            cap = conv.max_analysis_periods
            while True:
                # each period ends with the step that would open the next: its sample closes
                # the books of the window so far; after it the next period has spp - 1 steps
                sim.run(spp if done == 0 else spp - 1, record_every=every, on_sample=both,
                        force_every=force_every, on_forces=on_forces)
                held = []
                due = on_forces is not None and force_every > 0 and sim.step_count % force_every == 0
                sim.step(record=True, on_forces=(lambda f: held.append(_copy_forces(f))) if due else None)
                both(sim.sample())
                done += 1
                w, e = window_books(rec.rows, plan.samples_per_period)
                stop = monitor.window_done(w, e) or done >= cap
                if progress is not None:
                    progress("analysis", done, done if stop else cap, sim.time, _window_note(monitor))
                clock("analysis", t0)
                if stop:  # the window closes here: the step's forces belong to no period of it
                    break
                for f in held:  # the step opens the next period: its forces are that period's
                    on_forces(f)
                save("analysis", done)
                t0 = _time.perf_counter()
                cpu_mark[0] = _time.process_time()
    except InstabilityError as err:
        err.series = recorders["series"]
        raise
    finally:
        interrupt.undefer()
    if interrupt.requested() is not None:  # a signal in the closing step: the last checkpoint stands
        raise interrupt.Interrupted(interrupt.requested(), checkpoint)
    steadiness = window_verdict(case, recorders, plan)
    if not (steadiness.steady and steadiness.converged):
        log.warning("%s: analysis window steady = %d, converged = %d: %s", case.name, steadiness.steady,
                    steadiness.converged, steadiness.reason)
    return DemRun(sim=sim, model=model, series=recorders["series"], profiles=recorders["profiles"],
                  window=recorders["window"], frames=recorders["frames"], on_forces=on_forces,
                  times=times, plan=plan, settle=settle_report, resumed=saved is not None, steadiness=steadiness)


def _stored(s) -> float:
    """Stored energy of a sample: kinetic, rotational, potential, elastic (J)."""
    return s.kinetic_translational + s.kinetic_rotational + s.potential + s.elastic


def window_books(rows, samples_per_period: int):
    """Per-period input work (J) and the stored energy at the period boundaries (J) of the
    series recorder's rows (the window starts at a period boundary; rows every record)."""
    k = np.arange(0, len(rows), samples_per_period)
    w = np.array([rows[i]["ledger"][INPUT_WORK] for i in k], dtype=float)
    e = np.array([rows[i]["ke_t"] + rows[i]["ke_r"] + rows[i]["pe"] + rows[i]["el"] for i in k], dtype=float)
    return np.diff(w), e


def window_verdict(case, recorders, plan: StepPlan):
    """The steadiness verdict (coupling.analysis.steady) on the recorded analysis window."""
    d, monitor = case.drive, recorders["monitor"]
    w, e = window_books(recorders["series"].rows, plan.samples_per_period)
    transient = monitor.transient_result() if d.transient_auto else None
    return verdict(w, e, d.period, multiple=monitor.multiple if d.analysis_auto else None,
                   tolerance=case.convergence.tolerance, transient=transient,
                   transient_periods=recorders.get("transient_periods", d.transient_range[0]),
                   transient_key="convergence.max_transient_periods" if d.transient_auto else "",
                   analysis_key="convergence.max_analysis_periods" if d.analysis_auto else "",
                   stored_tolerance=case.convergence.stored_tolerance,
                   drift_tolerance=case.convergence.drift_tolerance)


def _copy_forces(f):
    """A ForceSample that outlives the step (its arrays are views of buffers the next step overwrites)."""
    from dataclasses import fields, replace
    return replace(f, **{x.name: np.array(getattr(f, x.name)) for x in fields(f)
                         if isinstance(getattr(f, x.name), np.ndarray)})


def _transient_note(monitor) -> str:
    t = monitor.last_test or {}
    if not t.get("judged"):
        return f"response {monitor.multiple} T, too few blocks yet"
    return (f"response {monitor.multiple} T, ΔE/W {100 * t['stored_ratio']:+.2g} % (≤ "
            f"{100 * monitor.stored_tolerance:.2g}), drift {100 * t['drift']:+.2g} % (≤ {100 * monitor.drift_tolerance:.2g})")


def _window_note(monitor) -> str:
    r = monitor.relative_half_width
    now = f"±{100 * r:.2g} %" if np.isfinite(r) else "no interval yet"
    return f"<P_in> {now}, target ±{100 * monitor.tolerance:.2g} %"


def _case_key(case) -> str:
    import json
    return json.dumps(case.identity(), sort_keys=True)


# The layout of what a checkpoint holds (Simulation.state, the recorders, the sound recorder):
# raise it whenever that layout changes, so that a run never resumes into objects of another
# shape. 2: the sound recorder's wall-impact separator (coupling.stages.wall_events). 3: the .npz
# checkpoint of coupling.output.checkpoint, in place of a pickle. 4: the recorders' classes are
# stored under their modules' new names (coupling.record, coupling.stages). 5: the series and
# window recorders moved to coupling.record, the sound recorder's plan is a SoundPlan, the
# Simulation's predicted velocities and spins are stored as v_pred, w_pred, and the sound
# recorder holds its propagation medium (acoustic.sources.Air, the case's air). 6: the frame
# recorder keeps spins and wall contact forces. 7: the steadiness monitor
# (coupling.analysis.steady.SteadyMonitor) and the transient's period count among the
# recorders, and the window recorder's adaptive thinning. 8: the sound recorder's wall records
# carry the in-plane force components and contact moments (WallPatches.components), the
# narrow-band wall load, and the k-Wave wall calibration. 9: the settle report carries the count
# at rest (rest_coordination), the sound recorder its column sums, and the frame recorder keeps the
# particles' contact force on each particle. 10: the modal wall response keeps its Rayleigh weights
# for the radiating flat faces and the bins below RAYLEIGH_TOP only (acoustic.modal_response).
CHECKPOINT_FORMAT = 10
CHECKPOINT_NAME = "checkpoint.npz"
log = logging.getLogger("graindamp")


def checkpoint_classes() -> dict:
    """The classes a checkpoint may hold, by the name it stores them under."""
    from acoustic.fastpath import Plate
    from acoustic.sources import Air
    from coupling.stages.sound import SoundPlan, SoundRecorder, WallPatches
    from acoustic.modal_response import ModalWallResponse
    from coupling.stages.wall_events import WallImpactSeparator
    classes = (SeriesRecorder, WindowRecorder, ProfileRecorder, FrameRecorder, SteadyMonitor,
               SoundRecorder, SoundPlan, WallPatches, WallImpactSeparator, Plate, Air, ModalWallResponse)
    return {f"{c.__module__}.{c.__qualname__}": c for c in classes}


def load_checkpoint(path: Path | None, case):
    """The saved state in ``path`` if it belongs to this very case and checkpoint format, else None.

    A file that does not match (another case, another format, not a checkpoint) is refused
    with one logged line and never decoded."""
    if path is None or not Path(path).exists():
        return None
    state, reason = checkpoint.read(path, {"format": CHECKPOINT_FORMAT, "case": _case_key(case)},
                                    checkpoint_classes())
    if state is None:
        log.warning("%s not used (%s): the run starts afresh", path, reason)
    return state


def write_checkpoint(path: Path, case, state: dict):
    """Atomically, owner-only, under a unique temporary name (coupling.output.checkpoint)."""
    checkpoint.write(path, {"format": CHECKPOINT_FORMAT, "case": _case_key(case)}, state,
                     checkpoint_classes())
