"""The analysis window cut into response blocks, and the 95 % half-widths of its powers.

dem.nc's series has a sample at every drive-period boundary of the window (``samples_per_period``
records per period) and the ledger's quantities are cumulative, so the increments between the
boundaries of m consecutive periods (a response block, m the response period in drive periods)
are exact block books: input work, dissipation by mechanism and contact, spring exchange,
stored-energy change, the air's drag. :func:`response_blocks` takes the last whole blocks of the window (the
part furthest from the transient; a remainder of fewer than m periods at its start is left out
of the blocks, not of the window totals). coupling.analysis.intervals turns the block values
into half-widths: :func:`power_interval_variables` for ``input_power`` and
``dissipation_power``; coupling.analysis.share for the shares.

:func:`window_verdict` is the one place that reads the block multiple m and the steadiness
verdict from energy.nc; everything downstream takes them from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from coupling.analysis.intervals import CONFIDENCE, balance_interval, mean_interval
from coupling.output.cf import number

HALF_WIDTH_SUFFIX = "_half_width"


@dataclass(frozen=True)
class Verdict:
    """Block multiple and steadiness of the analysis window."""

    multiple: int     # drive periods per response block (0: no response analysis)
    steady: bool
    reason: str       # why not steady ("" when steady)


def window_verdict(energy: xr.Dataset) -> Verdict:
    """The window's block multiple and steadiness, from energy.nc's ``response_period_multiple``,
    ``steady`` and ``steady_reason`` (or ``steadiness_warning``), each a variable or an attribute."""
    def get(name, default=None):
        if name in energy.variables:
            v = energy[name].values
            return v.item() if v.ndim == 0 else v
        return energy.attrs.get(name, default)

    multiple = get("response_period_multiple")
    if multiple is None:
        return Verdict(0, False, "no response analysis of the window (no drive, or no analysis periods)")
    steady = bool(int(get("steady", 0)))
    reason = "" if steady else str(get("steady_reason", get("steadiness_warning", "")) or "not steady")
    return Verdict(int(multiple), steady, reason)


@dataclass(frozen=True)
class Blocks:
    """Per-block increments of the window's books (leading axis: block)."""

    multiple: int
    duration: np.ndarray        # s
    input_work: np.ndarray      # J
    dissipation: np.ndarray     # J, (block, mechanism, contact)
    spring_exchange: np.ndarray  # J, (block, contact)
    stored_change: np.ndarray   # J
    air_drag: np.ndarray | None = None  # J, the interstitial air's drag (None: a series without it)

    @property
    def count(self) -> int:
        return int(self.duration.size)


def _stored(s: xr.Dataset) -> np.ndarray:
    return (s.kinetic_energy_translational + s.kinetic_energy_rotational + s.potential_energy
            + s.elastic_energy).values


def response_blocks(series: xr.Dataset, samples_per_period: int, multiple: int) -> Blocks:
    """The last whole response blocks of m = ``multiple`` drive periods in the window's series."""
    step = int(samples_per_period) * int(multiple)
    n = series.sizes["time"] - 1
    count = n // step if step > 0 else 0
    idx = np.arange(n - count * step, n + 1, step) if count else np.zeros(0, dtype=int)
    s = series.isel(time=idx)
    d = lambda x: np.diff(np.asarray(x), axis=0)
    return Blocks(multiple=int(multiple), duration=d(s.time.values), input_work=d(s.input_work_cumulative.values),
                  dissipation=d(s.dissipation_cumulative.transpose("time", "mechanism", "contact").values),
                  spring_exchange=d(s.spring_exchange_cumulative.transpose("time", "contact").values),
                  stored_change=d(_stored(s)),
                  air_drag=d(s.air_drag_cumulative.values) if "air_drag_cumulative" in s else None)


def half_width_attrs(parent: xr.DataArray | dict, **extra) -> dict:
    """Attributes of ``<name>_half_width``: the parent's units, a long_name that says what it is."""
    attrs = parent.attrs if isinstance(parent, xr.DataArray) else parent
    return {"units": attrs.get("units", "1"),
            "long_name": f"{100 * CONFIDENCE:g} % confidence half-width of: {attrs.get('long_name', '')}",
            "confidence": CONFIDENCE,
            "method": "batch means over response blocks (coupling.analysis.intervals)", **extra}


def link(energy: xr.Dataset, name: str) -> None:
    """CF ancillary_variables: the variable names its half-width."""
    energy[name].attrs["ancillary_variables"] = name + HALF_WIDTH_SUFFIX


def power_interval_variables(energy: xr.Dataset, blocks: Blocks) -> dict:
    """``input_power_half_width``, ``dissipation_power`` (window dissipation / duration) and its half-width."""
    nan = float("nan")
    diss = energy.dissipation
    duration = float(number(energy, "window_end")) - float(number(energy, "window_start"))
    rate = lambda x: x / blocks.duration.reshape((-1,) + (1,) * (x.ndim - 1))
    p_in = balance_interval(rate(blocks.input_work), rate(blocks.stored_change)).half_width if blocks.count else nan
    hw = np.full(diss.shape, nan)
    if blocks.count:
        per_block = rate(blocks.dissipation)
        for i in np.ndindex(*diss.shape):
            hw[i] = mean_interval(per_block[(slice(None),) + i]).half_width
    power_attrs = {"units": "W", "long_name": "mean dissipation power over the analysis window, dissipation / "
                   "window duration", "ancillary_variables": "dissipation_power" + HALF_WIDTH_SUFFIX}
    return {
        "input_power" + HALF_WIDTH_SUFFIX: ((), p_in, half_width_attrs(energy.input_power)),
        "dissipation_power": (diss.dims, diss.values / duration if duration > 0 else diss.values * nan, power_attrs),
        "dissipation_power" + HALF_WIDTH_SUFFIX: (diss.dims, hw, half_width_attrs(power_attrs)),
    }


def with_power_intervals(energy: xr.Dataset, blocks: Blocks) -> xr.Dataset:
    energy = energy.assign(power_interval_variables(energy, blocks))
    link(energy, "input_power")
    energy.attrs.update(response_blocks=blocks.count, response_block_periods=blocks.multiple)
    return energy
