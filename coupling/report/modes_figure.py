"""Figures of the modal wall model (``acoustic.wall_model = "modal"``): the cup's mode shapes in
its (r, z) section, and the outer faces' normal-velocity spectra of a run.

:func:`mode_shapes_figure` draws section modes of an :class:`acoustic.cup_modes.CupModes` (the
bench of docs/cup_modes.md draws its figure with it too); :func:`wall_velocity_figure` draws
acoustic.nc's ``wall_velocity_psd`` with the modes' frequencies marked; :func:`modal_figures` is
what ``graindamp report`` calls: both figures for a run whose acoustic.nc carries the modal
variables, the modes solved again (read from the cache, coupling.stages.sound_modal) from the
recorded case, and drawn only where their frequencies are those the run recorded.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from coupling.output.figures import save_figure  # noqa: E402

__all__ = ["first_section_modes", "draw_section_mode", "mode_shapes_figure", "wall_velocity_figure",
           "recorded_cup_modes", "modal_figures"]


def first_section_modes(modes, count: int) -> list[int]:
    """The section modes (columns of ``modes.shapes``) of the lowest ``count`` distinct modes, a
    cos/sin pair counted once."""
    picks = []
    for k in range(modes.frequency.size):
        if modes.section[k] not in picks:
            picks.append(int(modes.section[k]))
        if len(picks) == count:
            break
    return picks


def draw_section_mode(ax, modes, s: int, label: str = "") -> None:
    """Section mode ``s`` on ``ax``: the rest mesh in grey, the displaced one (U, W; scaled to
    12 % of the cup) coloured by |(U, V, W)|, the circumferential V in the colour only."""
    mesh, cup = modes.mesh, modes.cup
    uvw = modes.section_values(mesh.p[0], mesh.p[1])[s]
    span = max(cup.outer_radius, cup.inner_height + 2 * cup.wall_thickness)
    scale = 0.12 * span / max(np.abs(uvw).max(), 1e-300)
    corners = mesh.t.T
    ax.add_collection(PolyCollection(mesh.p.T[corners] * 1e3, facecolor="none", edgecolor="0.8", linewidth=0.4))
    moved = (mesh.p + scale * uvw[[0, 2]]).T[corners] * 1e3
    ax.add_collection(PolyCollection(moved, array=np.linalg.norm(uvw, axis=0)[corners].mean(1),
                                     cmap="viridis", edgecolor="k", linewidth=0.2))
    top = cup.inner_height + (cup.wall_thickness if cup.lid else 0.0)
    ax.set_xlim(-2, cup.outer_radius * 1e3 + 8)
    ax.set_ylim(-cup.wall_thickness * 1e3 - 6, top * 1e3 + 6)
    ax.set_aspect("equal")
    ax.set_title(f"{modes.section_frequency[s]:.0f} Hz, n = {modes.section_harmonic[s]}"
                 + (f"\n{label}" if label else ""), fontsize=7)
    ax.tick_params(labelsize=6)


def mode_shapes_figure(rows, path, count: int = 6, title: str = "") -> Path:
    """One row of ``count`` section modes per entry of ``rows`` ((row title, CupModes) pairs)."""
    path = Path(path)
    fig, axes = plt.subplots(len(rows), count, figsize=(2.1 * count, 2.9 * len(rows)), squeeze=False)
    for axrow, (name, modes) in zip(axes, rows):
        labels = modes.labels()
        picks = first_section_modes(modes, count)
        for ax, s in zip(axrow, picks):
            draw_section_mode(ax, modes, s, labels[s].split(" (")[0])
        for ax in axrow[len(picks):]:
            ax.set_axis_off()
        axrow[0].set_ylabel(f"{name}\nz (mm)", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("r (mm)", fontsize=7)
    fig.suptitle(title or "cup modes in the (r, z) section; colour |(U, V, W)|, grey the rest shape, "
                 "u_θ only in the colour", fontsize=8)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.08, top=0.9, wspace=0.25, hspace=0.45)
    save_figure(fig, path)
    return path


def wall_velocity_figure(acoustic, path, title: str = "") -> Path:
    """The outer faces' mean-square normal-velocity PSD (acoustic.nc ``wall_velocity_psd``), each
    face and the whole surface, with the natural frequencies of the modes as ticks."""
    path = Path(path)
    psd = acoustic["wall_velocity_psd"]
    f = psd.frequency.values
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ok = f > 0
    for face in psd.outer_face.values:
        y = psd.sel(outer_face=face).values
        if np.any(y[ok] > 0):
            ax.semilogy(f[ok] / 1e3, np.where(y[ok] > 0, y[ok], np.nan), lw=1.0, label=str(face))
    if "wall_velocity_psd_surface" in acoustic:
        y = acoustic["wall_velocity_psd_surface"].values
        ax.semilogy(f[ok] / 1e3, np.where(y[ok] > 0, y[ok], np.nan), "k", lw=1.4, label="whole outer surface")
    if "mode_frequency" in acoustic.coords or "mode_frequency" in acoustic:
        for fk in np.unique(acoustic["mode_frequency"].values):
            ax.axvline(fk / 1e3, color="0.6", lw=0.3, ymax=0.04)
    top = float(acoustic["mode_frequency"].max()) if "mode_frequency" in acoustic else f[-1]
    ax.set_xlim(0, min(f[-1], 1.5 * top) / 1e3)
    ax.set_xlabel("frequency (kHz); ticks: the cup's modes")
    ax.set_ylabel("normal velocity PSD, mean square over the face (m² s⁻² Hz⁻¹)")
    ax.set_title(title or "outer wall velocity (modal wall model)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return path


def recorded_cup_modes(case: dict):
    """The modes a recorded case (manifest.json's ``case``) solved, from the mode cache (or solved
    again), or None where the record does not say enough."""
    # here, not at the top: a report of a run without modal variables never loads scikit-fem
    from acoustic.axisym_elastic import Solid
    from acoustic.cup_modes import Cup, cup_modes
    from coupling.stages.sound_modal import modes_cache_dir

    try:
        c, a = case["container"], case.get("acoustic", {})
        wm = case["materials"][c["material"]]
        cup = Cup(float(c["inner_radius"]), float(c["inner_height"]), float(c["wall_thickness"]), bool(c["lid"]))
        solid = Solid(float(wm["youngs_modulus"]), float(wm["poisson_ratio"]), float(wm["density"]))
        support, f_max = a.get("wall_support", "clamped"), float(a.get("modal_f_max", 20e3))
    except (KeyError, TypeError, ValueError):
        return None
    return cup_modes(cup, solid, support, f_max=f_max, cache_dir=modes_cache_dir())


def modal_figures(acoustic, case: dict, out: Path, title: str = "") -> tuple[list[tuple[Path, str]], list[str]]:
    """The report's modal figures, as (path, caption) pairs, and the lines saying what was not drawn."""
    figures, skipped = [], []
    if acoustic is None or "wall_velocity_psd" not in acoustic:
        return figures, skipped
    figures.append((wall_velocity_figure(acoustic, out / "wall_velocity.png", title),
                    "the cup's outer faces: normal-velocity PSD, mean square over each face and the whole "
                    "surface (modal wall model); ticks: the modes' natural frequencies"))
    modes = recorded_cup_modes(case)
    recorded = np.asarray(acoustic["mode_frequency"].values) if "mode_frequency" in acoustic else None
    if modes is None or recorded is None or modes.frequency.shape != recorded.shape \
            or not np.allclose(modes.frequency, recorded, rtol=1e-9):
        skipped.append("cup mode shapes: the recorded case's modes could not be solved again as the run had them")
        return figures, skipped
    support = case.get("acoustic", {}).get("wall_support", "clamped")
    name = f"bottom {support}, lid {'on' if modes.cup.lid else 'off'}"
    figures.append((mode_shapes_figure([(name, modes)], out / "cup_modes.png", title=title),
                    f"the cup's six lowest modes ({name}) in the (r, z) section, of the "
                    f"{modes.frequency.size} below {modes.f_max:g} Hz that the wall path used"))
    return figures, skipped
