"""energy.nc: the energy books of the DEM's analysis window, from dem.nc (coupling.record.series)."""

from __future__ import annotations

import numpy as np
import xarray as xr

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
        coords={"mechanism": list(MECHANISMS), "contact": list(CONTACTS)},
        attrs={**attrs, "window_start": float(first.time), "window_end": float(last.time)},
    )
    return ds
