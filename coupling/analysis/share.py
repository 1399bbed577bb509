"""The energy distribution of a steady analysis window, from the ledger (docs/physics.md §7).

Over the window the ledger balances exactly as

    W_in = ΣD + D_air + ΔE + X + r

(input work, dissipation by mechanism and contact, the interstitial air's drag, stored-energy
change, net spring-stiffness exchange of the Mindlin tangential springs, closure residual). X < 0 is energy the springs
*release* (their stiffness rises with the overlap while they are loaded): a source beside the
input work, not a sink. So the distribution is taken over the energy supplied

    E = W_in + max(−X, 0)

and its rows (``share[form]``), which sum to 1 exactly, are

    collision        (ΣD − Q_A) / E, broken down as ``collision_share[mechanism, contact]``
    acoustic         Q_A / E (sound radiated to the room; NaN when acoustics did not run, and
                     then collision keeps the whole ΣD)
    air_drag         D_air / E (work of the air's drag relative to the air, dem/air.py; 0 when
                     air.drag = off)
    spring_exchange  max(X, 0) / E  (energy the springs absorbed; 0 when they released)
    other            (ΔE + r) / E   (stored-energy change and closure residual)

``spring_release_share`` = max(−X, 0) / E is the part of E the springs supplied (the input work
supplied the rest). The sound model does not resolve mechanisms, so Q_A is taken out of every
collision entry in proportion to its dissipation. ``thermal_share`` (written by the heat
stage, coupling.stages.heat) = heat_stored / heat_generated at the end of the heat run is the
part of the collision share still stored as heat; it is not added to the rows.

Each row has a 95 % half-width (``share_half_width[form]``, ``collision_share_half_width``):
the delta-method interval of a ratio (coupling.analysis.intervals.ratio_interval) over the
window's response blocks (coupling.analysis.blocks), every row of a window with the batch size
of the block supplies less its stored-energy change, whose swings telescope over the window
(``stored_change``, coupling.analysis.intervals docstring). Q_A is known only for the whole window, so the acoustic row's blocks
take it in proportion to each block's dissipation: its half-width leaves out how the
sound-to-dissipation ratio itself varies.

A distribution is a property of a steady state: where the window is not steady, or the input
work is ≤ 0, every share and half-width is NaN and the global attribute ``share_reason`` says
why ("" where the shares are defined).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from coupling.analysis.blocks import HALF_WIDTH_SUFFIX, Blocks, Verdict, half_width_attrs
from coupling.analysis.intervals import batch_size, ratio_interval

FORMS = ["collision", "acoustic", "air_drag", "spring_exchange", "other"]

DEFINITIONS = {
    "energy_supplied": "input_work + max(-sum(spring_stiffness_exchange), 0)",
    "collision": "(sum of dissipation - sum of acoustic_energy) / energy_supplied",
    "acoustic": "sum of acoustic_energy / energy_supplied (NaN when acoustics did not run)",
    "air_drag": "air_drag / energy_supplied",
    "spring_exchange": "max(sum(spring_stiffness_exchange), 0) / energy_supplied",
    "other": "(stored_energy_change + closure_residual) / energy_supplied",
}


def share_reason(energy: xr.Dataset, verdict: Verdict) -> str:
    """Why the window has no distribution ("" when it has one)."""
    reasons = []
    if not verdict.steady:
        reasons.append(f"window not steady ({verdict.reason})")
    w_in = float(energy.input_work)
    if not w_in > 0:
        reasons.append(f"input work {w_in:.3g} J ≤ 0: the container did no net work on the bed over the window")
    return "; ".join(reasons)


def _sum(energy: xr.Dataset, name: str) -> float:
    return float(energy[name].sum()) if name in energy else float("nan")


def share_variables(energy: xr.Dataset, blocks: Blocks, reason: str) -> dict:
    """``energy_supplied``, ``share[form]``, ``collision_share[mechanism, contact]``,
    ``spring_release_share`` and the half-widths (module docstring)."""
    nan = float("nan")
    diss = energy.dissipation
    d_total = float(diss.sum())
    x = float(energy.spring_stiffness_exchange.sum())
    released = max(-x, 0.0)
    supplied = float(energy.input_work) + released
    sound = _sum(energy, "acoustic_energy")
    sound0 = 0.0 if np.isnan(sound) else sound
    keep = 1.0 - sound0 / d_total if d_total > 0 else 1.0  # part of each dissipation term not radiated
    per = 1.0 / supplied if supplied > 0 else nan  # no energy supplied: no distribution (share_reason)
    air = float(energy.air_drag) if "air_drag" in energy else 0.0
    values = {"collision": (d_total - sound0) * per, "acoustic": sound * per, "air_drag": air * per,
              "spring_exchange": max(x, 0.0) * per,
              "other": float(energy.stored_energy_change + energy.closure_residual) * per}
    by_mechanism = diss.values * keep * per
    hw = {f: nan for f in FORMS}
    hw_mech = np.full(diss.shape, nan)
    batch = 0
    if blocks.count:
        b_x = blocks.spring_exchange.sum(axis=1)
        b_d = blocks.dissipation.sum(axis=(1, 2))
        b_air = blocks.air_drag if blocks.air_drag is not None else np.zeros_like(b_d)
        denominator = blocks.input_work + (-b_x if x < 0 else 0.0)
        de = blocks.stored_change  # the input work's stored-energy swings telescope (intervals docstring)
        batch = batch_size(denominator - de)
        interval = lambda numerator, holds=False: ratio_interval(
            numerator, denominator, size=batch, stored_change=de, numerator_holds_stored=holds).half_width
        numerators = {"collision": b_d * keep, "spring_exchange": b_x if x > 0 else np.zeros_like(b_x),
                      "air_drag": b_air,
                      "acoustic": sound * b_d / d_total if d_total > 0 and np.isfinite(sound) else None}
        hw.update({f: interval(n) for f, n in numerators.items() if n is not None})
        hw["other"] = interval(blocks.input_work - b_d - b_x - b_air, holds=True)  # ΔE + closure
        for i in np.ndindex(*diss.shape):
            hw_mech[i] = interval(blocks.dissipation[(slice(None),) + i] * keep)
    if reason:
        values = {f: nan for f in values}
        hw = {f: nan for f in hw}
        by_mechanism, hw_mech = by_mechanism * nan, hw_mech * nan
    share_attrs = {"units": "1", "long_name": "energy distribution of the analysis window: share of the energy "
                   "supplied by form (rows sum to 1)", "ancillary_variables": "share" + HALF_WIDTH_SUFFIX,
                   **{f"definition_{k}": v for k, v in DEFINITIONS.items()}}
    mech_attrs = {"units": "1", "long_name": "collision share by mechanism and contact class: dissipation less "
                  "its part of the radiated sound, over energy_supplied (sums to share[collision])",
                  "ancillary_variables": "collision_share" + HALF_WIDTH_SUFFIX}
    hw_extra = {"batch_size": batch, "denominator": "energy supplied per response block"}
    return {
        "energy_supplied": ((), supplied, {"units": "J", "long_name": "energy supplied over the analysis window: "
                                           "input work + energy released by the tangential springs",
                                           "definition": DEFINITIONS["energy_supplied"]}),
        "share": (("form",), np.array([values[f] for f in FORMS]), share_attrs),
        "share" + HALF_WIDTH_SUFFIX: (("form",), np.array([hw[f] for f in FORMS]),
                                      half_width_attrs(share_attrs, **hw_extra)),
        "collision_share": (diss.dims, by_mechanism, mech_attrs),
        "collision_share" + HALF_WIDTH_SUFFIX: (diss.dims, hw_mech, half_width_attrs(mech_attrs, **hw_extra)),
        "spring_release_share": ((), nan if reason else released * per,
                                 {"units": "1", "long_name": "part of energy_supplied released by the tangential "
                                  "springs (a source beside the input work, not a row of share)"}),
    }


def with_share(energy: xr.Dataset, blocks: Blocks, verdict: Verdict) -> xr.Dataset:
    reason = share_reason(energy, verdict)
    energy = energy.assign(share_variables(energy, blocks, reason)).assign_coords(form=FORMS)
    energy.attrs["share_reason"] = reason
    return energy
