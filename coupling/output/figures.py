"""Figures written with each run (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coupling.output.files import atomic_write  # noqa: E402


def save_figure(fig, path: Path):
    """Atomic PNG write: a figure is never seen half-written."""
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight"))
    finally:
        plt.close(fig)


def ke_profile_figure(dem, path, title: str = "") -> Path:
    """Kinetic energy per particle against height at each recorded phase (paper Fig. 2 style)."""
    path = Path(path)
    h = dem.height.values * 1e3
    fig, ax = plt.subplots(figsize=(4.2, 4.8))
    for ph in dem.phase.values:
        sel = dict(phase=ph)
        count = dem.particles_per_bin.sel(sel).values
        ket = dem.ke_profile_translational.sel(sel).values
        ker = dem.ke_profile_rotational.sel(sel).values
        with np.errstate(invalid="ignore", divide="ignore"):
            per_t = np.where(count > 0, ket / count, np.nan)
            per_r = np.where(count > 0, ker / count, np.nan)
        ax.plot(per_t, h, "o-", ms=3, label=f"translational, t = {ph:g} T")
        ax.plot(per_r, h, "s--", ms=3, label=f"rotational, t = {ph:g} T")
    if any((np.asarray(line.get_xdata(), float) > 0).any() for line in ax.get_lines()):
        ax.set_xscale("log")  # a bed that never moved has no energy to put on a log axis
    ax.set_xlabel("kinetic energy per particle (J)")
    ax.set_ylabel("height above the container bottom (mm)")
    ax.set_title(title or "kinetic energy against height")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    save_figure(fig, path)
    return path
