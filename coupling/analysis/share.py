"""The energy distribution share[view, form] (docs/physics.md §7): the paper's view and the ledger's.

The two views answer different questions and are never forced to agree:

* paper: the shares as the paper measures them: α_c = cot φ (eq. 19), α_a = Q_A / Q
  (eq. 28), α_h = Q_H / Q (eq. 36) with Q_H from virtual thermometers, α_o = 1 − the rest;
  Q is the paper's eq. 38 input energy, Σ over periods of ½ m v̄² (m the bed mass, v̄ the
  container's mean speed over the period), not the work the shaker does.
* ledger: fractions of the true input work W_in from the DEM ledger: collision = contact
  dissipation less the part radiated as sound, acoustic = sound radiated to the room,
  other = W_in − dissipation (change of stored mechanical energy, spring exchange, closure
  residual), and thermal = heat still stored at the end of the heat run over the input
  energy of that run. Collision, acoustic and other sum to 1; thermal is the part of the
  collision share that stays as heat, so it is not added to them.

A share whose physics did not run is NaN, and so is the paper view's α_o then; with no input
work (a bed the container never touches) every ledger share is NaN too.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

VIEWS = ["paper", "ledger"]
FORMS = ["collision", "acoustic", "thermal", "other"]

DEFINITIONS = {
    "paper/collision": "loss_factor = cot(phi), paper eq. 19",
    "paper/acoustic": "acoustic_energy (all bands, both paths) / input_energy_paper over the analysis window, eq. 28",
    "paper/thermal": "heat_stored_paper / (input_energy_paper scaled to thermal.duration), eq. 36",
    "paper/other": "1 - the three above, eq. 37",
    "ledger/collision": "(sum of dissipation - acoustic_energy) / input_work over the analysis window",
    "ledger/acoustic": "acoustic_energy / input_work over the analysis window",
    "ledger/thermal": "heat_stored / heat_input_energy at the end of the heat run (part of collision)",
    "ledger/other": "(input_work - sum of dissipation) / input_work",
}


def input_energy_paper(series: xr.Dataset, bed_mass: float, frequency: float) -> float:
    """Eq. 38 over the analysis window: n periods × ½ m v̄², v̄ = mean |v_c| over the window."""
    v = np.abs(series.container_v.values[:-1])  # samples span whole periods: drop the closing one
    t = series.time.values
    periods = (t[-1] - t[0]) * frequency
    return float(periods * 0.5 * bed_mass * np.mean(v) ** 2) if v.size else float("nan")


def share_variables(energy: xr.Dataset, case, q_paper: float) -> dict:
    """``share`` and ``input_energy_paper`` for energy.nc."""
    nan = float("nan")
    get = lambda name: float(energy[name]) if name in energy else nan
    w_in = get("input_work")
    dissipated = float(energy.dissipation.sum())
    sound = float(energy.acoustic_energy.sum()) if "acoustic_energy" in energy else nan
    window = float(energy.attrs.get("window_end", nan)) - float(energy.attrs.get("window_start", nan))
    q_run = q_paper * case.thermal.duration / window if window > 0 else nan
    # a share of nothing is undefined, not an error: a zero-gravity bed the container never
    # touches gets no input work and no heat
    ratio = lambda a, b: a / b if b else nan
    paper = [get("loss_factor"), ratio(sound, q_paper), ratio(get("heat_stored_paper"), q_run)]
    paper.append(1.0 - sum(paper))
    heat_in = get("heat_input_energy")
    sound_or_zero = 0.0 if np.isnan(sound) else sound
    ledger = [ratio(dissipated - sound_or_zero, w_in), ratio(sound, w_in), ratio(get("heat_stored"), heat_in),
              ratio(w_in - dissipated, w_in)]
    attrs = {"units": "1", "long_name": "energy distribution: share of the input energy by form",
             **{f"definition_{k.replace('/', '_')}": v for k, v in DEFINITIONS.items()}}
    return {
        "share": (("view", "form"), np.array([paper, ledger]), attrs),
        "input_energy_paper": ((), q_paper, {"units": "J", "long_name": "paper eq. 38 input energy Q over the "
                                             "analysis window: periods x 1/2 m_bed mean(|v_c|)^2"}),
    }


def with_share(energy: xr.Dataset, case, q_paper: float) -> xr.Dataset:
    return energy.assign(share_variables(energy, case, q_paper)).assign_coords(view=VIEWS, form=FORMS)
