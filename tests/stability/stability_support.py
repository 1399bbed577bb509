"""Shared pieces of the stability tests: a tiny case and the audit of outputs.

Every run here is a bed of tens of balls for a few drive periods at the fast preset, so the
whole directory stays near a minute on two cores. docs/stability.md has the same extremes
on larger beds (bench/stability.py).

Closure tolerances. The ledger's residual is the integrator's quadrature error, which grows
with the step a little faster than second order: on the 60-ball bed below (fast preset,
contacts softened 100x) closure_relative is 1.3e-4 at 0.2 t_R, 2.4e-3 at 0.5 t_R and 1.1e-2
at 1 t_R, and over the extremes tested here at 0.5 t_R it stays within 5e-5 .. 3.5e-3.
CLOSURE_AT_HALF = 5e-3 is twice the base bed's value at the fast preset's 0.5 t_R (room for
another seed or machine, small enough to catch a broken ledger, which is off by >= 1e-2),
and a run at another step gets CLOSURE_AT_HALF (dt / 0.5 t_R)².

No NaN. A diverged run never writes NaN: it stops (InstabilityError, exit 3) and keeps only
the finite samples. What remains non-finite in the outputs of a healthy run is a value that
is undefined by its definition, each listed in :data:`UNDEFINED` with the reason, and
:func:`audit` allows exactly those (and only where they are undefined).
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

from coupling.analysis.intervals import MIN_BATCHES
from coupling.output.cf import number

CLOSURE_AT_HALF = 5e-3


def closure_tolerance(fraction: float) -> float:
    return CLOSURE_AT_HALF * (fraction / 0.5) ** 2


BASE = {
    "case": {"name": "base", "seed": 3, "physics": ["dem"], "fidelity": "fast"},
    "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 60},
    "container": {"material": "pmma", "inner_diameter": 14.0e-3, "inner_height": 12.0e-3,
                  "wall_thickness": 3.0e-3, "lid": True},
    "drive": {"frequency": 100.0, "gamma": 3.0, "transient_periods": 1, "analysis_periods": 2},
    "dem": {"settle_time": 0.1},
}


def tiny_case(name: str, **sections) -> dict:
    """BASE with some sections updated key by key, e.g. tiny_case("x", drive={"gamma": 10.0})."""
    c = copy.deepcopy(BASE)
    c["case"]["name"] = name
    for section, values in sections.items():
        c.setdefault(section, {}).update(values)
    return c


def same_restitution(e: float) -> dict:
    return {"steel_304/steel_304": {"restitution": e}, "steel_304/pmma": {"restitution": e}}


# ------------------------------------------------------------------------------------------
# the audit
# ------------------------------------------------------------------------------------------

UNDEFINED = {
    "dem.nc:bed_force_mean": "the record-interval mean force has no interval before the first sample",
    "energy.nc:share": "every share of a window without a distribution (share_reason: not steady, "
                       "or no input work), and the acoustic row where acoustics did not run",
    "energy.nc:share_half_width": "as share, and where the window has fewer than MIN_BATCHES blocks",
    "energy.nc:collision_share": "as share",
    "energy.nc:collision_share_half_width": "as share_half_width",
    "energy.nc:spring_release_share": "as share",
    "acoustic.nc:third_octave_power": "one-third-octave bands narrower than the spectrum's bins, or "
                                      "beyond its top (third_octave_resolved = 0)",
    "acoustic.nc:third_octave_level": "as third_octave_power, and -inf for a band of zero power",
    "acoustic.nc:third_octave_level_a": "as third_octave_level",
    "energy.nc:input_power_half_width": "a window of fewer than MIN_BATCHES response blocks",
    "energy.nc:dissipation_power_half_width": "a window of fewer than MIN_BATCHES response blocks",
    "energy.nc:paper_acoustic_ratio": "Q_A / Q where acoustics did not run, or Q = 0",
    "energy.nc:paper_thermal_ratio": "Q_H / Q where the heat stage did not run, or Q = 0",
    "thermal.nc:ir_bed_top": "pixels of the bed-top view under which there is no particle",
    # only when the container never does work on the bed (no_work=True)
    "energy.nc:closure_relative": "residual / input work with no input work",
    "energy.nc:closure_relative_throughput": "residual / work moved with no work moved",
    "energy.nc:alpha_h_paper": "heat share of no input energy",
    "energy.nc:alpha_h_budget": "heat share of no input energy",
    "energy.nc:thermal_share": "heat stored over no heat generated (no sources without input power)",
    "energy.nc:heat_source_scale": "no input power to scale the window's heat booking to",
    "thermal.nc:source_scale": "no input power to scale the window's heat booking to",
    "energy.nc:eq15_relative_to_ledger": "eq. 15 against a ledger input power of 0",
    "acoustic.nc:sound_power_level": "dB of zero power is -inf",
    "acoustic.nc:sound_power_level_band": "dB of zero power is -inf",
    "acoustic.nc:level_1m": "dB of zero power is -inf",
    "acoustic.nc:level_near_10mm": "dB of zero power is -inf",
    "acoustic.nc:sound_power_level_a": "dB of zero power is -inf",
    "acoustic.nc:sound_power_level_a_total": "dB of zero power is -inf",
    "acoustic.nc:radiated_to_generated": "radiated over generated sound where nothing was generated",
    "energy.nc:acoustic_radiated_share": "sound over no input work",
    "energy.nc:acoustic_generated_share": "sound over no input work",
    "energy.nc:acoustic_generated_interior_share": "sound over no input work",
    "energy.nc:acoustic_absorbed_share": "sound over no input work",
    # the vibration-state measures (coupling.analysis.states), undefined for some scenes in any run
    "energy.nc:state_shaking_strength": "S = (A ω)² / (g d) without gravity",
    "energy.nc:state_flight_fraction": "a fraction of the bed's weight without gravity",
    "energy.nc:state_enduring_coordination": "pairs per particle with fewer than two particles",
    "energy.nc:state_geometric_coordination": "as state_enduring_coordination",
    "energy.nc:state_top_enduring_coordination": "as state_enduring_coordination",
    "energy.nc:state_rest_coordination": "as state_enduring_coordination",
    "energy.nc:state_enduring_ratio": "as state_enduring_coordination, or over a bed at rest without contacts",
    "energy.nc:state_ke_top_ratio": "the top layer's share of a kinetic energy of zero",
    "acoustic.nc:wall_force_level": "the narrow-band level of a wall no ball touched (its rms force is 0): "
                                    "NaN, as the variable's comment says",
    "acoustic.nc:narrowband_power_level": "the level of a bin that radiates nothing (the DC bin, a wall no ball "
                                          "touched): NaN, as the variable's comment says",
    "acoustic.nc:narrowband_power_level_total": "as narrowband_power_level (the DC bin)",
}
_SHARES = ("share", "share_half_width", "collision_share", "collision_share_half_width", "spring_release_share")
_ALWAYS = ("bed_force_mean", "ir_bed_top", "input_power_half_width", "dissipation_power_half_width",
           "paper_acoustic_ratio", "paper_thermal_ratio", "third_octave_power", "third_octave_level",
           "third_octave_level_a", "state_shaking_strength", "state_flight_fraction",
           "state_enduring_coordination", "state_geometric_coordination", "state_top_enduring_coordination",
           "state_rest_coordination", "state_enduring_ratio", "wall_force_level", "narrowband_power_level",
           "narrowband_power_level_total") + _SHARES
_NO_WORK_ONLY = {k for k in UNDEFINED if k.split(":")[1] not in _ALWAYS}


def _allowed(file: str, name: str, ds: xr.Dataset, physics, no_work: bool) -> np.ndarray | bool:
    """Where variable ``name`` of ``file`` may be non-finite (a mask, or True/False)."""
    key = f"{file}:{name}"
    if key in _NO_WORK_ONLY:
        if not no_work:
            return False
        # levels of zero power are -inf, a ratio of zero sounds NaN
        return np.isneginf(ds[name].values) if file == "acoustic.nc" and name != "radiated_to_generated" else True
    if key == "dem.nc:bed_force_mean":
        mask = np.zeros(ds[name].shape, bool)
        if ds[name].dims[0] == "time":
            mask[0, ...] = True
        return mask
    name_only = key.split(":")[1]
    if file == "energy.nc" and name_only in _SHARES:
        if ds.attrs.get("share_reason", ""):
            return True  # no distribution: share_reason says why
        mask = np.zeros(ds[name].shape, bool)
        if name_only in ("share", "share_half_width") and "acoustic" not in physics:
            mask[list(ds.form.values).index("acoustic")] = True
        if name_only.endswith("_half_width"):
            mask[...] |= int(number(ds, "response_blocks", 0)) < MIN_BATCHES
        return mask
    if key in ("energy.nc:input_power_half_width", "energy.nc:dissipation_power_half_width"):
        return int(number(ds, "response_blocks", 0)) < MIN_BATCHES
    if key == "energy.nc:paper_acoustic_ratio":
        return "acoustic" not in physics or no_work
    if key == "energy.nc:paper_thermal_ratio":
        return "thermal" not in physics or no_work
    if file == "energy.nc" and name_only.startswith("state_") and name_only in _ALWAYS:
        return True  # a state measure its scene leaves undefined (UNDEFINED says which)
    if key == "thermal.nc:ir_bed_top":
        return True  # the finite pixels are checked against the particle temperatures
    if key == "acoustic.nc:wall_force_level":
        untouched = np.asarray(ds.wall_force_rms.values) == 0
        return np.isnan(ds[name].values) & untouched[:, None]
    if file == "acoustic.nc" and name_only.startswith("narrowband_power_level"):
        power = ds[name.replace("_level", "")].values  # narrowband_power(_total), W per bin
        return np.isnan(ds[name].values) & (power == 0)
    if file == "acoustic.nc" and name_only.startswith("third_octave_"):
        unresolved = ds.third_octave_resolved.values == 0
        return unresolved | (no_work & ~np.isfinite(ds[name].values)) if name_only != "third_octave_power" \
            else np.broadcast_to(unresolved, ds[name].shape)
    return False


def audit(directory, physics=("dem",), *, no_work: bool = False) -> list[str]:
    """Problems with the outputs in ``directory``: every float variable and float attribute
    of every .nc file must be finite except where :data:`UNDEFINED` says it is undefined,
    and manifest.json must be strict JSON (no NaN / Infinity)."""
    directory = Path(directory)
    problems = []
    files = sorted(directory.glob("*.nc"))
    if not files:
        problems.append(f"no .nc files in {directory}")
    for path in files:
        ds = xr.load_dataset(path)
        for name, var in ds.variables.items():
            if var.dtype.kind not in "fc":
                continue
            bad = ~np.isfinite(var.values)
            if bad.any():
                bad &= ~np.asarray(_allowed(path.name, name, ds, physics, no_work), dtype=bool)
            if bad.any():
                problems.append(f"{path.name}: {name} has {int(bad.sum())} non-finite value(s)")
        holders = [("", ds.attrs)] + [(f"{n}.", ds[n].attrs) for n in ds.variables]
        for prefix, attrs in holders:
            for k, v in attrs.items():
                if isinstance(v, (float, np.floating)) and not math.isfinite(v):
                    if not (no_work and f"{path.name}:@{prefix}{k}" in _NO_WORK_ONLY):
                        problems.append(f"{path.name}: attribute {prefix}{k} = {v}")
        if "ir_bed_top" in ds:
            img = ds.ir_bed_top.values
            seen = img[np.isfinite(img)]
            t = ds.particle_temperature_final.values
            if seen.size == 0:
                problems.append("thermal.nc: ir_bed_top sees no particle at all")
            elif seen.min() < t.min() - 1e-9 or seen.max() > t.max() + 1e-9:
                problems.append("thermal.nc: ir_bed_top shows temperatures no particle has")
    manifest = directory / "manifest.json"
    if manifest.exists():
        def reject(token):
            raise ValueError(f"manifest.json holds {token}")
        try:
            json.loads(manifest.read_text(), parse_constant=reject)
        except ValueError as exc:
            problems.append(str(exc))
    return problems


def burst_run(cfl):
    """A 20 kHz monopole burst on a 32³ grid at Courant number ``cfl``: the grid, the field, the
    peak |p| after every step and the analytic radiated energy (J)."""
    import numpy as np
    from acoustic import field as F

    g = F.grid_for(80e3, n=32, ppw=3, cfl=cfl, duration=400e-6)
    t = np.arange(g.nt) * g.dt
    q = 1e-6 * np.exp(-((t - 100e-6) / 25e-6) ** 2) * np.sin(2 * np.pi * 20e3 * (t - 100e-6))
    peak = []
    res = F.run_field(g, [F.PointMonopole((g.center,) * 3, q)],
                      on_step=lambda sim, n: peak.append(float(np.abs(np.asarray(sim.p)).max())))
    _, bins = F.monopole_energy_spectrum(q, g.dt)
    return g, res, np.array(peak), float(bins.sum())
