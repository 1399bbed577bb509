"""What a whole run costs before it starts, by stage: DEM, sound, heat and writing.

:func:`run_cost` adds to the DEM estimate of :func:`coupling.case.formulas.dem_cost` (a range:
a shaken, mostly flying bed to a dense one, plus the per-step floor) point estimates of the
other stages, each a law in what drives its cost with constants measured on two calibration
runs (below). All figures are CPU seconds on one core of the 2-core development machine: the
DEM is single-threaded, so that is its wall time on an idle core; the heat stage's sparse
solves and k-Wave's FFTs use both cores, so for them it is an upper bound on the wall time.
``bench/cost_estimate.py`` checks the estimate against runs it was not calibrated on and
writes the error into docs/cost_estimate.md.

- **Sound, analytic** (``acoustic.method = "analytic"``): a fixed part and a part per
  particle and analysis period (the collision records it reads).
- **Sound, field** (``"field"``): the analytic part plus k-Wave, cells × steps × windows at a
  cost per cell-step (coupling.case.formulas.field_size gives the grid and steps).
- **Wall calibration** (``acoustic.wall_field = "calibrate"``): its k-Wave run's cells × steps at
  a cost per cell-step of its own (the body's velocity and mirror operators on every step), added
  to the sound stage as the most it takes: the first run of a cup pays it, later runs read the
  cache.
- **Heat**: BDF2 steps (``thermal.duration / thermal.time_step``) at a cost per step of a fixed
  part (the container's FEM and the solver's set-up, which rule beds of up to a few thousand
  balls) and a part that grows as N² (the sparse factors' fill of the 3-D contact network).
- **Writing**: a fixed part and a part per particle (frames, records, the ParaView series).
"""

from __future__ import annotations

import math

from coupling.case.formulas import dem_cost, field_size

__all__ = ["run_cost", "SOUND_FIXED_S", "SOUND_S_PER_PARTICLE_PERIOD", "FIELD_S_PER_CELL_STEP",
           "HEAT_FIXED_S_PER_STEP", "HEAT_S_PER_STEP_17K", "HEAT_EXPONENT", "WRITE_FIXED_S", "WRITE_S_PER_PARTICLE"]

# Calibration, 2026-12-17 at 36cc4b1 on the development machine (CPU time of each stage, from
# the runs' manifests): the quickstart (2000 balls, fast, 10 + 10 periods, analytic sound, 2 h of
# heat at 10 s): sound 0.41 s, heat 4.65 s, write 1.52 s; state e (17,048 balls, fast, 1 + 2
# periods): sound 0.52 s, heat 44.3 s, write 8.91 s; the quickstart with field sound (1 + 1
# periods, one k-Wave window): sound 34.97 s, of which k-Wave 34.7 s after the analytic part,
# heat 5.44 s; the quickstart with 500 balls (2 + 2 periods): heat 5.73 s. The fixed part of the
# heat law was added after the first check (bench/cost_estimate.py) showed a 10-ball bed's heat
# stage costing what the 2000-ball one does; the 500-ball run, not a checked scene, set it.
SOUND_FIXED_S = 0.25
SOUND_S_PER_PARTICLE_PERIOD = 7.8e-6
FIELD_S_PER_CELL_STEP = 2.2e-7   # 34.7 s of k-Wave over 68³ cells × 509 steps
# The wall calibration of the paper's cup (docs/wall_radiation.md): 77.8 s over 60³ cells × 560
# steps on the loaded machine; that page's single-forcing runs of the same body took 2.4-3.7e-7
# s per cell-step. The calibration's own figure, the most:
WALL_FIELD_S_PER_CELL_STEP = 6.4e-7
# Heat: the quickstart and its 500-ball variant (2 + 2 periods) took 4.65, 5.44 (the field run)
# and 5.73 s, the same within the machine's scatter, so below a few thousand balls the fixed
# part rules: their mean, 5.27 s over 720 steps. State e's 44.3 s leaves 39.0 s for its 17,048
# balls; with the N part within that scatter at 2000 balls it grows at least as N^2.
HEAT_FIXED_S_PER_STEP = 7.3e-3
HEAT_S_PER_STEP_17K = 0.0542
HEAT_EXPONENT = 2.0
WRITE_FIXED_S = 0.54
WRITE_S_PER_PARTICLE = 4.9e-4


def wall_field_cell_steps(case) -> int:
    """Cells times steps of the k-Wave wall calibration (coupling.stages.sound_wall_field)."""
    from coupling.stages.sound_wall_field import calibration_grid

    _, grid, _ = calibration_grid(case)
    return grid.n**3 * grid.nt


def run_cost(case) -> dict:
    """CPU seconds by stage (``dem`` as the (shaken, dense) pair, the others as one number),
    and the whole run's range ``total`` (for "auto" windows, at their caps: the most they can take)."""
    dem = dem_cost(case)
    n = case.particles.count
    stages = {}
    if "acoustic" in case.physics:
        periods = case.drive.analysis_range[1]
        s = SOUND_FIXED_S + SOUND_S_PER_PARTICLE_PERIOD * n * periods
        if case.acoustic.method == "field":
            cells, steps = field_size(case)
            s += FIELD_S_PER_CELL_STEP * cells**3 * steps * case.acoustic.field_windows
        if case.acoustic.wall_field == "calibrate":
            # the k-Wave wall calibration, paid by the first run of a cup (then cached): the most
            s += WALL_FIELD_S_PER_CELL_STEP * wall_field_cell_steps(case)
        stages["sound"] = s
    if "thermal" in case.physics:
        t = case.thermal
        stages["heat"] = math.ceil(t.duration / t.time_step) * (
            HEAT_FIXED_S_PER_STEP + HEAT_S_PER_STEP_17K * (n / 17048.0) ** HEAT_EXPONENT)
    stages["write"] = WRITE_FIXED_S + WRITE_S_PER_PARTICLE * n
    rest = sum(stages.values())
    shaken, dense = dem["estimated_seconds_shaken"], dem["estimated_seconds"]
    return {"dem": (shaken, dense), **stages,
            "total": (shaken + rest, dense + rest)}
