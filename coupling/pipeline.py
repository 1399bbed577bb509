"""The pipeline behind ``graindamp run``: the order of the stages, and the manifest.

A run of a case owns its folder DIR/<case.name>/ (coupling.output.run_folder: checked and
locked before any compute, cleared of an earlier run's files but its checkpoint). In it:

1. the DEM stage (coupling.stages.dem): settle or load the bed, drive it, record the analysis
   window; it feeds the sound recorder when the case lists acoustics, and checkpoints;
2. the sound stage (coupling.stages.sound, and its k-Wave windows in .sound_field, which step
   the DEM on from where the window ended) writes acoustic.nc;
3. the heat stage (coupling.stages.heat) writes thermal.nc, container.vtu (the end), container.pvd
   (every thermometer time) and the IR image;
4. energy.nc (coupling.analysis.energy.energy_file) joins the DEM's books with the two stages;
5. dem.nc, frames.nc, particles.vtu (the last frame), particles.pvd (every frame) and the KE profile figure, and manifest.json last: a run
   folder with status "ok" in its manifest is complete.

Each output file's schema has one home: dem.nc coupling.record.series (+ .profiles),
energy.nc coupling.analysis.energy, acoustic.nc coupling.stages.sound, thermal.nc
coupling.stages.heat, frames.nc coupling.record.frames, the VTU files coupling.output.vtu;
the manifest is written here.
"""

from __future__ import annotations

import contextlib
from dataclasses import asdict, dataclass, field
import json
import logging
import platform
from pathlib import Path
import sys
import time as _time

import numpy as np
import xarray as xr

from coupling.analysis.energy import energy_dataset, energy_file
from coupling.stages.dem import CHECKPOINT_NAME, run_dem
from coupling.output.figures import ke_profile_figure
from thermal.instruments import save_ir_png
from coupling.output import scalars
from coupling.output.cf import move_numbers, number
from coupling.output.files import atomic_write, package_version, write_dataset, write_json
from coupling.progress import Progress
from coupling.output.vtu import (has_container_field, has_container_series, write_container_series,
                                 write_container_vtu, write_particles_series, write_particles_vtu)


@dataclass
class Result:
    """What a run produced: the Datasets, the manifest and where they were written.

    ``dem`` (dem.nc), ``energy`` (energy.nc), ``acoustic`` (acoustic.nc), ``thermal``
    (thermal.nc) and ``frames`` (frames.nc) are the Datasets of the output files; a Dataset
    is None where the run did not write its file (``acoustic`` and ``thermal`` when the case
    does not list that physics). docs/outputs.md lists every variable.
    """

    directory: Path
    dem: xr.Dataset
    energy: xr.Dataset
    manifest: dict
    acoustic: xr.Dataset | None = None
    thermal: xr.Dataset | None = None
    frames: xr.Dataset | None = None
    # in-memory stage products (the DEM Simulation and recorders), for notebooks and studies
    # that re-run a later stage with other settings; empty for load_result
    stages: dict = field(default_factory=dict, repr=False)


def _versions() -> dict:
    import warp
    out = {"python": platform.python_version(), "numpy": np.__version__, "xarray": xr.__version__,
           "warp": warp.config.version}
    out["graindamp"] = package_version()
    return out


def _as_case(case):
    from coupling.case import Case, load_case, resolve_case
    if isinstance(case, Case):
        return case
    if isinstance(case, dict):
        return resolve_case(case, Path.cwd())
    return load_case(case)


def run_case(case, out_dir="out", *, progress: bool | None = None, resume: bool = True,
             checkpoint_every: float = 300.0) -> Result:
    """Run a case (a Case, a path to a TOML file, or a dict) and write its outputs.

    The run owns DIR/<name>/ (coupling.output.run_folder). Before any compute it refuses a folder it
    cannot use (an empty DIR, a file in the way, a symbolic link, no write permission, a
    read-only or full file system, a folder of files no run wrote) with an OutputError that
    names the path and the cause; it then locks the folder (DIR/<name>/.lock: a second run
    into it is refused at once) and removes everything an earlier run left there but the
    checkpoint. So after a successful run the folder holds this run's files only. A run that
    fails leaves what it wrote before it failed and nothing older: an unstable run its
    partial dem.nc and a manifest with status "unstable" (its checkpoint removed, since
    resuming would only diverge again); a run killed or interrupted its checkpoint, if it got
    to one (and any outputs it had finished writing).

    The DEM stage saves a checkpoint (DIR/<name>/checkpoint.npz, data only: coupling.output.checkpoint)
    every ``checkpoint_every`` seconds of wall time (at the end of a drive period; 170 MB for
    17k balls with sound, so not every minute), and at the end of the drive period in which
    SIGINT or SIGTERM came when the caller installed coupling.interrupt's handlers (the CLI
    does); it then raises coupling.interrupt.Interrupted, which names the checkpoint. With
    ``resume`` a run of the same resolved case continues from it and ends with the outputs of
    an uninterrupted run. It is removed once the run is done.
    """
    from coupling import interrupt
    from coupling.output import run_folder

    case = _as_case(case)
    out = run_folder.prepare(out_dir, case.name)
    with run_folder.lock(out):
        if (out / "checkpoint.pkl").exists():
            logging.getLogger("graindamp").warning(
                "%s is a pickle checkpoint of an earlier version and is never read (a pickle can carry "
                "code): removed", out / "checkpoint.pkl")
        run_folder.clear(out, keep=[CHECKPOINT_NAME] if resume else [])
        try:
            return _run_in(case, out, progress, checkpoint_every)
        except interrupt.Interrupted as exc:
            # a signal outside the drive (settling, heat, sound) leaves the last periodic checkpoint
            ckpt = out / CHECKPOINT_NAME
            exc.checkpoint = ckpt if ckpt.exists() else None
            raise


def _run_in(case, out: Path, progress, checkpoint_every) -> Result:
    """run_case's work, in the prepared, locked and cleared run folder ``out``."""
    from dem.errors import InstabilityError

    wall0 = _time.perf_counter()
    # None: bars in a terminal, log lines without one; False: silent
    prog = Progress(sys.stderr.isatty() if progress is None else True, enabled=progress is not False)
    manifest = {"case": case.to_dict(), "seed": case.seed, "versions": _versions(),
                "physics": list(case.physics), "status": "running"}
    attrs = {"case": case.name, "seed": case.seed, "fidelity": case.fidelity}
    try:
        sound = None
        if "acoustic" in case.physics:
            from coupling.stages.dem import step_plan
            from coupling.stages.sound import SoundRecorder
            sound = SoundRecorder(case, step_plan(case).time_step)
        ckpt = out / CHECKPOINT_NAME
        dem = run_dem(case, progress=prog, on_forces=sound,
                      force_every=sound.plan.every if sound is not None else 0,
                      checkpoint=ckpt, checkpoint_every=checkpoint_every)
        sound = dem.on_forces
    except InstabilityError as err:
        prog.close()
        (out / CHECKPOINT_NAME).unlink(missing_ok=True)  # resuming would only diverge again
        rec = getattr(err, "series", None)
        if rec is not None and rec.rows:
            write_dataset(rec.dataset().assign_attrs({**attrs, "status": "unstable"}), out / "dem.nc")
        manifest.update(status="unstable", diagnosis=str(err),
                        wall_time={"total": _time.perf_counter() - wall0})
        write_json(manifest, out / "manifest.json")
        raise
    prog.close()
    dem_steps = dem.sim.step_count  # the sound field's windows step the DEM on: not the DEM stage's
    series = xr.merge([move_numbers(dem.series.dataset().assign_attrs({**attrs, "time_step": dem.plan.time_step}),
                                    scalars.DEM), dem.profiles.dataset()], combine_attrs="override")
    books = energy_dataset(series, attrs)
    wall, cpu = dict(dem.times), dict(dem.times.get("cpu", {}))
    acoustic = heat = None
    if sound is not None:
        with _timed("acoustic", wall, cpu):
            acoustic = sound_stage(case, dem, sound, books, attrs, prog)
            write_dataset(acoustic, out / "acoustic.nc")
    if "thermal" in case.physics:
        with _timed("heat", wall, cpu):
            heat = heat_stage(case, dem, books, prog, acoustic=acoustic)
            _write_heat_outputs(case, heat, out)
    frames = dem.frames.dataset()  # its lasting contacts are a vibration-state measure
    energy = energy_file(books, series, case, bed_mass=float(dem.model.mass.sum()),
                         samples_per_period=dem.plan.samples_per_period, acoustic=acoustic, heat=heat,
                         steadiness=dem.steadiness, frames=frames,
                         rest_coordination=dem.settle.get("rest_coordination"))
    with _timed("write", wall, cpu):
        write_dataset(series, out / "dem.nc")
        write_dataset(energy, out / "energy.nc")
        ke_profile_figure(series, out / "ke_profile.png",
                          f"{case.name}: {case.drive.frequency:g} Hz, Γ = {case.drive.gamma:.3g}")
        write_dataset(frames, out / "frames.nc")
        if frames.sizes["frame"]:
            write_particles_vtu(frames, out / "particles.vtu", thermal=None if heat is None else heat.thermal)
            write_particles_series(frames, out / "particles.pvd")
    wall.pop("cpu", None)
    wall["total"] = _time.perf_counter() - wall0
    sim = dem.sim
    manifest.update(
        status="ok",
        wall_time=wall,
        cpu_time=cpu,
        fidelity_knobs={**asdict(dem.plan), "requested_time_step": case.dem.time_step,
                        "time_step_note": "time_step is the step the run took: the requested dem.time_step "
                                          "lengthened so that each record interval holds a whole number of "
                                          "steps and each drive period a whole number of records",
                        "stiffness_scale": case.dem.stiffness_scale,
                        "skin": case.dem.skin_length,
                        "restitution_mapping": case.dem.restitution_mapping, "fidelity": case.fidelity,
                        **({"auto": case.auto_fidelity} if case.auto_fidelity else {})},
        settle=dem.settle,
        resumed_from_checkpoint=dem.resumed,
        dem={"particles": sim.n, "steps": dem_steps, "sound_field_steps": sim.step_count - dem_steps,
             "neighbour_rebuilds": sim.rebuilds, "device": str(sim.device), "threads": sim.threads},
        closure_relative=float(energy.closure_relative),
        periods={"transient": dem.steadiness.transient_periods, "analysis": dem.steadiness.analysis_periods,
                 "steady": dem.steadiness.steady, "converged": dem.steadiness.converged},
    )
    write_json(manifest, out / "manifest.json")
    (out / CHECKPOINT_NAME).unlink(missing_ok=True)
    return Result(out, series, energy, manifest, acoustic=acoustic, thermal=None if heat is None else heat.thermal,
                  frames=frames, stages={"dem": dem, "sound": sound})


@contextlib.contextmanager
def _timed(stage: str, wall: dict, cpu: dict):
    """Wall and process time of one stage, into the manifest's wall_time and cpu_time."""
    t0, c0 = _time.perf_counter(), _time.process_time()
    yield
    wall[stage] = _time.perf_counter() - t0
    cpu[stage] = _time.process_time() - c0


def _write_heat_outputs(case, heat, out: Path):
    write_dataset(heat.thermal, out / "thermal.nc")
    if has_container_field(heat.thermal):
        write_container_vtu(heat.thermal, out / "container.vtu")
    if has_container_series(heat.thermal):
        write_container_series(heat.thermal, out / "container.pvd")
    atomic_write(out / "ir_outer_surface.png", lambda tmp: save_ir_png(
        heat.ir_image, tmp, f"{case.name}: outer surface after {case.thermal.duration:g} s"))


def heat_stage(case, dem, energy, progress, acoustic=None):
    """DEM window -> heat sources, links and hours of heat (coupling.stages.heat). The sources
    carry the window's input power less the sound ``acoustic`` (acoustic.nc) radiated over it."""
    from coupling.stages.heat import HeatWindow, run_heat

    w = dem.window.dataset()
    sound = 0.0
    if acoustic is not None:
        span = float(number(energy, "window_end") - number(energy, "window_start"))
        sound = float(acoustic.band_energy.sum()) / span if span > 0 else 0.0
    window = HeatWindow(positions=w.position.values, times=w.snapshot_time.values,
                        radius=dem.model.radius, particle_power=w.particle_power.values,
                        wall_power=w.wall_power.values, input_power=float(energy.input_power),
                        stiffness_scale=case.dem.stiffness_scale, acoustic_power=sound)
    return run_heat(case, window, progress=progress, element_size=case.thermal.element_size)


def sound_stage(case, dem, sound, energy, attrs, progress=None):
    """Analysis-window source records -> band energies by path (coupling.stages.sound)."""
    from coupling.stages.sound import acoustic_dataset

    sound.flush()
    window = float(number(energy, "window_end") - number(energy, "window_start"))
    calibration = None
    if case.acoustic.method == "field":
        from coupling.stages.sound_field import field_windows
        calibration = field_windows(case, dem.sim, progress=progress)
    return acoustic_dataset(case, sound, window, attrs, field=calibration)


def recorded_case_matches(stored: dict | None, case) -> bool:
    """Whether a manifest's recorded case is this case (``Case.identity``) on every key it
    recorded: keys the case gained since, at their defaults, do not make a finished run stale."""
    from coupling.case.model import identity_of

    def same(a, b):
        if isinstance(a, dict) and isinstance(b, dict):
            return all(k in b and same(v, b[k]) for k, v in a.items())
        return a == b
    if not isinstance(stored, dict):
        return False
    return same(identity_of(stored), case.identity())


def load_result(directory) -> Result:
    """Open the outputs of an earlier run: every Dataset whose file is in ``directory``
    (``acoustic``, ``thermal``, ``frames`` are None where their file is absent, and
    ``acoustic``, ``thermal`` also where the manifest's physics does not list them: such a
    file was left by an earlier run of another case into the same folder)."""
    d = Path(directory)
    manifest = json.loads((d / "manifest.json").read_text())
    physics = manifest.get("physics", ["acoustic", "thermal"])
    opened = {name: xr.load_dataset(d / f"{name}.nc")
              if (d / f"{name}.nc").exists() and (name == "frames" or name in physics) else None
              for name in ("acoustic", "thermal", "frames")}
    return Result(d, xr.load_dataset(d / "dem.nc"), xr.load_dataset(d / "energy.nc"), manifest, **opened)
