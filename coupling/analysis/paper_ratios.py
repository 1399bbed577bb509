"""The paper's ratios (docs/physics.md §7), under their own names: ratios, not a distribution.

The paper measures three numbers it calls shares: α_c = cot φ (eq. 19, energy.nc
``loss_factor``, set by coupling.analysis.vibration), α_a = Q_A / Q (eq. 28) and α_h = Q_H / Q
(eq. 36), with Q its eq. 38 input energy, Σ over periods of ½ m v̄² (m the bed mass, v̄ the
container's mean speed over the period). Q is not the work the shaker does, and cot φ is a loss
factor that depends on the container mass, so the three need not lie in [0, 1] nor sum to 1;
the energy distribution is coupling.analysis.share's.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from coupling.output.cf import number


def input_energy_paper(series: xr.Dataset, bed_mass: float, frequency: float) -> float:
    """Eq. 38 over the analysis window: n periods × ½ m v̄², v̄ = mean |v_c| over the window."""
    v = np.abs(series.container_v.values[:-1])  # samples span whole periods: drop the closing one
    t = series.time.values
    periods = (t[-1] - t[0]) * frequency
    return float(periods * 0.5 * bed_mass * np.mean(v) ** 2) if v.size else float("nan")


def paper_ratio_variables(energy: xr.Dataset, case, q_paper: float) -> dict:
    """``input_energy_paper``, ``paper_acoustic_ratio`` (Q_A/Q) and ``paper_thermal_ratio`` (Q_H/Q)."""
    nan = float("nan")
    ratio = lambda a, b: a / b if b else nan  # nothing moved: undefined, not an error
    window = float(number(energy, "window_end", nan)) - float(number(energy, "window_start", nan))
    q_run = q_paper * case.thermal.duration / window if window > 0 else nan
    sound = float(energy.acoustic_energy.sum()) if "acoustic_energy" in energy else nan
    stored = float(energy.heat_stored_paper) if "heat_stored_paper" in energy else nan
    return {
        "input_energy_paper": ((), q_paper, {"units": "J", "long_name": "paper eq. 38 input energy Q over the "
                                             "analysis window: periods x 1/2 m_bed mean(|v_c|)^2"}),
        "paper_acoustic_ratio": ((), ratio(sound, q_paper), {
            "units": "1", "long_name": "paper eq. 28 alpha_a = Q_A / Q: sound radiated (all bands, both paths) "
            "over the paper's input energy of the window; a ratio, not a share of the input work"}),
        "paper_thermal_ratio": ((), ratio(stored, q_run), {
            "units": "1", "long_name": "paper eq. 36 alpha_h = Q_H / Q: heat_stored_paper over the paper's "
            "input energy scaled to thermal.duration; a ratio, not a share of the input work"}),
    }


def with_paper_ratios(energy: xr.Dataset, case, q_paper: float) -> xr.Dataset:
    return energy.assign(paper_ratio_variables(energy, case, q_paper))
