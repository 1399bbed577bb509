"""Vibration response of a run: the virtual impedance head applied to dem.nc.

Turns the recorded container motion and bed force into the paper's power-flow numbers
(``coupling.analysis.impedance``) and the variables energy.nc carries: ``input_power_eq15``,
``loss_factor``, ``dynamic_mass``, with the force's response period and the comparison with the
ledger's input power as attributes. The steadiness verdict is not the impedance head's: it is
coupling.analysis.steady's, on the ledger's exact per-period books.

The bed force used is the record-interval mean when dem.nc has it (``bed_force_mean``: the
impulse delivered over each record interval divided by its length, which does not alias the
microsecond impacts), else the instantaneous samples. An interval mean is the true force
seen through a boxcar of the record interval Δt, which scales the drive-frequency component by
sinc(f Δt); that known factor is divided out.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from coupling.analysis.impedance import analyse_impedance_head, energy_balance_mismatch


def response_variables(series: xr.Dataset, *, container_mass: float, frequency: float,
                       samples_per_period: int, gravity: float, bed_mass: float,
                       ledger_input_power: float) -> tuple[dict, dict]:
    """(variables, attributes) for energy.nc from the analysis-window series."""
    n = series.sizes["time"] - 1  # the closing sample repeats phase 0
    s = series.isel(time=slice(0, n)) if "bed_force_mean" not in series else series.isel(time=slice(1, n + 1))
    if "bed_force_mean" in series:
        fz = s.bed_force_mean.sum("wall").values
        dt_rec = 1.0 / (frequency * samples_per_period)
        x = math.pi * frequency * dt_rec
        gain = math.sin(x) / x
        # the interval mean ending at t_n is centred half an interval earlier
        t = s.time.values - 0.5 * dt_rec
        v = np.interp(t, series.time.values, series.container_v.values)
        a = np.interp(t, series.time.values, series.container_a.values)
        source = "record-interval mean (sinc-corrected)"
    else:
        fz, t = s.bed_force.sel(component="z").values, s.time.values
        v, a = s.container_v.values, s.container_a.values
        gain, source = 1.0, "instantaneous samples"
    head = analyse_impedance_head(t, v, a, fz / gain, container_mass, frequency, samples_per_period,
                                  gravity, bed_mass * gravity)
    pf = head.power_flow
    # (P_eq15 - P_ledger) / P_ledger: the impedance head against the exact per-step work
    mism = energy_balance_mismatch(ledger_input_power, pf.input_power, 0.0)
    u = lambda units, name, **kw: {"units": units, "long_name": name, **kw}
    variables = {
        "input_power_eq15": ((), pf.input_power, u("W", "P_in = 1/2 |F||V| cos(phi), paper eq. 15, from the "
                                                 "drive-frequency Fourier coefficients of the shaker force and "
                                                 "the container velocity over whole response periods")),
        "loss_factor": ((), pf.loss_factor, u("1", "alpha_c = cot(phi), paper eq. 19")),
        "dynamic_mass": ((), pf.dynamic_mass, u("kg", "|F| sin(phi) / (omega |V|), paper eq. 18 "
                                              "(container + the bed's effective mass)")),
        "shaker_force_phase": ((), pf.phase, u("rad", "phi = arg(F) - arg(V)")),
        "period_power": (("period",), np.array(head.period_power),
                         u("W", "<f v> over each drive period of the analysis window")),
    }
    attrs = {
        "impedance_force_source": source,
        "impedance_response_period_multiple": int(head.response.multiple),
        "impedance_response_periodic": int(head.response.periodic),
        "eq15_relative_to_ledger": float(mism) if np.isfinite(mism) else float("nan"),
        "static_weight": "carried by the shaker: f = M_c a - F_bed,z + M_c g",
        "container_mass": container_mass,
    }
    return variables, attrs
