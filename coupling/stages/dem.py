"""From a resolved case to a DEM run: model, bed, transient, analysis window, records.

The drive period is resolved by an integer number of steps (the time step is rounded down
so that T/dt is an integer multiple of the record interval): records then fall on the same
phases in every period, and the analysis window spans exactly an integer number of periods,
as the power-flow method (PHYSICS §4) needs.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path
import time as _time

import numpy as np
import xarray as xr

from dem.errors import InstabilityError
from dem.model import Container, Drive, Elastic, Friction, build_model
from dem.packing import read_packing, settled_bed
from thermal.network import effusivity, effusivity_share

from coupling import interrupt

from coupling.output import checkpoint
from coupling.record.frames import FrameRecorder
from coupling.record.profiles import ProfileRecorder

MECHANISMS = ["normal_damping", "tangential_damping", "sliding", "rolling"]
CONTACTS = ["particle_particle", "particle_wall"]
WALLS = ["bottom", "side", "lid"]


def cache_dir() -> Path:
    """Where settled beds are kept: $GRAINDAMP_CACHE, else ~/.cache/graindamp/beds."""
    return Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "beds"


def step_plan(case) -> dict:
    """Time step, record interval and step counts for the case (dt never exceeds the request)."""
    d = case.drive
    dt_req = case.dem.time_step
    if d.frequency > 0:
        samples = max(1, int(round(case.dem.record_rate * d.period)))
        every = max(1, int(math.floor(d.period / (samples * dt_req))))
        dt = d.period / (samples * every)
        per_period = samples * every
    else:
        every = max(1, int(round(1.0 / (case.dem.record_rate * dt_req))))
        dt, per_period, samples = dt_req, 0, 0
    return {"time_step": dt, "record_every": every, "steps_per_period": per_period,
            "samples_per_period": samples}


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
    # thermal effusivity sqrt(k rho c) of the two bodies (PHYSICS §5)
    heat = "thermal" in case.physics
    share_pw = float(effusivity_share(
        effusivity(pm.thermal_conductivity, pm.density, pm.heat_capacity),
        effusivity(wm.thermal_conductivity, wm.density, wm.heat_capacity))) if heat else 0.5
    model = build_model(
        radius, el(pm), el(wm), fr(case.particle_particle), fr(case.particle_wall),
        Container(c.inner_radius, c.inner_height, c.lid),
        Drive(case.drive.frequency, case.drive.amplitude), time_step,
        gravity=case.dem.gravity, skin=case.dem.skin_length, stiffness_scale=case.dem.stiffness_scale,
        restitution_mapping=case.dem.restitution_mapping, device=case.dem.device, threads=case.dem.threads,
        heat=heat, heat_share_pp=0.5, heat_share_pw=share_pw)
    return model, positions


class SeriesRecorder:
    """Collects samples of the analysis window; ``dataset()`` turns them into dem.nc."""

    def __init__(self):
        self.rows = []

    def __call__(self, s):
        self.rows.append({
            "time": s["time"], "z": s["container_z"], "v": s["container_v"], "a": s["container_a"],
            "bed_force": s["bed_force"], "bed_force_by_wall": s["bed_force_by_wall"],
            "ke_t": s["kinetic_translational"], "ke_r": s["kinetic_rotational"],
            "pe": s["potential"], "el": s["elastic"], "ledger": s["ledger"],
            "pp": s["pp_contacts"], "pw": s["pw_contacts"],
        })

    @staticmethod
    def _interval_mean(t, impulse_on_particles):
        """Force of the bed on each wall, z: minus the particles' impulse over each interval."""
        out = np.full(impulse_on_particles.shape, np.nan)
        if len(t) > 1:
            out[1:] = -np.diff(impulse_on_particles, axis=0) / np.diff(t)[:, None]
        return out

    def dataset(self, attrs: dict) -> xr.Dataset:
        r = self.rows
        col = lambda k: np.array([row[k] for row in r])
        t = col("time")
        led = col("ledger").reshape(len(r), -1) if r else np.zeros((0, 14))
        diss = led[:, :8].reshape(-1, 2, 4).transpose(0, 2, 1) if r else np.zeros((0, 4, 2))
        var = lambda data, dims, units, name: (dims, data, {"units": units, "long_name": name})
        ds = xr.Dataset(
            {
                "container_z": var(col("z"), ("time",), "m", "container displacement z_c(t)"),
                "container_v": var(col("v"), ("time",), "m s-1", "container velocity"),
                "container_a": var(col("a"), ("time",), "m s-2", "container acceleration"),
                "bed_force": var(col("bed_force").reshape(-1, 3), ("time", "component"), "N",
                                 "force of the bed on the container (all walls)"),
                "bed_force_by_wall": var(col("bed_force_by_wall").reshape(-1, 3, 3),
                                         ("time", "wall", "component"), "N", "force of the bed on each wall"),
                "kinetic_energy_translational": var(col("ke_t"), ("time",), "J", "translational kinetic energy"),
                "kinetic_energy_rotational": var(col("ke_r"), ("time",), "J", "rotational kinetic energy"),
                "potential_energy": var(col("pe"), ("time",), "J", "gravitational potential energy, m g z"),
                "elastic_energy": var(col("el"), ("time",), "J", "elastic energy in contacts (normal + tangential)"),
                "dissipation_cumulative": var(diss, ("time", "mechanism", "contact"), "J",
                                              "cumulative dissipation since the start of the drive"),
                "input_work_cumulative": var(led[:, 8], ("time",), "J",
                                             "cumulative work of the container on the bed"),
                "bed_force_mean": var(self._interval_mean(t, led[:, 11:14]), ("time", "wall"), "N",
                                      "z force of the bed on each wall averaged over the record interval "
                                      "ending at this sample (impulse / interval; NaN at the first sample)"),
                "spring_exchange_cumulative": var(led[:, 9:11], ("time", "contact"), "J",
                                                  "cumulative energy absorbed by tangential springs through "
                                                  "the change of their stiffness with the overlap"),
                "contacts": var(np.stack([col("pp"), col("pw")], axis=-1).reshape(-1, 2),
                                ("time", "contact"), "1", "number of contacts"),
            },
            coords={"time": ("time", t, {"units": "s"}), "mechanism": MECHANISMS, "contact": CONTACTS,
                    "wall": WALLS, "component": ["x", "y", "z"]},
            attrs=attrs,
        )
        return ds


class WindowRecorder:
    """Snapshots for the heat stage: positions in the container frame at about ``count``
    evenly spaced samples of the window, and the per-body heat booked at its ends."""

    def __init__(self, total_samples: int, count: int = 20):
        self.every = max(1, total_samples // max(count - 1, 1))
        self.k = 0
        self.positions, self.times = [], []
        self.first = self.last = None

    def __call__(self, s):
        if "heat_particle" not in s:
            return
        if self.k % self.every == 0:
            x = s["x"].copy()
            x[:, 2] -= s["container_z"]
            self.positions.append(x)
            self.times.append(s["time"])
        self.k += 1
        book = (s["time"], s["heat_particle"], s["heat_wall"])
        if self.first is None:
            self.first = book
        self.last = book

    def powers(self):
        """Mean heat rate per particle (W) and to the wall at each particle's contacts (N, 3)."""
        (t0, p0, w0), (t1, p1, w1) = self.first, self.last
        return (p1 - p0) / (t1 - t0), (w1 - w0) / (t1 - t0)


def energy_dataset(series: xr.Dataset, attrs: dict) -> xr.Dataset:
    """energy.nc: the energy books of the analysis window (first to last sample)."""
    s = series
    first, last = s.isel(time=0), s.isel(time=-1)
    duration = float(last.time - first.time)
    stored = lambda x: float(x.kinetic_energy_translational + x.kinetic_energy_rotational
                             + x.potential_energy + x.elastic_energy)
    w_in = float(last.input_work_cumulative - first.input_work_cumulative)
    diss = last.dissipation_cumulative - first.dissipation_cumulative
    d_stored = stored(last) - stored(first)
    exchange = last.spring_exchange_cumulative - first.spring_exchange_cumulative
    residual = w_in - d_stored - float(diss.sum()) - float(exchange.sum())
    # below Γ = 1 the bed rides with the container and W_in over whole periods is a tiny
    # part (2e-4 at Γ 0.1) of the work it takes in and gives back each period, so
    # residual / W_in says nothing about the books; the work moved (as sampled) does
    throughput = float(np.abs(np.diff(s.input_work_cumulative.values)).sum())
    # time-domain <f v>: over whole periods only the bed's reaction does net work on the
    # sinusoidal container motion; the container pushes the bed with -bed_force
    fv = -s.bed_force.sel(component="z") * s.container_v
    fv_mean = float(fv.isel(time=slice(0, -1)).mean()) if s.sizes["time"] > 1 else float("nan")
    a = lambda units, name, **kw: {"units": units, "long_name": name, **kw}
    ds = xr.Dataset(
        {
            "input_work": ((), w_in, a("J", "work of the container on the bed over the analysis window")),
            "input_power": ((), w_in / duration if duration > 0 else float("nan"),
                            a("W", "mean input power, input_work / window duration (equals the time-domain <f v>)")),
            "input_power_sampled": ((), fv_mean, a("W", "-<F_bed→container,z v_c> averaged over the recorded samples "
                                                   "(a check on input_power; differs by sampling error)")),
            "dissipation": (("mechanism", "contact"), diss.values,
                            a("J", "energy dissipated over the analysis window")),
            "stored_energy_change": ((), d_stored, a("J", "change of kinetic + potential + elastic energy")),
            "spring_stiffness_exchange": (("contact",), exchange.values,
                                          a("J", "energy absorbed (negative: released) by the Mindlin tangential "
                                            "springs when their stiffness changes with the normal overlap; a "
                                            "model term of the balance, not a dissipation")),
            "closure_residual": ((), residual, a("J", "input_work - stored_energy_change - total dissipation "
                                                 "- spring_stiffness_exchange")),
            "closure_relative": ((), residual / w_in if w_in else float("nan"),
                                 a("1", "closure_residual / input_work")),
            "input_work_throughput": ((), throughput, a("J", "sum over the record intervals of |work of the "
                                                        "container on the bed|: the energy moved in and out")),
            "closure_relative_throughput": ((), residual / throughput if throughput else float("nan"),
                                            a("1", "closure_residual / input_work_throughput (meaningful also "
                                              "when input_work is ~0, as below Γ = 1)")),
        },
        coords={"mechanism": MECHANISMS, "contact": CONTACTS},
        attrs={**attrs, "window_start": float(first.time), "window_end": float(last.time)},
    )
    return ds


def run_dem(case, progress=None, on_forces=None, force_every: int = 0, checkpoint: Path | None = None,
            checkpoint_every: float = 300.0) -> dict:
    """Settle (or load) the bed, drive it, record the analysis window.

    ``on_forces`` (e.g. coupling.stages.sound.SoundRecorder) gets the contact forces every
    ``force_every`` steps of the analysis window.
    ``checkpoint``: a file the run's state is written to at the end of a drive period once
    ``checkpoint_every`` seconds of wall time have passed since the last one (0: every period).
    If it holds the state of this same case, the run continues from there and ends with the
    outputs an uninterrupted run gives (the DEM restores bit for bit).
    Returns the Simulation, the dem.nc Dataset, timing per stage and the settle report. On an
    instability the partial series is attached to the raised InstabilityError as ``.series``.
    """
    from dem.simulation import Simulation

    plan = step_plan(case)
    model, positions = build(case, plan["time_step"])
    d = case.drive
    spp, every = plan["steps_per_period"], plan["record_every"]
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
                max_time=case.dem.settle_time,
                progress=None if progress is None else (lambda ph, t, r: progress("settle", ph, t, r)))
        else:
            settle_report = {"packing": str(case.particles.packing)}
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
        if phase == "transient":
            for k in range(done, d.transient_periods):
                sim.run(spp - 1)
                sim.step(record=True)
                sim.sample()  # instability check once per period
                if progress is not None:
                    progress("transient", k + 1, d.transient_periods, sim.time)
                clock("transient", t0)
                save("transient", k + 1)
                t0 = _time.perf_counter()
                cpu_mark[0] = _time.process_time()
            times.setdefault("transient", 0.0)
            c = case.container
            recorders.update(
                profiles=ProfileRecorder(mass=model.mass, radius=model.radius, inertia=model.inertia,
                                         height=c.inner_height, diameter=case.particles.diameter,
                                         frequency=d.frequency, t_start=sim.time,
                                         samples_per_period=plan["samples_per_period"], phases=case.dem.ke_phases),
                window=WindowRecorder(d.analysis_periods * plan["samples_per_period"] + 1),
                frames=FrameRecorder(frequency=d.frequency, t_start=sim.time, mass=model.mass, radius=model.radius,
                                     container={"inner_radius": c.inner_radius, "inner_height": c.inner_height,
                                                "wall_thickness": c.wall_thickness, "lid": c.lid}))
            phase, done = "analysis", 0
        rec = recorders["series"]
        both = lambda s: (rec(s), recorders["profiles"](s), recorders["window"](s), recorders["frames"](s))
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
    except InstabilityError as err:
        err.series = recorders["series"]
        raise
    finally:
        interrupt.undefer()
    if interrupt.requested() is not None:  # a signal in the closing step: the last checkpoint stands
        raise interrupt.Interrupted(interrupt.requested(), checkpoint)
    return {"sim": sim, "model": model, "recorder": recorders["series"], "profiles": recorders["profiles"],
            "window": recorders["window"], "frames": recorders["frames"], "on_forces": on_forces,
            "times": times, "plan": plan, "settle": settle_report, "resumed": saved is not None}


def _case_key(case) -> str:
    import json
    return json.dumps(case.identity(), sort_keys=True)


# The layout of what a checkpoint holds (Simulation.state, the recorders, the sound recorder):
# raise it whenever that layout changes, so that a run never resumes into objects of another
# shape. 2: the sound recorder's wall-impact separator (coupling.stages.wall_events). 3: the .npz
# checkpoint of coupling.output.checkpoint, in place of a pickle. 4: the recorders' classes are
# stored under their modules' new names (coupling.record, coupling.stages). 5: the sound recorder
# holds its propagation medium (acoustic.sources.Air, the case's air).
CHECKPOINT_FORMAT = 5
CHECKPOINT_NAME = "checkpoint.npz"
log = logging.getLogger("graindamp")


def checkpoint_classes() -> dict:
    """The classes a checkpoint may hold, by the name it stores them under."""
    from acoustic.fastpath import Plate
    from acoustic.sources import Air
    from coupling.stages.sound import SoundRecorder, WallPatches
    from coupling.stages.wall_events import WallImpactSeparator
    classes = (SeriesRecorder, WindowRecorder, ProfileRecorder, FrameRecorder,
               SoundRecorder, WallPatches, WallImpactSeparator, Plate, Air)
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
