"""energy.nc, the one home of its schema: what a run's energy went where, from every stage.

:func:`energy_dataset` books the DEM's analysis window (input work, dissipation by mechanism
and contact, the air's drag, stored energy, spring exchange, closure) from dem.nc's series; the sound and heat
stages read it (window bounds, input power). :func:`energy_file` then assembles the file in a
fixed order: the books, the steadiness verdict (coupling.analysis.steady, judged by the DEM
stage), the impedance-head response and the vibration state (coupling.analysis.vibration,
.states), the sound radiated by band and path (from acoustic.nc), the heat terms (from the heat
stage), the 95 % half-widths of the powers from the window's response blocks
(coupling.analysis.blocks), the paper's ratios (coupling.analysis.paper_ratios) and the energy
distribution (coupling.analysis.share). A new energy.nc variable goes into one of these steps here.
The steps keep their numbers as attributes while they build the file (they read each other's:
the window bounds); the finished file holds them as scalar variables (coupling.output.scalars.ENERGY).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from coupling.analysis.blocks import response_blocks, window_verdict, with_power_intervals
from coupling.analysis.paper_ratios import input_energy_paper, with_paper_ratios
from coupling.analysis.share import with_share
from coupling.analysis.states import STATES, classify, state_metrics
from coupling.analysis.vibration import response_variables
from coupling.output import scalars
from coupling.output.cf import is_number, move_numbers
from dem.ledger import CONTACTS, MECHANISMS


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
    # the interstitial air's drag (dem/air.py): a series from before it has none
    air = (float(last.air_drag_cumulative - first.air_drag_cumulative) if "air_drag_cumulative" in s
           else 0.0)
    residual = w_in - d_stored - float(diss.sum()) - float(exchange.sum()) - air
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
            "air_drag": ((), air, a("J", "work of the interstitial air's drag on the bed relative to the air, "
                                   "over the analysis window (air.drag; 0 when off)")),
            "stored_energy_change": ((), d_stored, a("J", "change of kinetic + potential + elastic energy")),
            "spring_stiffness_exchange": (("contact",), exchange.values,
                                          a("J", "energy absorbed (negative: released) by the Mindlin tangential "
                                            "springs when their stiffness changes with the normal overlap; a "
                                            "model term of the balance, not a dissipation")),
            "closure_residual": ((), residual, a("J", "input_work - stored_energy_change - total dissipation "
                                                 "- air_drag - spring_stiffness_exchange")),
            "closure_relative": ((), residual / w_in if w_in else float("nan"),
                                 a("1", "closure_residual / input_work")),
            "input_work_throughput": ((), throughput, a("J", "sum over the record intervals of |work of the "
                                                        "container on the bed|: the energy moved in and out")),
            "closure_relative_throughput": ((), residual / throughput if throughput else float("nan"),
                                            a("1", "closure_residual / input_work_throughput (meaningful also "
                                              "when input_work is ~0, as below Γ = 1)")),
        },
        coords={"mechanism": list(MECHANISMS), "contact": list(CONTACTS)},
        attrs={**attrs, "window_start": float(first.time), "window_end": float(last.time)},
    )
    return ds


def steadiness_variables(v) -> dict:
    """energy.nc's steadiness verdict (a coupling.analysis.steady.Verdict) as variables."""
    a = lambda units, name, **kw: {"units": units, "long_name": name, **kw}
    flag = lambda name, meanings: ((), np.int8(getattr(v, name)), a(
        "1", f"{name} verdict on the analysis window (coupling.analysis.steady)",
        flag_values=np.array([0, 1], dtype=np.int8), flag_meanings=meanings))
    return {
        "steady": flag("steady", "not_steady steady"),
        "steady_reason": ((), v.reason, {"long_name": "which steadiness or convergence test failed, by how much, "
                                         "what to change; empty when the window is steady and converged"}),
        "converged": flag("converged", "not_converged converged"),
        "transient_periods": ((), np.int32(v.transient_periods), a("1", "drive periods run before the window")),
        "analysis_periods": ((), np.int32(v.analysis_periods), a("1", "drive periods in the analysis window")),
        "response_period_multiple": ((), np.int32(v.multiple), a(
            "1", "response period in drive periods, from the per-period input work (the blocks of the tests)")),
    }


def with_response(energy: xr.Dataset, series: xr.Dataset, case, *, bed_mass: float,
                  samples_per_period: int, steadiness=None, frames: xr.Dataset | None = None,
                  rest_coordination: float | None = None) -> xr.Dataset:
    """The impedance head's response (paper eqs. 15-19), the steadiness verdict (``steadiness``,
    from the DEM stage) and the vibration state (``frames``: frames.nc, for the lasting contacts;
    ``rest_coordination``: theirs in the bed at rest, coupling.analysis.states)."""
    if steadiness is not None:
        energy = energy.assign(steadiness_variables(steadiness))
    variables, attrs = response_variables(
        series, container_mass=case.container.mass, frequency=case.drive.frequency,
        samples_per_period=samples_per_period, gravity=case.dem.gravity,
        bed_mass=bed_mass, ledger_input_power=float(energy.input_power))
    energy = energy.assign(variables)
    energy.attrs.update(attrs)
    metrics = state_metrics(series, energy, case, frames=frames, rest_coordination=rest_coordination)
    energy = energy.assign(vibration_state=((), classify(metrics), {
        "long_name": "vibration state of the bed (coupling.analysis.states)", "comment": "one of: " + ", ".join(STATES)}))
    energy.attrs.update({f"state_{k}": v for k, v in metrics.items() if k not in ("frequency", "gamma")})
    return energy


def with_sound(energy: xr.Dataset, acoustic: xr.Dataset) -> xr.Dataset:
    """The sound radiated to the room over the window, by band and path, the sound generated into
    the air and the part absorbed before the room (from acoustic.nc, coupling.stages.sound_ledger),
    each also as a share of the input work."""
    method = acoustic.attrs["method"]
    terms = {"acoustic_energy": (acoustic.band_energy, "sound radiated to the room over the analysis window"),
             "acoustic_generated_energy": (acoustic.get("generated_energy"), "sound generated into the air over the "
                                           "analysis window (before the wall)"),
             "acoustic_generated_interior_energy": (acoustic.get("generated_energy_interior"), "sound generated "
                                                    "into the air inside the cup over the analysis window"),
             "acoustic_absorbed_energy": (acoustic.get("absorbed_energy"), "sound generated that does not reach the "
                                          "room: absorbed in the bed and the cup interior, or in the shaker table")}
    w_in = float(energy.input_work)
    out = {}
    for name, (da, long_name) in terms.items():
        if da is None:  # an acoustic.nc from before the ledger
            continue
        out[name] = (("band", "path"), da.values, {"units": "J", "long_name": long_name + ", by band and path",
                                                   "method": method})
        share = name.replace("_energy", "_share").replace("acoustic_share", "acoustic_radiated_share")
        out[share] = (("band", "path"), da.values / w_in if w_in else np.full(da.shape, np.nan), {
            "units": "1", "long_name": f"{name} / input_work: share of the input power, by band and path"})
    return energy.assign(out).assign_coords(band=acoustic.band.values, path=acoustic.path.values)


def with_heat(energy: xr.Dataset, heat) -> xr.Dataset:
    """The heat stage's terms (coupling.stages.heat.HeatResult), its numbers as ``heat_*``
    variables and its texts as ``heat_*`` attributes."""
    energy = xr.merge([energy, heat.energy_dataset()], combine_attrs="override")
    energy.attrs.update({f"heat_{k}": v for k, v in heat.attrs.items() if is_number(v) or isinstance(v, str)})
    return move_numbers(energy, scalars.THERMAL_IN_ENERGY)


def energy_file(books: xr.Dataset, series: xr.Dataset, case, *, bed_mass: float, samples_per_period: int,
                acoustic: xr.Dataset | None = None, heat=None, steadiness=None,
                frames: xr.Dataset | None = None, rest_coordination: float | None = None) -> xr.Dataset:
    """energy.nc from the DEM's books and whichever of the sound and heat stages ran."""
    energy = books
    driven = case.drive.frequency > 0
    if driven and series.sizes["time"] > samples_per_period:
        energy = with_response(energy, series, case, bed_mass=bed_mass, samples_per_period=samples_per_period,
                               steadiness=steadiness, frames=frames, rest_coordination=rest_coordination)
    verdict = window_verdict(energy)
    blocks = response_blocks(series, samples_per_period, verdict.multiple) if driven else None
    if blocks is not None and blocks.count:
        energy = with_power_intervals(energy, blocks)
    if acoustic is not None:
        energy = with_sound(energy, acoustic)
    if heat is not None:
        energy = with_heat(energy, heat)
    if driven:
        energy = with_paper_ratios(energy, case, input_energy_paper(series, bed_mass, case.drive.frequency))
    if blocks is not None:
        energy = with_share(energy, blocks, verdict)
    return move_numbers(energy, scalars.ENERGY)
