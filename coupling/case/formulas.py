"""The physics a case is checked with: contact durations, step plans, cost and memory.

- :func:`hertz_contact_time`: elastic Hertz duration of a head-on impact of two equal spheres,
  t_c = 2.868 (m*²/(R* E*² v))^(1/5). acoustic.sources.hertz_impact computes the same duration
  as 2.9432 δ_max / v (the exact prefactor, 7e-5 above 2.868); this one stays because its
  E*² overflows for the unphysical moduli that resolve must refuse (E = 1e300 Pa), where
  hertz_impact returns a finite, tiny t_c. The Rayleigh time is :func:`dem.model.rayleigh_time`.
- :func:`min_steps_per_contact`: steps a contact needs for a rebound within ~5 % of e.
- :func:`run_time_step`, :func:`workable_record_rate`: the step a run takes once a whole number
  of steps fits each record interval (coupling.stages.dem.step_plan), and a record rate that fits.
- :func:`dem_cost`, :func:`run_memory`: what ``Case.cost_estimate`` and ``Case.memory_estimate``
  return, from the throughput and per-item sizes below.
"""

from __future__ import annotations

import math

from coupling.case.materials import case_air

__all__ = ["CONTACT_SPEED", "MIN_STEPS_PER_CONTACT", "ASSUMED_PARTICLE_STEPS_PER_S", "SHAKEN_PARTICLE_STEPS_PER_S", "STEP_FLOOR_S",
           "MEMORY_CAP_BYTES", "RECORD_SAMPLES_PER_PERIOD", "MIN_SAMPLES_PER_PERIOD", "MIN_STEPS_PER_DRIVE_PERIOD",
           "SOUND_SPEED_AIR", "hertz_contact_time", "min_steps_per_contact", "run_time_step", "workable_record_rate",
           "sphere_volume", "ceil_steps", "dem_cost", "run_memory", "sound_sample_every", "sound_step", "field_size"]

# Soft time-step bound (a warning): the realised restitution of an impact depends only on e and
# the number of steps the contact lasts, t_c / dt (measured: a 3 m/s impact of real-stiffness
# 2 mm steel and a 0.3 m/s one of contacts softened 100x give the same errors at the same
# t_c / dt). So the soft bound is a step count for a particle–particle impact at CONTACT_SPEED:
# below MIN_STEPS_PER_CONTACT(e) the rebound is more than ~5 % off the requested e. The dashpot's
# explicit update is what fails first, so a lower e needs more steps. Points (e, steps), each
# between the largest measured step count that failed and the smallest that passed (both in
# docs/stability.md), interpolated linearly and held beyond the ends.
CONTACT_SPEED = 1.0   # m/s, a hard impact in a vibrated bed (2 A ω at 20 Hz, Γ 6 is 0.9 m/s)
MIN_STEPS_PER_CONTACT = ((0.05, 44.0), (0.1, 27.0), (0.3, 16.0), (0.5, 11.0), (0.7, 7.0), (0.92, 4.1),
                         (0.99, 3.5))
HERTZ_TIME_PREFACTOR = 2.868  # t_c = 2.868 (m*²/(R* E*² v))^(1/5) (docs/physics.md §1)
RECORD_SAMPLES_PER_PERIOD = 50      # default dem.record_rate = 50 f
MIN_STEPS_PER_DRIVE_PERIOD = 20     # a drive period must span at least this many DEM steps
# The impedance analysis needs the drive frequency below the Nyquist frequency of the
# records: with 2 samples per period it sits on it and the run fails after the DEM.
MIN_SAMPLES_PER_PERIOD = 3

# DEM throughput used by Case.cost_estimate(), one core of the 2-core development machine
# (bench/dem_throughput.py, docs/performance_dem.md, 2026-12-12): 1.5e6-2.0e6 particle-steps/s
# for a dense resting 17k lattice, the slowest scene, and 1.3e7 for the shaken 17k bed at
# 100 Hz, Γ 6. The estimate takes the dense figure (an upper bound on the time) and also gives
# the shaken-bed one (a lower bound).
ASSUMED_PARTICLE_STEPS_PER_S = 2e6
SHAKEN_PARTICLE_STEPS_PER_S = 1.3e7
# The per-step floor: what a step costs beyond its particles (launch and Python overhead),
# which rules small beds. docs/performance_overhead.md (bench/dem_overhead.py, 2026-12-17):
# 6.0, 9.9 and 15.9 µs per plain step at 1, 10 and 100 balls after the fused kernel; the
# estimate adds the largest per step of the drive and the settle.
STEP_FLOOR_S = 16e-6
# Estimated memory of a run (Case.memory_estimate) must stay below this: a third of a 48 GB
# workstation, and 100x the paper's 17k bed with sound (about 0.3 GB).
MEMORY_CAP_BYTES = 16 * 2**30
# Bytes the run holds, counted from the arrays of dem.simulation, the recorders of
# coupling.stages.dem and coupling.stages.sound, and acoustic.stream, rounded up:
MEMORY_PER_PARTICLE = 8192          # device state ~1.2 kB, ~7 pair slots of ~240 B, samples, frames
MEMORY_PER_GRID_CELL = 8            # the neighbour grid's cell start and end
MEMORY_PER_RECORD = 2048            # one row of the dem.nc series (a dict of small arrays)
MEMORY_PER_SOUND_VALUE = 36         # per particle and segment sample: float32 xyz + its FFT
MEMORY_PER_FIELD_CELL = 80          # k-Wave's ~12 float32 fields and FFT workspace
MODAL_NARROWBAND_BYTES = 96 * 2**20  # the modal narrow band's blocks of bins and their temporaries
SOUND_SPEED_AIR = 343.2             # m/s, acoustic.sources.AIR
SOUND_CFL = 0.3                     # coupling.stages.sound.CFL
FIELD_MARGIN = 3                    # coupling.stages.sound_field.MARGIN


def hertz_contact_time(radius: float, density: float, youngs_modulus: float, poisson_ratio: float,
                       speed: float = CONTACT_SPEED) -> float:
    """Elastic Hertz duration of a head-on impact of two equal spheres at relative speed v, s."""
    m_eff = 0.5 * density * 4.0 / 3.0 * math.pi * radius**3
    e_eff = youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))
    return HERTZ_TIME_PREFACTOR * (m_eff**2 / (0.5 * radius * e_eff**2 * speed)) ** 0.2


def min_steps_per_contact(restitution: float) -> float:
    """Steps a particle–particle contact needs for a rebound within ~5 % of restitution e
    (:data:`MIN_STEPS_PER_CONTACT`)."""
    pts = MIN_STEPS_PER_CONTACT
    if restitution <= pts[0][0]:
        return pts[0][1]
    for (e0, n0), (e1, n1) in zip(pts, pts[1:]):
        if restitution <= e1:
            return n0 + (n1 - n0) * (restitution - e0) / (e1 - e0)
    return pts[-1][1]


def run_time_step(frequency: float, record_rate: float, time_step: float) -> tuple[float, int, int]:
    """The step a run takes, its records per drive period and DEM steps per record, as
    coupling.stages.dem.step_plan sets them: round(record_rate / f) records per period, each a whole
    number of steps no shorter than ``time_step`` (so the run's step is never shorter)."""
    period = 1.0 / frequency
    samples = max(1, int(round(record_rate * period)))
    every = max(1, int(math.floor(period / (samples * time_step))))
    return period / (samples * every), samples, every


def workable_record_rate(frequency: float, time_step: float, max_step: float):
    """The highest record rate (a whole number of records per period, ≤ 50) whose run step is
    ≤ max_step with ≥ MIN_STEPS_PER_DRIVE_PERIOD steps per period, or None."""
    for n in range(RECORD_SAMPLES_PER_PERIOD, MIN_SAMPLES_PER_PERIOD - 1, -1):
        rate = n * frequency
        if rate * time_step > 1.0:
            continue
        step, samples, every = run_time_step(frequency, rate, time_step)
        if step <= max_step and samples * every >= MIN_STEPS_PER_DRIVE_PERIOD:
            return rate
    return None


def sphere_volume(diameter: float) -> float:
    return math.pi / 6.0 * diameter * diameter * diameter


def ceil_steps(x: float):
    """ceil(x), and inf beyond 1e18 steps: no run ends (and an exact int of 300 digits would
    not divide into a float)."""
    return math.ceil(x) if x <= 1e18 else math.inf


def dem_cost(case) -> dict:
    """Rough DEM cost: steps, particle-steps, and seconds at an *assumed* throughput plus the
    per-step floor (STEP_FLOOR_S per step, which rules beds of a few hundred balls or fewer)."""
    dt = case.dem.time_step
    # "auto" periods: the most they can take (their caps); "fewest" the least
    drive_steps = ceil_steps(case.drive.total_periods / case.drive.frequency / dt)
    fewest_steps = ceil_steps(case.drive.fewest_periods / case.drive.frequency / dt)
    # dem.packing settles at 0.2 t_R: first 100x softened (t_R 10x longer) for up to
    # settle_time, then at the run's stiffness for up to max(0.02, 0.2 settle_time);
    # an upper bound, and zero when the bed is cached or read from a packing file
    t_r = case.dem.rayleigh_time
    settle_steps = 0 if case.particles.packing is not None else (
        ceil_steps(case.dem.settle_time / (2.0 * t_r)) + ceil_steps(max(0.02, 0.2 * case.dem.settle_time) / (0.2 * t_r)))
    if case.particles.packing is None and case.dem.compaction == "taps":
        # dem.packing.compact: the taps (50 Hz cycles at 0.5 t_R of 100x softer contacts, t_R 10x
        # longer), then a second settle whose stiff phase may take the whole settle_time
        settle_steps += (ceil_steps(case.dem.compaction_taps / 50.0 / (5.0 * t_r))
                         + ceil_steps(case.dem.settle_time / (2.0 * t_r)) + ceil_steps(case.dem.settle_time / (0.2 * t_r)))
    n_steps = drive_steps + settle_steps
    particle_steps = n_steps * case.particles.count
    fewest_particle_steps = (fewest_steps + settle_steps) * case.particles.count
    return {
        "fewest_drive_steps": fewest_steps,
        "fewest_particle_steps": fewest_particle_steps,
        "fewest_estimated_seconds_shaken": fewest_particle_steps / SHAKEN_PARTICLE_STEPS_PER_S
        + (fewest_steps + settle_steps) * STEP_FLOOR_S,
        "n_steps": n_steps,
        "settle_steps": settle_steps,
        "drive_steps": drive_steps,
        "particle_steps": particle_steps,
        "estimated_seconds": particle_steps / ASSUMED_PARTICLE_STEPS_PER_S + n_steps * STEP_FLOOR_S,
        "assumed_particle_steps_per_s": ASSUMED_PARTICLE_STEPS_PER_S,
        "estimated_seconds_shaken": particle_steps / SHAKEN_PARTICLE_STEPS_PER_S + n_steps * STEP_FLOOR_S,
        "step_floor_s": STEP_FLOOR_S,
    }


def run_memory(case) -> dict:
    """Rough peak memory of the run in bytes, by part (the MEMORY_PER_* constants): the
    particles (device state, pair list, samples, frames), the neighbour grid, the dem.nc
    records and, with acoustic, the sound stage's segment of forces and the k-Wave grid."""
    p, c, d, dem, a = case.particles, case.container, case.drive, case.dem, case.acoustic
    h = p.diameter * (1.0 + dem.skin)  # cell edge (dem.simulation); the mean diameter over-counts cells
    nxy = math.ceil((2.0 * c.inner_radius + 2.0 * h) / h)
    nz = math.ceil((c.inner_height + 2.0 * h) / h)
    _, samples, _ = run_time_step(d.frequency, dem.record_rate, dem.time_step)
    parts = {
        "particles": p.count * MEMORY_PER_PARTICLE,
        "neighbour grid": nxy * nxy * nz * MEMORY_PER_GRID_CELL,
        "records": (d.analysis_range[1] * samples + 1) * MEMORY_PER_RECORD,
    }
    if "acoustic" in case.physics:
        dt = sound_step(case)
        parts["sound"] = p.count * max(8, round(a.segment / dt)) * MEMORY_PER_SOUND_VALUE
        # the whole window's total force per wall (coupling.stages.sound_narrowband): 3 float64 a
        # force sample, held twice while its buffer doubles, and its transform at the end (3
        # complex128 a bin, half as many bins as samples); force samples are dt / s^(2/5) apart.
        # The modal model's narrow-band power takes its bins in blocks of MODAL_BLOCK_BYTES
        # (coupling.stages.sound_narrowband_power; 86 MB traced at the 64 MiB default)
        if d.frequency > 0:
            window = d.analysis_range[1] / d.frequency
            parts["sound narrow band"] = (2 * 24 + 24) * math.ceil(window * dem.stiffness_scale ** 0.4 / dt)
            if a.wall_model == "modal":
                parts["sound narrow band"] += MODAL_NARROWBAND_BYTES
        if a.method == "field":  # coupling.stages.sound_field.field_grid and acoustic.stream's surface record
            n, nt = field_size(case)
            parts["sound field"] = n**3 * MEMORY_PER_FIELD_CELL + 48 * nt * n * n
    return {"parts": parts, "total": sum(parts.values()), "cap": MEMORY_CAP_BYTES}


def sound_sample_every(case, base_step: float, sound_speed: float) -> int:
    """DEM steps between sound samples, ``base_step`` the real-clock length of one (s): as many
    as fit in the half period of acoustic.f_max and, for the field method, in the k-Wave CFL
    step of the grid in air of ``sound_speed`` (m/s), so a field window steps once per sample."""
    a = case.acoustic
    target = 0.5 / a.f_max
    if a.method == "field":
        target = min(target, SOUND_CFL * a.grid_spacing / sound_speed)
    return max(1, math.floor(target / base_step + 1e-9))


def sound_step(case) -> float:
    """The sound stage's sample step (coupling.stages.sound.sample_plan) before the run: on the
    DEM record plan's step, scaled back to real contact times."""
    step, _, _ = run_time_step(case.drive.frequency, case.dem.record_rate, case.dem.time_step)
    base = step * case.dem.stiffness_scale ** 0.4
    return sound_sample_every(case, base, case_air(case).acoustic.c) * base


def field_size(case) -> tuple[int, int]:
    """Cells per edge and steps of one k-Wave window (coupling.stages.sound_field.field_grid):
    the container's outer box, the margin and the PML, and the window plus the time sound
    takes to cross 0.9 of the grid."""
    a, c = case.acoustic, case.container
    dt = sound_step(case)
    half = max(c.inner_radius + c.wall_thickness, 0.5 * c.inner_height + c.wall_thickness)
    n = 2 * (a.pml_size + FIELD_MARGIN + math.ceil(half / a.grid_spacing) + 2)
    crossing = 0.9 * n * a.grid_spacing / (case_air(case).acoustic.c * dt)
    nt = max(8, round(a.field_window / dt)) + math.ceil(crossing) + 8
    return n, nt
