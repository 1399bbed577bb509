"""The numbers each NetCDF file carries as scalar variables: their names, units and long names.

Keyed by the name the number has where it is computed (the stage's attribute dictionaries,
HeatResult.attrs included, which keep those names); coupling.output.cf.scalar_variables and
move_numbers turn them into variables. Units are UDUNITS-2 strings; counts and ratios are "1".
"""

from dataclasses import replace

from coupling.output.cf import Number

_OUTER_FACES = ("outer_side", "outer_top", "outer_bottom", "ambient")

# thermal.nc (coupling.stages.heat); energy.nc carries the same numbers prefixed "heat_"
THERMAL = {
    "ambient_temperature": Number("K", "room temperature of the heat run", standard_name="air_temperature"),
    "duration": Number("s", "simulated shaking time of the heat run"),
    "time_step": Number("s", "heat-model time step"),
    "stiffness_scale": Number("1", "DEM stiffness softening factor E_sim / E of the window the links come from"),
    "gap_cutoff": Number("1", "surface gap, in particle radii, below which a pair is linked"),
    "snapshots": Number("1", "DEM window snapshots the links are averaged over"),
    "window_span_s": Number("s", "time the DEM window snapshots span", "window_span"),
    "particles": Number("1", "particles in the heat network"),
    "pair_links": Number("1", "particle-particle conduction links"),
    "wall_contact_links": Number("1", "particle-wall conduction links"),
    "mixing_links": Number("1", "mixing links (heat carried by self-diffusion)"),
    "air_links": Number("1", "particles linked to the interior air"),
    "air_node": Number("1", "whether the model has an interior air node (closed lid)", flag="no_air_node air_node"),
    "self_diffusion_m2_s": Number("m2 s-1", "particle self-diffusion coefficient of the DEM window",
                                  "self_diffusion"),
    "self_diffusion_cap_m2_s": Number("m2 s-1", "largest self-diffusion coefficient the bed's spread allows",
                                      "self_diffusion_cap"),
    "self_diffusion_used_m2_s": Number("m2 s-1", "self-diffusion coefficient of the mixing links",
                                       "self_diffusion_used"),
    "mixing_conductivity_W_mK": Number("W m-1 K-1", "bed conductivity the mixing links amount to",
                                       "mixing_conductivity"),
    "mean_coordination": Number("1", "mean number of conduction links per particle"),
    "mean_contact_coordination": Number("1", "mean number of touching neighbours per particle"),
    "bed_heat_capacity_J_K": Number("J K-1", "heat capacity of the bed", "bed_heat_capacity"),
    "container_heat_capacity_J_K": Number("J K-1", "heat capacity of the container", "container_heat_capacity"),
    "container_dofs": Number("1", "degrees of freedom of the container's finite-element model"),
    "unknowns": Number("1", "unknowns of the heat model"),
    "factorizations": Number("1", "matrix factorisations of the heat run"),
    "heat_budget_relative_residual": Number("1", "heat budget residual over the heat generated"),
    "solver_relative_residual": Number("1", "relative residual of the last linear solve"),
    "input_power_W": Number("W", "input power of the DEM window", "input_power"),
    "source_power_W": Number("W", "heat rate of the sources", "source_power"),
    "acoustic_power_W": Number("W", "sound power the sources leave out (radiated to the room)", "acoustic_power"),
    "booked_power_W": Number("W", "heat rate the DEM window booked to the bodies", "booked_power"),
    "source_scale": Number("1", "source scale: source power over booked power"),
    "thermal_time_constant_s": Number("s", "thermal time constant of the damper at the end of the heat run",
                                      "thermal_time_constant"),
    "heat_capacity_total_J_K": Number("J K-1", "heat capacity of the whole model", "heat_capacity_total"),
    "outer_conductance_W_K": Number("W K-1", "conductance to the surroundings at the end of the heat run",
                                    "outer_conductance"),
    **{f"outer_conductance_{k}_W_K": Number("W K-1", f"conductance to the surroundings through {k.replace('_', ' ')}",
                                            f"outer_conductance_{k}") for k in _OUTER_FACES},
    "contact_conductance_W_m2K": Number("W m-2 K-1", "contact conductance between the cup's bottom and the shaker",
                                        "contact_conductance"),
    "shaker_temperature_K": Number("K", "shaker table temperature", "shaker_temperature"),
    "air_capacity_J_K": Number("J K-1", "heat capacity of the interior air", "air_capacity"),
    "air_volume_m3": Number("m3", "volume of the interior air", "air_volume"),
    "air_h_inner_W_m2K": Number("W m-2 K-1", "heat-transfer coefficient of the interior air to the inner faces",
                                "air_h_inner"),
    "air_wetted_area_m2": Number("m2", "inner face area the interior air touches", "air_wetted_area"),
    "bed_surface_m": Number("m", "height of the bed surface above the inner bottom", "bed_surface"),
    "head_space_m": Number("m", "height of the head space between the bed surface and the lid", "head_space"),
    "head_space_rayleigh_per_K": Number("K-1", "Rayleigh number of the head space per kelvin of temperature "
                                               "difference", "head_space_rayleigh_per_kelvin"),
    # wall times of the heat stage (HeatResult.attrs only, so energy.nc only)
    **{f"time_{k}_s": Number("s", f"wall time of the heat stage: {k}", f"time_{k}")
       for k in ("links", "container", "setup", "solve", "outputs", "total")},
}



def _in_energy(table: dict) -> dict:
    """THERMAL as energy.nc has it: the attributes prefixed "heat_" (coupling.analysis.energy.with_heat),
    the variables too (not twice); the two numbers energy.nc already holds keep its names (an equal
    value is checked when they are moved)."""
    same = {"input_power_W": "input_power", "thermal_time_constant_s": "thermal_time_constant"}
    out = {}
    for key, spec in table.items():
        name = spec.name or key
        out["heat_" + key] = replace(spec, name=same.get(key, name if name.startswith("heat_") else "heat_" + name))
    return out


THERMAL_IN_ENERGY = _in_energy(THERMAL)

# energy.nc (coupling.analysis: energy, vibration, states, blocks)
ENERGY = {
    "window_start": Number("s", "time of the first sample of the analysis window"),
    "window_end": Number("s", "time of the last sample of the analysis window"),
    "impedance_response_period_multiple": Number("1", "response period, in drive periods, of the impedance head's "
                                                      "Fourier coefficients"),
    "impedance_response_periodic": Number("1", "whether the response repeats over the window",
                                          flag="not_periodic periodic"),
    "eq15_relative_to_ledger": Number("1", "(input_power_eq15 - input_power) / input_power: the impedance head "
                                           "against the exact per-step work"),
    "container_mass": Number("kg", "rigid-body container mass of the virtual impedance head"),
    "state_flight_fraction": Number("1", "fraction of the window in which the walls carry under 10 % of the bed's "
                                         "weight: its centre of mass falls freely (vibration-state measure)"),
    "state_temperature_ratio": Number("1", "granular temperature over (A omega)^2 (vibration-state reference)"),
    "state_granular_temperature": Number("m2 s-2", "mean granular temperature of the window (vibration-state "
                                                   "reference)"),
    "state_lift": Number("1", "peak-to-peak lift of the bed's centre of mass over the container, in particle "
                              "diameters (vibration-state measure)"),
    "state_coordination": Number("1", "mean particle-particle contacts per particle at an instant "
                                      "(vibration-state reference)"),
    "state_lift_over_amplitude": Number("1", "peak-to-peak lift of the bed's centre of mass over the container, "
                                             "over the drive amplitude A (vibration-state measure)"),
    "state_shaking_strength": Number("1", "shaking strength S = (A omega)^2 / (g d)"),
    "state_enduring_coordination": Number("1", "particle pairs per particle within 2 % of a diameter of touching "
                                               "in two consecutive frames (vibration-state measure)"),
    "state_top_enduring_coordination": Number("1", "particle pairs per particle of the top two layers within 2 % "
                                                   "of a diameter of touching in two consecutive frames "
                                                   "(vibration-state reference)"),
    "state_rest_coordination": Number("1", "particle pairs per particle of the top two layers within 2 % of a "
                                           "diameter of touching in the bed at rest the run started from "
                                           "(vibration-state reference)"),
    "state_enduring_ratio": Number("1", "state_top_enduring_coordination over state_rest_coordination: the share "
                                        "of its contacts at rest the top of the bed keeps (vibration-state "
                                        "measure)"),
    "state_geometric_coordination": Number("1", "particle pairs per particle within 2 % of a diameter of "
                                                "touching, one frame (vibration-state reference)"),
    "state_packing_half_period": Number("1", "particle-weighted mean packing fraction of the height bins at "
                                             "phase 0.5 (vibration-state reference)"),
    "state_ke_top_ratio": Number("1", "kinetic energy per particle of the top tenth of the bed over the bed's, "
                                      "at phase 0.5 (vibration-state reference)"),
    "state_period_multiple": Number("1", "response period in drive periods (vibration-state reference)"),
    "response_blocks": Number("1", "blocks of whole response periods the half-widths come from"),
    "response_block_periods": Number("1", "drive periods per block"),
}

# dem.nc (coupling.pipeline)
DEM = {"time_step": Number("s", "DEM time step the run took")}

# acoustic.nc (coupling.stages.sound)
ACOUSTIC = {
    "sample_interval": Number("s", "interval of the sound source records"),
    "dem_steps_per_sample": Number("1", "DEM steps per source record"),
    "time_compression": Number("1", "time compression of the softened contacts' impacts (Hertz duration ratio)"),
    "f_nyquist": Number("Hz", "Nyquist frequency of the source records"),
    "segments": Number("1", "spectral segments the source records are cut into"),
    "window": Number("s", "duration of the analysis window the sound covers"),
}

# frames.nc (coupling.record.frames)
FRAMES = {
    "frequency": Number("Hz", "drive frequency"),
    "period": Number("s", "drive period"),
    "t_start": Number("s", "time of the window start the phases count from"),
    "frames_requested": Number("1", "frames asked for per drive period"),
    "sample_stride": Number("1", "record samples between frames"),
    "container_inner_radius": Number("m", "inner radius of the container"),
    "container_inner_height": Number("m", "inner height of the container"),
    "container_wall_thickness": Number("m", "wall, bottom and lid thickness of the container"),
    "container_lid": Number("1", "whether the container has a lid", flag="open closed"),
}
